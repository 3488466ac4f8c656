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
//! | [`sampled`] | the same loops sampled: ZOH, delay, actuator lag and torque loops, sensor filters; margins and the gains at which they go unstable |
//! | [`arm_loop`] | the sampled admittance loop of the whole arm linearised at a contact pose (every joint, the environment's springs, the structural mode) |
//! | [`environment`] | environment stiffness, damping and robot mass from a force step log (App. B) |
//! | [`plot`] | Bode plot SVG (Figures 78, 82) |
//!
//! Nothing here is real-time; functions allocate freely. SI units throughout; frequencies
//! are rad/s unless the name ends in `_hz`.

pub mod admittance;
pub mod arm_loop;
pub mod environment;
pub mod error;
pub mod joints;
pub mod lti;
pub mod plot;
pub mod sampled;

pub use error::TuneError;
