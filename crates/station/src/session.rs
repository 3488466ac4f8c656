//! One scenario run: the rig stepped one control period at a time with the operator's
//! input, the supervisor's e-stop, live parameters and the scenario's success tracking.
//!
//! [`Session::step`] is one control period, in the same order as the experiments' loops
//! (`insertion::setup::run_scene`, `adept_insertion::rig::run`): the handle wrench is set
//! on the plant, the plant is read, the controller updates, its commands are written and
//! the plant takes its own number of physics steps. A session is deterministic: the same
//! inputs at the same periods give the same states bit for bit (the real-time loop of
//! [`crate::realtime`] only decides *when* a period runs).
//!
//! Input semantics ([`crate::api::InputRequest`]): the joystick and the handle hold for
//! `hold_s` of wall time after the message that set them and then return to zero (a
//! closed page or a lost connection stops the arm); the mode request persists; tare and
//! acknowledge are edges. The stop buttons latch (like a mushroom button) and drive the
//! controller's maintained stop inputs every period: the e-stop category 0 or 1
//! (`OperatorInput::emergency_stop`) and the protective stop, category 2
//! (`OperatorInput::protective_stop`). The controller's supervisor does the stopping:
//! category 0 brakes now, category 1 ramps the motion down and then brakes, category 2 ramps
//! down and holds with power. Pressing a stop also drops the joystick (it must be moved
//! anew after the restart: a reset does not restart motion by itself). Acknowledge releases
//! the buttons and raises the controller's acknowledge in the same period; the controller
//! clears what it latched under its rules (valid measurements, force below the relief
//! level, an encoder jump confirmed) and restarts from the measured state (bumpless:
//! `q_des := q`), or says why not ([`crate::api::Supervisor::ack_refused`]).

use heavylift_control::supervisor::{
    AckRefusal, EStop, ForceChannel, SafeState, SafetyEvent, StopCategory,
};
use heavylift_control::{Joystick, Lifecycle, LiveTuning, Mode, OperatorInput, SafeAction, Status};
use heavylift_experiments::rig::{HandFrame, HandWrench, Sample, Tare};
use heavylift_model::{forward_kinematics, Data};
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

use crate::api::{
    ContactMsg, InputRequest, JoystickInput, State, StopRequest, Supervisor, WrenchFrame,
    WrenchMsg, DEFAULT_HOLD_S,
};
use crate::live::Live;
use crate::scenario::{self, pose16, Rig, ScenarioSpec, SceneInfo};
use crate::task::TaskSample;
use crate::StationError;

/// Largest number of contact points sent to the page per state.
const MAX_CONTACTS_SHOWN: usize = 64;

/// A session event, kept in the recording's summary.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Event {
    /// Scenario time, s.
    pub t_s: f64,
    /// What happened.
    pub what: String,
}

/// One scenario run (see the module documentation).
pub struct Session {
    rig: Rig,
    spec: ScenarioSpec,
    data: Data,
    live: Live,
    base_tuning: LiveTuning,
    joystick: Joystick,
    joystick_twist: [f64; 6],
    handle: HandWrench,
    held_until_wall_s: f64,
    requested_mode: Mode,
    tare_request: bool,
    ack_request: bool,
    /// The e-stop button (category 0 or 1), latched.
    estop: Option<EStop>,
    /// The protective-stop button (category 2), latched.
    protective_stop: bool,
    first_input_t: Option<f64>,
    samples: u64,
    t0: f64,
    status: Status,
    error: Option<String>,
    /// The rig's sample of the last period.
    last: Sample,
    endpoint: Isometry3<f64>,
    handle_pose: Isometry3<f64>,
    contact_count: usize,
    events: Vec<Event>,
    warning: Option<String>,
}

fn iso(p: &heavylift_model::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.translation.vector),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    )
}

fn arr3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// A fault in words.
pub(crate) fn fault_words(f: &heavylift_control::faults::Fault) -> String {
    use heavylift_control::faults::Fault;
    match f {
        Fault::NonFinite { signal } => format!("{signal:?} is not a finite number"),
        Fault::OutOfRange { signal, value } => format!("{signal:?} out of range ({value:.4})"),
        Fault::Saturated { signal, value } => format!("{signal:?} saturated ({value:.1})"),
        Fault::Stale { signal, .. } => format!("{signal:?} is stale"),
        Fault::Frozen { signal, .. } => format!("{signal:?} is frozen"),
        Fault::OutOfOrder { signal } => format!("{signal:?} arrived out of order"),
        other => format!("{other:?}"),
    }
}

impl Session {
    /// Builds the scenario (not real-time).
    pub fn new(spec: ScenarioSpec) -> Result<Self, StationError> {
        let rig = scenario::build(&spec)?;
        let data = Data::new(&rig.model);
        let ctrl = rig.rig.controller();
        let base_tuning = ctrl.live_tuning();
        let live = Live::new(
            spec.name,
            rig.config.clone(),
            ctrl.config(),
            ctrl.model().clone(),
        );
        let t0 = rig.rig.plant().time_s();
        let view = *rig.rig.view();
        let mut last = Sample::at(t0, view.payload_world);
        last.endpoint = view.endpoint_world.translation.vector;
        last.endpoint_rotation = view.endpoint_world.rotation;
        last.insertion_mode = false;
        let mut s = Self {
            requested_mode: rig.start_mode,
            status: *ctrl.status(),
            rig,
            spec,
            data,
            live,
            base_tuning,
            joystick: Joystick::None,
            joystick_twist: [0.0; 6],
            handle: HandWrench::default(),
            held_until_wall_s: f64::NEG_INFINITY,
            tare_request: false,
            ack_request: false,
            estop: None,
            protective_stop: false,
            first_input_t: None,
            samples: 0,
            t0,
            error: None,
            last,
            endpoint: view.endpoint_world,
            handle_pose: Isometry3::identity(),
            contact_count: 0,
            events: Vec::new(),
            warning: None,
        };
        s.refresh_kinematics();
        Ok(s)
    }

    /// The scenario that was asked for.
    pub fn spec(&self) -> &ScenarioSpec {
        &self.spec
    }

    /// The static description of the scene.
    pub fn scene(&self) -> &SceneInfo {
        &self.rig.scene
    }

    /// Scenario time, s.
    pub fn time_s(&self) -> f64 {
        self.rig.rig.plant().time_s() - self.t0
    }

    /// Control period, s.
    pub fn control_period_s(&self) -> f64 {
        self.rig.rig.control_period_s()
    }

    /// Duration of the last controller `update`, ns.
    pub fn last_update_ns(&self) -> u64 {
        self.rig.rig.update_ns()
    }

    /// The events so far.
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.rig.model.dof()
    }

    /// The simulation stopped on an error (a plant step failed).
    pub fn failed(&self) -> Option<&str> {
        self.error.as_deref()
    }

    /// The controller's status after the last period.
    pub fn status(&self) -> &Status {
        &self.status
    }

    /// The scenario status.
    pub fn scenario_status(&self) -> &crate::task::ScenarioStatus {
        self.rig.task.status()
    }

    /// The controller (its telemetry, desired state, live tuning).
    pub fn controller(&self) -> &heavylift_control::Controller {
        self.rig.rig.controller()
    }

    /// The commands written to the plant in the last period.
    pub fn commands(&self) -> &heavylift_model::io::Commands {
        self.rig.rig.commands()
    }

    /// The plant.
    pub fn plant(&self) -> &heavylift_sim::Plant {
        self.rig.rig.plant()
    }

    /// An e-stop button (category 0 or 1) is engaged.
    pub fn estopped(&self) -> bool {
        self.estop.is_some()
    }

    /// The stop button engaged (an e-stop wins over the protective stop).
    pub fn stop_button(&self) -> Option<StopRequest> {
        match (self.estop, self.protective_stop) {
            (Some(EStop::Category0), _) => Some(StopRequest::Category0),
            (Some(EStop::Category1), _) => Some(StopRequest::Category1),
            (None, true) => Some(StopRequest::Category2),
            (None, false) => None,
        }
    }

    fn event(&mut self, what: String) {
        let t_s = self.time_s();
        self.events.push(Event { t_s, what });
    }

    /// Applies an operator input at wall time `wall_s` (s, monotonic). The input must have
    /// been validated ([`InputRequest::validate`]).
    pub fn input(&mut self, i: &InputRequest, wall_s: f64) {
        let hold = i.hold_s.unwrap_or(DEFAULT_HOLD_S);
        let mut moved = false;
        if let Some(j) = &i.joystick {
            match j {
                JoystickInput::TwistBase(t) => {
                    self.joystick = Joystick::Cartesian(*t);
                    self.joystick_twist = *t;
                    moved |= t.iter().any(|v| *v != 0.0);
                }
                JoystickInput::JointRates(r) => {
                    let mut a = [0.0; heavylift_control::MAX_JOINTS];
                    for (d, s) in a.iter_mut().zip(r) {
                        *d = *s;
                    }
                    moved |= a.iter().any(|v| *v != 0.0);
                    self.joystick = Joystick::Joint(a);
                    self.joystick_twist = [0.0; 6];
                }
            }
            self.held_until_wall_s = wall_s + hold;
        }
        if let Some(h) = &i.handle {
            self.handle = HandWrench {
                force: Vector3::from(h.force_n),
                torque: Vector3::from(h.torque_nm),
                frame: match h.frame {
                    WrenchFrame::Handle => HandFrame::Handle,
                    WrenchFrame::Base => HandFrame::Base,
                },
            };
            moved |= self.handle.force.norm() > 0.0 || self.handle.torque.norm() > 0.0;
            self.held_until_wall_s = wall_s + hold;
        }
        if moved && self.first_input_t.is_none() && self.stop_button().is_none() {
            self.first_input_t = Some(self.time_s());
            self.event("first input".into());
        }
        if let Some(m) = i.mode {
            if m != self.requested_mode {
                self.requested_mode = m;
                self.event(format!("mode {m:?} requested"));
            }
        }
        if i.tare {
            self.tare_request = true;
            self.event("tare".into());
        }
        let stop = if i.estop {
            Some(StopRequest::Category0)
        } else {
            i.stop
        };
        if let Some(b) = stop {
            self.press(b);
        }
        if i.acknowledge {
            self.release_stops();
            self.ack_request = true;
            self.warning = None;
            self.event("acknowledge".into());
        }
    }

    /// A stop button pressed (or released).
    fn press(&mut self, b: StopRequest) {
        let before = self.stop_button();
        match b {
            StopRequest::Category0 => self.estop = Some(EStop::Category0),
            StopRequest::Category1 => {
                self.estop.get_or_insert(EStop::Category1);
            }
            StopRequest::Category2 => self.protective_stop = true,
            StopRequest::Release => {
                self.release_stops();
                return;
            }
        }
        // A stop drops the joystick: after the restart it must be moved anew.
        self.joystick = Joystick::None;
        self.joystick_twist = [0.0; 6];
        if self.stop_button() != before {
            let what = stop_words(self.stop_button());
            self.event(format!("{what} pressed"));
        }
    }

    fn release_stops(&mut self) {
        if self.stop_button().is_some() {
            self.estop = None;
            self.protective_stop = false;
            self.event("stop buttons released".into());
        }
    }

    /// Changes live parameters (see [`crate::live`]): all or nothing, bumpless.
    pub fn set_params(
        &mut self,
        changes: &serde_json::Map<String, serde_json::Value>,
    ) -> Result<(), StationError> {
        let tuning = self.live.apply(changes, &self.base_tuning)?;
        let (ctrl, meas) = self.rig.rig.controller_with_measurements();
        ctrl.retune(&tuning, meas)
            .map_err(|e| StationError::invalid(&e.param.clone(), e.to_string()))?;
        let list: Vec<String> = changes.iter().map(|(k, v)| format!("{k}={v}")).collect();
        self.event(format!("set {}", list.join(", ")));
        Ok(())
    }

    /// The live parameter values.
    pub fn params(&self) -> serde_json::Map<String, serde_json::Value> {
        self.live.values()
    }

    /// One control period at wall time `wall_s`. After a plant error the session stays
    /// stopped (the error is in the state) until it is replaced.
    pub fn step(&mut self, wall_s: f64) -> Result<(), StationError> {
        if let Some(e) = &self.error {
            return Err(StationError::Build(e.clone()));
        }
        if wall_s > self.held_until_wall_s {
            self.joystick = Joystick::None;
            self.joystick_twist = [0.0; 6];
            self.handle = HandWrench::default();
        }
        let time = self.rig.rig.plant().time_s();
        let tare = self.tare_request
            || match self.rig.tare {
                Tare::Never => false,
                Tare::FirstSamples(m) => (self.samples as usize) < m,
                Tare::Until(t_end) => time < t_end,
            };
        let stopped = self.stop_button().is_some();
        let input = OperatorInput {
            mode: self.requested_mode,
            joystick: if stopped {
                Joystick::None
            } else {
                self.joystick
            },
            tare,
            acknowledge: self.ack_request,
            emergency_stop: self.estop,
            protective_stop: self.protective_stop,
            ..OperatorInput::default()
        };
        let acknowledged = self.ack_request;
        // Edges: a request is held for one sample, then released.
        self.tare_request = false;
        self.ack_request = false;
        match self.rig.rig.step(self.handle, 0, &input) {
            Ok(sample) => self.last = sample,
            Err(e) => {
                let msg = format!(
                    "the simulation stopped at t = {:.4} s: {e} (reset the scenario)",
                    self.time_s()
                );
                self.error = Some(msg.clone());
                self.event(msg.clone());
                return Err(StationError::Build(msg));
            }
        }
        let before = self.status.safety;
        self.status = *self.rig.rig.status();
        let now = self.status.safety;
        if now.event != before.event {
            if let Some(e) = &now.event {
                let what = event_words(e, now.force_limit_n);
                self.event(what);
            }
        }
        if acknowledged {
            if let Some(r) = &now.ack_refused {
                let what = format!("acknowledge refused: {}", refusal_words(r, &self.status));
                self.event(what);
            }
        }
        self.samples += 1;
        self.refresh_kinematics();
        let sample = TaskSample {
            s: &self.last,
            t: self.last.t - self.t0,
            dt: self.rig.rig.control_period_s(),
            first_input_t: self.first_input_t,
            user_gain: self.rig.rig.controller().live_tuning().admittance.user_gain,
        };
        let was = self.rig.task.status().success;
        self.rig.task.update(&sample);
        if !was && self.rig.task.status().success {
            let line = self.rig.task.status().score.clone();
            self.event(format!("success: {line}"));
        }
        Ok(())
    }

    /// The endpoint pose of the last sample, and the handle pose (forward kinematics at the
    /// measured joints) for drawing and for the state's base-frame handle force.
    fn refresh_kinematics(&mut self) {
        self.endpoint = Isometry3::from_parts(
            Translation3::from(self.last.endpoint),
            self.last.endpoint_rotation,
        );
        let rig = &self.rig;
        if forward_kinematics(&rig.model, &mut self.data, rig.rig.plant().q()).is_ok() {
            self.handle_pose = iso(&self.data.handle);
        }
        self.contact_count = rig
            .rig
            .plant()
            .last_contact()
            .map(|c| c.contact_count)
            .unwrap_or(0);
    }

    fn supervisor(&self) -> Supervisor {
        let st = &self.status;
        let fault = st.fault.as_ref().map(fault_words);
        let watchdog = st.watchdog.map(|w| format!("{w:?}"));
        let warning = self
            .warning
            .clone()
            .or_else(|| st.sensor_warning.as_ref().map(fault_words))
            .or_else(|| {
                st.cartesian_refused
                    .map(|r| format!("motion stopped: {r:?}"))
            });
        let force = &self.rig.rig.controller().config().supervisor.force;
        let relief_n = force.relief_fraction * force.limit_n;
        let mut words = supervisor_words(
            st,
            self.stop_button(),
            relief_n,
            fault.as_deref(),
            watchdog.is_some(),
        );
        let ack_refused = st.safety.ack_refused.as_ref().map(|r| refusal_words(r, st));
        if let Some(r) = &ack_refused {
            words.push_str(&format!(" Acknowledge refused: {r}."));
        }
        Supervisor {
            lifecycle: match st.lifecycle {
                Lifecycle::Active => "active".into(),
                Lifecycle::Inactive => "inactive".into(),
            },
            estop: self.estopped(),
            stop: self.stop_button(),
            safe_state: safe_state_words(st.safety.state).into(),
            safety_event: st
                .safety
                .event
                .as_ref()
                .map(|e| event_words(e, st.safety.force_limit_n)),
            ack_refused,
            safety: st.safety,
            safe_action: match st.safe_action {
                SafeAction::None => "none".into(),
                SafeAction::Hold => "hold".into(),
                SafeAction::Brake => "brake".into(),
            },
            fault,
            watchdog,
            warning,
            words,
        }
    }

    /// The state (allocates: call it at the publishing rate, not every period).
    pub fn state(&self) -> State {
        let st = &self.status;
        let rig = &self.rig;
        let mut limits = Vec::new();
        if st.joint_limit_active {
            limits.push("joint limit".to_string());
        }
        if st.speed_limited {
            limits.push("speed limit".to_string());
        }
        if st.torque_saturated {
            limits.push("torque saturated".to_string());
        }
        if st.taring {
            limits.push("taring".to_string());
        }
        if st.singular {
            limits.push("near singularity".to_string());
        }
        let contacts = rig
            .rig
            .plant()
            .contact_model()
            .map(|cm| {
                cm.contacts()
                    .iter()
                    .take(MAX_CONTACTS_SHOWN)
                    .map(|c| ContactMsg {
                        point_base_m: arr3(&c.point_world.coords),
                        force_base_n: arr3(
                            &(c.normal_world * c.normal_force_n + c.friction_force_world),
                        ),
                    })
                    .collect()
            })
            .unwrap_or_default();
        let q_des = rig.rig.controller().q_des().to_vec();
        let last = &self.last;
        State {
            t_s: self.time_s(),
            scenario: Some(self.spec.name),
            source: "live".into(),
            mode: st.mode,
            mode_requested: self.requested_mode,
            mode_refused: st.mode_refused.map(|r| format!("{r:?}")),
            supervisor: self.supervisor(),
            q: rig.rig.plant().q().to_vec(),
            q_des,
            endpoint_pose: pose16(&self.endpoint),
            desired_endpoint_pose: pose16(&iso(rig.rig.controller().desired_endpoint_pose())),
            payload_pose: pose16(&last.payload_world),
            handle_pose: pose16(&self.handle_pose),
            skeleton_base_m: skeleton(&rig.model, &self.data, rig.rig.plant().q(), &self.endpoint),
            handle_wrench: WrenchMsg {
                force_n: arr3(&last.user_handle.force),
                torque_nm: arr3(&last.user_handle.torque),
            },
            handle_force_base_n: arr3(&last.user_base.force),
            joystick_twist_base: self.joystick_twist,
            contact_wrench: WrenchMsg {
                force_n: arr3(&last.contact_force_endpoint),
                torque_nm: arr3(&last.contact_torque_endpoint),
            },
            contact_force_base_n: arr3(&last.contact_force),
            contacts,
            contact_count: self.contact_count,
            singularity_measure: st.singularity_measure,
            limits,
            status: rig.task.status().clone(),
            timing: Default::default(),
            params: self.params(),
            error: self.error.clone(),
        }
    }

    /// The recording's columns (the experiments' series format: SI units, frames in the
    /// names).
    pub fn record_columns(&self) -> Vec<String> {
        record_columns(&self.rig.model)
    }

    /// One recording row (as long as [`Self::record_columns`]); `timing` = (lateness of
    /// this period, µs; controller update, µs).
    pub fn record_row(&self, timing: (f64, f64), out: &mut Vec<f64>) {
        out.clear();
        let st = &self.status;
        let status = self.rig.task.status();
        out.push(self.time_s());
        out.push((st.mode == Mode::Insertion) as u8 as f64);
        out.push(self.estopped() as u8 as f64);
        out.push(stop_code(self.stop_button()));
        out.push(safe_state_code(st.safety.state));
        out.push(match st.safe_action {
            SafeAction::None => 0.0,
            SafeAction::Hold => 1.0,
            SafeAction::Brake => 2.0,
        });
        out.push(st.fault.is_some() as u8 as f64);
        out.push(st.watchdog.is_some() as u8 as f64);
        let last = &self.last;
        out.extend_from_slice(self.rig.rig.plant().q());
        out.extend_from_slice(self.rig.rig.controller().q_des());
        push_pose(out, &self.endpoint);
        out.extend_from_slice(last.desired.as_slice());
        push_pose(out, &last.payload_world);
        out.extend_from_slice(last.user_handle.force.as_slice());
        out.extend_from_slice(last.user_handle.torque.as_slice());
        out.extend_from_slice(&self.joystick_twist);
        out.extend_from_slice(last.contact_force_endpoint.as_slice());
        out.extend_from_slice(last.contact_torque_endpoint.as_slice());
        out.push(self.contact_count as f64);
        out.push(status.contact_force_n);
        out.push(status.contact_target_n.unwrap_or(f64::NAN));
        out.push(status.tracking_error_m);
        out.push(status.inserted as u8 as f64);
        out.push(status.success as u8 as f64);
        out.push(status.peak_contact_force_n);
        out.push(st.singularity_measure);
        out.push(timing.0);
        out.push(timing.1);
    }
}

/// A stop button in words.
pub(crate) fn stop_words(b: Option<StopRequest>) -> &'static str {
    match b {
        Some(StopRequest::Category0) => "E-STOP (category 0)",
        Some(StopRequest::Category1) => "E-STOP (category 1)",
        Some(StopRequest::Category2) => "PROTECTIVE STOP (category 2)",
        Some(StopRequest::Release) | None => "no stop",
    }
}

/// The recording's `stop_button` code: 0 none, 1 category 0, 2 category 1, 3 category 2.
fn stop_code(b: Option<StopRequest>) -> f64 {
    match b {
        Some(StopRequest::Category0) => 1.0,
        Some(StopRequest::Category1) => 2.0,
        Some(StopRequest::Category2) => 3.0,
        Some(StopRequest::Release) | None => 0.0,
    }
}

/// The stop button of a recording's `stop_button` code.
pub(crate) fn stop_of_code(c: f64) -> Option<StopRequest> {
    match c as i64 {
        1 => Some(StopRequest::Category0),
        2 => Some(StopRequest::Category1),
        3 => Some(StopRequest::Category2),
        _ => None,
    }
}

/// The recording's `safe_state` code: 0 normal, 1 stopping (category 1), 2 stopping
/// (category 2), 3 braked, 4 holding, 5 relieving.
fn safe_state_code(s: SafeState) -> f64 {
    match s {
        SafeState::Normal => 0.0,
        SafeState::Stopping {
            category: StopCategory::Two,
        } => 2.0,
        SafeState::Stopping { .. } => 1.0,
        SafeState::Braked => 3.0,
        SafeState::Holding => 4.0,
        SafeState::Relieving => 5.0,
    }
}

/// The safe state of a recording's `safe_state` code.
pub(crate) fn safe_state_of_code(c: f64) -> SafeState {
    match c as i64 {
        1 => SafeState::Stopping {
            category: StopCategory::One,
        },
        2 => SafeState::Stopping {
            category: StopCategory::Two,
        },
        3 => SafeState::Braked,
        4 => SafeState::Holding,
        5 => SafeState::Relieving,
        _ => SafeState::Normal,
    }
}

/// The controller's safe state in words (`Supervisor::safe_state`).
pub(crate) fn safe_state_words(s: SafeState) -> &'static str {
    match s {
        SafeState::Normal => "normal",
        SafeState::Stopping {
            category: StopCategory::Two,
        } => "stopping (category 2)",
        SafeState::Stopping {
            category: StopCategory::One,
        } => "stopping (category 1)",
        SafeState::Stopping {
            category: StopCategory::Zero,
        } => "stopping (category 0)",
        SafeState::Braked => "braked",
        SafeState::Holding => "holding",
        SafeState::Relieving => "relieving",
    }
}

fn channel_words(c: ForceChannel) -> &'static str {
    match c {
        ForceChannel::ContactSensor => "the payload contact sensor",
        ForceChannel::JointSide => "the joint side (momentum observer)",
    }
}

/// A latched supervisor event in words.
pub(crate) fn event_words(e: &SafetyEvent, limit_n: f64) -> String {
    match e {
        SafetyEvent::EmergencyStop { category } => {
            let c = match category {
                StopCategory::Zero => 0,
                StopCategory::One => 1,
                StopCategory::Two => 2,
            };
            format!("emergency stop, category {c}")
        }
        SafetyEvent::ProtectiveStop => "protective stop (category 2)".into(),
        SafetyEvent::OverForce { channel, force_n } => format!(
            "over-force: {force_n:.0} N on {} over the {limit_n:.0} N limit",
            channel_words(*channel)
        ),
    }
}

/// Why an acknowledge was refused, in words.
pub(crate) fn refusal_words(r: &AckRefusal, st: &Status) -> String {
    match r {
        AckRefusal::StopInputActive => "a stop button is still pressed".into(),
        AckRefusal::MeasurementsInvalid => format!(
            "the measurements are not valid{}",
            st.fault
                .as_ref()
                .map(|f| format!(" ({})", fault_words(f)))
                .unwrap_or_default()
        ),
        AckRefusal::ForceAboveRelief { force_n } => format!(
            "the external force is still {force_n:.0} N, above the relief level; \
             back the payload off first"
        ),
        AckRefusal::EncoderUnconfirmed { joint } => format!(
            "joint {}'s encoder jumped and its reading is not confirmed (re-home it, \
             or confirm the encoders)",
            joint + 1
        ),
    }
}

/// One sentence: what the controller is doing and what to do about it. `relief_n` is the
/// relief level (N), `fault` the latched fault in words, `watchdog` a watchdog event.
pub(crate) fn supervisor_words(
    st: &Status,
    stop: Option<StopRequest>,
    relief_n: f64,
    fault: Option<&str>,
    watchdog: bool,
) -> String {
    let sup = &st.safety;
    let restart = "Press Acknowledge to release it and restart from where the arm is.";
    if st.lifecycle == Lifecycle::Inactive {
        return "Inactive: brakes on.".to_string();
    }
    match (stop, sup.state) {
        (Some(StopRequest::Category0), _) => {
            return format!("E-STOP (category 0): brakes on, motors off. {restart}")
        }
        (Some(StopRequest::Category1), SafeState::Stopping { .. }) => {
            return format!(
                "E-STOP (category 1): decelerating under power, then brakes on. {restart}"
            )
        }
        (Some(StopRequest::Category1), _) => {
            return format!("E-STOP (category 1): stopped, brakes on, motors off. {restart}")
        }
        (Some(StopRequest::Category2), SafeState::Stopping { .. }) => {
            return format!(
                "PROTECTIVE STOP (category 2): decelerating, then holding with power on. {restart}"
            )
        }
        (Some(StopRequest::Category2), _) => {
            return format!(
                "PROTECTIVE STOP (category 2): holding position with power on. {restart}"
            )
        }
        _ => {}
    }
    if let Some(ev @ SafetyEvent::OverForce { .. }) = &sup.event {
        let e = event_words(ev, sup.force_limit_n);
        return match sup.state {
            SafeState::Relieving => format!(
                "OVER-FORCE ({e}): backing the payload off until the force is below \
                 {relief_n:.0} N."
            ),
            SafeState::Braked => format!("OVER-FORCE ({e}): brakes on. Acknowledge to restart."),
            _ => format!(
                "OVER-FORCE ({e}): relieved, holding with power on. Acknowledge to resume once \
                 the force is below {relief_n:.0} N."
            ),
        };
    }
    if let Some(e) = &sup.event {
        let what = match sup.state {
            SafeState::Braked => "brakes on",
            SafeState::Holding => "holding with power on",
            _ => "stopping",
        };
        return format!(
            "Stopped ({}; button released): {what}. Acknowledge to restart.",
            event_words(e, sup.force_limit_n)
        );
    }
    let fault = fault.unwrap_or_default();
    match st.safe_action {
        SafeAction::Brake => {
            format!("BRAKE: {fault}; brakes on, motors off. Acknowledge once the signal is valid.")
        }
        SafeAction::Hold => {
            format!(
                "HOLD: {fault}; position held, friction compensation off. Acknowledge to resume."
            )
        }
        SafeAction::None if watchdog => {
            "Watchdog: motion stopped (jam or over-force). Back off, then Acknowledge.".to_string()
        }
        SafeAction::None => match st.mode {
            Mode::Position => {
                "Running, position mode: the joystick moves the endpoint.".to_string()
            }
            Mode::Insertion => {
                "Running, insertion mode: the handle force moves the payload (admittance)."
                    .to_string()
            }
        },
    }
}

/// The link polyline (base frame) of `data` (forward kinematics at `q` done): the base,
/// then per joint the point after its DH offset `d` along the previous z axis and the next
/// frame's origin, then the endpoint.
pub(crate) fn skeleton(
    model: &heavylift_model::Model,
    data: &Data,
    q: &[f64],
    endpoint: &Isometry3<f64>,
) -> Vec<[f64; 3]> {
    let f = &data.frames;
    let mut out = Vec::with_capacity(2 * f.len() + 1);
    if let Some(f0) = f.first() {
        out.push(arr3(&f0.translation.vector));
    }
    for (i, j) in model.joints.iter().enumerate() {
        let (Some(a), Some(b), Some(qi)) = (f.get(i), f.get(i + 1), q.get(i)) else {
            break;
        };
        let d = match j.kind {
            heavylift_model::JointKind::Prismatic => j.dh.d + qi,
            _ => j.dh.d,
        };
        let z = a.rotation * Vector3::z();
        out.push(arr3(&(a.translation.vector + z * d)));
        out.push(arr3(&b.translation.vector));
    }
    out.push(arr3(&endpoint.translation.vector));
    out
}

fn push_pose(out: &mut Vec<f64>, p: &Isometry3<f64>) {
    out.extend_from_slice(p.translation.vector.as_slice());
    let q = p.rotation.quaternion();
    out.extend_from_slice(&[q.w, q.i, q.j, q.k]);
}

/// The recording columns for a robot.
pub fn record_columns(model: &heavylift_model::Model) -> Vec<String> {
    let mut c: Vec<String> = [
        "t_s",
        "insertion_mode",
        "estop",
        "stop_button",
        "safe_state",
        "safe_action",
        "fault",
        "watchdog",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let unit = |j: &heavylift_model::Joint| match j.kind {
        heavylift_model::JointKind::Prismatic => "m",
        _ => "rad",
    };
    for (i, j) in model.joints.iter().enumerate() {
        c.push(format!("q{}_{}", i + 1, unit(j)));
    }
    for (i, j) in model.joints.iter().enumerate() {
        c.push(format!("q_des{}_{}", i + 1, unit(j)));
    }
    let pose = |c: &mut Vec<String>, name: &str| {
        for a in ["x", "y", "z"] {
            c.push(format!("{name}_{a}_base_m"));
        }
        for a in ["qw", "qx", "qy", "qz"] {
            c.push(format!("{name}_{a}_base"));
        }
    };
    pose(&mut c, "endpoint");
    for a in ["x", "y", "z"] {
        c.push(format!("desired_{a}_base_m"));
    }
    pose(&mut c, "payload");
    for a in ["x", "y", "z"] {
        c.push(format!("handle_force_{a}_handle_n"));
    }
    for a in ["x", "y", "z"] {
        c.push(format!("handle_torque_{a}_handle_nm"));
    }
    for a in ["vx", "vy", "vz"] {
        c.push(format!("joystick_{a}_base_m_s"));
    }
    for a in ["wx", "wy", "wz"] {
        c.push(format!("joystick_{a}_base_rad_s"));
    }
    for a in ["x", "y", "z"] {
        c.push(format!("contact_force_{a}_endpoint_n"));
    }
    for a in ["x", "y", "z"] {
        c.push(format!("contact_torque_{a}_endpoint_nm"));
    }
    for s in [
        "contact_points",
        "chart_contact_force_n",
        "contact_target_n",
        "tracking_error_m",
        "inserted",
        "success",
        "peak_contact_force_n",
        "singularity_measure",
        "lateness_us",
        "update_us",
    ] {
        c.push(s.to_string());
    }
    c
}

/// A rotation from a recorded quaternion (w, x, y, z).
pub(crate) fn quat(w: f64, x: f64, y: f64, z: f64) -> Rotation3<f64> {
    UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)).to_rotation_matrix()
}
