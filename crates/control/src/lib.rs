//! # heavylift-control
//!
//! The real-time controller of heavylift: [`Controller`] (lifecycle configure / activate /
//! update / deactivate; position mode with resolved rate, joint PID, gravity and base-motion
//! compensation by RNEA, load-cell force loops and Friedland-Park observers; insertion mode
//! with the two-sensor admittance law and feed-forward friction; faults and safe
//! behaviour), configured by [`ControllerConfig`], fed by [`OperatorInput`] and
//! `heavylift_model::io::Measurements`, writing `heavylift_model::io::Commands` and a
//! [`Status`]. It is assembled from the blocks below, each usable alone.
//!
//! ## Lifecycle
//! [`Controller::configure`] (validate, allocate; not real-time) → [`Controller::activate`]
//! (the measured state becomes the reference, bumpless) → [`Controller::update`] once per
//! control period (real-time) → [`Controller::deactivate`] (brakes). Against the plant of
//! `heavylift-sim` through the [`heavylift_model::Hardware`] interface (a real robot
//! implements the same `read` / `write`):
//!
//! ```
//! use heavylift_control::{Controller, ControllerConfig, Joystick, OperatorInput};
//! use heavylift_model::{builtin, Commands, Hardware, Measurements};
//! use heavylift_sim::{Plant, PlantParams};
//!
//! let model = builtin("heavy-lift-light")?;
//! // The robot: at rest, holding its weight (thesis friction, Tables 23-24).
//! let mut plant = Plant::new(model.clone(), PlantParams::for_model(&model), None, Default::default())?;
//! plant.set_state(&[0.0, -1.0, 1.05, 1.0, 0.5, 0.0], &[0.0; 6])?;
//! let hold = plant.hold_torques();
//! plant.preset_motor_torques(hold.as_slice());
//!
//! // configure: the controller's own model (here exact) and the thesis's gains.
//! let mut controller = Controller::configure(model.clone(), ControllerConfig::heavy_lift_light())?;
//! let (mut m, mut cmd) = (Measurements::new(&model, 3), Commands::new(&model));
//! plant.read(&mut m);
//! controller.activate(&m)?;
//! let start = controller.desired_endpoint_pose().translation.vector;
//!
//! // update: read → update → write → run the plant one period. Joystick up at 5 cm/s.
//! let period = 1e-3;
//! let up = OperatorInput {
//!     joystick: Joystick::Cartesian([0.0, 0.0, 0.05, 0.0, 0.0, 0.0]),
//!     ..OperatorInput::default()
//! };
//! for _ in 0..200 {
//!     let status = controller.update(m.time_s, period, &m, &up, &mut cmd);
//!     assert!(status.fault.is_none());
//!     plant.write(&cmd);
//!     plant.advance(period)?;
//!     plant.read(&mut m);
//! }
//! // The desired endpoint (base frame) rose 5 cm/s × 0.2 s, straight up.
//! let rise = controller.desired_endpoint_pose().translation.vector - start;
//! assert!((rise.z - 0.01).abs() < 1e-4 && rise.xy().norm() < 1e-4);
//!
//! // deactivate: from the next sample on, zero torque with the brakes engaged.
//! controller.deactivate();
//! controller.update(m.time_s, period, &m, &OperatorInput::default(), &mut cmd);
//! assert!(cmd.brake && cmd.motor_torque.iter().all(|t| *t == 0.0));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! `cargo run --release -p heavylift-experiments --example minimal` runs a longer version
//! and prints the tracking error.
//!
//! | assembly | file | thesis |
//! |---|---|---|
//! | [`Controller`] | `controller/` (stages: `validate`, `estimate`, `law`, `supervise`, `output`) | Figures 9, 10, 13, 14; 2.2-2.3 |
//! | [`ControllerConfig`] and its parts | `config.rs` | Tables 7, 11-14, 17; Appendix A |
//! | [`OperatorInput`], [`Status`], [`Telemetry`] | `mode.rs` | 2.1.4 |
//!
//! | block | file | thesis |
//! |---|---|---|
//! | [`pid::Pid`] joint PID with natural damping, integral saturation, integral on/off | `pid.rs` | 2.2.1, (A.1), Tables 11-12 |
//! | [`torque_loop::TorqueLoop`] PI force loop on a load cell, roller-screw conversion | `torque_loop.rs` | 2.2.3.1, (2.7), Table 13 |
//! | [`base_actuators::BaseActuators`] joint 1-2 ↔ two linear actuators | `base_actuators.rs` | (2.5) |
//! | [`friction_observer::FrictionObserver`] Friedland-Park, standard / composite / two-sided | `friction_observer.rs` | (2.8)-(2.12), 4.2.3, 4.4.2, Tables 7, 14 |
//! | [`recorder::Recorder`] ring buffer of observer samples for the fitter | `recorder.rs` | 2.3.2 |
//! | [`refit`] refit of the feed-forward models from the recorders, on demand and on entering insertion mode (off the real-time path) | `refit.rs` | 2.3.2, 3.2.2 |
//! | [`admittance::Admittance`] purely viscous two-sensor admittance law | `admittance.rs` | (2.15)-(2.18), 3.3 |
//! | [`deadband`] smooth C¹ magnitude dead band | `deadband.rs` | 4.4.1 |
//! | [`contact_estimate::ContactEstimator`] payload weight / inertia removal, taring | `contact_estimate.rs` | 2.1.2, 2.3 |
//! | [`watchdog::JamWatchdog`] jam and over-force watchdog | `watchdog.rs` | 1.3.5 (DiCicco) |
//! | [`faults`] measurement validation and a latched [`faults::Fault`] | `faults.rs` | — |
//! | [`autonomy`] time- or power-optimal transport within joint and actuator limits, played with the operator as watchdog (handle push, dead man, e-stop) | `autonomy.rs` | 5.1 |
//!
//! ## Conventions shared by every block
//! - SI units (m, rad, kg, N, N·m, s). Every vector names its frame in its name or doc.
//! - Every block takes the sample period `dt` (s) explicitly and never reads a clock.
//! - `update` allocates nothing and never panics. Parameters are validated once, when the
//!   block is built (`new` returns a [`ParamError`]); a non-finite input gives a documented
//!   safe output (usually zero command, state untouched) and a `valid: false` flag, never NaN.
//! - Every parameter struct is `Copy`, serde-(de)serialisable, has a `Default` equal to the
//!   thesis value (or a documented plausible value where the thesis is silent), and a
//!   `validate()`.
//! - Each stateful block has a `reset(...)` for bumpless transfer between modes.
//!
//! Sign conventions of the two force sensors (used by [`admittance`], [`contact_estimate`],
//! [`watchdog`]): the user handle sensor reports the wrench the user applies to the handle;
//! the contact sensor reports the wrench the payload side exerts on the robot side
//! (so that, after weight removal, it is the wrench the environment applies to the payload).
//! Torques are about the sensor origin.
//!
//! ## What the blocks do about the problems users report elsewhere (`PEERS.md`)
//! - Live parameter changes never make a command jump: PID and torque-loop integrators are
//!   stored as their output contribution, admittance gains are rate-limited, the friction
//!   observer keeps its estimate across parameter changes.
//! - A purely viscous law is written directly (velocity per force), with no stiffness or
//!   damping ratio; letting go gives zero desired twist at once (tested).
//! - Each wrench is rotated from its sensor frame and transferred to the endpoint (2.16-2.17);
//!   taring is built in and orientation-independent; the payload model is live-settable.
//! - Speed limits scale the whole twist (direction kept); integrators are clamped at the
//!   state, so a limit never leaves a wound-up integrator behind.
//! - Friction compensation can act at the commanded position (composite law, 4.2.3); the
//!   observer can be frozen and unfrozen bumplessly for mode switches.
//! - Non-finite or saturated readings give a defined zero command and a latched fault.

pub mod admittance;
pub mod autonomy;
/// Geometry and force mapping of the two base actuators (eq. 2.5); the type lives in
/// [`heavylift_model::actuation`] so the plant shares it without depending on the controller.
pub use heavylift_model::actuation::base_actuators;
pub mod config;
pub mod contact_estimate;
pub mod contact_feedforward;
pub mod controller;
pub mod deadband;
pub mod faults;
pub mod friction_observer;
mod limit_projection;
mod linsolve;
pub mod mode;
pub mod pid;
pub mod recorder;
pub mod refit;
pub mod structural_filter;
pub mod supervisor;
pub mod torque_loop;
mod util;
pub mod watchdog;

pub use config::{
    ActuationConfig, CompensationConfig, ControllerConfig, FaultConfig, GravityMode, JointBand,
    JointConfig, ModeSwitchParams,
};
pub use controller::{ActivateError, ConfigError, Controller, LiveTuning};
pub use mode::{
    Compensations, Joystick, Lifecycle, Mode, OperatorInput, Refusal, SafeAction, Status,
    Telemetry, MAX_JOINTS,
};
pub use refit::{JointRefit, JointRefitJob, RefitJob, RefitOutcome, RefitParams, RefitTrigger};

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// A parameter failed validation (shared with `heavylift-model`, whose actuation types
/// validate with it). Built at configure time only (it allocates).
pub use heavylift_model::ParamError;

/// A force/torque pair, shared with the hardware interface of `heavylift-model` (the sensor
/// readings of [`heavylift_model::Measurements`] are of this type). The frame and the
/// reference point of the torque are stated where the wrench is used (e.g.
/// `contact_sensor`: contact sensor axes, torque about its origin).
pub use heavylift_model::Wrench;

/// Builds a [`Wrench`] from force (N) and torque (N·m).
pub fn wrench(force: Vector3<f64>, torque: Vector3<f64>) -> Wrench {
    Wrench { force, torque }
}

/// A spatial velocity: linear velocity of a point and angular velocity of the body. The
/// frame and the point are stated where the twist is used.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3<f64>,
    /// Angular velocity, rad/s.
    pub angular: Vector3<f64>,
}

impl Twist {
    /// The zero twist.
    pub fn zero() -> Self {
        Self::default()
    }

    /// True when all six components are finite.
    pub fn is_finite(&self) -> bool {
        util::vec_finite(&self.linear) && util::vec_finite(&self.angular)
    }
}
