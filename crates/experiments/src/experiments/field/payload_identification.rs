//! `payload-identification` (thesis 5.1): the light payload mounted several centimetres off
//! its nominal place (random, seeded) and 10 % heavier; its mass and centre of mass
//! identified from the payload contact sensor and the joint encoders, by a short static
//! procedure and online while the operator moves; and the identified values used in the
//! gravity compensation and the payload-weight removal.
//!
//! # Runs
//! 1. **Static procedure** (twice: ideal sensors, then the TOML's realistic ones): from point
//!    A of the representative task the controller (nominal payload model) turns the wrist
//!    through the TOML's orientations by joint-mode joystick segments and holds each; during
//!    the last part of each hold the contact sensor's wrench and the apparent gravity (the
//!    accelerometer, rotated into the sensor frame by the encoders' forward kinematics) are
//!    sampled, and [`identify_static`] solves for mass, centre of mass and the sensor's bias
//!    (no tare needed).
//! 2. **Three recorded runs** of `friction-extraction` (the compensated representative task
//!    and the wrist training motion, realistic sensors): the controller's payload model is
//!    the *nominal* one, the *identified* one (step 1, realistic sensors; the inertia about
//!    the centre of mass is kept nominal, as a static procedure cannot see it), and the
//!    *true* one. Each reports the task's tracking error, the friction-extraction range
//!    errors of joints 4-6 and the payload-weight removal residual: the controller's own
//!    contact estimator ([`ContactEstimator`], tared at point A as on entering insertion
//!    mode) with that run's payload model, whose output in free space should be zero.
//! 3. **Online**: during the nominal run an [`OnlinePayloadEstimator`] (started from the
//!    nominal payload) is fed by a [`PayloadSignalFilter`] of the same readings; its estimate
//!    at the end and the time after which it stays within the goals are reported.
//!
//! # What is true
//! The error metrics compare with the plant's payload model (mass, centre of mass in the
//! link-6 frame). The compliant gripper (Table 15) lets the payload sag about 3 mm under its
//! weight, which the sensor sees and the model does not: part of the centre-of-mass error is
//! that sag, and it is the loaded centre of mass the compensation needs.

use heavylift_control::contact_estimate::{
    ContactEstimator, ContactEstimatorParams, PayloadParams as ControlPayload,
};
use heavylift_control::Controller;
use heavylift_identify::payload::{
    identify_static, OnlinePayloadEstimator, OnlinePayloadParams, PayloadParams, PayloadSample,
    PayloadSignalFilter, SignalFilterParams, StaticIdConfig, StaticPayloadEstimate,
};
use heavylift_model::io::Measurements;
use heavylift_model::{forward_kinematics, jacobians, Data, Inertia, Model};
use heavylift_sim::{Gripper, Plant, PlantParams};
use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use super::super::representative_task::{self as rt, CustomRun, Segment, SegmentMode};
use super::{
    evaluate_task, extraction_setup, in_range, invalid, SensorErrors, TaskConditions, TaskEval,
};
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../../experiments/payload-identification.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "payload-identification",
    section: "5.1",
    title: "Payload identification: mass and centre of mass from the contact sensor and encoders, static and online, used in the compensation",
    toml: TOML,
    run,
};

/// The payload the plant carries.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadCfg {
    /// True mass over nominal. Range [0.5, 2].
    pub mass_factor: f64,
    /// Each axis of the centre-of-mass offset (link-6 frame) is drawn uniformly in
    /// `±com_offset_max_m` from the seed, m. Range [0, 0.2].
    pub com_offset_max_m: f64,
}

/// The static procedure.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcedureCfg {
    /// Duration of each move between orientations, s. Range [0.5, 30].
    pub move_s: f64,
    /// Hold at each orientation, s. Range (settle_s, 30].
    pub hold_s: f64,
    /// Time after the start of a hold before sampling, s. Range [0, hold_s).
    pub settle_s: f64,
    /// Sampling period during a hold, s. Range [0.001, 1].
    pub sample_period_s: f64,
    /// A sample is taken only while every measured joint speed is below this (the arm at
    /// rest), rad/s (m/s for joint 3). Range (0, 1].
    pub rest_speed: f64,
    /// Wrist joints (4, 5, 6) of each orientation, degrees, the first at point A's.
    pub wrist_deg: Vec<[f64; 3]>,
}

/// The online estimator.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnlineCfg {
    /// Period of the estimator's updates (the filter runs every control period), s. Range
    /// [0.001, 1].
    pub update_period_s: f64,
    /// The signal filter.
    pub filter: SignalFilterParams,
    /// The estimator.
    pub estimator: OnlinePayloadParams,
}

/// Goals.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChecksCfg {
    /// Mass error goal, %.
    pub max_mass_error_pct: f64,
    /// Centre-of-mass error goal, m.
    pub max_com_error_m: f64,
}

/// Every parameter (see the TOML for units, ranges and defaults).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Seed of the payload offset (and of the sensors' noise).
    pub seed: u64,
    /// `key=value` overrides of `friction-extraction`'s configuration.
    pub extraction_overrides: Vec<String>,
    /// The true payload.
    pub payload: PayloadCfg,
    /// The realistic sensors.
    pub sensors: SensorErrors,
    /// The static procedure.
    pub procedure: ProcedureCfg,
    /// Static identification settings.
    pub static_id: StaticIdConfig,
    /// Online estimation.
    pub online: OnlineCfg,
    /// Goals.
    pub checks: ChecksCfg,
}

impl Params {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range("payload.mass_factor", self.payload.mass_factor, 0.5, 2.0)?;
        in_range(
            "payload.com_offset_max_m",
            self.payload.com_offset_max_m,
            0.0,
            0.2,
        )?;
        self.sensors.validate("sensors")?;
        let pr = &self.procedure;
        in_range("procedure.move_s", pr.move_s, 0.5, 30.0)?;
        in_range("procedure.hold_s", pr.hold_s, 1e-3, 30.0)?;
        in_range("procedure.settle_s", pr.settle_s, 0.0, pr.hold_s - 1e-3)?;
        in_range("procedure.sample_period_s", pr.sample_period_s, 1e-3, 1.0)?;
        in_range("procedure.rest_speed", pr.rest_speed, 1e-9, 1.0)?;
        if pr.wrist_deg.len() < 3 {
            return Err(invalid(
                "procedure.wrist_deg",
                "needs at least 3 orientations",
            ));
        }
        for (i, w) in pr.wrist_deg.iter().enumerate() {
            for (k, v) in w.iter().enumerate() {
                in_range(&format!("procedure.wrist_deg[{i}][{k}]"), *v, -360.0, 360.0)?;
            }
        }
        in_range(
            "online.update_period_s",
            self.online.update_period_s,
            1e-3,
            1.0,
        )?;
        PayloadSignalFilter::new(self.online.filter).map_err(|e| invalid("online.filter", e))?;
        self.online
            .estimator
            .validate()
            .map_err(|e| invalid("online.estimator", e))?;
        in_range(
            "static_id.max_condition",
            self.static_id.max_condition,
            1.0 + 1e-9,
            1e16,
        )?;
        in_range(
            "checks.max_mass_error_pct",
            self.checks.max_mass_error_pct,
            0.0,
            100.0,
        )?;
        in_range(
            "checks.max_com_error_m",
            self.checks.max_com_error_m,
            0.0,
            1.0,
        )?;
        Ok(())
    }
}

/// The plant's payload: the nominal one `mass_factor` heavier (inertia scaled alike: the
/// same body, denser) with its centre of mass moved by a seeded offset (link-6 frame).
pub fn true_payload(nominal: &Inertia, cfg: &PayloadCfg, seed: u64) -> Inertia {
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5041_594c_4f41_4400);
    let d = cfg.com_offset_max_m;
    let mut draw = || if d > 0.0 { rng.gen_range(-d..=d) } else { 0.0 };
    let offset = Vector3::new(draw(), draw(), draw());
    Inertia {
        mass: nominal.mass * cfg.mass_factor,
        com: nominal.com + offset,
        inertia_com: nominal.inertia_com * cfg.mass_factor,
    }
}

/// The payload of `model` as the sensor sees it (sensor frame = the model's endpoint frame).
fn sensor_payload(model: &Model) -> PayloadParams {
    let e = model.endpoint.pose_in_last_link;
    let com = e.inverse() * Point3::from(model.payload.com);
    let r = e.rotation.inverse();
    PayloadParams::new(
        model.payload.mass,
        com.coords,
        r.matrix() * model.payload.inertia_com * r.matrix().transpose(),
    )
}

/// A payload estimated in the sensor frame as the model's payload (link-6 frame), with the
/// inertia about the centre of mass taken from `keep_inertia`.
fn model_payload(
    model: &Model,
    mass: f64,
    com_sensor: &Vector3<f64>,
    keep_inertia: &Inertia,
) -> Inertia {
    let e = model.endpoint.pose_in_last_link;
    Inertia {
        mass,
        com: (e * Point3::from(*com_sensor)).coords,
        inertia_com: keep_inertia.inertia_com,
    }
}

/// The errors of an estimate (mass %, centre of mass m in the sensor frame) against `truth`.
fn errors(truth: &PayloadParams, mass: f64, com: &Vector3<f64>) -> (f64, f64) {
    (
        100.0 * (mass - truth.mass_kg) / truth.mass_kg,
        (com - truth.com_sensor_m).norm(),
    )
}

/// The static procedure as a scripted joystick run from point A's arm with the first
/// orientation's wrist; returns the run's task parameters and the sampling windows.
fn procedure_task(task: &rt::Params, pr: &ProcedureCfg) -> (rt::Params, Vec<(f64, f64)>) {
    let mut t = task.clone();
    let deg = |w: &[f64; 3]| w.map(f64::to_radians);
    let first = deg(&pr.wrist_deg[0]);
    t.q_a[3..6].copy_from_slice(&first);
    t.segments.clear();
    let mut windows = Vec::new();
    let step = pr.hold_s + pr.move_s;
    for (k, w) in pr.wrist_deg.iter().enumerate() {
        let hold_start = k as f64 * step;
        windows.push((hold_start + pr.settle_s, hold_start + pr.hold_s));
        if let Some(next) = pr.wrist_deg.get(k + 1) {
            let (a, b) = (deg(w), deg(next));
            let start = hold_start + pr.hold_s;
            t.segments.insert(
                format!("procedure_{k:02}"),
                Segment {
                    mode: SegmentMode::Joint,
                    start_s: start,
                    end_s: start + pr.move_s,
                    displacement: [0.0, 0.0, 0.0, b[0] - a[0], b[1] - a[1], b[2] - a[2]],
                },
            );
        }
    }
    t.duration_s = pr.wrist_deg.len() as f64 * step - pr.move_s + 1e-3;
    (t, windows)
}

/// Runs the static procedure with `sensors`; returns the estimate.
#[allow(clippy::too_many_arguments)]
fn static_procedure(
    p: &Params,
    task: &rt::Params,
    plant_model: &Model,
    ctrl_model: &Model,
    gripper: Gripper,
    sensors: SensorErrors,
    progress: (f64, f64),
) -> Result<StaticPayloadEstimate, RunError> {
    let (ptask, windows) = procedure_task(task, &p.procedure);
    let hook = move |pp: &mut PlantParams| {
        pp.gripper = gripper;
        sensors.apply_plant(pp);
    };
    let mut data = Data::new(ctrl_model);
    let mut samples: Vec<PayloadSample> = Vec::new();
    let mut next_t = 0.0;
    let period = p.procedure.sample_period_s;
    let rest = p.procedure.rest_speed;
    let mut measure = |t: f64, m: &mut Measurements, _: &mut Plant, _: &mut Controller| {
        sensors.apply_bias(m);
        let in_hold = windows.iter().any(|(a, b)| t >= *a && t <= *b);
        if !in_hold || t + 1e-9 < next_t || m.qd.amax() >= rest {
            return;
        }
        next_t = t + period;
        if forward_kinematics(ctrl_model, &mut data, m.q.as_slice()).is_err() {
            return;
        }
        let r = data.endpoint.rotation;
        let g_s = r.inverse() * m.apparent_gravity_base();
        samples.push(PayloadSample::stationary(
            m.contact_wrench.force,
            m.contact_wrench.torque,
            g_s,
        ));
    };
    rt::simulate_custom(
        &ptask,
        ptask.runs.compensated,
        CustomRun {
            plant_model: Some(plant_model),
            controller_model: Some(ctrl_model),
            plant_hook: &hook,
            on_measure: Some(&mut measure),
            progress,
            metric_window_s: (0.0, f64::INFINITY),
        },
    )?;
    identify_static(&samples, &p.static_id)
        .map_err(|e| RunError::Failed(format!("static identification: {e}")))
}

/// Free-space output of the controller's contact estimator for one run's payload model.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct WeightRemoval {
    /// Largest |force| at rest after the tare, N.
    max_force_rest_n: f64,
    /// Largest |torque| at rest after the tare, N·m.
    max_torque_rest_nm: f64,
    /// RMS |force| over the run after the tare (inertial forces included), N.
    rms_force_n: f64,
}

/// The online estimator's trace: (t, mass error %, centre-of-mass error m).
type Trace = Vec<(f64, f64, f64)>;

/// Runs model `ctrl_model` through the recorded task; returns its figures, the weight-removal
/// residual and, if `online` is given, the online estimator's trace and final estimate.
#[allow(clippy::too_many_arguments)]
fn task_run(
    p: &Params,
    fe_params: &super::super::friction_extraction::Params,
    task: &rt::Params,
    task_duration_s: f64,
    plant_model: &Model,
    ctrl_model: &Model,
    gripper: Gripper,
    online: Option<&mut (OnlinePayloadEstimator, Trace)>,
    progress: (f64, f64),
) -> Result<(TaskEval, WeightRemoval), RunError> {
    let truth = sensor_payload(plant_model);
    let belief = sensor_payload(ctrl_model);
    let mut estimator = ContactEstimator::new(ContactEstimatorParams {
        payload: ControlPayload {
            mass_kg: belief.mass_kg,
            com_in_sensor_m: belief.com_sensor_m.into(),
        },
        ..ContactEstimatorParams::default()
    })
    .map_err(|e| RunError::Failed(format!("contact estimator: {e}")))?;
    let mut data = Data::new(ctrl_model);
    let mut filter = PayloadSignalFilter::new(p.online.filter)
        .map_err(|e| RunError::Failed(format!("online filter: {e}")))?;
    let mut wr = WeightRemoval::default();
    let (mut sum2, mut count) = (0.0, 0usize);
    let mut tared = false;
    let mut last_update = f64::NEG_INFINITY;
    let mut last_t = 0.0;
    let up = p.online.update_period_s;
    let mut online = online;
    let tare_at = 0.05;
    let mut measure = |t: f64, m: &mut Measurements, _: &mut Plant, _: &mut Controller| {
        let dt = t - last_t;
        last_t = t;
        if jacobians(ctrl_model, &mut data, m.q.as_slice()).is_err() {
            return;
        }
        let r = data.endpoint.rotation;
        let g = m.apparent_gravity_base();
        // Weight removal: tare once at rest at point A, then watch the output.
        if !tared && t >= tare_at {
            estimator.start_tare();
            tared = true;
        }
        let out = estimator.update(&m.contact_wrench, &r, &g, &Vector3::zeros());
        if tared && !out.taring && out.valid {
            let f = out.contact_sensor.force.norm();
            let tq = out.contact_sensor.torque.norm();
            sum2 += f * f;
            count += 1;
            if m.qd.amax() < 1e-3 {
                wr.max_force_rest_n = wr.max_force_rest_n.max(f);
                wr.max_torque_rest_nm = wr.max_torque_rest_nm.max(tq);
            }
        }
        // Online identification.
        if let Some((est, trace)) = online.as_mut() {
            if dt > 0.0 {
                let tw = &data.jacobian_base * &m.qd;
                let v = Vector3::new(tw[0], tw[1], tw[2]);
                let w = Vector3::new(tw[3], tw[4], tw[5]);
                let f = &m.contact_wrench;
                if let Some(s) = filter.update(&f.force, &f.torque, &g, &r, &v, &w, dt) {
                    if t - last_update >= up - 1e-9 {
                        let h = if last_update.is_finite() {
                            t - last_update
                        } else {
                            up
                        };
                        last_update = t;
                        est.update(&s, h);
                        let e = est.estimate();
                        let (em, ec) = errors(&truth, e.payload.mass_kg, &e.payload.com_sensor_m);
                        trace.push((t, em, ec));
                    }
                }
            }
        }
    };
    let eval = evaluate_task(
        fe_params,
        task,
        task_duration_s,
        TaskConditions {
            plant_model,
            controller_model: ctrl_model,
            gripper,
            ship: None,
            sensors: p.sensors,
            preroll_s: 0.0,
            on_measure: Some(&mut measure),
            progress,
        },
    )?;
    wr.rms_force_n = if count > 0 {
        (sum2 / count as f64).sqrt()
    } else {
        f64::NAN
    };
    Ok((eval, wr))
}

/// The time after which every trace entry stays within both goals (NaN if the last is out).
fn converged_time(trace: &Trace, mass_pct: f64, com_m: f64) -> f64 {
    let ok = |e: &(f64, f64, f64)| e.1.abs() <= mass_pct && e.2 <= com_m;
    match trace.iter().rposition(|e| !ok(e)) {
        None => trace.first().map(|e| e.0).unwrap_or(f64::NAN),
        Some(i) if i + 1 < trace.len() => trace[i + 1].0,
        Some(_) => f64::NAN,
    }
}

/// The three payload models compared in the task runs.
pub const MODELS: [&str; 3] = ["nominal", "identified", "true"];

/// Runs the experiment.
pub fn run(cfg: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = cfg.typed()?;
    p.validate()?;
    let (fe_params, task, gripper) =
        extraction_setup(p.seed, &p.extraction_overrides, "extraction_overrides")?;
    // The representative task's own length (the recorded run appends the training).
    let task_duration_s = {
        let rt_cfg = ExperimentConfig::parse(rt::ENTRY.name, rt::TOML)?;
        let t: rt::Params = rt_cfg.typed()?;
        t.duration_s
    };
    let nominal = heavylift_model::load(&task.robot).map_err(|e| invalid("robot", e))?;
    let truth_inertia = true_payload(&nominal.payload, &p.payload, p.seed);
    let plant_model = nominal.with_payload(truth_inertia);
    let truth = sensor_payload(&plant_model);
    let mut out = Outcome::new(ENTRY.name);

    // 1. Static procedure, ideal and realistic sensors.
    let mut statics = Vec::new();
    for (i, (name, sensors)) in [("ideal", SensorErrors::default()), ("realistic", p.sensors)]
        .into_iter()
        .enumerate()
    {
        let e = static_procedure(
            &p,
            &task,
            &plant_model,
            &nominal,
            gripper,
            sensors,
            (0.1 * i as f64, 0.1),
        )?;
        let (em, ec) = errors(&truth, e.payload.mass_kg, &e.payload.com_sensor_m);
        out.metric(format!("static_mass_error_pct.{name}"), em, "%");
        out.metric(format!("static_com_error_m.{name}"), ec, "m");
        out.metric(format!("static_mass_std_kg.{name}"), e.mass_std_kg, "kg");
        out.metric(format!("static_com_std_m.{name}"), e.com_std_m.norm(), "m");
        out.metric(format!("static_condition.{name}"), e.condition, "1");
        out.metric(
            format!("static_force_bias_error_n.{name}"),
            (e.payload.force_bias_n - Vector3::from(sensors.contact_force_bias_n)).norm(),
            "N",
        );
        statics.push(e);
    }
    out.metric("static_samples", statics[1].samples as f64, "count");
    let identified = nominal.with_payload(model_payload(
        &nominal,
        statics[1].payload.mass_kg,
        &statics[1].payload.com_sensor_m,
        &nominal.payload,
    ));

    // 2-3. The recorded task with the three models; the online estimator in the nominal run.
    let prior = sensor_payload(&nominal);
    let mut online = (
        OnlinePayloadEstimator::new(p.online.estimator, &prior)
            .map_err(|e| RunError::Failed(format!("online estimator: {e}")))?,
        Trace::new(),
    );
    let models = [&nominal, &identified, &plant_model];
    let mut evals = Vec::new();
    for (i, m) in models.iter().enumerate() {
        let o = if i == 0 { Some(&mut online) } else { None };
        let r = task_run(
            &p,
            &fe_params,
            &task,
            task_duration_s,
            &plant_model,
            m,
            gripper,
            o,
            (0.2 + 0.8 * i as f64 / 3.0, 0.8 / 3.0),
        )?;
        evals.push(r);
    }
    crate::progress::report(1.0);

    // Metrics.
    out.metric("true_mass_kg", truth.mass_kg, "kg");
    out.metric("nominal_mass_kg", nominal.payload.mass, "kg");
    out.metric(
        "true_com_offset_m",
        (plant_model.payload.com - nominal.payload.com).norm(),
        "m",
    );
    let (em, ec) = errors(&truth, prior.mass_kg, &prior.com_sensor_m);
    out.metric("nominal_mass_error_pct", em, "%");
    out.metric("nominal_com_error_m", ec, "m");
    let (est, trace) = &online;
    let e = est.estimate();
    let (om, oc) = errors(&truth, e.payload.mass_kg, &e.payload.com_sensor_m);
    out.metric("online_mass_error_pct", om, "%");
    out.metric("online_com_error_m", oc, "m");
    out.metric("online_mass_std_kg", e.mass_std_kg, "kg");
    out.metric("online_com_std_m", e.com_std_m.norm(), "m");
    out.metric(
        "online_converged_time_s",
        converged_time(trace, p.checks.max_mass_error_pct, p.checks.max_com_error_m),
        "s",
    );
    out.metric("online_samples_used", e.used as f64, "count");
    out.metric("online_samples_gated", e.gated as f64, "count");
    // Inertia: which elements the motion excited (posterior std below half the prior).
    let excited: Vec<usize> = (0..6)
        .filter(|k| e.std_ratio[heavylift_identify::payload::index::INERTIA + k] < 0.5)
        .collect();
    out.metric(
        "online_inertia_elements_identified",
        excited.len() as f64,
        "count",
    );
    let ti = truth.to_vector();
    let ei = e.payload.to_vector();
    // Worst error of an identified element, in % of the largest true moment of inertia
    // about the sensor origin.
    let i0 = heavylift_identify::payload::index::INERTIA;
    let scale = [ti[i0], ti[i0 + 3], ti[i0 + 5]]
        .iter()
        .fold(0.0_f64, |a, b| a.max(b.abs()));
    let worst_inertia = excited
        .iter()
        .map(|k| 100.0 * (ei[i0 + k] - ti[i0 + k]).abs() / scale)
        .fold(f64::NAN, f64::max);
    out.metric("online_inertia_error_max_pct", worst_inertia, "%");

    for (name, (eval, wr)) in MODELS.iter().zip(&evals) {
        out.metric(
            format!("max_tracking_error_m.{name}"),
            eval.tracking.max_m,
            "m",
        );
        out.metric(
            format!("mean_tracking_error_m.{name}"),
            eval.tracking.mean_m,
            "m",
        );
        out.metric(
            format!("max_tracking_error_after_first_segment_m.{name}"),
            eval.tracking.max_after_first_segment_m,
            "m",
        );
        for j in &eval.joints {
            let jn = format!("j{}", j.joint + 1);
            out.metric(
                format!("range_error_pct_min.{jn}.{name}"),
                j.range_error_pct_min,
                "%",
            );
            out.metric(
                format!("range_error_pct_max.{jn}.{name}"),
                j.range_error_pct_max,
                "%",
            );
            out.metric(
                format!("ff_range_error_pct_max.{jn}.{name}"),
                j.ff_range_error_pct_max,
                "%",
            );
        }
        out.metric(
            format!("worst_abs_range_error_pct.{name}"),
            eval.worst_abs_range_error_pct(),
            "%",
        );
        out.metric(
            format!("weight_removal_force_rest_max_n.{name}"),
            wr.max_force_rest_n,
            "N",
        );
        out.metric(
            format!("weight_removal_torque_rest_max_nm.{name}"),
            wr.max_torque_rest_nm,
            "N·m",
        );
        out.metric(
            format!("weight_removal_force_rms_n.{name}"),
            wr.rms_force_n,
            "N",
        );
    }

    // Checks: the goals, with realistic sensors, static and online.
    let goal_m = p.checks.max_mass_error_pct;
    let goal_c = p.checks.max_com_error_m;
    for k in ["static_mass_error_pct.realistic", "online_mass_error_pct"] {
        let v = out
            .metrics
            .get(k)
            .and_then(|v| v.as_f64())
            .unwrap_or(f64::NAN);
        out.metric(format!("abs_{k}"), v.abs(), "%");
        out.check(&format!("abs_{k}"), "<=", goal_m);
    }
    out.check("static_com_error_m.realistic", "<=", goal_c);
    out.check("online_com_error_m", "<=", goal_c);
    // The identified model removes the weight better than the nominal one.
    let wr_n = evals[0].1.max_force_rest_n;
    out.check("weight_removal_force_rest_max_n.identified", "<", wr_n);

    // Series and plots.
    let mut s = Series::new("online_estimate", &["t_s", "mass_error_pct", "com_error_m"]);
    for (t, m, c) in trace {
        s.push(&[*t, *m, *c]);
    }
    out.series.push(s);
    let chart = Chart {
        title: "Online payload estimate during the nominal-model run (realistic sensors)".into(),
        x_label: "task time (s)".into(),
        y_label: "error (% of mass; mm of centre of mass)".into(),
        series: vec![
            PlotSeries::line("mass error (%)", trace.iter().map(|e| (e.0, e.1)).collect()),
            PlotSeries::line(
                "centre-of-mass error (mm)",
                trace.iter().map(|e| (e.0, 1000.0 * e.2)).collect(),
            ),
        ],
        hlines: vec![
            ("mass goal +1 %".into(), goal_m),
            ("mass goal −1 %".into(), -goal_m),
            ("COM goal 5 mm".into(), 1000.0 * goal_c),
        ],
        ..Chart::default()
    };
    out.plots.push(super::super::common::plot(
        "online_estimate.svg",
        "Online estimate (recursive least squares from the nominal payload) against the true payload while the operator moves",
        &chart,
    ));
    let mut range_series = Vec::new();
    for (name, (eval, _)) in MODELS.iter().zip(&evals) {
        range_series.push(PlotSeries::points(
            &format!("{name} model: min"),
            eval.joints
                .iter()
                .map(|j| ((j.joint + 1) as f64, j.range_error_pct_min))
                .collect(),
        ));
        range_series.push(PlotSeries::points(
            &format!("{name} model: max"),
            eval.joints
                .iter()
                .map(|j| ((j.joint + 1) as f64, j.range_error_pct_max))
                .collect(),
        ));
    }
    out.plots.push(super::super::common::plot(
        "range_errors.svg",
        "Friction-extraction range errors of joints 4-6 (Table 4's measure) with the nominal, identified and true payload models",
        &Chart {
            title: "Extracted friction model over the expected range".into(),
            x_label: "joint".into(),
            y_label: "range error (%)".into(),
            series: range_series,
            ..Chart::default()
        },
    ));
    out.notes.push(format!(
        "True payload: {:.1} kg (nominal {:.1}), centre of mass moved {:.1} mm (seed {}). \
         Static procedure: {} orientations, {} samples. Online: {} updates, {} gated.",
        truth.mass_kg,
        nominal.payload.mass,
        1000.0 * (plant_model.payload.com - nominal.payload.com).norm(),
        p.seed,
        p.procedure.wrist_deg.len(),
        statics[1].samples,
        e.used,
        e.gated
    ));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::common::testing::assert_err_names;
    use heavylift_identify::payload::PayloadParams;

    fn params() -> Params {
        ExperimentConfig::parse(ENTRY.name, TOML)
            .unwrap()
            .typed()
            .unwrap()
    }

    #[test]
    fn embedded_toml_validates_and_names_bad_keys() {
        let p = params();
        p.validate().unwrap();
        let mut c = ExperimentConfig::parse(ENTRY.name, TOML).unwrap();
        c.set("payload.mass_factor=3").unwrap();
        let q: Params = c.typed().unwrap();
        assert_err_names(q.validate(), "payload.mass_factor");
        let mut c = ExperimentConfig::parse(ENTRY.name, TOML).unwrap();
        c.set("procedure.settle_s=10").unwrap();
        let q: Params = c.typed().unwrap();
        assert_err_names(q.validate(), "procedure.settle_s");
    }

    #[test]
    fn true_payload_is_seeded_and_within_the_offset() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let cfg = params().payload;
        let a = true_payload(&model.payload, &cfg, 1);
        let b = true_payload(&model.payload, &cfg, 1);
        let c = true_payload(&model.payload, &cfg, 2);
        assert_eq!(a, b);
        assert_ne!(a.com, c.com);
        let d = a.com - model.payload.com;
        assert!(d.amax() <= cfg.com_offset_max_m);
        assert!((a.mass - 1.1 * model.payload.mass).abs() < 1e-9);
    }

    #[test]
    fn the_procedure_orientations_determine_the_payload() {
        // Synthetic readings at the TOML's orientations (the model's forward kinematics, the
        // plant's payload, a bias): the static identification recovers the payload exactly.
        let p = params();
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let cfg = ExperimentConfig::parse(rt::ENTRY.name, rt::TOML).unwrap();
        let task: rt::Params = cfg.typed().unwrap();
        let (ptask, windows) = procedure_task(&task, &p.procedure);
        assert_eq!(windows.len(), p.procedure.wrist_deg.len());
        let truth = PayloadParams {
            force_bias_n: Vector3::new(10.0, -5.0, 3.0),
            torque_bias_nm: Vector3::new(1.0, 2.0, -1.0),
            ..sensor_payload(&model.with_payload(true_payload(&model.payload, &p.payload, 4)))
        };
        let mut data = Data::new(&model);
        let mut q = ptask.q_a.clone();
        let mut samples = Vec::new();
        for w in &p.procedure.wrist_deg {
            q[3..6].copy_from_slice(&w.map(f64::to_radians));
            forward_kinematics(&model, &mut data, &q).unwrap();
            let mut s = PayloadSample::stationary(
                Vector3::zeros(),
                Vector3::zeros(),
                data.endpoint.rotation.inverse() * Vector3::new(0.0, 0.0, -9.81),
            );
            let w = truth.predict(&s);
            s.force_sensor_n = w.fixed_rows::<3>(0).into_owned();
            s.torque_sensor_nm = w.fixed_rows::<3>(3).into_owned();
            samples.push(s);
        }
        let e = identify_static(&samples, &p.static_id).unwrap();
        assert!((e.payload.mass_kg - truth.mass_kg).abs() < 1e-6);
        assert!((e.payload.com_sensor_m - truth.com_sensor_m).norm() < 1e-8);
        assert!(e.condition < 1e4, "{}", e.condition);
        // The joint displacements of the scripted moves reach every orientation in turn.
        let mut wrist = ptask.q_a[3..6].to_vec();
        let mut segs: Vec<_> = ptask.segments.values().collect();
        segs.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
        for (s, w) in segs.iter().zip(p.procedure.wrist_deg.iter().skip(1)) {
            for k in 0..3 {
                wrist[k] += s.displacement[3 + k];
                assert!((wrist[k] - w[k].to_radians()).abs() < 1e-12);
            }
        }
        assert!(model.within_limits(&q));
    }

    #[test]
    fn converged_time_is_the_start_of_the_last_run_within_goals() {
        let tr = vec![
            (0.0, 5.0, 0.01),
            (1.0, 0.5, 0.004),
            (2.0, 2.0, 0.001),
            (3.0, 0.1, 0.001),
            (4.0, 0.2, 0.002),
        ];
        assert_eq!(converged_time(&tr, 1.0, 0.005), 3.0);
        let bad = vec![(0.0, 0.1, 0.001), (1.0, 5.0, 0.001)];
        assert!(converged_time(&bad, 1.0, 0.005).is_nan());
    }
}
