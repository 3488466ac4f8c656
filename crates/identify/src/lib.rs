//! # heavylift-identify
//!
//! Friction-model identification from the recorded output of the Friedland-Park friction
//! observers (thesis 2.3.2, 3.2.2, 4.4, Appendix C), and the feed-forward compensation that
//! uses the fitted model during insertion (4.4.1).
//!
//! The pipeline (everything but [`feedforward`] is off the real-time path and may allocate):
//!
//! 1. [`Sample`]s `(t, â, q̇, τ_motor, q2)` recorded by the controller in position mode;
//! 2. [`crop`](mod@crop): resample to 20 Hz, drop slow points and learning transients (3.2.2);
//! 3. [`fit`]: bounded nonlinear least squares of eq. (2.19) (`α1..α4`, `C` fixed) per joint
//!    and optionally per velocity sign, plus the AdeptOne forms (C.1)/(4.6), (4.7), (4.8);
//!    degenerate data gives [`FitOutcome::NotEnoughExcitation`] and keeps the previous model;
//! 4. [`evaluate`]: the fitted-vs-true error at the fitted points (Table 3) and over the
//!    expected velocity × torque range (Table 4, Figures 22-24), optionally with the
//!    compensation gain (0.94) applied;
//! 5. [`refit`](mod@refit): window → crop → fit of the previous law's form, the one call a
//!    controller makes to follow drifting friction (2.3.2), keeping the previous law on a
//!    refusal;
//! 6. [`feedforward`]: `τ_ff = gain·|F̂(q̇, τ_m, …)|·sgn(q̇)`, allocation-free, for the
//!    controller's insertion mode.
//!
//! The friction laws themselves live in [`heavylift_model::friction`].

pub mod crop;
pub mod error;
pub mod evaluate;
pub mod feedforward;
pub mod fit;
pub mod payload;
pub mod refit;
pub mod sample;
pub mod slot;

pub use crop::{crop, crop_samples, last_window, CropConfig, CropReport};
pub use error::IdentifyError;
pub use evaluate::{point_errors, range_error, PointErrors, RangeError, RangeSpec};
pub use feedforward::{feedforward_torque, FeedForward};
pub use fit::{
    fit_adept_joint1, fit_asymmetric_coulomb_viscous, fit_coulomb, fit_motor_torque,
    fit_motor_torque_per_sign, AdeptJoint1FitConfig, FitConfig, FitOutcome, FitReport, FitStats,
    MotorTorqueFitConfig, PerSign, SignSelection, Weighting,
};
pub use refit::{refit, Refit, RefitConfig};
pub use sample::Sample;
