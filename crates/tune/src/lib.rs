//! # heavylift-tune
//!
//! Offline tuning analyses of thesis Appendix A and B, each a pure function of a
//! parameter struct returning a serde-serializable result that repeats every parameter
//! it used (ready for `--json`):
//!
//! | module | what |
//! |---|---|
//! | [`lti`] | transfer functions, state space, composition, poles, bandwidth, Bode data |
//! | [`joints`] | joint PID loop (A.1): analysis of a gain set and tuning to ζ and bandwidth |
//! | [`admittance`] | 6th-order robot-sensor-payload-environment model (A.3-A.9), stable K_A |
//! | [`environment`] | environment stiffness, damping and robot mass from a force step log (App. B) |
//! | [`plot`] | Bode plot SVG (Figures 78, 82) |
//!
//! Nothing here is real-time; functions allocate freely. SI units throughout; frequencies
//! are rad/s unless the name ends in `_hz`.

pub mod admittance;
pub mod environment;
pub mod error;
pub mod joints;
pub mod lti;
pub mod plot;

pub use error::TuneError;
