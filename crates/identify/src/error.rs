//! Errors of the identification crate.
//!
//! Data that merely does not excite the model is *not* an error: the fit functions return
//! [`crate::FitOutcome::NotEnoughExcitation`] for it. Errors are for invalid configuration,
//! invalid previous models and malformed recordings.

use heavylift_model::friction::FrictionParamError;

/// An invalid configuration, previous model or recording.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    /// A configuration field is out of its documented range.
    #[error("invalid configuration `{name}` = {value}: {requirement}")]
    InvalidConfig {
        /// Field name.
        name: &'static str,
        /// Value found.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// The previous (start) law does not validate.
    #[error("invalid previous friction law: {0}")]
    InvalidLaw(#[from] FrictionParamError),
    /// A recording is malformed (e.g. time not finite or going backwards).
    #[error("sample {index}: {problem}")]
    BadSamples {
        /// Index of the offending sample.
        index: usize,
        /// What is wrong with it.
        problem: &'static str,
    },
}

pub(crate) fn positive(name: &'static str, value: f64) -> Result<(), IdentifyError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(IdentifyError::InvalidConfig {
            name,
            value,
            requirement: "must be finite and > 0",
        })
    }
}

pub(crate) fn nonneg(name: &'static str, value: f64) -> Result<(), IdentifyError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(IdentifyError::InvalidConfig {
            name,
            value,
            requirement: "must be finite and >= 0",
        })
    }
}
