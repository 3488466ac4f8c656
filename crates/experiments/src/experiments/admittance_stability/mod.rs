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
//! window's amplitude exceeds `limit_cycle_n` (an oscillation grown large), when it exceeds
//! `growth_floor_n` and has not decayed below `sustain_ratio` × the previous window's (a
//! growing or sustained oscillation: with 0.9 per 0.5 s window, a decay rate below 0.21 /s,
//! a damping ratio below 0.3 % at the 10-20 Hz of the contact modes — a loop that is
//! unstable in its linear range and held to a limit cycle by the joint friction counts as
//! unstable), or when the contact is lost; *stable* when the amplitude falls below `quiet_n`
//! or has decayed window by window after `windows` windows. A trial stops as soon as it is
//! decided.
//!
//! **Search.** From the thesis's K_A (7.2e-5 m/s/N) up by `ratio` until a trial is unstable,
//! then bisection of log K_A between the last stable and the first unstable trial to
//! `rel_tol`; the simulated limit is the geometric mean of the final bracket.
//!
//! **Variants.** The rigid arm of 3.1; the arm with its first structural mode
//! ([`heavylift_sim::flexible_mode`], 7 Hz, 2 %); that arm with the controller's structural
//! filter on the contact wrench, a low-pass (`filter`) or a notch (`notch`, at the frequency
//! the prediction gives for the mode that goes unstable); that arm without joint friction —
//! the very loop the linear prediction models. Each simulated limit is set beside the
//! prediction of the sampled-data analysis (`heavylift_tune::arm_loop`) of the same
//! configuration, and the frequency the simulation oscillates at beside the frequency of
//! the mode the prediction finds leaving the unit circle.
//!
//! **Findings** (measured, see the report): with the joint friction the structural-mode
//! loop limit-cycles at the predicted mode's frequency (24 Hz simulated, 21.7 predicted) but
//! only at 4× the predicted K_A (the stick-slip friction damps it); without friction the
//! simulated loop goes unstable first in a 13 Hz mode, at half the predicted K_A; with the
//! notch both agree on the limit within 20 % and on a 11-12 Hz mode. Both filters lower the
//! limit, simulated and predicted: their phase lag below the corner destabilises the lower
//! mode.

pub mod prediction;
pub mod trial;

use heavylift_control::config::ControllerConfig;
use heavylift_control::structural_filter::{FilterKind, StructuralFilterParams};
use heavylift_sim::scenes::{FlatWingParams, LightPayloadParams};
use heavylift_sim::{ContactParams, FlexibleModeParams, PlantFrictionParams, PlantParams};
use serde::{Deserialize, Serialize};

use crate::experiments::insertion::params::{in_range, invalid, ContactWeightParams};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ExperimentConfig, Outcome};

use heavylift_tune::sampled::SampledAdmittance;
use trial::{build_scene, run_trial, Scene, Trial};

use crate::outcome::{Plot, Series};
use crate::plot::{Chart, PlotSeries};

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
    /// A window amplitude above `growth_floor_n` and above this factor × the previous
    /// window's is a growing or sustained oscillation (unstable). Range [0.5, 10]. Default
    /// 0.9 (a decay rate below 0.21 /s with 0.5 s windows).
    pub sustain_ratio: f64,
    /// Sustained or growing counts only above this amplitude, N: the joint friction's
    /// stick-slip keeps a wobble of up to ~1 N at every gain, which is not the loop's
    /// instability. Range [0, limit_cycle_n]. Default 5 (1 % of the contact force).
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
    /// Factor between steps until the first unstable trial. Range (1, 10]. Default 3.
    pub ratio: f64,
    /// Highest K_A tried, m/(s·N). Range (start, 1]. Default 1.
    pub max: f64,
    /// Relative width of the final bracket. Range [1e-3, 0.5]. Default 0.1.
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
    /// The structural filter of the filtered variant (`kind` must not be off).
    pub filter: StructuralFilterParams,
    /// The structural filter of the notched variant (`kind` must not be off).
    pub notch: StructuralFilterParams,
    /// Checks.
    pub checks: CheckParams,
}

/// Pass limits of the checks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckParams {
    /// Largest |predicted − simulated| / simulated limit with the structural mode, %.
    /// Default 20 (issue 18).
    pub max_prediction_error_pct: f64,
    /// Smallest simulated limit / the thesis's K_A, rigid arm and structural mode. Default 2
    /// ("the thesis's gains stable with margin").
    pub min_thesis_margin: f64,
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
        in_range("criterion.sustain_ratio", k.sustain_ratio, 0.5, 10.0)?;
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
        if self.filter.kind == FilterKind::Off {
            return Err(invalid(
                "filter.kind",
                "the filtered variant needs `notch` or `low-pass`",
            )
            .into());
        }
        self.filter
            .validate(1.0 / self.timing.control_period_s)
            .map_err(|e| invalid("filter", e.to_string()))?;
        if self.notch.kind == FilterKind::Off {
            return Err(invalid(
                "notch.kind",
                "the notched variant needs `notch` or `low-pass`",
            )
            .into());
        }
        self.notch
            .validate(1.0 / self.timing.control_period_s)
            .map_err(|e| invalid("notch", e.to_string()))?;
        in_range(
            "checks.max_prediction_error_pct",
            self.checks.max_prediction_error_pct,
            0.0,
            1000.0,
        )?;
        in_range(
            "checks.min_thesis_margin",
            self.checks.min_thesis_margin,
            0.0,
            1e6,
        )?;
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
    /// The structural mode and the controller's structural filter (`filter`: the low-pass).
    Filtered,
    /// The structural mode and the controller's second structural filter (`notch`).
    Notched,
    /// The structural mode without joint friction: the very loop the prediction models
    /// (the linear model has no friction).
    FlexibleFrictionless,
}

impl Variant {
    /// All variants, in order.
    pub const ALL: [Variant; 5] = [
        Variant::Rigid,
        Variant::Flexible,
        Variant::Filtered,
        Variant::Notched,
        Variant::FlexibleFrictionless,
    ];

    /// Metric suffix.
    pub fn key(&self) -> &'static str {
        match self {
            Variant::Rigid => "rigid",
            Variant::Flexible => "flexible",
            Variant::Filtered => "filtered",
            Variant::Notched => "notched",
            Variant::FlexibleFrictionless => "flexible_frictionless",
        }
    }

    /// Legend label.
    pub fn label(&self) -> &'static str {
        match self {
            Variant::Rigid => "rigid arm",
            Variant::Flexible => "structural mode",
            Variant::Filtered => "structural mode + low-pass",
            Variant::Notched => "structural mode + notch",
            Variant::FlexibleFrictionless => "structural mode, no joint friction",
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
    if !p.friction.enabled || v == Variant::FlexibleFrictionless {
        params.friction = PlantFrictionParams::none(n);
    } else {
        for k in 3..n {
            params.friction.scale[k] = p.friction.uncompensated_fraction;
        }
    }
    params.flexible_mode = FlexibleModeParams {
        enabled: v != Variant::Rigid,
        ..p.flexible_mode
    };
    params
}

fn controller_config(
    p: &StabilityParams,
    model: &heavylift_model::Model,
    v: Variant,
) -> Result<ControllerConfig, RunError> {
    let mut c = ControllerConfig::for_robot(&model.name).ok_or_else(|| {
        invalid(
            "robot",
            format!("no built-in controller configuration for `{}`", model.name),
        )
    })?;
    c.rate_hz = 1.0 / p.timing.control_period_s;
    c.admittance.translational = [p.controller.other_admittance; 3];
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
    if v == Variant::Filtered {
        c.structural_filter = p.filter;
    }
    if v == Variant::Notched {
        c.structural_filter = p.notch;
    }
    Ok(c)
}

/// What one variant gave.
struct VariantResult {
    search: Search,
    predicted: SampledAdmittance,
}

/// The search and the prediction of one variant.
fn run_variant(
    p: &StabilityParams,
    model: &heavylift_model::Model,
    v: Variant,
) -> Result<VariantResult, RunError> {
    let plant = plant_params(p, model, v);
    let cfg = controller_config(p, model, v)?;
    let scene = build_scene(p, model, plant.clone(), cfg.clone())?;
    let s = search(p, &scene)?;
    let op = s
        .trials
        .first()
        .filter(|t| !t.unstable)
        .and_then(|t| t.operating_point.as_ref())
        .ok_or_else(|| {
            RunError::Failed(format!(
                "{}: the thesis-gain trial is unstable or has no contact: no operating point to linearise at",
                v.label()
            ))
        })?;
    // the analysed channel: the endpoint axis of the wing normal, the others as run
    let mut lin = cfg;
    lin.admittance.translational[scene.normal_axis] = p.search.start;
    let predicted =
        prediction::predict(model, op, scene.normal_axis, &plant, &lin, p.search.start)?;
    Ok(VariantResult {
        search: s,
        predicted,
    })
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
    // the variants are independent: one thread each (deterministic: nothing is shared but
    // the parameters and the robot)
    let results: Vec<Result<(Variant, VariantResult), RunError>> = std::thread::scope(|sc| {
        let handles: Vec<_> = Variant::ALL
            .iter()
            .map(|v| {
                let (p, model) = (&p, &model);
                sc.spawn(move || run_variant(p, model, *v).map(|r| (*v, r)))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(RunError::Failed("a variant's thread panicked".into())))
            })
            .collect()
    });
    let results = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    crate::progress::report(1.0);
    report(&p, &results, &mut out);
    Ok(out)
}

fn report(p: &StabilityParams, results: &[(Variant, VariantResult)], out: &mut Outcome) {
    let thesis = p.search.start;
    let mut chart = Chart {
        title: "Contact-force oscillation against the contact admittance (dashed: limits)".into(),
        x_label: "log10 K_A along the wing normal (K_A in m/(s·N))".into(),
        y_label: "oscillation amplitude of the last window, N".into(),
        ..Chart::default()
    };
    for (v, r) in results {
        let key = v.key();
        let s = &r.search;
        let sim = s.limit().unwrap_or(f64::NAN);
        let pred = r.predicted.critical_admittance.unwrap_or(f64::NAN);
        let m = &r.predicted.margins;
        out.metric(format!("simulated_limit.{key}"), sim, "m/(s·N)");
        out.metric(format!("predicted_limit.{key}"), pred, "m/(s·N)");
        out.metric(
            format!("prediction_error_pct.{key}"),
            100.0 * (pred / sim - 1.0),
            "%",
        );
        out.metric(
            format!("simulated_thesis_margin.{key}"),
            s.stable.unwrap_or(f64::NAN) / thesis,
            "1",
        );
        out.metric(
            format!("predicted_gain_margin.{key}"),
            m.gain_margin.unwrap_or(f64::NAN),
            "1",
        );
        out.metric(
            format!("predicted_phase_margin_deg.{key}"),
            m.phase_margin_deg.unwrap_or(f64::NAN),
            "deg",
        );
        out.metric(
            format!("predicted_crossover_hz.{key}"),
            m.phase_crossover_hz.unwrap_or(f64::NAN),
            "Hz",
        );
        out.metric(format!("trials.{key}"), s.trials.len() as f64, "count");
        // the frequency the loop oscillates at: the bracket's unstable trial, and the mode the
        // prediction finds leaving the unit circle
        let sim_hz = s
            .trials
            .iter()
            .find(|t| Some(t.admittance) == s.unstable)
            .map_or(f64::NAN, |t| t.frequency_hz);
        out.metric(format!("simulated_oscillation_hz.{key}"), sim_hz, "Hz");
        out.metric(
            format!("predicted_oscillation_hz.{key}"),
            r.predicted.unstable_mode_hz.unwrap_or(f64::NAN),
            "Hz",
        );
        out.metric(
            format!("largest_stable_admittance.{key}"),
            s.stable.unwrap_or(f64::NAN),
            "m/(s·N)",
        );
        // no unstable trial up to search.max: the simulated limit is above it (NaN)
        out.flag(format!("stable_to_search_max.{key}"), s.unstable.is_none());
        out.flag(
            format!("thesis_gain_stable.{key}"),
            s.trials.first().is_some_and(|t| !t.unstable),
        );
        let pts = s
            .trials
            .iter()
            .map(|t| (t.admittance.log10(), t.last_amplitude_n()))
            .collect();
        chart.series.push(PlotSeries::points(v.label(), pts));
        // a limit not found (stable to search.max) is not drawn
        for (what, x) in [("simulated", sim), ("predicted", pred)] {
            if x.is_finite() {
                chart
                    .vlines
                    .push((format!("{} {what}", v.label()), x.log10()));
            }
        }
        for t in &s.trials {
            out.notes.push(format!(
                "{}: K_A {:.4e} m/(s·N): {} ({}), last window at {:.1} Hz, window amplitudes {:?} N",
                v.label(),
                t.admittance,
                if t.unstable { "unstable" } else { "stable" },
                t.reason,
                t.frequency_hz,
                t.amplitudes_n
                    .iter()
                    .map(|a| (a * 100.0).round() / 100.0)
                    .collect::<Vec<_>>(),
            ));
        }
        if let Some(t) = s.trials.iter().rev().find(|t| t.unstable) {
            let mut ser = Series::new(&format!("force_unstable_{key}"), &["t_s", "normal_force_n"]);
            for (k, f) in t.force_n.iter().enumerate() {
                ser.push(&[(k + 1) as f64 * p.timing.control_period_s, *f]);
            }
            out.series.push(ser);
        }
    }
    chart.vlines.push(("thesis K_A".into(), thesis.log10()));
    out.plots.push(Plot {
        file: "admittance_stability.svg".into(),
        caption: "Oscillation amplitude of the contact force against K_A, with the simulated and predicted limits (issue 18)".into(),
        svg: crate::plot::render(&chart),
    });
    // with the joint friction (the realistic plant) and without it (the loop the prediction
    // models)
    for key in ["flexible", "flexible_frictionless"] {
        let m = format!("prediction_error_pct.{key}");
        out.check(&m, "<=", p.checks.max_prediction_error_pct);
        out.check(&m, ">=", -p.checks.max_prediction_error_pct);
    }
    for key in ["rigid", "flexible"] {
        out.check_flag(&format!("thesis_gain_stable.{key}"), true);
        out.check(
            &format!("simulated_thesis_margin.{key}"),
            ">=",
            p.checks.min_thesis_margin,
        );
    }
    let lim = |k: &str| {
        out.metrics
            .get(k)
            .and_then(|m| m.as_f64())
            .unwrap_or(f64::NAN)
    };
    let (sx, px) = (
        lim("simulated_limit.flexible"),
        lim("predicted_limit.flexible"),
    );
    let effects: Vec<(&str, f64, f64)> = ["filtered", "notched"]
        .iter()
        .map(|key| {
            (
                *key,
                lim(&format!("simulated_limit.{key}")) / sx,
                lim(&format!("predicted_limit.{key}")) / px,
            )
        })
        .collect();
    // each filter's effect: the prediction must get its direction right
    for (key, rs, rp) in effects {
        out.metric(format!("filter_effect_simulated.{key}"), rs, "1");
        out.metric(format!("filter_effect_predicted.{key}"), rp, "1");
        out.check_custom(
            &format!("the prediction gets the direction of the {key} variant's effect on the limit right (simulated ratio to the unfiltered limit, predicted on the same side of 1)"),
            rs,
            "same side of 1 as",
            rp,
            (rs - 1.0) * (rp - 1.0) > 0.0,
        );
    }
    out.notes.push(format!(
        "limits are K_A along the wing normal (endpoint axis); the two in-plane axes keep {:.1e} m/(s·N) and the rotations {:.1e} rad/(s·N·m); prediction: heavylift_tune::arm_loop linearised at the end of the thesis-gain trial (joint positions, active contact points); plant with the thesis's joint friction (the linear model has none: friction only damps)",
        p.controller.other_admittance, p.controller.rotational_admittance
    ));
}
