//! `ship-motion` (thesis 2.2.2, 1.2.1): gravity and ship-motion compensation from the
//! apparent gravity vector, on a moving deck.
//!
//! The controller's gravity torques are RNEA with the apparent gravity `g_app = Rᵀ(g − a)`
//! the base accelerometer measures (2.2.2). Ref. \[17\] of the thesis found that this removes
//! "over 90% of the disturbance from the ship moving under the maximum sea state", the
//! "uncompensated rotational effects" being "relatively small", and that compensated ship
//! motion "did not greatly diminish the tracking ability" in the position task. This
//! experiment measures both on the plant, with a documented sea state (the TOML header).
//!
//! # Runs
//! - **hold** (zero joystick, the payload held at `hold.q`): `compensated` (ship moving,
//!   accelerometer compensation), `static` (ship moving, apparent gravity frozen at the
//!   model's `g`, [`GravityMode::Model`]), `still` (no ship motion: the floor) and, beyond
//!   the thesis, `gyro` (ship moving, [`GravityMode::AccelerometerAndGyro`]: the base rate
//!   gyro adds the deck's rotation to the compensation; metrics with the suffix `.gyro`,
//!   its worst joint checked ≥ 90 too). Endpoint position / orientation error against the
//!   controller's commanded pose, base frame.
//! - **task**: the representative task (its TOML with `task_overrides`, after
//!   `task.preroll_s` of hold) on the moving ship with compensation (`ship`), optionally
//!   with static gravity (`ship_static`), and on a still ship (`still`); the representative
//!   task's perpendicular tracking error.
//!
//! # Metrics (defined in full in `experiments/ship-motion.toml`)
//! - `disturbance_compensated_pct` = `100·(1 − (rms_c − rms_s)/(rms_b − rms_s))`, the RMS
//!   endpoint position errors of the compensated, static and still hold runs over
//!   `[hold.settle_s, hold.duration_s]`: the share of the ship-induced error removed
//!   (checked ≥ 90, the thesis's "over 90%"); `orientation_disturbance_compensated_pct` the
//!   same on the orientation error.
//! - `torque_disturbance_compensated_pct.jN` = `100·(1 − rms(τ_true − τ_applied)/rms(τ_true −
//!   τ_static))` in the compensated hold, with `τ_true` the static torque on the moving deck
//!   ([`moving_base_rnea`] at `q̇ = q̈ = 0`), `τ_applied` the controller's `tau_gravity`,
//!   `τ_static` RNEA with the model's `g`; `.min` over the joints is checked ≥ 90.
//!   `rotational_share_pct.jN` = `100·rms(τ_true − τ(g_app))/rms(τ_true − τ_static)`: what no
//!   apparent-gravity RNEA removes.
//! - `max_tracking_error_m.{ship, ship_static, still}` (and `_after_first_segment_m`), and
//!   `tracking_error_ratio_ship_to_still`, checked ≤ `task.bound_ratio`; `.ship` is checked
//!   below the representative task's 2.5 cm goal.
//!
//! # The moving deck in the plant
//! The plant (`heavylift_sim::Plant`) integrates the deck's whole motion: the apparent gravity
//! at the base origin (translation and tilt) and the base rotation's centrifugal, Coriolis and
//! Euler terms on the arm and the payload (`PlantParams::base_rotation_terms`, switched by
//! `plant.rotational_terms` here; false keeps the apparent gravity only, for comparison). Its
//! accelerometer reads the deck's specific force at `sensor.accelerometer_offset_base_m`
//! (`PlantParams::accelerometer_offset_base_m`, the lever-arm terms `ω̇×r + ω×(ω×r)` of the
//! rotation). On top of the plant's reading, [`Accelerometer`] models a first-order lag.
//! The controller's apparent-gravity RNEA cannot remove the rotational terms (2.2.2's
//! "uncompensated rotational effects"): what they leave is what `torque_disturbance_*` and
//! `rotational_share_pct.*` measure against [`moving_base_rnea`], the model crate's RNEA on a
//! moving base.
//!
//! The closed loop is written here rather than reused from `representative_task` because
//! that module's loop is private and has no hook for the sensor model; everything else (the
//! task's parameters, segments, metric, plots) is reused.
//!
//! Everything per sample ([`moving_base_rnea`], [`Accelerometer::apply`]) is allocation-free.

use heavylift_control::{
    CompensationConfig, Controller, ControllerConfig, GravityMode, Joystick, OperatorInput,
};
use heavylift_model::io::{Commands, Hardware, Measurements};
use heavylift_model::{
    gravity_torques, rnea_moving_base, Data, DimensionError, Inertia, JointKind, Model,
};
use heavylift_sim::ship::ShipMotionKind;
use heavylift_sim::{BaseMotion, Plant, PlantParams, ShipMotion, ShipMotionParams};
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;

use super::representative_task::{self, RunCfg, Segment};
use crate::metrics::{max, mean, perpendicular_tracking_error, rms};
use crate::plot::{render, Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../experiments/ship-motion.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "ship-motion",
    section: "2.2.2",
    title: "Gravity and ship-motion compensation from the apparent gravity vector: hold and representative task on a moving deck",
    toml: TOML,
    run,
};

/// Names of the hold runs, in the order they are simulated and reported.
pub const HOLD_RUNS: [&str; 4] = ["compensated", "static", "still", "gyro"];

/// Names of the task runs (`ship_static` only with `task.static_run`).
pub const TASK_RUNS: [&str; 3] = ["ship", "ship_static", "still"];

/// The base accelerometer as modelled here (`[sensor]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SensorCfg {
    /// Mounting point of the accelerometer in the base frame, m (the plant's
    /// `accelerometer_offset_base_m`); each component in [−10, 10]. Default (0, 0, 0): at the
    /// base origin.
    pub accelerometer_offset_base_m: [f64; 3],
    /// First-order low-pass time constant of the reading, s; [0, 1]; 0 = none. Default 0.
    pub accelerometer_lag_s: f64,
    /// Standard deviation of the plant's accelerometer noise, m/s²; [0, 1]. Default 0.
    pub accelerometer_noise_m_s2: f64,
}

/// Plant additions (`[plant]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PlantCfg {
    /// The plant's base-rotation terms (`PlantParams::base_rotation_terms`: centrifugal,
    /// Coriolis and Euler loads of the deck's rotation on the arm and payload); false keeps
    /// the apparent gravity only, for comparison. Default true.
    pub rotational_terms: bool,
}

/// The hold runs (`[hold]`).
#[derive(Clone, Debug, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct HoldCfg {
    /// The pose held, joint units (rad; m prismatic), within the joint limits. Default the
    /// representative task's point A.
    pub q: Vec<f64>,
    /// Length of each run, s; [2, 300]. Default 65.
    pub duration_s: f64,
    /// Start of the metric window, s; [0, duration_s). Default 5.
    pub settle_s: f64,
}

/// The task runs (`[task]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct TaskCfg {
    /// Hold at point A before the task, s; [0, 60]. Default 10.
    pub preroll_s: f64,
    /// Allowed ratio of the moving-ship to the still-ship max tracking error; [1, 10].
    /// Default 1.5.
    pub bound_ratio: f64,
    /// Also run the task on the moving ship with static gravity. Default true.
    pub static_run: bool,
}

/// Check limits (`[checks]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct ChecksCfg {
    /// Smallest share of the disturbance the compensation must remove, %; [0, 100].
    /// Default 90 (the thesis's "over 90%").
    pub disturbance_compensated_pct_min: f64,
}

/// Every parameter of the experiment (the TOML without its descriptive keys). The documented
/// defaults are the embedded TOML's (`Default` is the empty value, which does not validate);
/// [`Params::validate`] checks every field.
#[derive(Clone, Debug, Default, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Sensor-noise seed (also given to the representative task).
    pub seed: u64,
    /// `key=value` overrides of the representative task's TOML.
    pub task_overrides: Vec<String>,
    /// The ship motion.
    pub ship: ShipMotionParams,
    /// The accelerometer model.
    pub sensor: SensorCfg,
    /// Plant additions.
    pub plant: PlantCfg,
    /// Hold runs.
    pub hold: HoldCfg,
    /// Task runs.
    pub task: TaskCfg,
    /// Check limits.
    pub checks: ChecksCfg,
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

/// Everything the runs need, checked.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The representative task's parameters (with `seed` and `task_overrides`).
    pub task: representative_task::Params,
    /// The robot.
    pub model: Model,
    /// The controller's model (the task's payload errors applied).
    pub ctrl_model: Model,
    /// Physics substeps per control period.
    pub substeps: usize,
    /// Control periods per recorded sample.
    pub record_every: usize,
    /// The task's segments in time order (task time).
    pub segments: Vec<Segment>,
}

impl Params {
    /// Checks every field and builds the [`Setup`].
    pub fn validate(&self) -> Result<Setup, ConfigError> {
        let mut cfg =
            ExperimentConfig::parse(representative_task::ENTRY.name, representative_task::TOML)?;
        cfg.set(&format!("seed={}", self.seed))
            .map_err(|e| invalid("seed", e))?;
        for o in &self.task_overrides {
            cfg.set(o).map_err(|e| invalid("task_overrides", e))?;
        }
        let task: representative_task::Params =
            cfg.typed().map_err(|e| invalid("task_overrides", e))?;
        let model = heavylift_model::load(&task.robot).map_err(|e| invalid("task_overrides", e))?;
        let (substeps, record_every, segments) = task
            .validate(&model)
            .map_err(|e| invalid("task_overrides", e))?;
        let n = model.dof();
        if n != 6 {
            return Err(invalid(
                "task_overrides",
                "needs a 6-joint heavy-lift robot",
            ));
        }
        self.ship.validate().map_err(|e| invalid("ship", e))?;
        let s = &self.sensor;
        for (i, v) in s.accelerometer_offset_base_m.iter().enumerate() {
            in_range(
                &format!("sensor.accelerometer_offset_base_m[{i}]"),
                *v,
                -10.0,
                10.0,
            )?;
        }
        in_range(
            "sensor.accelerometer_lag_s",
            s.accelerometer_lag_s,
            0.0,
            1.0,
        )?;
        in_range(
            "sensor.accelerometer_noise_m_s2",
            s.accelerometer_noise_m_s2,
            0.0,
            1.0,
        )?;
        let h = &self.hold;
        if h.q.len() != n {
            return Err(invalid("hold.q", format!("needs {n} values")));
        }
        if !model.within_limits(&h.q) {
            return Err(invalid("hold.q", "outside the joint limits"));
        }
        in_range("hold.duration_s", h.duration_s, 2.0, 300.0)?;
        if !(h.settle_s.is_finite() && h.settle_s >= 0.0 && h.settle_s < h.duration_s) {
            return Err(invalid(
                "hold.settle_s",
                format!("{} is outside [0, hold.duration_s)", h.settle_s),
            ));
        }
        in_range("task.preroll_s", self.task.preroll_s, 0.0, 60.0)?;
        in_range("task.bound_ratio", self.task.bound_ratio, 1.0, 10.0)?;
        in_range(
            "checks.disturbance_compensated_pct_min",
            self.checks.disturbance_compensated_pct_min,
            0.0,
            100.0,
        )?;
        let mut payload: Inertia = model.payload;
        payload.mass += task.controller.payload_mass_error_kg;
        payload.com += Vector3::from(task.controller.payload_com_error_m);
        if payload.mass < 0.0 {
            return Err(invalid(
                "task_overrides",
                "controller.payload_mass_error_kg gives a negative mass",
            ));
        }
        let ctrl_model = model.with_payload(payload);
        Ok(Setup {
            task,
            model,
            ctrl_model,
            substeps,
            record_every,
            segments,
        })
    }

    /// The ship parameters of a run on a still ship: no motion, the same world gravity.
    pub fn still_ship(&self) -> ShipMotionParams {
        ShipMotionParams {
            kind: ShipMotionKind::None,
            ..self.ship
        }
    }
}

// ------------------------------------------------------------------ moving-base RNEA

/// Inverse dynamics on a moving base, written to `tau` (n, N·m or N): the joint torques for
/// `q̈` at `q`, `q̇` when the base frame moves with angular velocity `base.angular_velocity_base`
/// and angular acceleration `base.angular_acceleration_base` (both base frame, rad/s and
/// rad/s²) and its origin feels the apparent gravity `base.apparent_gravity_base` (gravity
/// minus the origin's acceleration, base frame, m/s²): [`heavylift_model::rnea_moving_base`]
/// (the dynamics the plant integrates) on a [`BaseMotion`]. Allocation-free.
pub fn moving_base_rnea(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    base: &BaseMotion,
    tau: &mut [f64],
) -> Result<(), DimensionError> {
    DimensionError::check("tau", tau.len(), model.dof())?;
    rnea_moving_base(model, data, q, qd, qdd, &base.moving_base())?;
    tau.copy_from_slice(data.tau.as_slice());
    Ok(())
}

// ------------------------------------------------------------------ accelerometer model

/// The base accelerometer's first-order lag on the plant's reading (the plant reads the
/// specific force at the mounting point, see [`SensorCfg`]). [`Self::apply`] is
/// allocation-free.
#[derive(Clone, Copy, Debug)]
pub struct Accelerometer {
    lag_s: f64,
    state: Option<Vector3<f64>>,
}

impl Accelerometer {
    /// From the configuration.
    pub fn new(cfg: &SensorCfg) -> Self {
        Self {
            lag_s: cfg.accelerometer_lag_s,
            state: None,
        }
    }

    /// Replace `m.base_specific_force` (the plant's reading at the mounting point) by the
    /// modelled sensor's: low-passed over `dt` seconds since the last call. A non-finite
    /// result keeps the plant's reading unfiltered.
    pub fn apply(&mut self, m: &mut Measurements, dt: f64) {
        let raw = m.base_specific_force;
        let a = if self.lag_s > 0.0 {
            1.0 - (-dt / self.lag_s).exp()
        } else {
            1.0
        };
        let y = match self.state {
            Some(prev) => prev + (raw - prev) * a,
            None => raw,
        };
        if y.iter().all(|v| v.is_finite()) {
            self.state = Some(y);
            m.base_specific_force = y;
        }
    }
}

// ------------------------------------------------------------------ the closed loop

/// One closed-loop run.
#[derive(Clone, Debug)]
struct Spec<'a> {
    q0: &'a [f64],
    duration_s: f64,
    /// Joystick segments in run time.
    segments: &'a [Segment],
    ship: ShipMotionParams,
    gravity: GravityMode,
    /// Record the torque comparison.
    torques: bool,
}

/// What a run records every `record_every` control periods.
#[derive(Clone, Debug, Default)]
struct Recording {
    t: Vec<f64>,
    desired: Vec<Vector3<f64>>,
    actual: Vec<Vector3<f64>>,
    pos_err: Vec<f64>,
    ori_err: Vec<f64>,
    /// roll, pitch (rad), heave (m).
    rph: Vec<[f64; 3]>,
    /// True apparent gravity at the base origin, base frame.
    g_true: Vec<Vector3<f64>>,
    /// The apparent gravity the controller was given (−modelled accelerometer reading).
    g_used: Vec<Vector3<f64>>,
    /// True static torque on the moving deck (rotational terms included).
    tau_true: Vec<[f64; 6]>,
    /// The compensation the controller applied (telemetry `tau_gravity`).
    tau_applied: Vec<[f64; 6]>,
    /// The static-gravity torque (controller model, model gravity).
    tau_static: Vec<[f64; 6]>,
    /// RNEA with the true apparent gravity alone (true model).
    tau_gapp: Vec<[f64; 6]>,
}

fn simulate(
    p: &Params,
    s: &Setup,
    spec: &Spec,
    run: RunCfg,
    progress: (f64, f64),
) -> Result<Recording, RunError> {
    let (model, task) = (&s.model, &s.task);
    let n = model.dof();
    let failed = |what: &str, e: &dyn std::fmt::Display| RunError::Failed(format!("{what}: {e}"));
    let mut params = PlantParams::for_model(model);
    params.physics_dt_s = task.timing.physics_dt_s;
    params.friction.enabled = run.plant_friction;
    params.friction.scale = task.plant.friction_scale.clone();
    params.actuator_lag_s = task.plant.actuator_lag_s.clone();
    params.sensors.seed = p.seed;
    params.sensors.accelerometer_noise = p.sensor.accelerometer_noise_m_s2;
    params.ship = Some(spec.ship);
    params.accelerometer_offset_base_m = p.sensor.accelerometer_offset_base_m;
    params.base_rotation_terms = p.plant.rotational_terms;
    params
        .validate(model)
        .map_err(|e| RunError::Config(invalid("plant", e)))?;
    let motion = ShipMotion::new(&spec.ship).map_err(|e| RunError::Config(invalid("ship", e)))?;
    let mut plant = Plant::new(model.clone(), params, None, Isometry3::identity())
        .map_err(|e| failed("plant", &e))?;
    plant
        .set_state(spec.q0, &vec![0.0; n])
        .map_err(|e| failed("initial state", &e))?;
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    plant.step().map_err(|e| failed("plant step", &e))?;

    let mut config = ControllerConfig::for_robot(&model.name).ok_or_else(|| {
        RunError::Config(invalid(
            "task_overrides",
            "no built-in controller configuration",
        ))
    })?;
    config.compensation = CompensationConfig {
        torque_loops: run.torque_loops,
        observers: run.observers,
        gravity: spec.gravity,
        ..config.compensation
    };
    let mut controller = Controller::configure(s.ctrl_model.clone(), config)
        .map_err(|e| failed("controller", &e))?;
    let tc = task.timing.control_period_s;
    let mut accel = Accelerometer::new(&p.sensor);
    let mut data_true = Data::new(model);
    let mut data_ctrl = Data::new(&s.ctrl_model);
    let mut m = Measurements::new(model, 3);
    let mut cmd = Commands::new(model);
    plant.read(&mut m);
    accel.apply(&mut m, tc);
    controller
        .activate(&m)
        .map_err(|e| failed("activation", &e))?;
    let t0 = m.time_s;
    let steps = (spec.duration_s / tc).round() as usize;
    let mut out = Recording::default();
    let zeros = [0.0; 6];
    for k in 0..=steps {
        plant.read(&mut m);
        let base = motion.eval(m.time_s);
        accel.apply(&mut m, tc);
        let t = m.time_s - t0;
        let joystick = spec
            .segments
            .iter()
            .find_map(|s| s.command(t))
            .unwrap_or(Joystick::None);
        let input = OperatorInput {
            joystick,
            ..OperatorInput::default()
        };
        let status = *controller.update(m.time_s, tc, &m, &input, &mut cmd);
        if let Some(f) = status.fault {
            return Err(RunError::Failed(format!(
                "controller fault at t = {t:.3} s: {f:?}"
            )));
        }
        if k % s.record_every == 0 {
            let actual = plant.endpoint_pose();
            let desired = *controller.desired_endpoint_pose();
            let pa = actual.translation.vector;
            let pd = desired.translation.vector;
            out.t.push(t);
            out.actual.push(pa);
            out.desired.push(pd);
            out.pos_err.push((pa - pd).norm());
            out.ori_err
                .push((desired.rotation.inverse() * actual.rotation).angle());
            out.rph.push([
                base.roll_pitch_yaw.x,
                base.roll_pitch_yaw.y,
                base.position_world.z,
            ]);
            out.g_true.push(base.apparent_gravity_base);
            out.g_used.push(m.apparent_gravity_base());
            if spec.torques {
                let q = plant.q();
                let mut tau_true = [0.0; 6];
                moving_base_rnea(
                    model,
                    &mut data_true,
                    q,
                    &zeros,
                    &zeros,
                    &base,
                    &mut tau_true,
                )
                .map_err(|e| failed("moving-base RNEA", &e))?;
                gravity_torques(model, &mut data_true, q, &base.apparent_gravity_base)
                    .map_err(|e| failed("RNEA", &e))?;
                let mut tau_gapp = [0.0; 6];
                tau_gapp.copy_from_slice(data_true.gravity_torque.as_slice());
                gravity_torques(&s.ctrl_model, &mut data_ctrl, q, &s.ctrl_model.gravity)
                    .map_err(|e| failed("RNEA", &e))?;
                let mut tau_static = [0.0; 6];
                tau_static.copy_from_slice(data_ctrl.gravity_torque.as_slice());
                let mut tau_applied = [0.0; 6];
                tau_applied.copy_from_slice(&controller.telemetry().tau_gravity[..6]);
                out.tau_true.push(tau_true);
                out.tau_gapp.push(tau_gapp);
                out.tau_static.push(tau_static);
                out.tau_applied.push(tau_applied);
            }
        }
        if k == steps {
            break;
        }
        plant.write(&cmd);
        for _ in 0..s.substeps {
            plant.step().map_err(|e| failed("plant step", &e))?;
        }
        if k % 1000 == 0 {
            crate::progress::report(progress.0 + progress.1 * k as f64 / steps as f64);
        }
    }
    Ok(out)
}

// ------------------------------------------------------------------ metrics

/// RMS of `v` over the samples with `t >= from`.
fn rms_from(t: &[f64], v: &[f64], from: f64) -> f64 {
    let w: Vec<f64> = t
        .iter()
        .zip(v)
        .filter(|(t, _)| **t >= from)
        .map(|(_, v)| *v)
        .collect();
    rms(&w)
}

/// `100·(1 − (x − floor)/(baseline − floor))`: the share of the baseline's excess over the
/// floor that `x` removes, %.
fn compensated_pct(x: f64, baseline: f64, floor: f64) -> f64 {
    100.0 * (1.0 - (x - floor) / (baseline - floor))
}

/// Joint `j`'s RMS torques of a hold run from `from` on: `[τ_true − τ_applied (residual),
/// τ_true − τ_static (disturbance), τ_true − τ(g_app) (rotational)]`, N·m or N.
fn joint_torque_rms(r: &Recording, from: f64, j: usize) -> [f64; 3] {
    let col = |w: &[[f64; 6]]| -> Vec<f64> {
        (0..r.t.len())
            .filter(|&i| r.t[i] >= from)
            .map(|i| r.tau_true[i][j] - w[i][j])
            .collect()
    };
    [
        rms(&col(&r.tau_applied)),
        rms(&col(&r.tau_static)),
        rms(&col(&r.tau_gapp)),
    ]
}

/// The hold runs and their metrics, series and plots, into `out`.
fn hold_part(p: &Params, s: &Setup, out: &mut Outcome, share: f64) -> Result<(), RunError> {
    let still = p.still_ship();
    let specs = [
        (p.ship, GravityMode::Accelerometer, true),
        (p.ship, GravityMode::Model, false),
        (still, GravityMode::Accelerometer, false),
        // Beyond the thesis: the rate gyro adds the deck's rotation to the compensation.
        (p.ship, GravityMode::AccelerometerAndGyro, true),
    ];
    let mut recs = Vec::with_capacity(specs.len());
    for (i, (ship, gravity, torques)) in specs.into_iter().enumerate() {
        let spec = Spec {
            q0: &p.hold.q,
            duration_s: p.hold.duration_s,
            segments: &[],
            ship,
            gravity,
            torques,
        };
        recs.push(simulate(
            p,
            s,
            &spec,
            s.task.runs.compensated,
            (share * i as f64 / 4.0, share / 4.0),
        )?);
    }
    let from = p.hold.settle_s;
    let mut pos = [0.0; 4];
    let mut ori = [0.0; 4];
    for (k, (name, r)) in HOLD_RUNS.iter().zip(&recs).enumerate() {
        pos[k] = rms_from(&r.t, &r.pos_err, from);
        ori[k] = rms_from(&r.t, &r.ori_err, from);
        let later = |v: &[f64]| {
            max(&r
                .t
                .iter()
                .zip(v)
                .filter(|(t, _)| **t >= from)
                .map(|(_, v)| *v)
                .collect::<Vec<_>>())
        };
        out.metric(format!("hold.rms_position_error_m.{name}"), pos[k], "m");
        out.metric(
            format!("hold.max_position_error_m.{name}"),
            later(&r.pos_err),
            "m",
        );
        out.metric(
            format!("hold.rms_orientation_error_rad.{name}"),
            ori[k],
            "rad",
        );
        out.metric(
            format!("hold.max_orientation_error_rad.{name}"),
            later(&r.ori_err),
            "rad",
        );
    }
    out.metric(
        "disturbance_compensated_pct",
        compensated_pct(pos[0], pos[1], pos[2]),
        "%",
    );
    out.metric(
        "orientation_disturbance_compensated_pct",
        compensated_pct(ori[0], ori[1], ori[2]),
        "%",
    );
    out.metric(
        "disturbance_compensated_pct.gyro",
        compensated_pct(pos[3], pos[1], pos[2]),
        "%",
    );
    out.metric(
        "orientation_disturbance_compensated_pct.gyro",
        compensated_pct(ori[3], ori[1], ori[2]),
        "%",
    );

    // Torques (compensated run, true q).
    let a = &recs[0];
    let idx: Vec<usize> = (0..a.t.len()).filter(|&i| a.t[i] >= from).collect();
    let mut worst = f64::INFINITY;
    let torque_unit = |j: usize| {
        if s.model.joints[j].is_angular() {
            "N·m"
        } else {
            "N"
        }
    };
    for j in 0..6 {
        let [residual, disturbance, rotational] = joint_torque_rms(a, from, j);
        let pct = 100.0 * (1.0 - residual / disturbance);
        worst = worst.min(pct);
        let jn = j + 1;
        out.metric(
            format!("torque_residual_rms.j{jn}"),
            residual,
            torque_unit(j),
        );
        out.metric(
            format!("torque_disturbance_rms.j{jn}"),
            disturbance,
            torque_unit(j),
        );
        out.metric(
            format!("torque_disturbance_compensated_pct.j{jn}"),
            pct,
            "%",
        );
        out.metric(
            format!("rotational_share_pct.j{jn}"),
            100.0 * rotational / disturbance,
            "%",
        );
    }
    out.metric("torque_disturbance_compensated_pct.min", worst, "%");
    // The same with the gyro term (GravityMode::AccelerometerAndGyro).
    let mut worst_b = f64::INFINITY;
    for j in 0..6 {
        let [residual, disturbance, _] = joint_torque_rms(&recs[3], from, j);
        let pct = 100.0 * (1.0 - residual / disturbance);
        worst_b = worst_b.min(pct);
        out.metric(
            format!("torque_disturbance_compensated_pct.j{}.gyro", j + 1),
            pct,
            "%",
        );
    }
    out.metric("torque_disturbance_compensated_pct.min.gyro", worst_b, "%");

    // The sea state as it was, and the apparent gravity the controller used.
    let pick = |k: usize| -> Vec<f64> { idx.iter().map(|&i| a.rph[i][k]).collect() };
    for (k, (name, unit)) in [("roll_rad", "rad"), ("pitch_rad", "rad"), ("heave_m", "m")]
        .into_iter()
        .enumerate()
    {
        let v = pick(k);
        let m = mean(&v);
        let sd = rms(&v.iter().map(|x| x - m).collect::<Vec<_>>());
        out.metric(format!("sea.significant_{name}"), 2.0 * sd, unit);
        out.metric(
            format!("sea.max_abs_{name}"),
            max(&v.iter().map(|x| x.abs()).collect::<Vec<_>>()),
            unit,
        );
    }
    let g0 = s.model.gravity;
    let tilt: Vec<f64> = idx.iter().map(|&i| a.g_true[i].angle(&g0)).collect();
    out.metric("sea.max_apparent_gravity_tilt_rad", max(&tilt), "rad");
    let dmag: Vec<f64> = idx
        .iter()
        .map(|&i| a.g_true[i].norm() - g0.norm())
        .collect();
    out.metric(
        "sea.rms_apparent_gravity_magnitude_change_m_s2",
        rms(&dmag),
        "m/s²",
    );
    let gerr: Vec<f64> = idx
        .iter()
        .map(|&i| (a.g_used[i] - a.g_true[i]).norm())
        .collect();
    out.metric("apparent_gravity_error_rms_m_s2", rms(&gerr), "m/s²");

    // Series.
    let mut cols: Vec<String> = vec!["t_s".into()];
    for name in HOLD_RUNS {
        cols.push(format!("position_error_base_m_{name}"));
    }
    for name in HOLD_RUNS {
        cols.push(format!("orientation_error_rad_{name}"));
    }
    cols.extend(
        [
            "roll_rad",
            "pitch_rad",
            "heave_world_m",
            "g_app_true_x_base_m_s2",
            "g_app_true_y_base_m_s2",
            "g_app_true_z_base_m_s2",
            "g_app_used_x_base_m_s2",
            "g_app_used_y_base_m_s2",
            "g_app_used_z_base_m_s2",
        ]
        .map(String::from),
    );
    let c: Vec<&str> = cols.iter().map(String::as_str).collect();
    let mut hold = Series::new("hold", &c);
    let len = recs.iter().map(|r| r.t.len()).min().unwrap_or(0);
    for i in 0..len {
        let mut row = vec![a.t[i]];
        row.extend(recs.iter().map(|r| r.pos_err[i]));
        row.extend(recs.iter().map(|r| r.ori_err[i]));
        row.extend_from_slice(&a.rph[i]);
        row.extend(a.g_true[i].iter());
        row.extend(a.g_used[i].iter());
        hold.push(&row);
    }
    let unit = |j: usize| {
        if matches!(s.model.joints[j].kind, JointKind::Prismatic) {
            "n"
        } else {
            "nm"
        }
    };
    let mut tcols: Vec<String> = vec!["t_s".into()];
    for j in 0..6 {
        for what in [
            "true_static",
            "applied",
            "static_gravity",
            "apparent_gravity_rnea",
        ] {
            tcols.push(format!("tau_{what}_j{}_{}", j + 1, unit(j)));
        }
    }
    let c: Vec<&str> = tcols.iter().map(String::as_str).collect();
    let mut torques = Series::new("hold_torques", &c);
    for i in 0..a.t.len() {
        let mut row = vec![a.t[i]];
        for j in 0..6 {
            row.extend_from_slice(&[
                a.tau_true[i][j],
                a.tau_applied[i][j],
                a.tau_static[i][j],
                a.tau_gapp[i][j],
            ]);
        }
        torques.push(&row);
    }
    out.series.push(hold);
    out.series.push(torques);

    // Plots.
    let line = |label: &str, r: &Recording, v: &[f64]| {
        PlotSeries::line(label, r.t.iter().copied().zip(v.iter().copied()).collect())
    };
    let err_chart = Chart {
        title: "Hold on a moving deck: endpoint position error vs the commanded pose (base frame)"
            .into(),
        x_label: "time (s)".into(),
        y_label: "position error (m)".into(),
        series: HOLD_RUNS
            .iter()
            .zip(&recs)
            .map(|(name, r)| line(name, r, &r.pos_err))
            .collect(),
        vlines: vec![("metric window start".into(), from)],
        ..Chart::default()
    };
    let comp = |k: usize, v: &[Vector3<f64>]| -> Vec<f64> { v.iter().map(|g| g[k]).collect() };
    let mut g_series = Vec::new();
    for (k, ax) in ["x", "y"].iter().enumerate() {
        g_series.push(line(&format!("true g_app {ax}"), a, &comp(k, &a.g_true)));
        g_series.push(line(&format!("used g_app {ax}"), a, &comp(k, &a.g_used)));
    }
    let g_chart = Chart {
        title: "Apparent gravity at the base, base frame: truth vs the accelerometer (x, y)".into(),
        x_label: "time (s)".into(),
        y_label: "apparent gravity (m/s²)".into(),
        series: g_series,
        ..Chart::default()
    };
    let gz_chart = Chart {
        title: "Apparent gravity at the base, base frame: truth vs the accelerometer (z)".into(),
        x_label: "time (s)".into(),
        y_label: "apparent gravity z (m/s²)".into(),
        series: vec![
            line("true g_app z", a, &comp(2, &a.g_true)),
            line("used g_app z", a, &comp(2, &a.g_used)),
        ],
        ..Chart::default()
    };
    let rph = |k: usize| -> Vec<f64> { a.rph.iter().map(|v| v[k]).collect() };
    let attitude_chart = Chart {
        title: "Base attitude (sea state)".into(),
        x_label: "time (s)".into(),
        y_label: "angle (rad)".into(),
        series: vec![line("roll", a, &rph(0)), line("pitch", a, &rph(1))],
        ..Chart::default()
    };
    let heave_chart = Chart {
        title: "Base heave (sea state)".into(),
        x_label: "time (s)".into(),
        y_label: "heave (m)".into(),
        series: vec![line("heave", a, &rph(2))],
        ..Chart::default()
    };
    let j2 = |f: &dyn Fn(usize) -> f64| -> Vec<f64> { (0..a.t.len()).map(f).collect() };
    let torque_chart = Chart {
        title: "Joint 2: ship-motion disturbance torque vs what the compensation leaves".into(),
        x_label: "time (s)".into(),
        y_label: "torque (N·m)".into(),
        series: vec![
            line(
                "true − static gravity (disturbance)",
                a,
                &j2(&|i| a.tau_true[i][1] - a.tau_static[i][1]),
            ),
            line(
                "true − applied (residual)",
                a,
                &j2(&|i| a.tau_true[i][1] - a.tau_applied[i][1]),
            ),
        ],
        ..Chart::default()
    };
    for (file, caption, chart) in [
        (
            "hold_position_error.svg",
            "Hold: endpoint position error of the compensated, static-gravity and still-ship runs",
            &err_chart,
        ),
        (
            "apparent_gravity_xy.svg",
            "Apparent gravity x, y: truth at the base origin vs the value the controller used",
            &g_chart,
        ),
        (
            "apparent_gravity_z.svg",
            "Apparent gravity z: truth at the base origin vs the value the controller used",
            &gz_chart,
        ),
        ("base_attitude.svg", "Base roll and pitch", &attitude_chart),
        ("base_heave.svg", "Base heave", &heave_chart),
        (
            "hold_torque_joint2.svg",
            "Joint 2: disturbance torque (true − static) and residual (true − applied)",
            &torque_chart,
        ),
    ] {
        out.plots.push(Plot {
            file: file.into(),
            caption: caption.into(),
            svg: render(chart),
        });
    }
    Ok(())
}

/// The task runs and their metrics, series and plot, into `out`.
fn task_part(
    p: &Params,
    s: &Setup,
    out: &mut Outcome,
    progress: (f64, f64),
) -> Result<(), RunError> {
    let pre = p.task.preroll_s;
    let segments: Vec<Segment> = s
        .segments
        .iter()
        .map(|g| Segment {
            start_s: g.start_s + pre,
            end_s: g.end_s + pre,
            ..*g
        })
        .collect();
    let still = p.still_ship();
    let mut runs = vec![(TASK_RUNS[0], p.ship, GravityMode::Accelerometer)];
    if p.task.static_run {
        runs.push((TASK_RUNS[1], p.ship, GravityMode::Model));
    }
    runs.push((TASK_RUNS[2], still, GravityMode::Accelerometer));
    let rp = s.task.timing.record_period_s;
    let back = (s.task.metric.window_back_s / rp).round() as usize;
    let ahead = (s.task.metric.window_ahead_s / rp).round() as usize;
    let count = runs.len() as f64;
    let first_end = s.segments.first().map(|g| g.end_s).unwrap_or(0.0);
    let mut errors = Vec::new();
    let mut times = Vec::new();
    for (i, (name, ship, gravity)) in runs.iter().enumerate() {
        let spec = Spec {
            q0: &s.task.q_a,
            duration_s: s.task.duration_s + pre,
            segments: &segments,
            ship: *ship,
            gravity: *gravity,
            torques: false,
        };
        let r = simulate(
            p,
            s,
            &spec,
            s.task.runs.compensated,
            (
                progress.0 + progress.1 * i as f64 / count,
                progress.1 / count,
            ),
        )?;
        // Task samples only (the preroll hold is not part of the task).
        let first = r.t.iter().position(|t| *t >= pre - 1e-9).unwrap_or(0);
        let e = perpendicular_tracking_error(&r.actual[first..], &r.desired[first..], back, ahead);
        let t: Vec<f64> = r.t[first..].iter().map(|t| t - pre).collect();
        let mx = max(&e);
        out.metric(format!("max_tracking_error_m.{name}"), mx, "m");
        out.metric(format!("mean_tracking_error_m.{name}"), mean(&e), "m");
        if let Some(i) = e.iter().position(|v| *v == mx) {
            out.metric(format!("max_tracking_error_time_s.{name}"), t[i], "s");
        }
        // As representative-task: after the first segment the observers have learnt (their
        // start-up spike in the lift dominates the max on any deck).
        let later: Vec<f64> = t
            .iter()
            .zip(&e)
            .filter(|(t, _)| **t >= first_end)
            .map(|(_, v)| *v)
            .collect();
        out.metric(
            format!("max_tracking_error_after_first_segment_m.{name}"),
            max(&later),
            "m",
        );
        errors.push((*name, e));
        times.push(t);
    }
    let num = |o: &Outcome, k: &str| {
        o.metrics
            .get(k)
            .and_then(|v| v.as_f64())
            .unwrap_or(f64::NAN)
    };
    let ratio = num(out, "max_tracking_error_m.ship") / num(out, "max_tracking_error_m.still");
    out.metric("tracking_error_ratio_ship_to_still", ratio, "1");
    out.metric("tracking_bound_ratio", p.task.bound_ratio, "1");
    out.metric("tracking_goal_m", s.task.metric.goal_m, "m");

    let mut cols: Vec<String> = vec!["t_task_s".into()];
    for (name, _) in &errors {
        cols.push(format!("tracking_error_m_{name}"));
    }
    let c: Vec<&str> = cols.iter().map(String::as_str).collect();
    let mut series = Series::new("task", &c);
    let len = errors.iter().map(|e| e.1.len()).min().unwrap_or(0);
    for i in 0..len {
        let mut row = vec![times[0][i]];
        row.extend(errors.iter().map(|e| e.1[i]));
        series.push(&row);
    }
    out.series.push(series);
    let chart = Chart {
        title: "Representative task on a moving deck: tracking error perpendicular to the path"
            .into(),
        x_label: "task time (s)".into(),
        y_label: "tracking error (m)".into(),
        series: errors
            .iter()
            .zip(&times)
            .map(|((name, e), t)| {
                PlotSeries::line(name, t.iter().copied().zip(e.iter().copied()).collect())
            })
            .collect(),
        hlines: vec![("2.5 cm goal".into(), s.task.metric.goal_m)],
        ..Chart::default()
    };
    out.plots.push(Plot {
        file: "task_tracking_error.svg".into(),
        caption: "Representative task: tracking error on the moving ship (compensated, static \
                  gravity) and on a still ship"
            .into(),
        svg: render(&chart),
    });
    Ok(())
}

/// Runs the experiment.
pub fn run(cfg: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = cfg.typed()?;
    let s = p.validate()?;
    let mut out = Outcome::new("ship-motion");
    // Share of the progress bar: the hold is 4 runs of hold.duration_s, the task 2-3 runs.
    let task_runs = if p.task.static_run { 3.0 } else { 2.0 };
    let hold_time = 4.0 * p.hold.duration_s;
    let task_time = task_runs * (s.task.duration_s + p.task.preroll_s);
    let share = hold_time / (hold_time + task_time);
    hold_part(&p, &s, &mut out, share)?;
    task_part(&p, &s, &mut out, (share, 1.0 - share))?;
    crate::progress::report(1.0);

    let min = p.checks.disturbance_compensated_pct_min;
    out.check("disturbance_compensated_pct", ">=", min);
    out.check("torque_disturbance_compensated_pct.min", ">=", min);
    // Beyond the thesis: with the base rate gyro the rotational terms are compensated too.
    out.check("torque_disturbance_compensated_pct.min.gyro", ">=", min);
    out.check(
        "tracking_error_ratio_ship_to_still",
        "<=",
        p.task.bound_ratio,
    );
    out.check("max_tracking_error_m.ship", "<", s.task.metric.goal_m);
    let num = |k: &str| {
        out.metrics
            .get(k)
            .and_then(|v| v.as_f64())
            .unwrap_or(f64::NAN)
    };
    let note = format!(
        "Thesis (2.2.2, ref. [17]): over 90 % of the ship-motion disturbance compensated; \
         heavylift: {:.1} % of the endpoint position error ({:.2} mm RMS compensated, {:.2} mm \
         static gravity, {:.2} mm still ship), {:.1} % on the worst joint's torque. Task: max \
         tracking error {:.4} m on the moving ship vs {:.4} m on a still ship ({:.2}×).",
        num("disturbance_compensated_pct"),
        1e3 * num("hold.rms_position_error_m.compensated"),
        1e3 * num("hold.rms_position_error_m.static"),
        1e3 * num("hold.rms_position_error_m.still"),
        num("torque_disturbance_compensated_pct.min"),
        num("max_tracking_error_m.ship"),
        num("max_tracking_error_m.still"),
        num("tracking_error_ratio_ship_to_still"),
    );
    out.notes.push(note);
    out.notes.push(
        "The thesis gives no sea state: sea state 5 with flight-deck motion limits is chosen \
         (TOML [ship]). The plant integrates the deck's rotation (centrifugal, Coriolis and \
         Euler terms on the arm and payload) besides the apparent gravity; the controller's \
         apparent-gravity compensation cannot remove the rotational terms (2.2.2), which is \
         what keeps torque_disturbance_compensated_pct below 100 %."
            .into(),
    );
    out.notes.push(format!(
        "Beyond the thesis, the `gyro` hold adds the base rate gyro to the compensation \
         (GravityMode::AccelerometerAndGyro: moving-base RNEA with the measured deck rate and \
         its filtered derivative): {:.1} % of the endpoint disturbance and {:.1} % on the worst \
         joint's torque.",
        num("disturbance_compensated_pct.gyro"),
        num("torque_disturbance_compensated_pct.min.gyro"),
    ));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use heavylift_model::{crba, forward_kinematics, rnea};
    use heavylift_sim::ship::SeaStateParams;
    use nalgebra::DVector;

    fn params() -> Params {
        let cfg = ExperimentConfig::parse("ship-motion", TOML).unwrap();
        cfg.typed().unwrap()
    }

    fn rough_sea(seed: u64) -> ShipMotion {
        ShipMotion::new(&rough_sea_params(seed)).unwrap()
    }

    fn rough_sea_params(seed: u64) -> ShipMotionParams {
        ShipMotionParams {
            kind: ShipMotionKind::SeaState,
            sea_state: SeaStateParams {
                seed,
                peak_period_s: 3.0,
                roll_significant_rad: 0.3,
                pitch_significant_rad: 0.2,
                yaw_significant_rad: 0.25,
                surge_significant_m: 0.5,
                sway_significant_m: 0.4,
                heave_significant_m: 1.0,
                ..Default::default()
            },
            ..Default::default()
        }
    }

    const Q: [f64; 6] = [0.3, -1.1, 1.1, 0.8, 0.6, -0.4];
    const QD: [f64; 6] = [0.2, -0.15, 0.05, 0.3, -0.25, 0.4];
    const QDD: [f64; 6] = [0.5, 0.3, -0.2, -0.4, 0.6, 0.1];

    #[test]
    fn embedded_toml_parses_and_validates() {
        let cfg = ExperimentConfig::parse("ship-motion", TOML).unwrap();
        let p: Params = cfg.typed().unwrap();
        let s = p.validate().unwrap();
        assert_eq!((s.substeps, s.record_every), (2, 10));
        assert_eq!(p.ship.kind, ShipMotionKind::SeaState);
        assert!(p.plant.rotational_terms);
        crate::thesis::thesis_section(&cfg).unwrap();
    }

    #[test]
    fn bad_values_name_their_key() {
        for (set, key) in [
            ("hold.settle_s=70.0", "hold.settle_s"),
            (
                "sensor.accelerometer_lag_s=-1.0",
                "sensor.accelerometer_lag_s",
            ),
            ("task.bound_ratio=0.5", "task.bound_ratio"),
            ("ship.sea_state.components=0", "ship"),
        ] {
            let mut cfg = ExperimentConfig::parse("ship-motion", TOML).unwrap();
            cfg.set(set).unwrap();
            let p: Params = cfg.typed().unwrap();
            let e = p.validate().unwrap_err().to_string();
            assert!(e.contains(key), "{set}: {e}");
        }
        let mut cfg = ExperimentConfig::parse("ship-motion", TOML).unwrap();
        assert!(cfg.set("ship.sea_state.nonsense=1").is_err());
    }

    #[test]
    fn moving_base_rnea_at_rest_is_the_model_rnea() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let mut data = Data::new(&model);
        let g = Vector3::new(0.4, -0.9, -9.6);
        let base = BaseMotion::at_rest(0.0, g);
        let mut tau = [0.0; 6];
        moving_base_rnea(&model, &mut data, &Q, &QD, &QDD, &base, &mut tau).unwrap();
        rnea(&model, &mut data, &Q, &QD, &QDD, &g).unwrap();
        for k in 0..6 {
            assert!(
                (tau[k] - data.tau[k]).abs() < 1e-9 * (1.0 + tau[k].abs()),
                "{k}"
            );
        }
    }

    /// A base turning about its z axis (joint 1's axis, DH frame 0 = base) is the same as
    /// joint 1 turning faster: the moving-base RNEA with (ω, ω̇) about z equals the fixed
    /// RNEA with q̇1 + ω, q̈1 + ω̇ — velocity coupling (Coriolis) included.
    #[test]
    fn base_yaw_equals_extra_joint_one_rate() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let mut data = Data::new(&model);
        forward_kinematics(&model, &mut data, &Q).unwrap();
        let z0: Vector3<f64> = data.frames[0].rotation.matrix().column(2).into_owned();
        assert!((z0 - Vector3::z()).norm() < 1e-12);
        assert!(matches!(model.joints[0].kind, JointKind::Revolute));
        let (w, dw) = (0.37, -0.8);
        let g = Vector3::new(0.0, 0.0, -9.81);
        let base = BaseMotion {
            angular_velocity_base: Vector3::z() * w,
            angular_acceleration_base: Vector3::z() * dw,
            ..BaseMotion::at_rest(0.0, g)
        };
        let mut tau = [0.0; 6];
        moving_base_rnea(&model, &mut data, &Q, &QD, &QDD, &base, &mut tau).unwrap();
        let mut qd = QD;
        let mut qdd = QDD;
        qd[0] += w;
        qdd[0] += dw;
        rnea(&model, &mut data, &Q, &qd, &qdd, &g).unwrap();
        for k in 0..6 {
            assert!(
                (tau[k] - data.tau[k]).abs() < 1e-9 * (1.0 + tau[k].abs()),
                "{k}: {} vs {}",
                tau[k],
                data.tau[k]
            );
        }
    }

    /// Independent check of the static case on an arbitrarily rotating, accelerating base:
    /// Newton-Euler per body from finite differences of each body's world position and
    /// angular momentum (the arm rigid on the deck), summed into each joint's torque.
    #[test]
    fn static_arm_on_a_rough_sea_matches_finite_differences() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let mut data = Data::new(&model);
        let motion = rough_sea(3);
        forward_kinematics(&model, &mut data, &Q).unwrap();
        let frames = data.frames.clone();
        let bodies = model.bodies().to_vec();
        let h = 1e-4;
        for t in [0.7, 2.3, 5.1] {
            let b = motion.eval(t);
            let mut tau = [0.0; 6];
            moving_base_rnea(&model, &mut data, &Q, &[0.0; 6], &[0.0; 6], &b, &mut tau).unwrap();
            // World kinematics of body i's centre of mass and angular momentum about it.
            let com_world = |t: f64, i: usize| {
                let m = motion.eval(t);
                let f = &frames[i + 1];
                m.position_world
                    + m.rotation_world_base * (f.translation.vector + f.rotation * bodies[i].com)
            };
            let momentum = |t: f64, i: usize| {
                let m = motion.eval(t);
                let r = m.rotation_world_base.matrix() * frames[i + 1].rotation.matrix();
                r * bodies[i].inertia_com * r.transpose() * m.angular_velocity_world
            };
            let g = b.gravity_world;
            let rw = b.rotation_world_base;
            for j in 0..6 {
                let axis_origin = b.position_world + rw * frames[j].translation.vector;
                let z = rw * frames[j].rotation.matrix().column(2).into_owned();
                let (mut f_sum, mut m_sum) = (Vector3::zeros(), Vector3::zeros());
                for i in j..6 {
                    let c = com_world(t, i);
                    let a = (com_world(t + h, i) - 2.0 * c + com_world(t - h, i)) / (h * h);
                    let f = (a - g) * bodies[i].mass;
                    let n = (momentum(t + h, i) - momentum(t - h, i)) / (2.0 * h);
                    f_sum += f;
                    m_sum += n + (c - axis_origin).cross(&f);
                }
                let expected = match model.joints[j].kind {
                    JointKind::Prismatic => f_sum.dot(&z),
                    _ => m_sum.dot(&z),
                };
                assert!(
                    (tau[j] - expected).abs() < 1e-4 * (1.0 + expected.abs()),
                    "t {t} joint {}: rnea {} vs fd {expected}",
                    j + 1,
                    tau[j]
                );
            }
        }
    }

    /// The plant integrates the base rotation this experiment's truth is computed with: one
    /// step from rest on a rough sea, holding the apparent gravity, gives
    /// `q̇ = dt·M⁻¹ f` with `f = −(τ_moving − τ(g_app))` the base rotation's generalized force
    /// ([`moving_base_rnea`] with and without the rotation, at `q̇ = q̈ = 0`).
    #[test]
    fn plant_applies_the_base_rotation_generalized_force() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let ship = rough_sea_params(5);
        let mut params = PlantParams::for_model(&model);
        params.friction.enabled = false;
        params.actuator_lag_s = vec![0.0; 6];
        params.ship = Some(ship);
        let mut plant = Plant::new(model.clone(), params, None, Isometry3::identity()).unwrap();
        plant.set_state(&Q, &[0.0; 6]).unwrap();
        let hold = plant.hold_torques();
        plant.preset_motor_torques(hold.as_slice());
        let b = ShipMotion::new(&ship).unwrap().eval(0.0);
        let mut data = Data::new(&model);
        let mut moving = [0.0; 6];
        moving_base_rnea(&model, &mut data, &Q, &[0.0; 6], &[0.0; 6], &b, &mut moving).unwrap();
        rnea(
            &model,
            &mut data,
            &Q,
            &[0.0; 6],
            &[0.0; 6],
            &b.apparent_gravity_base,
        )
        .unwrap();
        let f: Vec<f64> = (0..6).map(|k| data.tau[k] - moving[k]).collect();
        assert!(
            f.iter().map(|v| v.abs()).fold(0.0, f64::max) > 10.0,
            "{f:?}"
        );
        let mut cmd = Commands::new(&model);
        cmd.motor_torque.copy_from(&hold);
        plant.write(&cmd);
        plant.step().unwrap();
        let dt = plant.params().physics_dt_s;
        crba(&model, &mut data, &Q).unwrap();
        let qdd = data
            .mass_matrix
            .clone()
            .cholesky()
            .unwrap()
            .solve(&DVector::from_row_slice(&f));
        for k in 0..6 {
            let got = plant.qd()[k] / dt;
            assert!(
                (got - qdd[k]).abs() < 1e-6 * (1.0 + qdd[k].abs()),
                "joint {}: {got} vs {}",
                k + 1,
                qdd[k]
            );
        }
    }

    /// The plant reacts to a pure base yaw (no change of apparent gravity): the arm, held in
    /// its joints against gravity only (joint 1 carries no gravity torque), keeps its absolute
    /// heading while the deck turns under it, so joint 1 turns back by about the yaw angle,
    /// `q₁ − q₁,still ≈ −(ψ(t) − ψ(0))` (not exactly: the other joints' motion couples in).
    /// With `plant.rotational_terms` off it does not react at all (the run is the still
    /// ship's, bit for bit).
    #[test]
    fn plant_reacts_to_base_yaw() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let run = |ship: Option<ShipMotionParams>, rotation: bool| {
            let mut params = PlantParams::for_model(&model);
            params.friction.enabled = false;
            params.ship = ship;
            params.base_rotation_terms = rotation;
            let mut plant = Plant::new(model.clone(), params, None, Isometry3::identity()).unwrap();
            plant.set_state(&Q, &QD).unwrap();
            let hold = plant.hold_torques();
            plant.preset_motor_torques(hold.as_slice());
            for _ in 0..1000 {
                plant.step().unwrap();
            }
            plant.q().to_vec()
        };
        let mut yaw = ShipMotionParams {
            kind: ShipMotionKind::Regular,
            ..Default::default()
        };
        // ψ = 0.5 cos(π t): the deck starts at rest (ψ̇(0) = 0) and turns by −0.5 rad in the
        // 0.5 s run.
        yaw.regular.yaw.amplitude = 0.5;
        yaw.regular.yaw.frequency_hz = 0.5;
        yaw.regular.yaw.phase_rad = std::f64::consts::FRAC_PI_2;
        let still = run(None, true);
        let turning = run(Some(yaw), true);
        let turn = 0.5 * ((std::f64::consts::PI * 0.5).cos() - 1.0);
        let back = turning[0] - still[0];
        assert!(
            back > -0.7 * turn && back < -1.3 * turn,
            "joint 1 turned by {back} relative to the still run; the deck by {turn}"
        );
        assert_eq!(run(Some(yaw), false), still);
    }

    #[test]
    fn accelerometer_model_offset_and_lag() {
        let motion = rough_sea(9);
        let b = motion.eval(2.0);
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let mut m = Measurements::new(&model, 3);
        m.base_specific_force = -b.apparent_gravity_base;
        // No lag: unchanged.
        let mut a = Accelerometer::new(&SensorCfg::default());
        a.apply(&mut m, 1e-3);
        assert_eq!(m.base_specific_force, -b.apparent_gravity_base);
        // Offset: the plant reads the rigid-body specific force at that point.
        let r = Vector3::new(1.0, -2.0, 0.5);
        let ship = rough_sea_params(9);
        let mut params = PlantParams::for_model(&model);
        params.ship = Some(ship);
        params.accelerometer_offset_base_m = [r.x, r.y, r.z];
        let mut plant = Plant::new(model.clone(), params, None, Isometry3::identity()).unwrap();
        plant.set_state(&Q, &[0.0; 6]).unwrap();
        plant.advance(2.0).unwrap();
        plant.read(&mut m);
        let b = motion.eval(m.time_s);
        assert!((m.time_s - 2.0).abs() < 1e-9);
        assert!((m.base_specific_force - b.specific_force_base(&r)).norm() < 1e-12);
        assert!((m.base_specific_force + b.apparent_gravity_base).norm() > 0.1);
        // Lag: a step of the input is followed exponentially.
        let mut a = Accelerometer::new(&SensorCfg {
            accelerometer_lag_s: 0.05,
            ..Default::default()
        });
        m.base_specific_force = Vector3::new(0.0, 0.0, 9.81);
        a.apply(&mut m, 1e-3);
        for _ in 0..50 {
            m.base_specific_force = Vector3::new(1.0, 0.0, 9.81);
            a.apply(&mut m, 1e-3);
        }
        let expected = 1.0 - (-50.0 * 1e-3 / 0.05f64).exp();
        assert!((m.base_specific_force.x - expected).abs() < 1e-12);
    }

    /// The truth this experiment evaluates is the plant's own base motion: at the same time,
    /// its accelerometer reads minus the same apparent gravity.
    #[test]
    fn truth_matches_the_plant_reading() {
        let p = params();
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let mut params = PlantParams::for_model(&model);
        params.ship = Some(p.ship);
        let motion = ShipMotion::new(&p.ship).unwrap();
        let mut plant = Plant::new(model.clone(), params, None, Isometry3::identity()).unwrap();
        plant.set_state(&p.hold.q, &[0.0; 6]).unwrap();
        let hold = plant.hold_torques();
        plant.preset_motor_torques(hold.as_slice());
        let mut m = Measurements::new(&model, 3);
        for _ in 0..20 {
            plant.advance(0.35).unwrap();
            plant.read(&mut m);
            let g = motion.eval(m.time_s).apparent_gravity_base;
            assert!((m.apparent_gravity_base() - g).norm() < 1e-12);
        }
        assert!(m.time_s > 5.0);
    }

    /// A shortened hold: the compensation removes most of the ship-motion error, and the
    /// outcome carries the metrics, series and plots.
    #[test]
    fn short_hold_compensation_beats_static_gravity() {
        let mut cfg = ExperimentConfig::parse("ship-motion", TOML).unwrap();
        for s in [
            "hold.duration_s=8.0",
            "hold.settle_s=2.0",
            "ship.ramp_time_s=2.0",
        ] {
            cfg.set(s).unwrap();
        }
        let p: Params = cfg.typed().unwrap();
        let s = p.validate().unwrap();
        let mut out = Outcome::new("ship-motion");
        hold_part(&p, &s, &mut out, 1.0).unwrap();
        let num = |k: &str| out.metrics[k].as_f64().unwrap();
        let (a, b, c) = (
            num("hold.rms_position_error_m.compensated"),
            num("hold.rms_position_error_m.static"),
            num("hold.rms_position_error_m.still"),
        );
        assert!(a < b, "compensated {a} vs static {b}");
        assert!(c <= b, "still {c} vs static {b}");
        assert!(num("disturbance_compensated_pct") > 50.0);
        assert!(num("torque_disturbance_compensated_pct.min") > 50.0);
        assert!(num("sea.max_apparent_gravity_tilt_rad") > 0.01);
        assert!(out.series.iter().any(|s| s.name == "hold_torques"));
        assert_eq!(out.plots.len(), 6);
    }
}
