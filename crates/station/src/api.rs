//! The JSON of the HTTP API and the WebSocket (what the page uses, and what scripts and
//! tests can use):
//!
//! | route | body | answer |
//! |---|---|---|
//! | `GET /api/state` | — | [`State`] |
//! | `GET /api/scene` | — | [`crate::scenario::SceneInfo`] + live parameters |
//! | `POST /api/input` | [`InputRequest`] | the new [`State`] (202) |
//! | `POST /api/scenario` | [`ScenarioRequest`] | the new scene (200) |
//! | `POST /api/params` | object of dotted key → value | the live values (200) |
//! | `GET /ws` | messages: [`InputRequest`] | `{"type":"scene",...}` then `{"type":"state",...}` at 50 Hz |
//! | `POST /api/replay` | [`ReplayRequest`] (replay only) | the new [`State`] |
//!
//! A request that does not parse, or a value out of range, is answered 400 (422 for a
//! value refused by the experiment's validation) with `{"error": message, "field": key}`;
//! the message names the field.
//!
//! Frames: `*_base` vectors are in the robot's base frame; the handle wrench is in the
//! handle frame unless `frame = "base"`; poses are 4×4 row-major base-frame matrices.

use heavylift_control::supervisor::SafetyStatus;
use heavylift_control::Mode;
use serde::{Deserialize, Serialize};

use crate::scenario::{ScenarioName, Start};
use crate::task::ScenarioStatus;
use crate::StationError;

/// Longest a held joystick or handle input lasts without a new message, s.
pub const MAX_HOLD_S: f64 = 60.0;
/// How long a held input lasts by default, s: the page repeats its input at 30 Hz, so a
/// closed tab or a lost connection stops the arm within this time.
pub const DEFAULT_HOLD_S: f64 = 0.5;
/// Largest joystick linear speed accepted, m/s (the controller's own limits apply after).
pub const MAX_SPEED_M_S: f64 = 2.0;
/// Largest joystick rate accepted, rad/s (or m/s for a prismatic joint).
pub const MAX_RATE_RAD_S: f64 = 2.0;
/// Largest handle force accepted, N.
pub const MAX_FORCE_N: f64 = 5000.0;
/// Largest handle torque accepted, N·m.
pub const MAX_TORQUE_NM: f64 = 2000.0;

/// The joystick of position mode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum JoystickInput {
    /// Endpoint twist in the base frame `[vx, vy, vz, wx, wy, wz]`, m/s and rad/s.
    TwistBase([f64; 6]),
    /// Joint rates, rad/s (m/s prismatic), one per joint.
    JointRates(Vec<f64>),
}

/// Frame of the handle wrench.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum WrenchFrame {
    /// The handle frame (the handle sensor's axes).
    #[default]
    Handle,
    /// The base frame (converted with the handle's measured orientation).
    Base,
}

/// The operator's wrench on the handle (the force handle of insertion mode).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandleInput {
    /// Force, N.
    #[serde(default)]
    pub force_n: [f64; 3],
    /// Torque about the handle origin, N·m.
    #[serde(default)]
    pub torque_nm: [f64; 3],
    /// Frame of both. Default the handle frame.
    #[serde(default)]
    pub frame: WrenchFrame,
}

/// `POST /api/input` and the page's WebSocket messages. Every field is optional: the
/// joystick and the handle hold for `hold_s` after the message (then return to zero), the
/// mode request persists, `tare`, `acknowledge` and `estop` act once.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InputRequest {
    /// Joystick command (position mode).
    pub joystick: Option<JoystickInput>,
    /// Handle wrench (insertion mode).
    pub handle: Option<HandleInput>,
    /// Requested mode.
    pub mode: Option<Mode>,
    /// Zero both force sensors (payload free, handle untouched).
    pub tare: bool,
    /// Acknowledge: releases the station's stop buttons and, in the same control period,
    /// asks the controller to clear what is latched (a fault, a watchdog event, the
    /// supervisor's stop or over-force event). The controller's rules decide
    /// (`heavylift_control::supervisor`, "Acknowledge"): valid measurements, the force
    /// below the relief level after an over-force, an encoder jump confirmed; a refusal is
    /// in `supervisor.ack_refused`, in words. An accepted acknowledge restarts from where
    /// the arm is (`q_des := q`); the joystick must be moved anew.
    pub acknowledge: bool,
    /// Press a stop button (latched until `stop: "release"` or `acknowledge`): emergency
    /// stop category 0 or 1, or the protective stop (category 2). An e-stop overrides a
    /// protective stop; category 0 overrides category 1.
    pub stop: Option<StopRequest>,
    /// Shorthand for `stop: "category0"` (the page's E-STOP button): brakes on, motors
    /// off, until acknowledged.
    pub estop: bool,
    /// How long the joystick and handle values hold without a new message, s. Range
    /// (0, 60]. Default 0.5.
    pub hold_s: Option<f64>,
    /// Pause (true) or resume (false) the simulation.
    pub pause: Option<bool>,
}

fn check_all(field: &str, v: &[f64], max: f64, unit: &str) -> Result<(), StationError> {
    check_from(field, v, 0, max, unit)
}

/// Checks `v`, whose first entry is index `first` of `field`.
fn check_from(
    field: &str,
    v: &[f64],
    first: usize,
    max: f64,
    unit: &str,
) -> Result<(), StationError> {
    for (i, x) in v.iter().enumerate() {
        let i = i + first;
        if !x.is_finite() || x.abs() > max {
            return Err(StationError::invalid(
                &format!("{field}[{i}]"),
                format!("{x} {unit} is outside [-{max}, {max}]"),
            ));
        }
    }
    Ok(())
}

impl InputRequest {
    /// Checks every value against the robot with `dof` joints.
    pub fn validate(&self, dof: usize) -> Result<(), StationError> {
        match &self.joystick {
            Some(JoystickInput::TwistBase(t)) => {
                check_all("joystick.twist_base", &t[..3], MAX_SPEED_M_S, "m/s")?;
                check_from("joystick.twist_base", &t[3..], 3, MAX_RATE_RAD_S, "rad/s")?;
            }
            Some(JoystickInput::JointRates(r)) => {
                if r.len() != dof {
                    return Err(StationError::invalid(
                        "joystick.joint_rates",
                        format!("{} values for {dof} joints", r.len()),
                    ));
                }
                check_all("joystick.joint_rates", r, MAX_RATE_RAD_S, "rad/s")?;
            }
            None => {}
        }
        if let Some(h) = &self.handle {
            check_all("handle.force_n", &h.force_n, MAX_FORCE_N, "N")?;
            check_all("handle.torque_nm", &h.torque_nm, MAX_TORQUE_NM, "N·m")?;
        }
        if self.estop && self.stop == Some(StopRequest::Release) {
            return Err(StationError::invalid(
                "stop",
                "`estop: true` presses the e-stop and `stop: \"release\"` releases it: send one",
            ));
        }
        if let Some(s) = self.hold_s {
            if !(s.is_finite() && s > 0.0 && s <= MAX_HOLD_S) {
                return Err(StationError::invalid(
                    "hold_s",
                    format!("{s} s is outside (0, {MAX_HOLD_S}]"),
                ));
            }
        }
        Ok(())
    }
}

/// A stop button of the station, mapped to the controller's maintained stop inputs
/// (`heavylift_control::OperatorInput::{emergency_stop, protective_stop}`; IEC 60204-1
/// stop categories).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopRequest {
    /// Emergency stop, category 0: brakes now, motor torque zero.
    Category0,
    /// Emergency stop, category 1: the motion ramps down within the controller's
    /// `supervisor.stops.ramp_s` (inside the joint limits), then brakes.
    Category1,
    /// Protective stop, category 2: the motion ramps down, then the arm holds its position
    /// with power on.
    Category2,
    /// Release every stop button (what the controller latched stays until acknowledged).
    Release,
}

/// `POST /api/scenario`: start (or restart) a scenario.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScenarioRequest {
    /// Scenario name; default: the running one.
    pub name: Option<String>,
    /// Seed; default: the experiment's.
    pub seed: Option<u64>,
    /// Robot (built-in name or path); default: the experiment's.
    pub robot: Option<String>,
    /// Start pose; default nominal.
    pub start: Option<Start>,
    /// `key=value` overrides of the experiment's parameters, as `heavylift run --set`.
    pub set: Vec<String>,
}

/// `POST /api/replay` (replay only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplayRequest {
    /// Jump to this recording time, s.
    pub t_s: Option<f64>,
    /// Play (true) or pause (false).
    pub playing: Option<bool>,
    /// Playback speed (× real time). Range (0, 100].
    pub speed: Option<f64>,
}

impl ReplayRequest {
    /// Checks the values.
    pub fn validate(&self) -> Result<(), StationError> {
        if let Some(t) = self.t_s {
            if !t.is_finite() {
                return Err(StationError::invalid("t_s", format!("{t} is not a time")));
            }
        }
        if let Some(v) = self.speed {
            if !(v.is_finite() && v > 0.0 && v <= 100.0) {
                return Err(StationError::invalid(
                    "speed",
                    format!("{v} is outside (0, 100]"),
                ));
            }
        }
        Ok(())
    }
}

/// A wrench in a named frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct WrenchMsg {
    /// Force, N.
    pub force_n: [f64; 3],
    /// Torque, N·m.
    pub torque_nm: [f64; 3],
}

/// One contact point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ContactMsg {
    /// Point, base frame, m.
    pub point_base_m: [f64; 3],
    /// Force on the payload (normal + friction), base frame, N.
    pub force_base_n: [f64; 3],
}

/// The supervisor: lifecycle, stops, safe state, faults, in plain words.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Supervisor {
    /// `active` or `inactive`.
    pub lifecycle: String,
    /// An emergency-stop button (category 0 or 1) is engaged.
    pub estop: bool,
    /// The stop button engaged: `category0`, `category1`, `category2` (protective), or
    /// none.
    pub stop: Option<StopRequest>,
    /// The controller's safe state: `normal`, `stopping (category 1)`, `stopping
    /// (category 2)`, `braked`, `holding` or `relieving`.
    pub safe_state: String,
    /// What the supervisor latched (an e-stop, a protective stop, an over-force), in
    /// words; cleared by an accepted acknowledge.
    pub safety_event: Option<String>,
    /// Why the last acknowledge was refused, in words.
    pub ack_refused: Option<String>,
    /// The supervisor's numbers (forces on both channels, the limit, the cross-check), as
    /// the controller reports them.
    pub safety: SafetyStatus,
    /// `none`, `hold` or `brake`.
    pub safe_action: String,
    /// The latched fault, in words.
    pub fault: Option<String>,
    /// The latched watchdog event, in words.
    pub watchdog: Option<String>,
    /// A warning (sensor problem on a signal the mode does not use, a refused request).
    pub warning: Option<String>,
    /// One sentence: what the controller is doing and what to do about it.
    pub words: String,
}

/// Real-time accounting of the loop (see [`crate::realtime`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TimingMsg {
    /// Speed factor (simulated s per wall s asked for).
    pub speed: f64,
    /// Simulated s per wall s achieved over the last second.
    pub achieved_speed: f64,
    /// Control periods run.
    pub periods: u64,
    /// Periods that started more than one period late.
    pub overruns: u64,
    /// Mean lateness of a period's start over the last second, µs.
    pub jitter_mean_us: f64,
    /// Largest lateness over the last second, µs.
    pub jitter_max_us: f64,
    /// Largest lateness of the session, µs.
    pub jitter_worst_us: f64,
    /// Longest controller `update`, µs.
    pub worst_update_us: f64,
    /// Longest control period's work (update + plant steps + bookkeeping), µs.
    pub worst_period_us: f64,
    /// Time the loop fell behind by more than 100 ms and dropped the backlog (e.g. a busy
    /// machine), count.
    pub resyncs: u64,
    /// Simulation paused.
    pub paused: bool,
}

/// The state (`GET /api/state`, and the WebSocket's `state` messages).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Scenario time, s.
    pub t_s: f64,
    /// Scenario.
    pub scenario: Option<ScenarioName>,
    /// `live` or `replay`.
    pub source: String,
    /// The mode in effect.
    pub mode: Mode,
    /// The mode requested.
    pub mode_requested: Mode,
    /// Why the requested mode is refused, in words.
    pub mode_refused: Option<String>,
    /// Supervisor.
    pub supervisor: Supervisor,
    /// Measured joint positions (rad; m prismatic).
    pub q: Vec<f64>,
    /// Desired joint positions.
    pub q_des: Vec<f64>,
    /// Endpoint pose, base frame, 4×4 row-major.
    pub endpoint_pose: [f64; 16],
    /// Desired endpoint pose (the controller's q_des), base frame.
    pub desired_endpoint_pose: [f64; 16],
    /// Payload pose, base frame.
    pub payload_pose: [f64; 16],
    /// Handle pose, base frame.
    pub handle_pose: [f64; 16],
    /// Link polyline for drawing: base, then per joint the DH offset point and the frame
    /// origin, then the endpoint, base frame, m.
    pub skeleton_base_m: Vec<[f64; 3]>,
    /// The operator's handle wrench, handle frame.
    pub handle_wrench: WrenchMsg,
    /// The handle force, base frame, N.
    pub handle_force_base_n: [f64; 3],
    /// The joystick twist in effect, base frame.
    pub joystick_twist_base: [f64; 6],
    /// True contact wrench of the environment on the payload, about the endpoint, endpoint
    /// frame.
    pub contact_wrench: WrenchMsg,
    /// The contact force, base frame, N.
    pub contact_force_base_n: [f64; 3],
    /// Active contact points (up to 64).
    pub contacts: Vec<ContactMsg>,
    /// Number of active contact points.
    pub contact_count: usize,
    /// Singularity measure at q_des (insertion mode refused below the model's threshold).
    pub singularity_measure: f64,
    /// Limits acting this period, in words (joint limit, speed limit, torque saturation,
    /// taring).
    pub limits: Vec<String>,
    /// Scenario status: success, elapsed time, peak force, score line.
    pub status: ScenarioStatus,
    /// Real-time accounting.
    pub timing: TimingMsg,
    /// Live parameter values.
    pub params: serde_json::Map<String, serde_json::Value>,
    /// The last error of the simulation (a plant step that failed stops it).
    pub error: Option<String>,
}
