//! `admittance-stability` (Appendix A, 2.2.1, 2.3.1; issue 18): where does the contact
//! admittance make the closed loop oscillate, and does the sampled-data analysis of
//! `heavylift tune` predict it?
//!
//! **Scene.** The force-impact scene of 3.3.1 shortened: the light payload level, 1 mm below
//! the flat wing, the user pushing up with 100 N (k_U = 5, so the contact force settles at
//! 500 N), the rigid gripper, the thesis's joint friction (Table 23 on joints 1-3 under their
//! load-cell loops, 20 % of Table 24 left on joints 4-6). The contact admittance along the
//! wing normal is raised step by step; the two other translational axes and the rotation
//! keep the thesis's 7.0e-5.
//!
//! **Criterion** (documented in the TOML, `[criterion]`). From `settle_s` after the first
//! contact, the normal contact force is cut into windows of `window_s`; each window's
//! oscillation amplitude is half the peak-to-peak of the force with its least-squares line
//! removed (the slow approach to 500 N is not an oscillation). A trial is *unstable* when a
//! window's amplitude exceeds `limit_cycle_n` (a limit cycle or an oscillation grown large),
//! when it exceeds `growth_ratio` × the previous window's (a growing oscillation), or when
//! the contact is lost; *stable* when the amplitude falls below `quiet_n` or has not grown
//! after `windows` windows. A trial stops as soon as it is decided.
//!
//! **Search.** From the thesis's K_A (7.2e-5 m/s/N) up by `ratio` until a trial is unstable,
//! then bisection of log K_A between the last stable and the first unstable trial to
//! `rel_tol`; the simulated limit is the geometric mean of the final bracket.
//!
//! **Variants.** The rigid arm of 3.1; the arm with its first structural mode
//! ([`heavylift_sim::flexible_mode`], 7 Hz, 2 %). Each simulated limit is set beside the
//! prediction of the sampled-data analysis (`heavylift_tune::sampled`) of the same
//! configuration.

pub mod prediction;
pub mod trial;

use heavylift_control::config::ControllerConfig;
use heavylift_sim::scenes::{FlatWingParams, LightPayloadParams};
use heavylift_sim::{ContactParams, FlexibleModeParams, PlantFrictionParams, PlantParams};
use serde::{Deserialize, Serialize};

use crate::experiments::insertion::params::{in_range, invalid, ContactWeightParams};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ExperimentConfig, Outcome};

use trial::{build_scene, run_trial, Scene, Trial};

/// The embedded TOML (repository `experiments/admittance-stability.toml`).
pub const TOML: &str = include_str!("../../../../../experiments/admittance-stability.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "admittance-stability",
    section: "A",
    title: "Contact admittance at which the force loop oscillates: simulated against the sampled-data prediction",
    toml: TOML,
    run,
};

/// Timing of a trial.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingParams {
    /// Physics step, s. Range (0, 0.01], a whole fraction of the control period. Default
    /// 2.5e-4 (the contact step of the insertion experiments).
    pub physics_dt_s: f64,
    /// Control period, s. Range [physics_dt_s, 0.01]. Default 1e-3 (3.1: 1 kHz).
    pub control_period_s: f64,
    /// Longest trial, s (an undecided trial is an error). Range (0, 60]. Default 8.
    pub max_duration_s: f64,
}

/// Start pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseParams {
    /// Reference configuration, rad (m for joint 3): payload level, lugs touching the wing.
    /// Default the insertion experiments' press pose (0, −60°, 1.124 m, 60°, 30°, 180°).
    pub q_ref: Vec<f64>,
    /// Start gap below the wing, m. Range [0, 0.05]. Default 1e-3.
    pub gap_m: f64,
}

/// The user's push on the handle.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushParams {
    /// Start of the push, s: after the sensors' tare (the controller's
    /// `contact.tare_samples`, 100 samples = 0.1 s at 1 kHz, with the handle untouched).
    /// Range [0.1, 5]. Default 0.2.
    pub start_s: f64,
    /// Upward handle force, N. Range (0, 1000]. Default 100 (3.3.1).
    pub force_n: f64,
    /// Linear ramp from `start_s`, s. Range [0, 5]. Default 0.1.
    pub ramp_s: f64,
}

/// Controller settings besides the contact admittance under test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// User gain k_U. Range [0, 100]. Default 5 (3.3).
    pub user_gain: f64,
    /// Translational admittance of the two axes in the wing's plane, m/(s·N). Range
    /// [0, 1e-3]. Default 7.0e-5 (3.3).
    pub other_admittance: f64,
    /// Rotational admittance of every axis, rad/(s·N·m). Range [0, 1e-3]. Default 7.0e-5.
    pub rotational_admittance: f64,
}

/// Plant joint friction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionParams {
    /// Joint friction at all. Default true.
    pub enabled: bool,
    /// Fraction of the joint 4-6 friction left (the rest counts as compensated, as in
    /// 3.3). Range [0, 1]. Default 0.2.
    pub uncompensated_fraction: f64,
}

/// The oscillation criterion (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CriterionParams {
    /// Evaluation starts this long after the first contact, s. Range [0, 10]. Default 0.5.
    pub settle_s: f64,
    /// Window length, s. Range [0.05, 5]. Default 0.5.
    pub window_s: f64,
    /// Windows before a non-growing oscillation counts as stable. Range 2..=20. Default 4.
    pub windows: usize,
    /// A window amplitude above this is a limit cycle or a grown oscillation (unstable), N.
    /// Range > 0. Default 25 (5 % of the 500 N contact force).
    pub limit_cycle_n: f64,
    /// Growth factor between consecutive windows that counts as growing. Range [1, 10].
    /// Default 1.05.
    pub growth_ratio: f64,
    /// Growth counts only above this amplitude, N: the joint friction's stick-slip keeps a
    /// wobble of up to ~1 N at every gain, which is not the loop's instability. Range
    /// [0, limit_cycle_n]. Default 5 (1 % of the contact force).
    pub growth_floor_n: f64,
    /// Two consecutive windows below this amplitude: stable at once, N. Range
    /// [0, growth_floor_n]. Default 0.05.
    pub quiet_n: f64,
    /// A normal force below this inside a window is a lost contact (unstable), N. Range
    /// [0, 100]. Default 1.
    pub contact_lost_n: f64,
}

/// The K_A search.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchParams {
    /// First K_A, m/(s·N). Range (0, max). Default 7.2e-5 (the thesis's, Appendix A).
    pub start: f64,
    /// Factor between steps until the first unstable trial. Range (1, 10]. Default 1.5.
    pub ratio: f64,
    /// Highest K_A tried, m/(s·N). Range (start, 1]. Default 0.02.
    pub max: f64,
    /// Relative width of the final bracket. Range [1e-3, 0.5]. Default 0.03.
    pub rel_tol: f64,
}

/// Every parameter of `admittance-stability`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StabilityParams {
    /// Seed (the sensors are noise-free; inert). Default 1.
    pub seed: u64,
    /// Robot (built-in name or path). Default `heavy-lift-light`.
    pub robot: String,
    /// Timing.
    pub timing: TimingParams,
    /// Start pose.
    pub pose: PoseParams,
    /// The push.
    pub push: PushParams,
    /// Controller.
    pub controller: ControllerParams,
    /// Plant friction.
    pub friction: FrictionParams,
    /// The structural mode of the flexible variants (`enabled` is set per variant).
    pub flexible_mode: FlexibleModeParams,
    /// Contact.
    pub contact: ContactParams,
    /// Payload.
    pub payload: LightPayloadParams,
    /// Contact weights of the lug samples.
    pub contact_weights: ContactWeightParams,
    /// Wing.
    pub wing: FlatWingParams,
    /// Oscillation criterion.
    pub criterion: CriterionParams,
    /// The search.
    pub search: SearchParams,
}

impl StabilityParams {
    /// Checks every field that does not need the robot.
    pub fn validate(&self) -> Result<(), RunError> {
        let t = &self.timing;
        in_range("timing.physics_dt_s", t.physics_dt_s, 1e-6, 0.01)?;
        in_range(
            "timing.control_period_s",
            t.control_period_s,
            t.physics_dt_s,
            0.01,
        )?;
        let r = t.control_period_s / t.physics_dt_s;
        if (r - r.round()).abs() > 1e-9 {
            return Err(invalid(
                "timing.control_period_s",
                "must be a whole multiple of timing.physics_dt_s",
            )
            .into());
        }
        in_range("timing.max_duration_s", t.max_duration_s, 1e-3, 60.0)?;
        in_range("pose.gap_m", self.pose.gap_m, 0.0, 0.05)?;
        in_range("push.start_s", self.push.start_s, 0.1, 5.0)?;
        in_range("push.force_n", self.push.force_n, 1e-9, 1000.0)?;
        in_range("push.ramp_s", self.push.ramp_s, 0.0, 5.0)?;
        let c = &self.controller;
        in_range("controller.user_gain", c.user_gain, 0.0, 100.0)?;
        in_range("controller.other_admittance", c.other_admittance, 0.0, 1e-3)?;
        in_range(
            "controller.rotational_admittance",
            c.rotational_admittance,
            0.0,
            1e-3,
        )?;
        in_range(
            "friction.uncompensated_fraction",
            self.friction.uncompensated_fraction,
            0.0,
            1.0,
        )?;
        self.flexible_mode
            .validate()
            .map_err(|e| invalid("flexible_mode", e.to_string()))?;
        self.contact
            .validate()
            .map_err(|e| invalid("contact", e.to_string()))?;
        self.payload
            .validate()
            .map_err(|e| invalid("payload", e.to_string()))?;
        self.contact_weights.validate()?;
        self.wing
            .validate()
            .map_err(|e| invalid("wing", e.to_string()))?;
        let k = &self.criterion;
        in_range("criterion.settle_s", k.settle_s, 0.0, 10.0)?;
        in_range("criterion.window_s", k.window_s, 0.05, 5.0)?;
        in_range("criterion.windows", k.windows as f64, 2.0, 20.0)?;
        in_range("criterion.limit_cycle_n", k.limit_cycle_n, 1e-9, 1e6)?;
        in_range("criterion.growth_ratio", k.growth_ratio, 1.0, 10.0)?;
        in_range(
            "criterion.growth_floor_n",
            k.growth_floor_n,
            0.0,
            k.limit_cycle_n,
        )?;
        in_range("criterion.quiet_n", k.quiet_n, 0.0, k.growth_floor_n)?;
        in_range("criterion.contact_lost_n", k.contact_lost_n, 0.0, 100.0)?;
        let s = &self.search;
        in_range("search.start", s.start, 1e-12, 1.0)?;
        in_range("search.max", s.max, s.start * (1.0 + 1e-9), 1.0)?;
        in_range("search.ratio", s.ratio, 1.0 + 1e-9, 10.0)?;
        in_range("search.rel_tol", s.rel_tol, 1e-3, 0.5)?;
        Ok(())
    }
}

/// One configuration of plant and controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// The rigid arm (3.1).
    Rigid,
    /// The arm with its structural mode.
    Flexible,
}

impl Variant {
    /// Metric suffix.
    pub fn key(&self) -> &'static str {
        match self {
            Variant::Rigid => "rigid",
            Variant::Flexible => "flexible",
        }
    }

    /// Legend label.
    pub fn label(&self) -> &'static str {
        match self {
            Variant::Rigid => "rigid arm",
            Variant::Flexible => "structural mode",
        }
    }
}

/// The search's result for one variant.
#[derive(Clone, Debug, PartialEq)]
pub struct Search {
    /// Every trial, in the order run.
    pub trials: Vec<Trial>,
    /// Largest stable K_A found, m/(s·N) (None: even the start was unstable).
    pub stable: Option<f64>,
    /// Smallest unstable K_A found (None: stable up to `search.max`).
    pub unstable: Option<f64>,
}

impl Search {
    /// The simulated limit: the geometric mean of the final bracket (None if not bracketed).
    pub fn limit(&self) -> Option<f64> {
        Some((self.stable? * self.unstable?).sqrt())
    }
}

/// Ladder then bisection on log K_A (see the module documentation).
pub fn search(p: &StabilityParams, scene: &Scene) -> Result<Search, RunError> {
    let s = &p.search;
    let mut trials = Vec::new();
    let mut stable = None;
    let mut unstable = None;
    let mut ka = s.start;
    loop {
        let t = run_trial(p, scene, ka)?;
        let bad = t.unstable;
        trials.push(t);
        if bad {
            unstable = Some(ka);
            break;
        }
        stable = Some(ka);
        if ka >= s.max {
            break;
        }
        ka = (ka * s.ratio).min(s.max);
    }
    if let (Some(mut lo), Some(mut hi)) = (stable, unstable) {
        while hi / lo - 1.0 > s.rel_tol {
            let mid = (lo * hi).sqrt();
            let t = run_trial(p, scene, mid)?;
            if t.unstable {
                hi = mid;
            } else {
                lo = mid;
            }
            trials.push(t);
        }
        stable = Some(lo);
        unstable = Some(hi);
    }
    Ok(Search {
        trials,
        stable,
        unstable,
    })
}

fn plant_params(p: &StabilityParams, model: &heavylift_model::Model, v: Variant) -> PlantParams {
    let n = model.dof();
    let mut params = PlantParams::for_model(model);
    params.physics_dt_s = p.timing.physics_dt_s;
    params.gripper = heavylift_sim::Gripper::Rigid;
    params.sensors.seed = p.seed;
    if !p.friction.enabled {
        params.friction = PlantFrictionParams::none(n);
    } else {
        for k in 3..n {
            params.friction.scale[k] = p.friction.uncompensated_fraction;
        }
    }
    params.flexible_mode = FlexibleModeParams {
        enabled: v == Variant::Flexible,
        ..p.flexible_mode
    };
    params
}

fn controller_config(
    p: &StabilityParams,
    model: &heavylift_model::Model,
) -> Result<ControllerConfig, RunError> {
    let mut c = ControllerConfig::for_robot(&model.name).ok_or_else(|| {
        invalid(
            "robot",
            format!("no built-in controller configuration for `{}`", model.name),
        )
    })?;
    c.admittance.rotational = [p.controller.rotational_admittance; 3];
    c.admittance.user_gain = p.controller.user_gain;
    // the plant's joint 4-6 friction is already scaled to what is left uncompensated
    c.compensation.feedforward = false;
    // noise-free sensors (3.1 assumption 2): no dead band, as force-impact
    for db in [&mut c.handle_deadband, &mut c.contact_deadband] {
        db.force.width = 0.0;
        db.force.transition = 0.0;
        db.torque.width = 0.0;
        db.torque.transition = 0.0;
    }
    Ok(c)
}

/// Runs the experiment.
pub fn run(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: StabilityParams = config.typed()?;
    p.validate()?;
    let model = heavylift_model::load(&p.robot).map_err(|e| invalid("robot", e.to_string()))?;
    if p.pose.q_ref.len() != model.dof() || !model.within_limits(&p.pose.q_ref) {
        return Err(invalid("pose.q_ref", "needs one value per joint, within the limits").into());
    }
    let mut out = Outcome::new("admittance-stability");
    for v in [Variant::Rigid, Variant::Flexible] {
        let plant = plant_params(&p, &model, v);
        let config = controller_config(&p, &model)?;
        let scene = build_scene(&p, &model, plant.clone(), config.clone())?;
        let lp = prediction::loop_params(&config, p.timing.control_period_s, 0, Vec::new());
        let pred = prediction::predict(
            &model,
            &p.pose.q_ref,
            scene.normal_base.into(),
            &plant,
            &config,
            None,
            scene.environment,
            &lp,
            p.search.start,
        )?;
        let s = search(&p, &scene)?;
        let axis = (0..3)
            .max_by(|a, b| scene.normal_in_endpoint[*a].abs().total_cmp(&scene.normal_in_endpoint[*b].abs()))
            .unwrap_or(1);
        let mut cfg = config.clone();
        cfg.admittance.translational = [p.controller.other_admittance; 3];
        if let Some(op) = s.trials.first().and_then(|t| t.operating_point.as_ref()) {
            let env = heavylift_tune::reduction::EndpointEnvironment::from_points(&op.contacts);
            let arm = prediction::predict_arm(&model, &op.q, axis, &plant, &cfg, &env, &lp, p.search.start)?;
            out.notes.push(format!("{} arm loop: {} contacts: {:?}", v.label(), op.contacts.len(), arm));
            out.metric(format!("arm_predicted_limit.{}", v.key()), arm.critical_admittance.unwrap_or(f64::NAN));
        }
        let key = v.key();
        let sim = s.limit().unwrap_or(f64::NAN);
        let predicted = pred.analysis.critical_admittance.unwrap_or(f64::NAN);
        out.metric(format!("simulated_limit.{key}"), sim);
        out.metric(format!("predicted_limit.{key}"), predicted);
        out.metric(
            format!("prediction_error_pct.{key}"),
            100.0 * (predicted / sim - 1.0),
        );
        out.metric(format!("trials.{key}"), s.trials.len() as f64);
        out.notes.push(format!(
            "{}: reduction twist {:?} M_R {:.1} kg, M_P {:.1} kg, groups {:?}, chain {:?}, margins {:?}",
            v.label(),
            pred.reduction.twist,
            pred.reduction.robot_mass,
            pred.reduction.payload_mass,
            pred.groups,
            pred.chain,
            pred.analysis.margins
        ));
        for (i, t) in s.trials.iter().enumerate() {
            let mut ser = crate::outcome::Series::new(&format!("force_{key}_{i:02}"), &["time", "normal_force_n"]);
            for (k, f) in t.force_n.iter().enumerate() {
                ser.push(&[(k + 1) as f64 * p.timing.control_period_s, *f]);
            }
            out.series.push(ser);
            out.notes.push(format!(
                "{}: K_A {:.4e}: {} ({}), amplitudes {:?} N, mean force {:.1} N, {:.2} s",
                v.label(),
                t.admittance,
                if t.unstable { "unstable" } else { "stable" },
                t.reason,
                t.amplitudes_n
                    .iter()
                    .map(|a| (a * 1000.0).round() / 1000.0)
                    .collect::<Vec<_>>(),
                t.mean_force_n,
                t.simulated_s
            ));
        }
    }
    Ok(out)
}

/// Debug: the scene of a variant.
pub fn probe_scene(p: &StabilityParams, model: &heavylift_model::Model, v: Variant) -> Scene {
    build_scene(p, model, plant_params(p, model, v), controller_config(p, model).unwrap()).unwrap()
}
