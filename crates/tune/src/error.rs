//! The one error type of the crate.
//!
//! Every analysis validates its parameters first and returns a [`TuneError`] that names the
//! offending field, the missing column or the missing feature of the data, so the CLI can
//! print it as is.

use thiserror::Error;

/// Errors of the tuning analyses, the linear-systems core, the CSV reader and the plotter.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum TuneError {
    /// A parameter is out of its documented range (or NaN/inf).
    #[error("invalid parameter `{name}` = {value}: {reason}")]
    InvalidParameter {
        /// Field name, dotted if nested (`mechanics.robot_mass`).
        name: String,
        /// The rejected value.
        value: f64,
        /// What the valid range is.
        reason: String,
    },
    /// A polynomial, matrix or system is malformed (empty, wrong size, non-finite).
    #[error("invalid system: {0}")]
    InvalidSystem(String),
    /// The eigenvalue (or root) iteration did not converge.
    #[error("eigenvalue computation did not converge for a {0}x{0} matrix")]
    EigenNoConvergence(usize),
    /// The DC gain is infinite (pole at s = 0) or undefined.
    #[error("DC gain is not finite: {0}")]
    DcGain(String),
    /// No −3 dB crossing in the searched band.
    #[error("bandwidth not found: {0}")]
    Bandwidth(String),
    /// The response is already below −3 dB at the lowest frequency searched: the bandwidth
    /// is below `omega_min` (rad/s).
    #[error("bandwidth is below the lowest frequency searched ({omega_min} rad/s)")]
    BandwidthBelowSearch {
        /// Lowest frequency searched, rad/s.
        omega_min: f64,
    },
    /// The closed loop is unstable where stability is required.
    #[error("unstable closed loop: {0}")]
    Unstable(String),
    /// A search (tuning or admittance limit) found no solution.
    #[error("search failed: {0}")]
    Search(String),
    /// A recorded log is unusable: missing column, too few samples, no oscillation, ...
    #[error("bad log: {0}")]
    BadLog(String),
    /// Reading or writing a file failed.
    #[error("i/o error on `{path}`: {message}")]
    Io {
        /// The file.
        path: String,
        /// The operating system's message.
        message: String,
    },
    /// Plot rendering failed.
    #[error("plot error: {0}")]
    Plot(String),
    /// The robot model failed (configuration, dynamics).
    #[error("model error: {0}")]
    Model(String),
}

/// Checks that `value` is finite and within `[min, max]`; `name` is the field name.
pub(crate) fn check_range(name: &str, value: f64, min: f64, max: f64) -> Result<(), TuneError> {
    if !value.is_finite() || value < min || value > max {
        return Err(TuneError::InvalidParameter {
            name: name.to_string(),
            value,
            reason: format!("must be finite and in [{min:e}, {max:e}]"),
        });
    }
    Ok(())
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn check_positive(name: &str, value: f64) -> Result<(), TuneError> {
    if !value.is_finite() || value <= 0.0 {
        return Err(TuneError::InvalidParameter {
            name: name.to_string(),
            value,
            reason: "must be finite and > 0".to_string(),
        });
    }
    Ok(())
}

/// Checks that `value` is finite and non-negative.
pub(crate) fn check_non_negative(name: &str, value: f64) -> Result<(), TuneError> {
    if !value.is_finite() || value < 0.0 {
        return Err(TuneError::InvalidParameter {
            name: name.to_string(),
            value,
            reason: "must be finite and >= 0".to_string(),
        });
    }
    Ok(())
}
