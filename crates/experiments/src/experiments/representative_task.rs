//! `representative-task` (thesis 3.2.1, Figures 17-21): position control of the light
//! payload along the representative task, run three ways — frictionless plant, joint
//! friction uncompensated, friction compensated — with the endpoint tracking error measured
//! perpendicular to the desired path.
//!
//! # The loop
//! [`heavylift_control::Controller`] (its built-in configuration for the robot, with the
//! run's compensation switches and the configured payload error) runs at the control period
//! against [`heavylift_sim::Plant`] through the hardware interface (`read` → `update` →
//! `write` → physics substeps). The plant starts at rest at point A holding its gravity
//! torques; the controller is activated on the first reading (bumpless). The operator's
//! joystick is scripted by the TOML's segments: a Cartesian segment commands the base-frame
//! twist `d·ṡ(t)` and a joint segment the joint rates `d·ṡ(t)`, with `s` the minimum-jerk
//! profile `10τ³ − 15τ⁴ + 6τ⁵` over the segment, so each segment moves the desired endpoint
//! (or joints) by exactly its displacement and starts and stops smoothly.
//!
//! # The metric
//! The desired path is the endpoint (contact sensor) position of the controller's `q_des`
//! ([`heavylift_control::Controller::desired_endpoint_pose`]); the actual one is the plant's
//! true endpoint. Both are sampled every `record_period_s`; the tracking error of each
//! actual sample is its distance to the desired polyline within a time window
//! ([`crate::metrics::perpendicular_tracking_error`]): lag along the path does not count,
//! deviation from it does (3.2.1). The desired path is the same in the three runs (it is a
//! pure function of the commands), so the runs are compared on one path.

use std::collections::BTreeMap;

use heavylift_control::{
    CompensationConfig, Controller, ControllerConfig, Joystick, OperatorInput, MAX_JOINTS,
};
use heavylift_model::io::{Commands, Hardware, Measurements};
use heavylift_model::{Inertia, Model};
use heavylift_sim::{Plant, PlantParams};
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;

use crate::metrics::{max, mean, perpendicular_tracking_error};
use crate::plot::{render, Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../experiments/representative-task.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "representative-task",
    section: "3.2.1",
    title: "Representative task: tracking error frictionless / uncompensated / compensated (Figures 19-21)",
    toml: TOML,
    run,
};

/// Names of the three runs, in the order they are simulated and reported.
pub const RUNS: [&str; 3] = ["frictionless", "uncompensated", "compensated"];

/// Physics and control timing.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Plant physics step, s.
    pub physics_dt_s: f64,
    /// Controller period, s (a whole multiple of the physics step).
    pub control_period_s: f64,
    /// Sampling of the series and the metric, s (a whole multiple of the control period).
    pub record_period_s: f64,
}

/// What a segment's displacement is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SegmentMode {
    /// Endpoint displacement in the base frame `[dx, dy, dz, rx, ry, rz]` (m, rad).
    Cartesian,
    /// Joint displacement (rad; m prismatic).
    Joint,
}

/// One scripted joystick segment.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Segment {
    /// Cartesian or joint.
    pub mode: SegmentMode,
    /// Start, s.
    pub start_s: f64,
    /// End, s (> start).
    pub end_s: f64,
    /// Total displacement (see [`SegmentMode`]).
    pub displacement: [f64; 6],
}

impl Segment {
    /// The joystick command at time `t` (s), or `None` outside the segment.
    pub fn command(&self, t: f64) -> Option<Joystick> {
        if t < self.start_s || t >= self.end_s {
            return None;
        }
        let dur = self.end_s - self.start_s;
        let tau = (t - self.start_s) / dur;
        let rate = 30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / dur;
        let v = self.displacement.map(|d| d * rate);
        Some(match self.mode {
            SegmentMode::Cartesian => Joystick::Cartesian(v),
            SegmentMode::Joint => {
                let mut j = [0.0; MAX_JOINTS];
                j.copy_from_slice(&v[..MAX_JOINTS]);
                Joystick::Joint(j)
            }
        })
    }
}

/// Plant settings of the runs with friction.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantCfg {
    /// Friction multiplier per actuator.
    pub friction_scale: Vec<f64>,
    /// Actuator lag per actuator, s.
    pub actuator_lag_s: Vec<f64>,
}

/// The controller's model errors.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerCfg {
    /// Payload mass error, kg.
    pub payload_mass_error_kg: f64,
    /// Payload centre-of-mass error, link-6 frame, m.
    pub payload_com_error_m: [f64; 3],
}

/// One run's switches.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunCfg {
    /// The plant has joint friction.
    pub plant_friction: bool,
    /// The load-cell force loops are closed.
    pub torque_loops: bool,
    /// The observers are applied.
    pub observers: bool,
}

/// The three runs.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Runs {
    /// Frictionless plant.
    pub frictionless: RunCfg,
    /// Friction, no compensation.
    pub uncompensated: RunCfg,
    /// Friction, compensated.
    pub compensated: RunCfg,
}

/// Metric settings.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricCfg {
    /// Search window before each sample, s.
    pub window_back_s: f64,
    /// Search window after each sample, s.
    pub window_ahead_s: f64,
    /// The 2.5 cm goal, m.
    pub goal_m: f64,
    /// Joint-6 speed above which the Figure 21 comparison counts, rad/s.
    pub joint6_speed_threshold_rad_s: f64,
}

/// Every parameter of the experiment (the TOML without its descriptive keys).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Sensor-noise seed.
    pub seed: u64,
    /// Robot name or path.
    pub robot: String,
    /// Length of each run, s.
    pub duration_s: f64,
    /// Point A, joint units.
    pub q_a: Vec<f64>,
    /// Timing.
    pub timing: Timing,
    /// Joystick segments by name.
    pub segments: BTreeMap<String, Segment>,
    /// Plant settings.
    pub plant: PlantCfg,
    /// Controller model errors.
    pub controller: ControllerCfg,
    /// The runs.
    pub runs: Runs,
    /// Metric settings.
    pub metric: MetricCfg,
}

fn invalid(key: &str, problem: impl std::fmt::Display) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        problem: problem.to_string(),
    }
}

fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(key, format!("{v} is outside [{lo}, {hi}]")))
    }
}

fn whole_multiple(key: &str, a: f64, b: f64) -> Result<usize, ConfigError> {
    let r = a / b;
    if (r - r.round()).abs() > 1e-6 || r.round() < 1.0 {
        return Err(invalid(key, format!("{a} must be a whole multiple of {b}")));
    }
    Ok(r.round() as usize)
}

impl Params {
    /// Checks every field against the robot; returns (physics substeps per control period,
    /// control periods per record) and the segments in time order.
    pub fn validate(&self, model: &Model) -> Result<(usize, usize, Vec<Segment>), ConfigError> {
        self.validate_with(model, (54.0, 120.0))
    }

    /// [`Self::validate`] with the run's length in `duration_range_s` instead of the task's
    /// [54, 120] s (for other scripted motions on this loop, e.g. a payload-identification
    /// procedure).
    pub fn validate_with(
        &self,
        model: &Model,
        duration_range_s: (f64, f64),
    ) -> Result<(usize, usize, Vec<Segment>), ConfigError> {
        let n = model.dof();
        if n != 6 || !model.name.starts_with("heavy-lift") {
            return Err(invalid(
                "robot",
                format!("needs a heavy-lift robot, got {} ({n} joints)", model.name),
            ));
        }
        in_range(
            "duration_s",
            self.duration_s,
            duration_range_s.0,
            duration_range_s.1,
        )?;
        if self.q_a.len() != n {
            return Err(invalid("q_a", format!("needs {n} values")));
        }
        if !model.within_limits(&self.q_a) {
            return Err(invalid("q_a", "outside the joint limits"));
        }
        let t = &self.timing;
        in_range("timing.physics_dt_s", t.physics_dt_s, 1e-6, 0.01)?;
        in_range(
            "timing.control_period_s",
            t.control_period_s,
            t.physics_dt_s,
            0.01,
        )?;
        in_range(
            "timing.record_period_s",
            t.record_period_s,
            t.control_period_s,
            0.1,
        )?;
        let sub = whole_multiple(
            "timing.control_period_s",
            t.control_period_s,
            t.physics_dt_s,
        )?;
        let rec = whole_multiple(
            "timing.record_period_s",
            t.record_period_s,
            t.control_period_s,
        )?;
        let mut segs: Vec<(&String, Segment)> =
            self.segments.iter().map(|(k, s)| (k, *s)).collect();
        segs.sort_by(|a, b| a.1.start_s.total_cmp(&b.1.start_s));
        let mut prev_end = f64::NEG_INFINITY;
        for (name, s) in &segs {
            let key = |f: &str| format!("segments.{name}.{f}");
            in_range(&key("start_s"), s.start_s, 0.0, self.duration_s)?;
            in_range(&key("end_s"), s.end_s, s.start_s + 1e-3, self.duration_s)?;
            if s.start_s < prev_end {
                return Err(invalid(&key("start_s"), "overlaps the previous segment"));
            }
            prev_end = s.end_s;
            for (i, d) in s.displacement.iter().enumerate() {
                in_range(&format!("{}[{i}]", key("displacement")), *d, -10.0, 10.0)?;
            }
        }
        for (key, v) in [
            ("plant.friction_scale", &self.plant.friction_scale),
            ("plant.actuator_lag_s", &self.plant.actuator_lag_s),
        ] {
            if v.len() != n {
                return Err(invalid(key, format!("needs {n} values")));
            }
        }
        for (i, v) in self.plant.friction_scale.iter().enumerate() {
            in_range(&format!("plant.friction_scale[{i}]"), *v, 0.0, 10.0)?;
        }
        for (i, v) in self.plant.actuator_lag_s.iter().enumerate() {
            in_range(&format!("plant.actuator_lag_s[{i}]"), *v, 0.0, 0.1)?;
        }
        let c = &self.controller;
        in_range(
            "controller.payload_mass_error_kg",
            c.payload_mass_error_kg,
            -100.0,
            100.0,
        )?;
        for (i, v) in c.payload_com_error_m.iter().enumerate() {
            in_range(
                &format!("controller.payload_com_error_m[{i}]"),
                *v,
                -0.2,
                0.2,
            )?;
        }
        let m = &self.metric;
        in_range("metric.window_back_s", m.window_back_s, 0.0, 10.0)?;
        in_range("metric.window_ahead_s", m.window_ahead_s, 0.0, 10.0)?;
        in_range("metric.goal_m", m.goal_m, 1e-6, 1.0)?;
        in_range(
            "metric.joint6_speed_threshold_rad_s",
            m.joint6_speed_threshold_rad_s,
            1e-6,
            10.0,
        )?;
        Ok((sub, rec, segs.into_iter().map(|(_, s)| s).collect()))
    }
}

/// The joystick at task time `t`.
fn joystick(segments: &[Segment], t: f64) -> Joystick {
    segments
        .iter()
        .find_map(|s| s.command(t))
        .unwrap_or(Joystick::None)
}

/// What one run records, every `record_period_s`.
#[derive(Debug, Default, Clone)]
struct Recording {
    t: Vec<f64>,
    desired: Vec<Vector3<f64>>,
    actual: Vec<Vector3<f64>>,
    q: Vec<[f64; 6]>,
    q_des: Vec<[f64; 6]>,
    /// Joint 6: velocity, observer estimate, |true friction|, motor torque.
    j6: Vec<[f64; 4]>,
    min_measure: f64,
}

/// Called after every plant reading, before the controller's update: the task time (s), the
/// measurements (which it may alter, e.g. a sensor bias), the plant (ground truth) and the
/// controller (e.g. to install an identified payload between updates).
pub type MeasureHook<'a> = &'a mut MeasureFn<'a>;

/// The callable behind a [`MeasureHook`].
pub type MeasureFn<'a> = dyn FnMut(f64, &mut Measurements, &mut Plant, &mut Controller) + 'a;

/// The plant at point A holding its weight and the controller active, with the switches of
/// `run`, as every run of the task starts (the operator station drives the same rig).
/// `plant_hook` changes the plant parameters after the run's own settings; `on_measure` sees
/// the first reading (task time 0) before the controller activates.
pub fn build_run(
    p: &Params,
    model: &Model,
    ctrl_model: &Model,
    run: RunCfg,
    plant_hook: &dyn Fn(&mut PlantParams),
    mut on_measure: Option<&mut MeasureFn<'_>>,
) -> Result<(Plant, Controller, Measurements, Commands), RunError> {
    let n = model.dof();
    let failed = |what: &str, e: &dyn std::fmt::Display| RunError::Failed(format!("{what}: {e}"));
    let mut params = PlantParams::for_model(model);
    params.physics_dt_s = p.timing.physics_dt_s;
    params.friction.enabled = run.plant_friction;
    params.friction.scale = p.plant.friction_scale.clone();
    params.actuator_lag_s = p.plant.actuator_lag_s.clone();
    params.sensors.seed = p.seed;
    plant_hook(&mut params);
    params
        .validate(model)
        .map_err(|e| RunError::Config(invalid("plant", e)))?;
    let mut plant = Plant::new(model.clone(), params, None, Isometry3::identity())
        .map_err(|e| failed("plant", &e))?;
    plant
        .set_state(&p.q_a, &vec![0.0; n])
        .map_err(|e| failed("initial state", &e))?;
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    // One physics step at the hold so the load cells read the holding forces.
    plant.step().map_err(|e| failed("plant step", &e))?;

    let mut config = ControllerConfig::for_robot(&model.name).ok_or_else(|| {
        RunError::Config(invalid("robot", "no built-in controller configuration"))
    })?;
    config.compensation = CompensationConfig {
        torque_loops: run.torque_loops,
        observers: run.observers,
        ..config.compensation
    };
    let mut controller =
        Controller::configure(ctrl_model.clone(), config).map_err(|e| failed("controller", &e))?;
    let mut m = Measurements::new(model, 3);
    let cmd = Commands::new(model);
    plant.read(&mut m);
    if let Some(h) = on_measure.as_mut() {
        h(0.0, &mut m, &mut plant, &mut controller);
    }
    controller
        .activate(&m)
        .map_err(|e| failed("activation", &e))?;
    Ok((plant, controller, m, cmd))
}

#[allow(clippy::too_many_arguments)]
fn simulate(
    p: &Params,
    model: &Model,
    ctrl_model: &Model,
    segments: &[Segment],
    run: RunCfg,
    (sub, rec): (usize, usize),
    progress: (f64, f64),
    plant_hook: &dyn Fn(&mut PlantParams),
    mut on_measure: Option<MeasureHook<'_>>,
) -> Result<(Recording, Controller), RunError> {
    let failed = |what: &str, e: &dyn std::fmt::Display| RunError::Failed(format!("{what}: {e}"));
    let (mut plant, mut controller, mut m, mut cmd) = build_run(
        p,
        model,
        ctrl_model,
        run,
        plant_hook,
        on_measure.as_deref_mut(),
    )?;
    let t0 = m.time_s;
    let tc = p.timing.control_period_s;
    let steps = (p.duration_s / tc).round() as usize;
    let mut out = Recording {
        min_measure: f64::INFINITY,
        ..Recording::default()
    };
    for k in 0..=steps {
        plant.read(&mut m);
        let t = m.time_s - t0;
        if let Some(h) = on_measure.as_mut() {
            h(t, &mut m, &mut plant, &mut controller);
        }
        let input = OperatorInput {
            joystick: joystick(segments, t),
            ..OperatorInput::default()
        };
        let status = *controller.update(m.time_s, tc, &m, &input, &mut cmd);
        if let Some(f) = status.fault {
            return Err(RunError::Failed(format!(
                "controller fault at t = {t:.3} s: {f:?}"
            )));
        }
        out.min_measure = out.min_measure.min(status.singularity_measure);
        if k % rec == 0 {
            let actual = plant.endpoint_pose().translation.vector;
            out.t.push(t);
            out.desired
                .push(controller.desired_endpoint_pose().translation.vector);
            out.actual.push(actual);
            let mut q = [0.0; 6];
            let mut qd = [0.0; 6];
            q.copy_from_slice(&plant.q()[..6]);
            qd.copy_from_slice(controller.q_des());
            out.q.push(q);
            out.q_des.push(qd);
            let friction6 = plant.true_state().friction[5].abs();
            out.j6.push([
                plant.qd()[5],
                controller.observer_estimates()[5],
                friction6,
                cmd.motor_torque[5],
            ]);
        }
        if k == steps {
            break;
        }
        plant.write(&cmd);
        for _ in 0..sub {
            plant.step().map_err(|e| failed("plant step", &e))?;
        }
        if k % 1000 == 0 {
            crate::progress::report(progress.0 + progress.1 * k as f64 / steps as f64);
        }
    }
    Ok((out, controller))
}

/// The controller's model: the robot's with the configured payload errors.
pub fn controller_model(p: &Params, model: &Model) -> Result<Model, ConfigError> {
    let mut payload: Inertia = model.payload;
    payload.mass += p.controller.payload_mass_error_kg;
    payload.com += Vector3::from(p.controller.payload_com_error_m);
    if payload.mass < 0.0 {
        return Err(invalid(
            "controller.payload_mass_error_kg",
            "gives a negative mass",
        ));
    }
    Ok(model.with_payload(payload))
}

/// One run of the task with the switches `run` (e.g. `p.runs.compensated`), for experiments
/// built on it (`friction-extraction`, 3.2.2): `plant_hook` changes the plant parameters
/// after the run's own settings (e.g. a friction drift); `progress` is the (start, share) of
/// the progress bar. Returns the controller at the end of the run (its recorders hold the
/// observer data of the run).
pub fn simulate_run(
    p: &Params,
    run: RunCfg,
    plant_hook: &dyn Fn(&mut PlantParams),
    progress: (f64, f64),
) -> Result<Controller, RunError> {
    let model = heavylift_model::load(&p.robot).map_err(|e| invalid("robot", e))?;
    let (sub, rec, segments) = p.validate(&model)?;
    let ctrl_model = controller_model(p, &model)?;
    let (_, controller) = simulate(
        p,
        &model,
        &ctrl_model,
        &segments,
        run,
        (sub, rec),
        progress,
        plant_hook,
        None,
    )?;
    Ok(controller)
}

/// How a [`simulate_custom`] run differs from the task's own.
pub struct CustomRun<'a> {
    /// The plant's robot (e.g. carrying an off-nominal payload); `None`: the task's robot.
    pub plant_model: Option<&'a Model>,
    /// The controller's own model; `None`: the plant's with the task's `[controller]` payload
    /// errors.
    pub controller_model: Option<&'a Model>,
    /// Changes the plant parameters after the run's own settings (gripper, ship, sensors).
    pub plant_hook: &'a dyn Fn(&mut PlantParams),
    /// Called after every plant reading ([`MeasureHook`]).
    pub on_measure: Option<MeasureHook<'a>>,
    /// (start, share) of the progress bar.
    pub progress: (f64, f64),
    /// Task-time window `[from, to]` (s) over which the tracking error is measured
    /// (`(0, f64::INFINITY)`: the whole run).
    pub metric_window_s: (f64, f64),
}

/// The tracking error of a run (the task's metric: perpendicular to the desired path, the
/// `[metric]` windows).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tracking {
    /// Largest error, m.
    pub max_m: f64,
    /// Mean error, m.
    pub mean_m: f64,
    /// Largest error after the first segment (the observers have learnt), m.
    pub max_after_first_segment_m: f64,
}

/// One run of the task with the switches `run` and the differences of `custom`; returns the
/// controller at the end (its recorders hold the observer data) and the run's tracking error.
pub fn simulate_custom(
    p: &Params,
    run: RunCfg,
    custom: CustomRun<'_>,
) -> Result<(Controller, Tracking), RunError> {
    let robot = heavylift_model::load(&p.robot).map_err(|e| invalid("robot", e))?;
    let model = custom.plant_model.unwrap_or(&robot);
    let (sub, rec, segments) = p.validate_with(model, (1.0, 1000.0))?;
    let ctrl_model = match custom.controller_model {
        Some(m) => m.clone(),
        None => controller_model(p, model)?,
    };
    let (r, controller) = simulate(
        p,
        model,
        &ctrl_model,
        &segments,
        run,
        (sub, rec),
        custom.progress,
        custom.plant_hook,
        custom.on_measure,
    )?;
    let rp = p.timing.record_period_s;
    let back = (p.metric.window_back_s / rp).round() as usize;
    let ahead = (p.metric.window_ahead_s / rp).round() as usize;
    let all = perpendicular_tracking_error(&r.actual, &r.desired, back, ahead);
    let (from, to) = custom.metric_window_s;
    let window = |after: f64| -> Vec<f64> {
        r.t.iter()
            .zip(&all)
            .filter(|(t, _)| **t >= from.max(after) && **t <= to)
            .map(|(_, v)| *v)
            .collect()
    };
    let e = window(from);
    let first_end = segments
        .iter()
        .find(|s| s.end_s > from)
        .map(|s| s.end_s)
        .unwrap_or(from);
    Ok((
        controller,
        Tracking {
            max_m: max(&e),
            mean_m: mean(&e),
            max_after_first_segment_m: max(&window(first_end)),
        },
    ))
}

/// Runs the experiment.
pub fn run(cfg: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = cfg.typed()?;
    let gripper = cfg.gripper()?;
    let model = heavylift_model::load(&p.robot).map_err(|e| invalid("robot", e))?;
    let (sub, rec, segments) = p.validate(&model)?;
    let ctrl_model = controller_model(&p, &model)?;
    let cfgs = [
        p.runs.frictionless,
        p.runs.uncompensated,
        p.runs.compensated,
    ];
    let mut recs = Vec::with_capacity(3);
    for (i, run) in cfgs.iter().enumerate() {
        recs.push(
            simulate(
                &p,
                &model,
                &ctrl_model,
                &segments,
                *run,
                (sub, rec),
                (i as f64 / 3.0, 1.0 / 3.0),
                &|pp: &mut PlantParams| pp.gripper = gripper,
                None,
            )?
            .0,
        );
    }
    crate::progress::report(1.0);

    let mut out = Outcome::new("representative-task");
    let rp = p.timing.record_period_s;
    let back = (p.metric.window_back_s / rp).round() as usize;
    let ahead = (p.metric.window_ahead_s / rp).round() as usize;
    let errors: Vec<Vec<f64>> = recs
        .iter()
        .map(|r| perpendicular_tracking_error(&r.actual, &r.desired, back, ahead))
        .collect();
    // The observers start from zero at activation ("except during an initial learning
    // period", 2.2.3.2): the error after the first segment shows the learnt behaviour.
    let first_end = segments.first().map(|s| s.end_s).unwrap_or(0.0);
    for (name, (e, r)) in RUNS.iter().zip(errors.iter().zip(&recs)) {
        let mx = max(e);
        out.metric(format!("max_tracking_error_m.{name}"), mx, "m");
        out.metric(format!("mean_tracking_error_m.{name}"), mean(e), "m");
        if let Some(i) = e.iter().position(|v| *v == mx) {
            out.metric(format!("max_tracking_error_time_s.{name}"), r.t[i], "s");
        }
        let later: Vec<f64> =
            r.t.iter()
                .zip(e)
                .filter(|(t, _)| **t >= first_end)
                .map(|(_, v)| *v)
                .collect();
        out.metric(
            format!("max_tracking_error_after_first_segment_m.{name}"),
            max(&later),
            "m",
        );
    }
    out.metric("tracking_goal_m", p.metric.goal_m, "m");
    out.metric("min_singularity_measure", recs[2].min_measure, "1");
    // Figure 21: joint-6 estimate against the true friction while moving (compensated run).
    let thr = p.metric.joint6_speed_threshold_rad_s;
    let mut rel: Vec<f64> = recs[2]
        .j6
        .iter()
        .filter(|s| s[0].abs() > thr && s[2] > 0.0)
        .map(|s| 100.0 * (s[1] - s[2]).abs() / s[2])
        .collect();
    rel.sort_by(f64::total_cmp);
    let median = rel.get(rel.len() / 2).copied().unwrap_or(f64::NAN);
    out.metric("joint6_estimate_error_pct_median", median, "%");
    // The desired paths of the three runs coincide (a function of the commands only).
    let path_spread = recs
        .iter()
        .skip(1)
        .flat_map(|r| {
            r.desired
                .iter()
                .zip(&recs[0].desired)
                .map(|(a, b)| (a - b).norm())
        })
        .fold(0.0, f64::max);
    out.metric("desired_path_spread_m", path_spread, "m");
    out.check("max_tracking_error_m.compensated", "<", p.metric.goal_m);
    out.check("max_tracking_error_m.uncompensated", ">", p.metric.goal_m);
    out.notes.push(
        "Figure 17 is lost: the waypoints A-F are chosen to fit 3.2.1's text (see the TOML header)."
            .into(),
    );
    let num = |k: &str| {
        out.metrics
            .get(k)
            .and_then(|v| v.as_f64())
            .unwrap_or(f64::NAN)
    };
    let note = format!(
        "Thesis: compensated max 0.016 m (Fig. 20); heavylift: {:.4} m at {:.1} s, {:.4} m after \
         the first segment (the observers start from zero at activation and learn during the \
         lift). Uncompensated: {:.4} m at {:.1} s; frictionless: {:.4} m at {:.1} s.",
        num("max_tracking_error_m.compensated"),
        num("max_tracking_error_time_s.compensated"),
        num("max_tracking_error_after_first_segment_m.compensated"),
        num("max_tracking_error_m.uncompensated"),
        num("max_tracking_error_time_s.uncompensated"),
        num("max_tracking_error_m.frictionless"),
        num("max_tracking_error_time_s.frictionless"),
    );
    out.notes.push(note);

    // Series.
    let mut cols: Vec<String> = vec![
        "t_s".into(),
        "desired_x_base_m".into(),
        "desired_y_base_m".into(),
        "desired_z_base_m".into(),
    ];
    for name in RUNS {
        for a in ["x", "y", "z"] {
            cols.push(format!("actual_{a}_base_m_{name}"));
        }
        cols.push(format!("tracking_error_m_{name}"));
    }
    let col_refs: Vec<&str> = cols.iter().map(String::as_str).collect();
    let mut tracking = Series::new("tracking", &col_refs);
    let mut joints_cols = vec!["t_s".to_string()];
    for name in RUNS {
        for j in 1..=6 {
            joints_cols.push(format!("q{j}_{name}"));
        }
        for j in 1..=6 {
            joints_cols.push(format!("q{j}_des_{name}"));
        }
    }
    let jc: Vec<&str> = joints_cols.iter().map(String::as_str).collect();
    let mut joints = Series::new("joints", &jc);
    let len = recs.iter().map(|r| r.t.len()).min().unwrap_or(0);
    for i in 0..len {
        let d = recs[0].desired[i];
        let mut row = vec![recs[0].t[i], d.x, d.y, d.z];
        for (r, e) in recs.iter().zip(&errors) {
            let a = r.actual[i];
            row.extend_from_slice(&[a.x, a.y, a.z, e[i]]);
        }
        tracking.push(&row);
        let mut row = vec![recs[0].t[i]];
        for r in &recs {
            row.extend_from_slice(&r.q[i]);
            row.extend_from_slice(&r.q_des[i]);
        }
        joints.push(&row);
    }
    let mut j6 = Series::new(
        "joint6_friction",
        &[
            "t_s",
            "qd6_rad_s",
            "estimate_magnitude_nm",
            "true_friction_magnitude_nm",
            "motor_torque6_nm",
        ],
    );
    for (t, s) in recs[2].t.iter().zip(&recs[2].j6) {
        j6.push(&[*t, s[0], s[1], s[2], s[3]]);
    }

    // Plots.
    let err_chart = Chart {
        title:
            "Representative task: tracking error perpendicular to the desired path (Figs. 19-20)"
                .into(),
        x_label: "time (s)".into(),
        y_label: "tracking error (m)".into(),
        series: RUNS
            .iter()
            .zip(errors.iter().zip(&recs))
            .map(|(name, (e, r))| {
                PlotSeries::line(name, r.t.iter().copied().zip(e.iter().copied()).collect())
            })
            .collect(),
        hlines: vec![("2.5 cm goal".into(), p.metric.goal_m)],
        ..Chart::default()
    };
    let fric_chart = Chart {
        title: "Joint 6 friction: adaptive estimate vs true (compensated run, Fig. 21)".into(),
        x_label: "time (s)".into(),
        y_label: "friction magnitude (N·m)".into(),
        series: vec![
            PlotSeries::line(
                "true friction |τ_f6|",
                recs[2]
                    .t
                    .iter()
                    .zip(&recs[2].j6)
                    .map(|(t, s)| (*t, s[2]))
                    .collect(),
            ),
            PlotSeries::line(
                "estimate â6",
                recs[2]
                    .t
                    .iter()
                    .zip(&recs[2].j6)
                    .map(|(t, s)| (*t, s[1]))
                    .collect(),
            ),
        ],
        ..Chart::default()
    };
    let path = |a: usize, b: usize, an: &str, bn: &str| Chart {
        title: format!(
            "Desired endpoint path, base frame {an}-{bn} (Figure 17, lost: chosen waypoints)"
        ),
        x_label: format!("{an} (m)"),
        y_label: format!("{bn} (m)"),
        series: vec![
            PlotSeries::line(
                "desired",
                recs[2].desired.iter().map(|v| (v[a], v[b])).collect(),
            ),
            PlotSeries::line(
                "actual (compensated)",
                recs[2].actual.iter().map(|v| (v[a], v[b])).collect(),
            ),
        ],
        equal_aspect: true,
        ..Chart::default()
    };
    out.plots.push(Plot {
        file: "tracking_error.svg".into(),
        caption: "Tracking error of the three runs with the 2.5 cm goal (Figures 19/20)".into(),
        svg: render(&err_chart),
    });
    out.plots.push(Plot {
        file: "joint6_friction.svg".into(),
        caption: "Joint 6: adaptive friction estimate against the true friction (Figure 21)".into(),
        svg: render(&fric_chart),
    });
    out.plots.push(Plot {
        file: "path_top.svg".into(),
        caption: "Desired and actual endpoint path, top view (x-y)".into(),
        svg: render(&path(0, 1, "x", "y")),
    });
    out.plots.push(Plot {
        file: "path_side.svg".into(),
        caption: "Desired and actual endpoint path, side view (y-z)".into(),
        svg: render(&path(1, 2, "y", "z")),
    });
    out.series = vec![tracking, joints, j6];
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_toml_parses_and_validates() {
        let cfg = ExperimentConfig::parse("representative-task", TOML).unwrap();
        let p: Params = cfg.typed().unwrap();
        let model = heavylift_model::load(&p.robot).unwrap();
        let (sub, rec, segs) = p.validate(&model).unwrap();
        assert_eq!((sub, rec), (2, 10));
        assert_eq!(segs.len(), 5);
        assert!(segs.windows(2).all(|w| w[0].end_s <= w[1].start_s));
        crate::thesis::thesis_section(&cfg).unwrap();
    }

    #[test]
    fn a_segment_moves_by_exactly_its_displacement() {
        let s = Segment {
            mode: SegmentMode::Cartesian,
            start_s: 2.0,
            end_s: 7.0,
            displacement: [0.1, -0.2, 0.5, 0.0, 0.3, 0.0],
        };
        let dt = 1e-4;
        let mut sum = [0.0; 6];
        let mut t = 0.0;
        while t < 8.0 {
            if let Some(Joystick::Cartesian(v)) = s.command(t + 0.5 * dt) {
                for i in 0..6 {
                    sum[i] += v[i] * dt;
                }
            }
            t += dt;
        }
        for i in 0..6 {
            assert!((sum[i] - s.displacement[i]).abs() < 1e-6, "{i}: {}", sum[i]);
        }
        assert!(s.command(1.999).is_none() && s.command(7.0).is_none());
        // Smooth: zero velocity at both ends.
        let Some(Joystick::Cartesian(v)) = s.command(2.0) else {
            panic!()
        };
        assert_eq!(v[2], 0.0);
    }

    #[test]
    fn overlapping_segments_are_refused() {
        let mut cfg = ExperimentConfig::parse("representative-task", TOML).unwrap();
        cfg.set("segments.b_crossover.start_s=4.0").unwrap();
        let p: Params = cfg.typed().unwrap();
        let model = heavylift_model::load(&p.robot).unwrap();
        let e = p.validate(&model).unwrap_err();
        assert!(
            e.to_string().contains("segments.b_crossover.start_s"),
            "{e}"
        );
    }
}
