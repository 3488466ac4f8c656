//! Operator input and controller status: what goes into [`crate::Controller::update`]
//! besides the measurements, and what comes out besides the commands.
//!
//! Everything here is `Copy` with fixed-size arrays (a Cartesian twist has six components
//! and a resolved-rate robot has at most six joints, [`MAX_JOINTS`]), so building an input
//! or reading the status never allocates.

use serde::{Deserialize, Serialize};

use crate::faults::Fault;
use crate::supervisor::{EStop, SafetyStatus};
use crate::watchdog::WatchdogEvent;

/// Largest number of joints the controller supports. A resolved-rate controller needs a
/// square task Jacobian and Cartesian space has six axes, so six is also the model's limit
/// for a robot with `task_axes` (one per joint).
pub const MAX_JOINTS: usize = 6;

/// The control mode (thesis 2.2 and 2.3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Position control (2.2): joystick input, resolved rate in the base frame, integral
    /// action on, adaptive friction observers on the joints without load cells.
    #[default]
    Position,
    /// Insertion control (2.3): force-handle input through the admittance law, contact
    /// force feedback, endpoint-frame Jacobian (2.13), integral off, feed-forward friction.
    Insertion,
}

/// The joystick command of position mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type", content = "value")]
pub enum Joystick {
    /// No command: the desired motion stops (q_des holds).
    #[default]
    None,
    /// Cartesian velocity of the endpoint (payload contact sensor) in the **base frame**,
    /// `[vx, vy, vz, wx, wy, wz]` (m/s, rad/s): the linear velocity of the endpoint origin
    /// and the angular velocity. Components outside the robot's task axes are ignored.
    Cartesian([f64; 6]),
    /// Joint velocities, rad/s (m/s prismatic), joint order; entries beyond the robot's
    /// joint count are ignored.
    Joint([f64; MAX_JOINTS]),
}

/// Everything the operator (or an experiment script) commands for one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OperatorInput {
    /// The requested mode. A change is a mode-switch request (bumpless; refused near a
    /// singularity or while faulted, with a status). Default position.
    pub mode: Mode,
    /// The joystick (position mode only; ignored in insertion mode, where the force handle
    /// is the input). Default none.
    pub joystick: Joystick,
    /// Zero (tare) both force sensors: a rising edge starts averaging over
    /// `contact.tare_samples` samples. The payload must be free of contact and the handle
    /// untouched. Default false.
    pub tare: bool,
    /// Acknowledge: a rising edge clears a latched fault, watchdog event and supervisor
    /// event when the measurements are valid again, the stop inputs are released, the
    /// external force is below the relief level and an encoder jump is confirmed (rules:
    /// [`crate::supervisor`]); the controller re-seeds `q_des` from the measured state.
    /// A refusal is reported in `Status::safety.ack_refused`. Default false.
    pub acknowledge: bool,
    /// The emergency stop (a maintained input: asserted while the button is pressed), with
    /// the category the installation wired it for: [`EStop::Category0`] brakes now,
    /// [`EStop::Category1`] decelerates inside the joint limits, then brakes. Latched until
    /// released and acknowledged. Default none.
    pub emergency_stop: Option<EStop>,
    /// The protective stop, category 2 (maintained input, e.g. a safeguard): the desired
    /// motion ramps to zero and the arm holds with power. Latched until released and
    /// acknowledged. Default false.
    pub protective_stop: bool,
    /// With an acknowledge after an encoder jump: the operator confirms that the joint
    /// positions now read are true (checked by other means, e.g. re-homing). Without it
    /// the acknowledge is refused unless the reading came back to its value before the
    /// jump. Default false.
    pub confirm_encoders: bool,
}

/// Why a request was refused.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum Refusal {
    /// The singularity measure (at `q_des`) is below the model's threshold (2.1.4,
    /// assumptions 2 and 5).
    NearSingularity {
        /// The measure.
        measure: f64,
    },
    /// A fault is latched.
    Faulted,
    /// A Cartesian step would move a joint into its software-blocked band
    /// ([`crate::config::JointBand`]; the AdeptOne's joint-2 extension block, 4.1).
    SoftwareBlock {
        /// The joint (0-based).
        joint: u8,
    },
    /// The jam watchdog has latched an event (insertion mode).
    Watchdog,
    /// The resolved-rate system could not be solved (numerically singular Jacobian).
    JacobianSingular,
    /// A force sensor needed by insertion mode is invalid (non-finite or saturated).
    SensorInvalid,
    /// A stop, a relief or a latched supervisor event is in effect
    /// ([`crate::supervisor`]; acknowledge first).
    Stopped,
}

/// What the controller does about a latched fault.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafeAction {
    /// No fault: normal control.
    #[default]
    None,
    /// Hold position: `q_des` frozen, PID + gravity compensation, **no friction
    /// compensation** (observers frozen and not applied, no feed-forward, the joint 1-3
    /// force loops bypassed: actuator force = desired force, open loop). Used when the
    /// encoders are still trustworthy (force sensors, load cells, accelerometer, joystick,
    /// period faults).
    Hold,
    /// Engage the brakes and command zero motor torque. Used when the joint state itself
    /// cannot be trusted (encoder, velocity, stale measurement, wrong buffer sizes, base
    /// actuator singularity, a non-finite computed command).
    Brake,
}

/// Lifecycle state (ros2_control).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Lifecycle {
    /// Configured (or deactivated): `update` commands zero torque with the brakes on.
    #[default]
    Inactive,
    /// Active: `update` controls.
    Active,
}

/// Which compensations act at this sample.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Compensations {
    /// Gravity / base-motion compensation is applied.
    pub gravity: bool,
    /// The apparent gravity comes from the accelerometer (false: the model's default
    /// gravity, e.g. after an accelerometer fault, or constant compensation).
    pub gravity_from_accelerometer: bool,
    /// The load-cell force loops of joints 1-3 are closed (2.2.3.1).
    pub torque_loops: bool,
    /// The Friedland-Park observers' compensation is applied (position mode, 2.2.3.2).
    pub observers: bool,
    /// The observers adapt (not frozen).
    pub observers_adapting: bool,
    /// The model-based feed-forward friction compensation is applied (insertion, 2.3.2).
    pub feedforward: bool,
    /// Integral action of the joint PIDs is on.
    pub integral: bool,
}

/// The controller's status after one `update` (all `Copy`; returned by reference).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Status {
    /// Lifecycle state.
    pub lifecycle: Lifecycle,
    /// The mode in effect.
    pub mode: Mode,
    /// Set while the requested mode differs from the mode in effect: why it was refused.
    pub mode_refused: Option<Refusal>,
    /// Compensations acting.
    pub compensations: Compensations,
    /// Singularity measure at `q_des` ([`heavylift_model::singularity_measure`]).
    pub singularity_measure: f64,
    /// Near a singular configuration (measure below the model's threshold, with
    /// hysteresis): Cartesian commands and insertion mode are refused.
    pub singular: bool,
    /// Set when this sample's Cartesian (or admittance) command was refused or stopped.
    pub cartesian_refused: Option<Refusal>,
    /// A joint limit (or software band) scaled or clipped this sample's desired motion.
    pub joint_limit_active: bool,
    /// A speed limit scaled this sample's desired velocity.
    pub speed_limited: bool,
    /// A motor torque (or actuator force) was clipped to its limit.
    pub torque_saturated: bool,
    /// The latched fault, if any.
    pub fault: Option<Fault>,
    /// The safe action in effect.
    pub safe_action: SafeAction,
    /// The latched watchdog event, if any (insertion mode; desired motion stopped).
    pub watchdog: Option<WatchdogEvent>,
    /// A problem with a signal the current mode does not use (e.g. the contact sensor in
    /// position mode): reported, not latched.
    pub sensor_warning: Option<Fault>,
    /// A sensor tare is in progress.
    pub taring: bool,
    /// The desired endpoint twist used this sample, `[vx, vy, vz, wx, wy, wz]`: base frame
    /// in position mode (joystick), endpoint frame in insertion mode (admittance law).
    pub desired_twist: [f64; 6],
    /// Time passed to the last `update`, s.
    pub time_s: f64,
    /// Number of `update` calls while active.
    pub samples: u64,
    /// The safety supervisor: its state, latched event, both force channels and the limit
    /// ([`crate::supervisor`]).
    pub safety: SafetyStatus,
}

/// Per-joint terms of the last sample, for recording and plots (joint order; entries
/// beyond the joint count are 0).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Telemetry {
    /// PID output τ_PID (with natural damping), N·m or N.
    pub tau_pid: [f64; MAX_JOINTS],
    /// Gravity / base-motion compensation torque, N·m or N.
    pub tau_gravity: [f64; MAX_JOINTS],
    /// Friction compensation applied (observer or feed-forward), N·m (direct-drive joints).
    pub tau_friction: [f64; MAX_JOINTS],
    /// Decaying mode-switch transfer torque, N·m or N.
    pub tau_transfer: [f64; MAX_JOINTS],
    /// Desired joint torque `τ_PID + τ_g + τ_fc + τ_transfer`, N·m or N.
    pub tau_joint: [f64; MAX_JOINTS],
    /// Motor torque commanded per actuator, N·m at the motor shaft.
    pub motor_torque: [f64; MAX_JOINTS],
    /// Desired actuator force of the linear actuators (heavy-lift actuators 0-2), N.
    pub actuator_force_des: [f64; 3],
    /// Actuator force command after the load-cell loops, N.
    pub actuator_force_cmd: [f64; 3],
    /// Observer friction-magnitude estimate for the current direction, N·m (0 where no
    /// observer).
    pub observer_estimate: [f64; MAX_JOINTS],
    /// Effective joint inertia used by the observers (the mass-matrix diagonal of the
    /// controller model), kg·m² (kg prismatic), for the joints from the first one with an
    /// observer out; 0 for the joints before it.
    pub effective_inertia: [f64; MAX_JOINTS],
}
