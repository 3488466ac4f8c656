//! Error types of the plant crate.
//!
//! Two kinds: [`ConfigError`] is returned at configure time (`validate()`, constructors) and
//! may carry a message; [`StepError`] is returned from real-time functions and is a plain
//! `Copy` enum so that reporting it never allocates.

/// A parameter or construction error, found at configure time.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A parameter is out of its documented range.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Dotted name of the parameter (e.g. `contact.stiffness_n_per_m`).
        name: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// A fixed-capacity container would be exceeded.
    #[error("capacity exceeded for `{what}`: {requested} > {capacity}")]
    Capacity {
        /// Which container.
        what: &'static str,
        /// Requested size.
        requested: usize,
        /// Maximum supported.
        capacity: usize,
    },
}

/// Error of a real-time function (allocation-free, `Copy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum StepError {
    /// The payload pose or twist contained NaN or infinite values.
    #[error("non-finite payload state")]
    NonFiniteState,
    /// The reference point contained NaN or infinite values.
    #[error("non-finite reference point")]
    NonFiniteReference,
    /// The time step is not finite and strictly positive.
    #[error("time step must be finite and > 0")]
    InvalidTimeStep,
}

/// Checks a condition at configure time, producing [`ConfigError::InvalidParameter`].
pub(crate) fn ensure(cond: bool, name: &'static str, reason: &str) -> Result<(), ConfigError> {
    if cond {
        Ok(())
    } else {
        Err(ConfigError::InvalidParameter {
            name,
            reason: reason.to_string(),
        })
    }
}

/// `x` is finite and `> 0`.
pub(crate) fn ensure_positive(x: f64, name: &'static str) -> Result<(), ConfigError> {
    ensure(x.is_finite() && x > 0.0, name, "must be finite and > 0")
}

/// `x` is finite and `>= 0`.
pub(crate) fn ensure_non_negative(x: f64, name: &'static str) -> Result<(), ConfigError> {
    ensure(x.is_finite() && x >= 0.0, name, "must be finite and >= 0")
}

/// `x` is finite.
pub(crate) fn ensure_finite(x: f64, name: &'static str) -> Result<(), ConfigError> {
    ensure(x.is_finite(), name, "must be finite")
}
