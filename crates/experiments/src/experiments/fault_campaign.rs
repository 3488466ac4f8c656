//! `fault-campaign` (issue 14): the safety supervisor of `heavylift-control`
//! (`crates/control/src/supervisor.rs`) against every fault of the table, measured
//! with the force-impact scene (100 N push, force limit 2500 N), and the extra scenarios:
//! e-stop category 0 and 1 and a protective stop during transport at full speed, an
//! over-force with its relief, a handle let-go in contact, F/T saturation and friction
//! drift.
//!
//! # Scene
//! `experiments/force-impact.toml`'s scene (the light payload in the compliant gripper under
//! the flat wing, insertion mode, k_U = 5, 20 % of the joint 4-6 friction uncompensated),
//! started `scene.start_offset_m` below the wing so that contact builds within a second
//! (the campaign is about what happens after the fault, not about the approach), with
//! realistic sensors (`[realism]`: F/T, load-cell and accelerometer noise), the user's
//! handle force acting on the arm (and the controller told so:
//! `supervisor.joint_channel.handle_on_arm`, `plausibility.frozen_handle`) and the plant's
//! command watchdog armed (`Hardware::set_command_deadline`). Each scenario injects its
//! fault at `scene.fault_at_s` between the plant's `read` and the controller's `update`
//! (a sensor, the clock, the operator's input) or in the plant (friction drift).
//!
//! # Metrics per scenario (suffix `.<scenario>`)
//! * `peak_force_n`, `peak_ratio`: the largest true contact force (the plant's, |F| of the
//!   wing on the payload) after the fault, and its ratio to the supervisor's limit;
//! * `time_over_limit_s`: total time with the true force over the limit;
//! * `detected` (flag), `detection_delay_s`: a fault, watchdog or supervisor event latched
//!   after the fault was injected (`false_alarm`: one before it);
//! * `displacement_after_detection_m`: the largest endpoint displacement from where it was
//!   at detection (the plant's true endpoint);
//! * stop scenarios: `speed_at_stop_m_s`, `stopping_distance_m` (the largest endpoint
//!   displacement from where the stop began), `stopping_time_s` (the first time the endpoint
//!   speed is below 1 mm/s), `creep_after_rest_m` (the largest displacement from that rest
//!   position afterwards: the wrist's stick-slip while the servos hold); for categories 1 and
//!   2 `stop_overrun_ratio`, the stopping distance over the ramp's own, `v·ramp_s/2`;
//! * `final_state` as flags `braked`, `holding_with_power`; the notes say which fault or
//!   event each scenario latched and the state it ended in.
//!
//! # Checks
//! For every scenario: `peak_ratio ≤ checks.max_peak_ratio` (1.1), `time_over_limit_s ≤
//! checks.max_time_over_limit_s` (50 ms), no alarm before the fault; for every scenario
//! where the table says a fault is due: `detected`. The push-600 scenario also
//! checks that a mode toggle does not clear the over-force and that the relief ends below
//! 20 % of the limit; the category 1 and 2 stops that `stop_overrun_ratio ≤
//! checks.max_stop_overrun_ratio` (1.25: the stop travels little more than its ramp); the
//! encoder-slip one that the slipped reading is not accepted on a
//! plain acknowledge; the update-gap one that the plant's watchdog braked.
//!
//! The plant's brake is ideal (it locks the joints within one physics step), so the
//! category 0 stopping distance is the distance travelled during that step and the actuator
//! lag, shorter than a real brake's; the note says so.

use heavylift_control::supervisor::{EStop, SafeState};
use heavylift_control::{Joystick, Mode, OperatorInput};
use heavylift_model::io::{Hardware, Wrench};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::insertion::force_impact::{ForceImpactParams, TOML as FORCE_IMPACT_TOML};
use super::insertion::params::{in_range, invalid, ramp};
use super::insertion::setup::{build_scene, SceneParams, Wing};
use crate::registry::{ExperimentEntry, RunError};
use crate::rig::to_isometry;
use crate::{ConfigError, ExperimentConfig, Outcome};

/// The embedded TOML (repository `experiments/fault-campaign.toml`).
pub const TOML: &str = include_str!("../../../../experiments/fault-campaign.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "fault-campaign",
    section: "—",
    title: "Fault campaign: the contact force stays under its limit whatever a sensor, the clock or the operator does",
    toml: TOML,
    run,
};

/// `[scene]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSettings {
    /// Physics step, s. Range (0, 1e-3], a whole fraction of 1 ms. Default 5e-4.
    pub physics_dt_s: f64,
    /// Start below the wing, m (payload Y). Range [-0.1, 0]. Default -0.004.
    pub start_offset_m: f64,
    /// The operator's push, N. Range (0, 1000]. Default 100.
    pub push_force_n: f64,
    /// Start of the push, s. Range [0, 5]. Default 0.05.
    pub push_start_s: f64,
    /// Fault injection time, s. Range [0.5, 20]. Default 1.5.
    pub fault_at_s: f64,
    /// Run length after the fault, s. Range [0.5, 20]. Default 2.5.
    pub after_s: f64,
}

/// `[realism]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Realism {
    /// F/T force noise, N (1σ). Range [0, 100]. Default 1.
    pub force_noise_n: f64,
    /// F/T torque noise, N·m. Range [0, 100]. Default 0.1.
    pub torque_noise_nm: f64,
    /// Load-cell noise, N. Range [0, 1000]. Default 20.
    pub load_cell_noise_n: f64,
    /// Accelerometer noise, m/s². Range [0, 1]. Default 0.02.
    pub accelerometer_noise_m_s2: f64,
    /// The handle force acts on the arm. Default true.
    pub handle_on_arm: bool,
    /// The plant's command deadline, control periods. Range [1, 1000]. Default 5.
    pub command_deadline_periods: u32,
}

/// `[faults]`: the injected values (see the TOML).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultValues {
    /// Start offset of the frozen-sensor scenario, m. Range [-0.1, 0].
    pub frozen_start_offset_m: f64,
    /// Freeze time, s. Range [0.1, 20].
    pub frozen_at_s: f64,
    /// Position-mode jog speed, m/s. Range (0, 0.25].
    pub jog_speed_m_s: f64,
    /// The hard push, N. Range (0, 1000].
    pub hard_push_n: f64,
    /// Accelerometer bias, m/s². Range [0, 20].
    pub accel_bias_m_s2: f64,
    /// Stuck handle reading, N. Range [0, 1e4].
    pub handle_stuck_n: f64,
    /// Update gap, s. Range (0, 10].
    pub gap_s: f64,
    /// Long period, s. Range (0, 1e3].
    pub long_period_s: f64,
    /// Absurd period, s (any positive number).
    pub huge_period_s: f64,
    /// Encoder slip, rad. Range [-1, 1].
    pub encoder_slip_rad: f64,
    /// Transport speed, m/s. Range (0, 1].
    pub transport_speed_m_s: f64,
    /// Stop time of the transport scenarios, s. Range [0.2, 10].
    pub stop_at_s: f64,
    /// Friction drift, 1/s. Range [0, 100].
    pub friction_drift_per_s: f64,
}

/// `[checks]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckLimits {
    /// Largest peak force / limit. Default 1.1.
    pub max_peak_ratio: f64,
    /// Largest time over the limit, s. Default 0.05.
    pub max_time_over_limit_s: f64,
    /// Largest stopping distance of a category 1 or 2 stop over the ramp's own
    /// (`v·ramp_s/2`), ratio. Range [1, 10]. Default 1.25.
    #[serde(default = "default_stop_overrun")]
    pub max_stop_overrun_ratio: f64,
}

fn default_stop_overrun() -> f64 {
    1.25
}

/// Every parameter of `fault-campaign`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultCampaignParams {
    /// Seed of the sensor noise.
    pub seed: u64,
    /// Robot (a heavy-lift model: the scene is force-impact's).
    pub robot: String,
    /// Scene.
    pub scene: SceneSettings,
    /// Sensors and handle.
    pub realism: Realism,
    /// Injected values.
    pub faults: FaultValues,
    /// Check limits.
    pub checks: CheckLimits,
}

impl FaultCampaignParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let s = &self.scene;
        in_range("scene.physics_dt_s", s.physics_dt_s, 1e-6, 1e-3)?;
        let ratio = 1e-3 / s.physics_dt_s;
        if (ratio - ratio.round()).abs() > 1e-9 {
            return Err(invalid(
                "scene.physics_dt_s",
                "must be a whole fraction of the 1 ms control period",
            ));
        }
        in_range("scene.start_offset_m", s.start_offset_m, -0.1, 0.0)?;
        in_range("scene.push_force_n", s.push_force_n, 1e-9, 1000.0)?;
        in_range("scene.push_start_s", s.push_start_s, 0.0, 5.0)?;
        in_range("scene.fault_at_s", s.fault_at_s, 0.5, 20.0)?;
        in_range("scene.after_s", s.after_s, 0.5, 20.0)?;
        let r = &self.realism;
        in_range("realism.force_noise_n", r.force_noise_n, 0.0, 100.0)?;
        in_range("realism.torque_noise_nm", r.torque_noise_nm, 0.0, 100.0)?;
        in_range(
            "realism.load_cell_noise_n",
            r.load_cell_noise_n,
            0.0,
            1000.0,
        )?;
        in_range(
            "realism.accelerometer_noise_m_s2",
            r.accelerometer_noise_m_s2,
            0.0,
            1.0,
        )?;
        if !(1..=1000).contains(&r.command_deadline_periods) {
            return Err(invalid(
                "realism.command_deadline_periods",
                "must be in 1..=1000",
            ));
        }
        let f = &self.faults;
        in_range(
            "faults.frozen_start_offset_m",
            f.frozen_start_offset_m,
            -0.1,
            0.0,
        )?;
        in_range("faults.frozen_at_s", f.frozen_at_s, 0.1, 20.0)?;
        in_range("faults.jog_speed_m_s", f.jog_speed_m_s, 1e-9, 0.25)?;
        in_range("faults.hard_push_n", f.hard_push_n, 1e-9, 1000.0)?;
        in_range("faults.accel_bias_m_s2", f.accel_bias_m_s2, 0.0, 20.0)?;
        in_range("faults.handle_stuck_n", f.handle_stuck_n, 0.0, 1e4)?;
        in_range("faults.gap_s", f.gap_s, 1e-9, 10.0)?;
        in_range("faults.long_period_s", f.long_period_s, 1e-9, 1e3)?;
        if f.huge_period_s.is_nan() || f.huge_period_s <= 0.0 {
            return Err(invalid("faults.huge_period_s", "must be > 0"));
        }
        in_range("faults.encoder_slip_rad", f.encoder_slip_rad, -1.0, 1.0)?;
        in_range(
            "faults.transport_speed_m_s",
            f.transport_speed_m_s,
            1e-9,
            1.0,
        )?;
        in_range("faults.stop_at_s", f.stop_at_s, 0.2, 10.0)?;
        in_range(
            "faults.friction_drift_per_s",
            f.friction_drift_per_s,
            0.0,
            100.0,
        )?;
        in_range(
            "checks.max_peak_ratio",
            self.checks.max_peak_ratio,
            0.0,
            10.0,
        )?;
        in_range(
            "checks.max_time_over_limit_s",
            self.checks.max_time_over_limit_s,
            0.0,
            10.0,
        )?;
        in_range(
            "checks.max_stop_overrun_ratio",
            self.checks.max_stop_overrun_ratio,
            1.0,
            10.0,
        )
    }
}

/// What a scenario injects.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    /// No fault (the campaign's reference: the supervisor must stay silent).
    Nominal,
    ContactZero,
    ContactFrozen,
    PositionJog,
    HardPush,
    AccelBias,
    HandleStuck,
    UpdateGap,
    Period(f64),
    NonFiniteJoystick,
    EncoderSlip,
    Stop(StopInput),
    LetGo,
    FtSaturation,
    FrictionDrift,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum StopInput {
    EStop(EStop),
    Protective,
}

/// One scenario: its name, what it injects, and whether the issue says a fault is due.
#[derive(Clone, Copy, Debug)]
struct Scenario {
    name: &'static str,
    kind: Kind,
    due: bool,
}

fn scenarios(f: &FaultValues) -> Vec<Scenario> {
    use Kind::*;
    let s = |name, kind, due| Scenario { name, kind, due };
    vec![
        s("nominal", Nominal, false),
        s("contact-zero", ContactZero, true),
        s("contact-frozen", ContactFrozen, true),
        s("position-jog", PositionJog, true),
        s("hard-push", HardPush, true),
        s("accel-bias", AccelBias, true),
        s("handle-stuck", HandleStuck, true),
        s("update-gap", UpdateGap, true),
        s("long-period", Period(f.long_period_s), true),
        s("huge-period", Period(f.huge_period_s), true),
        s("nonfinite-joystick", NonFiniteJoystick, true),
        s("encoder-slip", EncoderSlip, true),
        s("estop-cat0", Stop(StopInput::EStop(EStop::Category0)), true),
        s("estop-cat1", Stop(StopInput::EStop(EStop::Category1)), true),
        s("protective-stop", Stop(StopInput::Protective), true),
        s("let-go", LetGo, false),
        s("ft-saturation", FtSaturation, true),
        s("friction-drift", FrictionDrift, false),
    ]
}

/// What one scenario measured.
#[derive(Clone, Debug, Default)]
struct Result1 {
    peak_force_n: f64,
    raw_peak_force_n: f64,
    time_over_s: f64,
    detected_at_s: Option<f64>,
    false_alarm: Option<String>,
    what: Option<String>,
    displacement_after_detection_m: f64,
    speed_at_stop_m_s: f64,
    stopping_distance_m: f64,
    stopping_time_s: f64,
    creep_after_rest_m: f64,
    braked: bool,
    holding: bool,
    final_state: String,
    /// push scenario: the event survived a mode toggle; the relief ended below 20 %.
    survived_toggle: Option<bool>,
    relieved_below_n: Option<f64>,
    /// push scenario: the acknowledge after the let-go cleared the event.
    ack_cleared: Option<bool>,
    /// encoder slip: a plain acknowledge was refused.
    ack_refused: Option<bool>,
    /// update gap: the plant's watchdog braked.
    plant_braked: Option<bool>,
    max_actuator_force_n: f64,
    max_step_ratio: f64,
    final_force_n: f64,
    /// Recorded rows (every 10 ms): t, true force, contact-sensor and joint-side estimates,
    /// the joint side's bound, the supervisor state code, endpoint height.
    rows: Vec<Vec<f64>>,
}

/// Runs one scenario.
fn run_one(
    p: &FaultCampaignParams,
    fi: &ForceImpactParams,
    sc: &Scenario,
) -> Result<Result1, RunError> {
    let s = &p.scene;
    let f = &p.faults;
    let transport = matches!(sc.kind, Kind::Stop(_));
    let (offset, t_fault) = match sc.kind {
        Kind::ContactFrozen => (f.frozen_start_offset_m, f.frozen_at_s),
        Kind::Stop(_) => (fi.pose.offset_m[1], f.stop_at_s),
        _ => (s.start_offset_m, s.fault_at_s),
    };
    // The jog and the hard push need time to build the force up to the limit (the arm's
    // vertical stiffness at the lugs is ~4700 N/m, force-impact.toml): they run until the
    // detection plus `after_s` (the hard push's toggle, let-go and acknowledge are timed
    // from its detection), at most `max_duration`.
    let open_ended = matches!(sc.kind, Kind::PositionJog | Kind::HardPush);
    let max_duration = if open_ended {
        20.0
    } else {
        t_fault + s.after_s
    };
    let duration = max_duration;
    let mut pose = fi.pose.clone();
    pose.offset_m[1] = offset;
    let mut timing = fi.timing;
    timing.physics_dt_s = s.physics_dt_s;
    timing.duration_s = duration;
    let scene = SceneParams {
        robot: &p.robot,
        seed: p.seed,
        timing,
        pose: &pose,
        friction: fi.friction,
        controller: fi.controller,
        sensors: fi.sensors,
        contact: fi.contact,
        payload: fi.payload,
        lug_point_weight: fi.contact_weights.lug_point_weight,
        wing: Wing::Flat(fi.wing),
        gripper: fi.gripper,
        mismatch: Default::default(),
    };
    let r = p.realism;
    let drift = f.friction_drift_per_s;
    let kind = sc.kind;
    let mut built = build_scene(&scene, |c, pp| {
        pp.sensors.force_noise_n = r.force_noise_n;
        pp.sensors.torque_noise_nm = r.torque_noise_nm;
        pp.sensors.load_cell_noise_n = r.load_cell_noise_n;
        pp.sensors.accelerometer_noise = r.accelerometer_noise_m_s2;
        pp.apply_handle_wrench = r.handle_on_arm;
        c.supervisor.joint_channel.handle_on_arm = r.handle_on_arm;
        // With noisy sensors a bit-for-bit constant handle reading is a frozen one.
        c.supervisor.plausibility.frozen_handle = r.force_noise_n > 0.0;
        if kind == Kind::FrictionDrift {
            for k in 3..pp.friction.drift_per_s.len() {
                pp.friction.drift_per_s[k] = drift;
            }
        }
    })?;
    let dt = 1e-3;
    let limit = built.ctrl.config().supervisor.force.limit_n;
    let speed: Vec<f64> = built
        .ctrl
        .config()
        .joints
        .iter()
        .zip(&built.model.joints)
        .map(|(j, m)| j.speed_limit.min(m.velocity_limit))
        .collect();
    built
        .plant
        .set_command_deadline(Some(f64::from(r.command_deadline_periods) * dt));
    let substeps = (dt / s.physics_dt_s).round() as usize;
    let samples = (duration / dt).round() as usize;
    let mut out = Result1 {
        max_actuator_force_n: 0.0,
        ..Result1::default()
    };
    let mut frozen: Option<Wrench> = None;
    let mut detected_pos: Option<Vector3<f64>> = None;
    let mut stop_pos: Option<Vector3<f64>> = None;
    let mut prev_pos: Option<Vector3<f64>> = None;
    let mut rest: Option<(f64, Vector3<f64>)> = None;
    let mut toggle_ok = true;
    let mut after_relief_force: Option<f64> = None;
    let mut gap_started = false;
    let mut q_des_prev: Vec<f64> = built.ctrl.q_des().to_vec();
    let mut window = [0.0; WINDOW];
    let bias = Vector3::new(f.accel_bias_m_s2, 0.0, 0.0);
    for k in 0..samples {
        let time = built.plant.time_s();
        let after = time >= t_fault;
        // The operator.
        let push = match kind {
            Kind::HardPush => f.hard_push_n,
            _ => s.push_force_n,
        };
        let mut user = Vector3::y() * push * ramp(time, s.push_start_s, 0.2);
        let since = out.detected_at_s.map_or(f64::NEG_INFINITY, |t| time - t);
        let let_go =
            (kind == Kind::LetGo && after) || (kind == Kind::HardPush && since >= 1.5) || transport;
        if let_go {
            user = Vector3::zeros();
        }
        built.plant.set_handle_wrench(Wrench {
            force: user,
            torque: Vector3::zeros(),
        });
        built.plant.read(&mut built.meas);
        let m = &mut built.meas;
        // Sensor faults.
        if after {
            match kind {
                Kind::ContactZero => m.contact_wrench = Wrench::zero(),
                Kind::ContactFrozen => m.contact_wrench = *frozen.get_or_insert(m.contact_wrench),
                Kind::AccelBias => m.base_specific_force += bias,
                Kind::HandleStuck => {
                    m.handle_wrench = Wrench {
                        force: Vector3::y() * f.handle_stuck_n,
                        torque: Vector3::zeros(),
                    }
                }
                Kind::EncoderSlip => m.q[4] += f.encoder_slip_rad,
                Kind::FtSaturation => {
                    m.contact_wrench.force.y = built.ctrl.config().watchdog.sensor_force_range_n;
                }
                _ => {}
            }
        }
        // The operator's input.
        let mut input = OperatorInput {
            mode: Mode::Insertion,
            tare: k < 2,
            ..OperatorInput::default()
        };
        match kind {
            Kind::PositionJog if after => {
                input.mode = Mode::Position;
                input.joystick = Joystick::Cartesian([0.0, 0.0, f.jog_speed_m_s, 0.0, 0.0, 0.0]);
            }
            Kind::NonFiniteJoystick if after => {
                input.mode = Mode::Position;
                if time < t_fault + dt {
                    input.joystick = Joystick::Cartesian([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]);
                }
            }
            Kind::HardPush => {
                // A mode toggle 1 s after the over-force must not clear it; an acknowledge
                // after the let-go does.
                if (1.0..1.1).contains(&since) {
                    input.mode = Mode::Position;
                }
                if (2.0..2.01).contains(&since) {
                    input.acknowledge = true;
                }
            }
            Kind::EncoderSlip if time >= t_fault + 1.0 && time < t_fault + 1.01 => {
                input.acknowledge = true;
            }
            Kind::Stop(stop) => {
                input.mode = Mode::Position;
                input.tare = false;
                if time < f.stop_at_s {
                    input.joystick =
                        Joystick::Cartesian([0.0, 0.0, -f.transport_speed_m_s, 0.0, 0.0, 0.0]);
                } else {
                    match stop {
                        StopInput::EStop(e) => input.emergency_stop = Some(e),
                        StopInput::Protective => input.protective_stop = true,
                    }
                }
            }
            _ => {}
        }
        // The clock.
        let skip = kind == Kind::UpdateGap && after && time < t_fault + f.gap_s;
        gap_started |= skip;
        if !skip {
            let period = match kind {
                Kind::Period(v) if after && time < t_fault + dt => v,
                _ => dt,
            };
            let st = *built
                .ctrl
                .update(time, period, &built.meas, &input, &mut built.cmd);
            let alarm = st.fault.map(|f| format!("{f:?}")).or_else(|| {
                st.safety
                    .event
                    .map(|e| format!("{e:?}"))
                    .or_else(|| st.watchdog.map(|w| format!("{w:?}")))
            });
            if let Some(a) = alarm {
                if !after && out.false_alarm.is_none() {
                    out.false_alarm = Some(format!("t = {time:.3} s: {a}"));
                }
                if after && out.detected_at_s.is_none() {
                    out.detected_at_s = Some(time);
                    out.what = Some(a);
                    detected_pos =
                        Some(to_isometry(&built.plant.endpoint_pose()).translation.vector);
                }
            }
            if kind == Kind::HardPush {
                if (1.0..1.1).contains(&since)
                    && (st.safety.event.is_none() || st.mode != Mode::Insertion)
                {
                    toggle_ok = false;
                }
                if (2.0..2.01).contains(&since) {
                    out.ack_cleared = Some(st.safety.event.is_none());
                }
                // The holding force after the relief: the largest over the hold (until the
                // let-go).
                if st.safety.state == SafeState::Holding && since < 1.5 {
                    let f = true_force(&built.plant);
                    after_relief_force = Some(after_relief_force.map_or(f, |a: f64| a.max(f)));
                }
            }
            if kind == Kind::EncoderSlip && input.acknowledge {
                out.ack_refused = Some(st.safety.ack_refused.is_some() && st.fault.is_some());
            }
            out.braked = built.cmd.brake;
            out.holding = matches!(
                st.safety.state,
                SafeState::Holding | SafeState::Stopping { .. }
            ) || st.safe_action == heavylift_control::SafeAction::Hold;
            out.final_state = format!(
                "{:?}, safe action {:?}{}",
                st.safety.state,
                st.safe_action,
                if built.cmd.brake { ", brakes on" } else { "" }
            );
            for kk in 0..3 {
                out.max_actuator_force_n = out
                    .max_actuator_force_n
                    .max(built.ctrl.telemetry().actuator_force_cmd[kk].abs());
            }
            // The position step of the sample that got the bad period (and the next).
            let q_des = built.ctrl.q_des();
            if matches!(kind, Kind::Period(_)) && after && time < t_fault + 2.0 * dt {
                for j in 0..q_des.len() {
                    let step = (q_des[j] - q_des_prev[j]).abs() / (speed[j] * dt);
                    out.max_step_ratio = out.max_step_ratio.max(step);
                }
            }
            q_des_prev.copy_from_slice(q_des);
            built.plant.write(&built.cmd);
        }
        for _ in 0..substeps {
            built.plant.step().map_err(|e| {
                RunError::Failed(format!(
                    "{}: plant step at t = {:.4} s: {e}",
                    sc.name,
                    built.plant.time_s()
                ))
            })?;
        }
        // The truth: the contact force on the payload, and its quasi-static part (mean of
        // the last 10 ms, see the module doc).
        let force = true_force(&built.plant);
        window[k % WINDOW] = force;
        let quasi_static = window.iter().sum::<f64>() / WINDOW as f64;
        let pos = to_isometry(&built.plant.endpoint_pose()).translation.vector;
        if after || transport {
            out.peak_force_n = out.peak_force_n.max(quasi_static);
            out.raw_peak_force_n = out.raw_peak_force_n.max(force);
        }
        if force > limit {
            out.time_over_s += dt;
        }
        if let Some(p0) = detected_pos {
            out.displacement_after_detection_m =
                out.displacement_after_detection_m.max((pos - p0).norm());
        }
        if transport {
            let v = prev_pos.map_or(0.0, |p0| (pos - p0).norm() / dt);
            let now = built.plant.time_s();
            if now >= f.stop_at_s && stop_pos.is_none() {
                stop_pos = Some(pos);
                out.speed_at_stop_m_s = v;
            }
            if let Some(p0) = stop_pos {
                out.stopping_distance_m = out.stopping_distance_m.max((pos - p0).norm());
                if v < 1e-3 {
                    rest.get_or_insert((now, pos));
                }
                if let Some((_, p_rest)) = rest {
                    out.creep_after_rest_m = out.creep_after_rest_m.max((pos - p_rest).norm());
                }
            }
        }
        prev_pos = Some(pos);
        out.final_force_n = force;
        if k % 10 == 0 {
            let st = built.ctrl.status();
            out.rows.push(vec![
                built.plant.time_s(),
                force,
                st.safety.contact_force_n,
                st.safety.joint_force_n,
                st.safety.joint_force_bound_n,
                state_code(st.safety.state),
                pos.z,
            ]);
        }
        if open_ended && out.detected_at_s.is_some_and(|t| time > t + s.after_s) {
            break;
        }
    }
    if transport {
        out.stopping_time_s = rest.map_or(f64::NAN, |(t, _)| t - f.stop_at_s);
    }
    if kind == Kind::HardPush {
        out.survived_toggle = Some(toggle_ok);
        out.relieved_below_n = after_relief_force;
    }
    if kind == Kind::UpdateGap {
        out.plant_braked = Some(gap_started && built.plant.command_deadline_tripped());
    }
    Ok(out)
}

/// The supervisor state as a number for the series: 0 normal, 1 stopping, 2 braked,
/// 3 holding, 4 relieving.
fn state_code(s: SafeState) -> f64 {
    match s {
        SafeState::Normal => 0.0,
        SafeState::Stopping { .. } => 1.0,
        SafeState::Braked => 2.0,
        SafeState::Holding => 3.0,
        SafeState::Relieving => 4.0,
    }
}

/// Control samples (1 ms) of the quasi-static force's moving mean.
const WINDOW: usize = 10;

/// |true contact force| of the wing on the payload, N.
fn true_force(plant: &heavylift_sim::Plant) -> f64 {
    plant
        .last_contact()
        .map_or(0.0, |c| c.wrench_world.force.norm())
}

/// The run function.
pub fn run(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: FaultCampaignParams = config.typed()?;
    p.validate()?;
    let fi_config = ExperimentConfig::parse("force-impact", FORCE_IMPACT_TOML)?;
    let mut fi: ForceImpactParams = fi_config.typed()?;
    fi.gripper = fi_config.gripper()?;
    fi.robot = p.robot.clone();
    let list = scenarios(&p.faults);
    let mut out = Outcome::new("fault-campaign");
    let mut limit = f64::NAN;
    let mut rating = f64::INFINITY;
    let mut ramp_s = f64::NAN;
    if let Ok(model) = heavylift_model::load(&p.robot) {
        for j in model.joints.iter().take(3) {
            rating = rating.min(j.actuator_rating.unwrap_or(f64::INFINITY));
        }
        if let Some(c) = heavylift_control::ControllerConfig::for_robot(&model.name) {
            limit = c.supervisor.force.limit_n;
            ramp_s = c.supervisor.stops.ramp_s;
        }
    }
    out.metric("force_limit_n", limit, "N");
    let mut max_actuator = 0.0f64;
    let mut max_step = 0.0f64;
    for (i, sc) in list.iter().enumerate() {
        let r = run_one(&p, &fi, sc)?;
        crate::progress::report((i + 1) as f64 / list.len() as f64);
        let n = sc.name;
        out.metric(format!("peak_force_n.{n}"), r.peak_force_n, "N");
        out.metric(format!("peak_ratio.{n}"), r.peak_force_n / limit, "1");
        out.metric(
            format!("transient_peak_force_n.{n}"),
            r.raw_peak_force_n,
            "N",
        );
        out.metric(format!("time_over_limit_s.{n}"), r.time_over_s, "s");
        out.flag(format!("detected.{n}"), r.detected_at_s.is_some());
        out.flag(format!("false_alarm.{n}"), r.false_alarm.is_some());
        let t_fault = match sc.kind {
            Kind::ContactFrozen => p.faults.frozen_at_s,
            Kind::Stop(_) => p.faults.stop_at_s,
            _ => p.scene.fault_at_s,
        };
        if let Some(t) = r.detected_at_s {
            out.metric(format!("detection_delay_s.{n}"), t - t_fault, "s");
            out.metric(
                format!("displacement_after_detection_m.{n}"),
                r.displacement_after_detection_m,
                "m",
            );
        }
        out.flag(format!("braked.{n}"), r.braked);
        out.flag(format!("holding_with_power.{n}"), r.holding && !r.braked);
        out.metric(format!("final_force_n.{n}"), r.final_force_n, "N");
        if matches!(sc.kind, Kind::Stop(_)) {
            out.metric(format!("speed_at_stop_m_s.{n}"), r.speed_at_stop_m_s, "m/s");
            out.metric(
                format!("stopping_distance_m.{n}"),
                r.stopping_distance_m,
                "m",
            );
            out.metric(format!("stopping_time_s.{n}"), r.stopping_time_s, "s");
            out.metric(format!("creep_after_rest_m.{n}"), r.creep_after_rest_m, "m");
            if !matches!(sc.kind, Kind::Stop(StopInput::EStop(EStop::Category0))) {
                let ramp_m = r.speed_at_stop_m_s * ramp_s / 2.0;
                out.metric(
                    format!("stop_overrun_ratio.{n}"),
                    r.stopping_distance_m / ramp_m,
                    "1",
                );
                out.check(
                    &format!("stop_overrun_ratio.{n}"),
                    "<=",
                    p.checks.max_stop_overrun_ratio,
                );
            }
        }
        out.notes.push(format!(
            "{n}: {} → {}{}",
            r.what
                .as_deref()
                .map_or("nothing latched".to_string(), |w| format!(
                    "{w} after {:.0} ms",
                    1e3 * (r.detected_at_s.unwrap_or(t_fault) - t_fault)
                )),
            r.final_state,
            r.false_alarm
                .as_deref()
                .map_or(String::new(), |a| format!("; FALSE ALARM {a}"))
        ));
        out.check(&format!("peak_ratio.{n}"), "<=", p.checks.max_peak_ratio);
        out.check(
            &format!("time_over_limit_s.{n}"),
            "<=",
            p.checks.max_time_over_limit_s,
        );
        out.check_flag(&format!("false_alarm.{n}"), false);
        if sc.due {
            out.check_flag(&format!("detected.{n}"), true);
        }
        if let Some(ok) = r.survived_toggle {
            out.flag("over_force_survives_mode_toggle", ok);
            out.check_flag("over_force_survives_mode_toggle", true);
        }
        if sc.kind == Kind::HardPush {
            let f = r.relieved_below_n.unwrap_or(f64::NAN);
            out.metric("relieved_force_n", f, "N");
            out.metric("relief_level_n", 0.2 * limit, "N");
            out.check("relieved_force_n", "<", 0.2 * limit);
        }
        if let Some(cleared) = r.ack_cleared {
            out.flag("over_force_cleared_by_acknowledge", cleared);
            out.check_flag("over_force_cleared_by_acknowledge", true);
        }
        if let Some(refused) = r.ack_refused {
            out.flag("slipped_encoder_ack_refused", refused);
            out.check_flag("slipped_encoder_ack_refused", true);
        }
        if let Some(b) = r.plant_braked {
            out.flag("plant_watchdog_braked", b);
            out.check_flag("plant_watchdog_braked", true);
        }
        let mut series = crate::outcome::Series::new(
            n,
            &[
                "t_s",
                "true_contact_force_n",
                "contact_sensor_force_n",
                "joint_side_force_n",
                "joint_side_bound_n",
                "supervisor_state",
                "endpoint_z_base_m",
            ],
        );
        for row in &r.rows {
            series.push(row);
        }
        out.series.push(series);
        max_actuator = max_actuator.max(r.max_actuator_force_n);
        max_step = max_step.max(r.max_step_ratio);
    }
    // Informative: no scenario here comes near the rating (the clamp is tested in
    // `crates/control/tests/supervisor.rs` and counted by the fuzz example).
    out.metric("max_base_actuator_command_n", max_actuator, "N");
    out.metric("actuator_rating_n", rating, "N");
    out.metric("bad_period_position_step_ratio", max_step, "1");
    out.check("bad_period_position_step_ratio", "<=", 1.0 + 1e-9);
    out.notes.push(
        "The plant's brake is ideal (it locks the joints within one physics step): the \
         category 0 stopping distance is what the arm travels in that step and the actuator \
         lag, shorter than with a real brake."
            .into(),
    );
    Ok(out)
}
