//! `friction-extraction` (thesis 3.2.2, Tables 2-4, Figures 21-24, 88; issue 5): the
//! observers' recorded friction estimates of the compensated representative task and a wrist
//! training motion, cropped and fitted to eq. 2.19 through the controller's own refit path,
//! evaluated against the plant's true friction; and a drift run refitted on its last window.
//!
//! # Pipeline
//! 1. **Record**: the compensated run of [`representative_task`] (its
//!    [`representative_task::simulate_run`]; no second task or controller here) with the
//!    TOML's `[training]` segments appended after point F. The controller's recorders hold
//!    `(t, q, q̇, â, τ_motor)` of joints 4-6 at 1 kHz for the last 60 s — with the default
//!    training, exactly the training motion.
//! 2. **Crop and fit** through the controller ([`Controller::refit_job`] →
//!    [`heavylift_control::RefitJob::run`] → [`Controller::install_refit`], the path
//!    [`Controller::service_refit`] takes on entering insertion mode): the neutral
//!    `start_alphas` are installed as the law in use, the job gets the 3.2.2 cropping and the
//!    TOML's fit settings, and the law it installs is the one evaluated.
//! 3. **Evaluate** against the true law (the plant's Table 24 law times the task's
//!    `plant.friction_scale`: `α1` unchanged, `α2..α4` scaled):
//!    [`heavylift_identify::point_errors`] at the fitted points (Table 3) and
//!    [`heavylift_identify::range_error`] over velocity `±v_limit` × motor torque
//!    `±1.5·max|τ_m|` (Table 4, Figures 22-24), raw and with the 0.94 gain. The torque side
//!    of that range is set by the recorded data (the training raises it).
//! 4. **Drift**: the recorded run again with the plant's joint 4-6 friction scale
//!    `s·(1 + d·t)`, `d = increase / duration`; refit (started from step 2's law) on the last
//!    `window_s` of the recorders and compare with the true law at the end of the run, and
//!    the step-2 law left in place ("stale") likewise.
//!
//! # Why a training motion, and why slow
//! Figure 17 is lost; in the reconstructed task (`representative-task.toml`) joints 4 and 5
//! barely move (joint 5 within 21-30°, ≤ 0.05 rad/s), so fitting the task alone extrapolates
//! them over the whole expected range (joint 5: −86 % / +50 %, joint 4 over-compensated by
//! +127 % with the gain). 3.2.2 names the remedy — the fit depends on "the richness of the
//! trajectory", and in practice the data "would encompass several cycles of the
//! manipulator" — so the recorded run appends explicit training segments (documented as such
//! in the TOML) instead of changing the shared task and its Figure 20 metric: joints 4-6
//! swept together through their ranges in both directions, through several loads (joint 5
//! turning the payload sideways loads joint 4 from −700 to −2900 N·m; joint 4 near its upper
//! limit is the low-load pose; joint 6's roll takes its gravity torque through zero).
//!
//! The sweeps are slow (19 s segments, peaks 0.12-0.33 rad/s) on purpose. The
//! Friedland-Park error decays at the rate `2k|q̇|` (`k` = 80, 40, 100, Table 14), so in
//! every minimum-jerk deceleration the estimate lags the falling friction by roughly
//! `α1/(k·T·(1 − τ))` of it (`T` the segment's duration, `τ` its phase): short, fast sweeps
//! (6-14 s reaching 0.3-0.56 rad/s, tried) bias `α1` low and `α2` high and over-compensate by
//! +13 … +35 % over the range. Above the recorded speeds the velocity range (to 0.5 rad/s) is
//! extrapolation by the fitted law.
//!
//! A refit estimates the friction *averaged over its window*: under a linear drift it lags
//! the end-of-run friction by about `d·window/2` (≈ 8 % of the initial friction for the
//! defaults), which shows as under-compensation in `drift_range_error_pct_min` — the safe
//! side (2.3.2).
//!
//! The heat maps of Figures 22-24 are drawn here with plotters (the shared `Chart` draws
//! lines and points only).

use heavylift_control::{Controller, RefitOutcome, RefitTrigger};
use heavylift_identify::{
    point_errors, range_error, CropConfig, MotorTorqueFitConfig, RangeError, RangeSpec, Refit,
    RefitConfig, Sample, Weighting,
};
use heavylift_model::friction::{FrictionLaw, MotorTorqueFriction};
use heavylift_model::Model;
use heavylift_sim::PlantParams;
use plotters::prelude::*;
use serde::Deserialize;

use super::representative_task::{self, Segment};
use crate::plot::{render, Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../experiments/friction-extraction.toml");

/// Units of the motor-torque friction law's `[α1, α2, α3, α4]` (thesis eq. 3.6, Table 2).
const ALPHA_UNITS: [&str; 4] = ["s/rad", "in·lbf", "1", "1/(in·lbf)"];

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "friction-extraction",
    section: "3.2.2",
    title: "Friction model extraction from the observers of the representative task (Tables 2-4, Figures 21-24)",
    toml: TOML,
    run,
};

/// The observed joints (0-based: joints 4, 5, 6).
pub const JOINTS: [usize; 3] = [3, 4, 5];

/// Cropping (3.2.2).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CropCfg {
    /// Resampling rate, Hz.
    pub rate_hz: f64,
    /// |q̇| thresholds of joints 4, 5, 6, rad/s.
    pub velocity_threshold_rad_s: [f64; 3],
    /// Learning transient dropped after a start or reversal, s.
    pub transient_s: f64,
}

/// Fit settings.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitCfg {
    /// Residual weighting.
    pub weighting: Weighting,
    /// Fewest points accepted.
    pub min_points: usize,
    /// Lower bounds of α1..α4.
    pub lower: [f64; 4],
    /// Upper bounds of α1..α4.
    pub upper: [f64; 4],
}

/// Where the velocity range of the evaluation grid comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VelocityRange {
    /// `±velocity_factor × max |q̇|` of the joint's recording.
    Recorded,
    /// `±` the joint's velocity limit of the robot file.
    Limit,
}

/// Evaluation grid.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeCfg {
    /// Velocity range source.
    pub velocity: VelocityRange,
    /// Velocity range factor on the largest recorded |q̇| (`velocity = "recorded"`).
    pub velocity_factor: f64,
    /// Torque range factor on the largest recorded |τ_m|.
    pub torque_factor: f64,
    /// Velocity grid points.
    pub n_velocity: usize,
    /// Torque grid points.
    pub n_torque: usize,
    /// Speeds below this are excluded, rad/s.
    pub min_abs_velocity_rad_s: f64,
}

/// Feed-forward compensation.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompensationCfg {
    /// Gain on the fitted model.
    pub gain: f64,
}

/// The drift run.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriftCfg {
    /// Relative rise of the friction over the run.
    pub increase: f64,
    /// Run the task there and back.
    pub round_trip: bool,
    /// Refit window, s.
    pub window_s: f64,
}

/// The training motion appended to the representative task (module doc).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainingCfg {
    /// Append the segments.
    pub enabled: bool,
    /// Hold after the last segment, s.
    pub hold_s: f64,
    /// The segments (representative-task's schema, task time).
    pub segments: Vec<Segment>,
}

/// Check limits.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChecksCfg {
    /// Least accepted `range_error_pct_min`, %.
    pub min_range_error_pct: f64,
    /// Largest accepted `ff_range_error_pct_max`, %.
    pub max_ff_over_pct: f64,
}

/// Every parameter (see the TOML for units, ranges and defaults).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Seed handed to the task.
    pub seed: u64,
    /// `key=value` overrides of the representative task's configuration.
    pub task_overrides: Vec<String>,
    /// The training segments appended to the task.
    pub training: TrainingCfg,
    /// Start of the first fit.
    pub start_alphas: [f64; 4],
    /// Cropping.
    pub crop: CropCfg,
    /// Fit.
    pub fit: FitCfg,
    /// Evaluation grid.
    pub range: RangeCfg,
    /// Compensation.
    pub compensation: CompensationCfg,
    /// Drift run.
    pub drift: DriftCfg,
    /// Checks.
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

impl Params {
    /// The refit configuration of joint `k` (0, 1, 2 for joints 4, 5, 6), window `window_s`
    /// (0: the whole recording).
    pub fn refit_config(&self, k: usize, window_s: f64) -> RefitConfig {
        let thr = self
            .crop
            .velocity_threshold_rad_s
            .get(k)
            .copied()
            .unwrap_or(0.005);
        let mut motor = MotorTorqueFitConfig {
            lower: self.fit.lower,
            upper: self.fit.upper,
            ..MotorTorqueFitConfig::default()
        };
        motor.fit.weighting = self.fit.weighting;
        motor.fit.min_points = self.fit.min_points;
        RefitConfig {
            window_s,
            crop: CropConfig {
                rate_hz: self.crop.rate_hz,
                transient_s: self.crop.transient_s,
                ..CropConfig::with_threshold(thr)
            },
            motor_torque: motor,
            ..RefitConfig::default()
        }
    }

    /// The evaluation grid over `±v_max` (rad/s) and the torques of recording `rec`.
    pub fn range_spec(&self, rec: &[Sample], v_max: f64) -> RangeSpec {
        RangeSpec {
            n_velocity: self.range.n_velocity,
            n_torque: self.range.n_torque,
            min_abs_velocity: self.range.min_abs_velocity_rad_s,
            ..RangeSpec::from_samples(rec, -v_max, v_max, self.range.torque_factor)
        }
    }

    /// The start law of the first fit.
    pub fn start_law(&self) -> MotorTorqueFriction {
        let a = self.start_alphas;
        MotorTorqueFriction::new(a[0], a[1], a[2], a[3])
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (k, v) in self.crop.velocity_threshold_rad_s.iter().enumerate() {
            in_range(&format!("crop.velocity_threshold_rad_s[{k}]"), *v, 0.0, 1.0)?;
        }
        in_range("crop.rate_hz", self.crop.rate_hz, 1e-3, 1000.0)?;
        in_range("crop.transient_s", self.crop.transient_s, 0.0, 30.0)?;
        if self.fit.min_points < 5 {
            return Err(invalid("fit.min_points", "must be >= 5"));
        }
        in_range("range.torque_factor", self.range.torque_factor, 1e-3, 100.0)?;
        in_range(
            "range.velocity_factor",
            self.range.velocity_factor,
            1e-3,
            100.0,
        )?;
        for (key, n) in [
            ("range.n_velocity", self.range.n_velocity),
            ("range.n_torque", self.range.n_torque),
        ] {
            if !(2..=1000).contains(&n) {
                return Err(invalid(key, format!("{n} is outside [2, 1000]")));
            }
        }
        in_range(
            "range.min_abs_velocity_rad_s",
            self.range.min_abs_velocity_rad_s,
            0.0,
            1.0,
        )?;
        if !(self.compensation.gain > 0.0 && self.compensation.gain <= 1.0) {
            return Err(invalid(
                "compensation.gain",
                format!("{} is outside (0, 1]", self.compensation.gain),
            ));
        }
        in_range("drift.increase", self.drift.increase, 0.0, 2.0)?;
        in_range("drift.window_s", self.drift.window_s, 1e-3, 1e4)?;
        in_range("training.hold_s", self.training.hold_s, 0.0, 10.0)?;
        in_range(
            "checks.min_range_error_pct",
            self.checks.min_range_error_pct,
            -100.0,
            0.0,
        )?;
        in_range(
            "checks.max_ff_over_pct",
            self.checks.max_ff_over_pct,
            0.0,
            100.0,
        )?;
        // Bounds and start: the fitter's own validation, reported under our keys.
        let cfg = self.refit_config(0, 0.0);
        cfg.validate().map_err(|e| invalid("fit", e))?;
        let start = self.start_law();
        start.validate().map_err(|e| invalid("start_alphas", e))?;
        for k in 0..4 {
            let a = self.start_alphas[k];
            if !(a >= self.fit.lower[k] && a <= self.fit.upper[k]) {
                return Err(invalid(
                    &format!("start_alphas[{k}]"),
                    format!("{a} is outside the fit bounds"),
                ));
            }
        }
        Ok(())
    }
}

/// The representative task's parameters with `seed` and the overrides applied.
pub fn task_params(p: &Params) -> Result<representative_task::Params, ConfigError> {
    let mut cfg =
        ExperimentConfig::parse(representative_task::ENTRY.name, representative_task::TOML)?;
    cfg.set(&format!("seed={}", p.seed))
        .map_err(|e| invalid("seed", e))?;
    for o in &p.task_overrides {
        cfg.set(o).map_err(|e| invalid("task_overrides", e))?;
    }
    let mut task: representative_task::Params =
        cfg.typed().map_err(|e| invalid("task_overrides", e))?;
    if p.training.enabled {
        for (i, s) in p.training.segments.iter().enumerate() {
            task.segments.insert(format!("training_{i}"), *s);
        }
        let end = p
            .training
            .segments
            .iter()
            .map(|s| s.end_s)
            .fold(f64::NEG_INFINITY, f64::max);
        if end.is_finite() {
            task.duration_s = task.duration_s.max(end + p.training.hold_s);
        }
    }
    let model = heavylift_model::load(&task.robot).map_err(|e| invalid("task_overrides", e))?;
    // The task's own checks (overlaps, limits, at most 120 s), named under our keys.
    task.validate(&model)
        .map_err(|e| invalid("training.segments", e))?;
    Ok(task)
}

/// The task there and back: the return trip mirrors the segments about the end of the last
/// one, shifted to start at `duration_s`, with negated displacements (the minimum-jerk
/// profile is symmetric in time, so the desired motion retraces its path back to point A).
/// The duration doubles.
pub fn round_trip(task: &representative_task::Params) -> representative_task::Params {
    let mut out = task.clone();
    let last_end = task.segments.values().map(|s| s.end_s).fold(0.0, f64::max);
    let d = task.duration_s;
    for (name, s) in &task.segments {
        out.segments.insert(
            format!("return_{name}"),
            Segment {
                mode: s.mode,
                start_s: d + (last_end - s.end_s),
                end_s: d + (last_end - s.start_s),
                displacement: s.displacement.map(|v| -v),
            },
        );
    }
    out.duration_s = 2.0 * d;
    out
}

/// The plant's law of actuator `joint` times `scale` (α2..α4 scale the load polynomial; α1 is
/// unchanged), or an error when it is not eq. 2.19.
fn scaled_law(
    base: &PlantParams,
    joint: usize,
    scale: f64,
) -> Result<MotorTorqueFriction, RunError> {
    match base.friction.laws.get(joint) {
        Some(FrictionLaw::MotorTorque(m)) => {
            let mut l = *m;
            l.alpha2 *= scale;
            l.alpha3 *= scale;
            l.alpha4 *= scale;
            Ok(l)
        }
        other => Err(RunError::Failed(format!(
            "joint {}: the plant's friction law is {other:?}, not eq. 2.19",
            joint + 1
        ))),
    }
}

/// The recorder of `joint` as fitter samples, oldest first.
fn recording(c: &Controller, joint: usize) -> Result<Vec<Sample>, RunError> {
    let r = c
        .recorder(joint)
        .ok_or_else(|| RunError::Failed(format!("joint {} has no observer recorder", joint + 1)))?;
    Ok(r.iter().map(|s| Sample::from(*s)).collect())
}

/// Refits joints 4-6 through the controller's own refit path — the one
/// [`Controller::service_refit`] takes on entering insertion mode: `start[k]` is installed as
/// the law in use (so the fit starts from it and keeps it where the data cannot determine a
/// law), the job is taken with this experiment's refit settings (crop, bounds, weighting,
/// `window_s`), run, and its outcome installed.
fn controller_refit(
    c: &mut Controller,
    p: &Params,
    start: [MotorTorqueFriction; 3],
    window_s: f64,
) -> Result<RefitOutcome, RunError> {
    for (k, &j) in JOINTS.iter().enumerate() {
        c.set_feedforward(j, FrictionLaw::MotorTorque(start[k]), p.compensation.gain)
            .map_err(|e| RunError::Failed(format!("joint {}: {e}", j + 1)))?;
    }
    let mut job = c.refit_job(RefitTrigger::OnDemand);
    for jj in &mut job.joints {
        if let Some(k) = JOINTS.iter().position(|&j| j == jj.joint) {
            jj.config = p.refit_config(k, window_s);
        }
    }
    Ok(c.install_refit(job.run()).clone())
}

/// Joint `j`'s refit of `out` and the law installed on `c` (eq. 2.19), or an error.
fn installed(
    out: &RefitOutcome,
    c: &Controller,
    j: usize,
) -> Result<(Refit, MotorTorqueFriction), RunError> {
    let fail = |e: String| RunError::Failed(format!("joint {}: {e}", j + 1));
    let jr = out
        .joint(j)
        .ok_or_else(|| fail("not part of the controller's refit".into()))?;
    let fit = jr.result.clone().map_err(|e| fail(e.to_string()))?;
    let law = c
        .feedforward(j)
        .and_then(|f| alphas_of(&f.law))
        .ok_or_else(|| fail("the installed law is not eq. 2.19".into()))?;
    Ok((fit, law))
}

/// Joint `j`'s evaluation grid (the configured velocity range, `v_limit` its velocity limit)
/// and the range-error maps of `law` against `truth`, raw and with the compensation gain.
fn range_maps(
    p: &Params,
    rec: &[Sample],
    law: &MotorTorqueFriction,
    truth: &MotorTorqueFriction,
    v_limit: f64,
    j: usize,
) -> Result<(RangeSpec, RangeError, RangeError), RunError> {
    let v_rec = rec.iter().map(|s| s.qd.abs()).fold(0.0, f64::max);
    let v_max = match p.range.velocity {
        VelocityRange::Recorded => p.range.velocity_factor * v_rec,
        VelocityRange::Limit => v_limit,
    };
    let spec = p.range_spec(rec, v_max);
    let fitted_law = FrictionLaw::MotorTorque(*law);
    let true_law = FrictionLaw::MotorTorque(*truth);
    let err = |e| RunError::Failed(format!("joint {} range: {e}", j + 1));
    let map = range_error(&fitted_law, &true_law, &spec, 1.0).map_err(err)?;
    let ff_map = range_error(&fitted_law, &true_law, &spec, p.compensation.gain).map_err(err)?;
    Ok((spec, map, ff_map))
}

/// One joint's extraction summary ([`evaluate_extraction`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointExtraction {
    /// The joint (0-based: 3, 4, 5).
    pub joint: usize,
    /// The fit was made (false: the previous law was kept; the errors are NaN).
    pub fitted: bool,
    /// Most negative range error (under-compensation) of the raw fitted model, %.
    pub range_error_pct_min: f64,
    /// Most positive range error of the raw model, %.
    pub range_error_pct_max: f64,
    /// Mean range error of the raw model, %.
    pub range_error_pct_mean: f64,
    /// Most positive range error with the compensation gain (over-compensation), %.
    pub ff_range_error_pct_max: f64,
}

/// The extraction of a recorded run, as the experiment makes it (module doc, steps 2-3):
/// refit joints 4-6 through `controller`'s refit path from the neutral start law, and evaluate
/// each installed law against the plant's true law times `friction_scale[j]` over the
/// expected range. For experiments built on this one (payload identification, disturbance
/// study).
pub fn evaluate_extraction(
    p: &Params,
    controller: &mut Controller,
    model: &Model,
    friction_scale: &[f64],
) -> Result<Vec<JointExtraction>, RunError> {
    let plant_base = PlantParams::for_model(model);
    let out = controller_refit(controller, p, [p.start_law(); 3], 0.0)?;
    let mut res = Vec::with_capacity(JOINTS.len());
    for &j in JOINTS.iter() {
        let rec = recording(controller, j)?;
        let truth = scaled_law(
            &plant_base,
            j,
            friction_scale.get(j).copied().unwrap_or(1.0),
        )?;
        let (fit, law) = installed(&out, controller, j)?;
        let (_, map, ff_map) =
            range_maps(p, &rec, &law, &truth, model.joints[j].velocity_limit, j)?;
        let ok = |v: f64| if fit.fitted { v } else { f64::NAN };
        res.push(JointExtraction {
            joint: j,
            fitted: fit.fitted,
            range_error_pct_min: ok(map.min),
            range_error_pct_max: ok(map.max),
            range_error_pct_mean: ok(map.mean),
            ff_range_error_pct_max: ok(ff_map.max),
        });
    }
    Ok(res)
}

/// `|law|` at a sample's inputs (velocity, motor torque).
fn mag(law: &MotorTorqueFriction, s: &Sample) -> f64 {
    law.magnitude(s.qd, s.tau_motor)
}

fn alphas_of(l: &FrictionLaw) -> Option<MotorTorqueFriction> {
    match l {
        FrictionLaw::MotorTorque(m) => Some(*m),
        _ => None,
    }
}

/// One joint's extraction.
struct JointResult {
    joint: usize,
    truth: MotorTorqueFriction,
    fit: Refit,
    law: MotorTorqueFriction,
    map: RangeError,
    ff_map: RangeError,
    spec: RangeSpec,
}

/// Signed heat map of a range-error map (Figures 22-24), with the fitted points overlaid.
fn heatmap_svg(title: &str, map: &RangeError, points: &[(f64, f64)]) -> String {
    let mut svg = String::new();
    let result = (|| -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let (main, bar) = root.split_horizontally(790);
        let (v, t) = (&map.velocities, &map.torques);
        let (v0, v1) = (
            *v.first().ok_or("empty grid")?,
            *v.last().ok_or("empty grid")?,
        );
        let (t0, t1) = (
            *t.first().ok_or("empty grid")?,
            *t.last().ok_or("empty grid")?,
        );
        // Symmetric colour scale, at least ±1 %.
        let lim = map.min.abs().max(map.max.abs()).max(1.0);
        let colour = |e: f64| -> RGBColor {
            let x = (e / lim).clamp(-1.0, 1.0);
            let w = |a: f64| (255.0 * (1.0 - a)) as u8;
            if x < 0.0 {
                // white → blue (under-compensation)
                RGBColor(w(-x * 0.85), w(-x * 0.55), 255 - (40.0 * -x) as u8)
            } else {
                // white → red (over-compensation)
                RGBColor(255 - (40.0 * x) as u8, w(x * 0.75), w(x * 0.85))
            }
        };
        let mut c = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(v0..v1, t0..t1)?;
        c.configure_mesh()
            .x_desc("joint velocity q̇ (rad/s)")
            .y_desc("motor torque τ_motor (N·m)")
            .disable_mesh()
            .draw()?;
        let half = |a: &[f64], i: usize| -> (f64, f64) {
            let lo = if i == 0 {
                a[0]
            } else {
                0.5 * (a[i - 1] + a[i])
            };
            let hi = if i + 1 == a.len() {
                a[i]
            } else {
                0.5 * (a[i] + a[i + 1])
            };
            (lo, hi)
        };
        let mut cells = Vec::new();
        for (i, row) in map.error_pct.iter().enumerate() {
            for (j, e) in row.iter().enumerate() {
                let (x0, x1) = half(v, i);
                let (y0, y1) = half(t, j);
                let fill = match e {
                    Some(e) => colour(*e),
                    None => RGBColor(200, 200, 200),
                };
                cells.push(Rectangle::new([(x0, y0), (x1, y1)], fill.filled()));
            }
        }
        c.draw_series(cells)?;
        c.draw_series(
            points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|p| Circle::new(*p, 1, BLACK.filled())),
        )?
        .label("fitted points")
        .legend(|(x, y)| Circle::new((x + 9, y), 3, BLACK.filled()));
        c.draw_series([
            Cross::new(map.min_at, 6, RGBColor(0, 0, 120).stroke_width(2)),
            Cross::new(map.max_at, 6, RGBColor(140, 0, 0).stroke_width(2)),
        ])?
        .label(format!("min {:.1} % / max {:.1} % (×)", map.min, map.max))
        .legend(|(x, y)| Cross::new((x + 9, y), 4, BLACK.stroke_width(2)));
        c.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
        // Colour bar.
        let mut b = ChartBuilder::on(&bar)
            .margin_top(40)
            .margin_bottom(57)
            .margin_right(8)
            .y_label_area_size(50)
            .caption("error %", ("sans-serif", 14))
            .build_cartesian_2d(0.0..1.0, -lim..lim)?;
        b.configure_mesh()
            .disable_x_axis()
            .disable_mesh()
            .y_labels(9)
            .y_label_style(("sans-serif", 12))
            .y_label_formatter(&|v| format!("{v:.0}"))
            .draw()?;
        let n = 100;
        b.draw_series((0..n).map(|k| {
            let y0 = -lim + 2.0 * lim * k as f64 / n as f64;
            let y1 = -lim + 2.0 * lim * (k + 1) as f64 / n as f64;
            Rectangle::new([(0.0, y0), (1.0, y1)], colour(0.5 * (y0 + y1)).filled())
        }))?;
        root.present()?;
        Ok(())
    })();
    match result {
        Ok(()) => svg,
        Err(e) => format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"900\" height=\"60\"><text x=\"10\" y=\"30\">plot failed: {}</text></svg>",
            e.to_string().replace('<', "&lt;")
        ),
    }
}

/// The range map as CSV rows (velocity, torque, error or NaN).
fn map_series(name: &str, map: &RangeError) -> Series {
    let mut s = Series::new(name, &["velocity_rad_s", "motor_torque_nm", "error_pct"]);
    for (i, row) in map.error_pct.iter().enumerate() {
        for (j, e) in row.iter().enumerate() {
            s.push(&[map.velocities[i], map.torques[j], e.unwrap_or(f64::NAN)]);
        }
    }
    s
}

/// Runs the experiment.
pub fn run(cfg: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = cfg.typed()?;
    p.validate()?;
    let gripper = cfg.gripper()?;
    let task = task_params(&p)?;
    let model: Model =
        heavylift_model::load(&task.robot).map_err(|e| invalid("task_overrides", e))?;
    if model.dof() != 6 {
        return Err(invalid("task_overrides", "needs the 6-joint heavy-lift robot").into());
    }
    let plant_base = PlantParams::for_model(&model);
    let scale: Vec<f64> = task.plant.friction_scale.clone();
    let gain = p.compensation.gain;

    // 1. The compensated representative task.
    let drift_task = if p.drift.round_trip {
        round_trip(&task)
    } else {
        task.clone()
    };
    drift_task
        .validate(&model)
        .map_err(|e| invalid("drift.round_trip", e))?;
    let share = task.duration_s / (task.duration_s + drift_task.duration_s);
    let mut controller = representative_task::simulate_run(
        &task,
        task.runs.compensated,
        &|pp: &mut PlantParams| pp.gripper = gripper,
        (0.0, share),
    )?;

    // 2-3. Crop, fit (the controller's refit path), evaluate.
    let mut out = Outcome::new("friction-extraction");
    let first = controller_refit(&mut controller, &p, [p.start_law(); 3], 0.0)?;
    let mut results = Vec::with_capacity(3);
    for &j in JOINTS.iter() {
        let name = format!("j{}", j + 1);
        let rec = recording(&controller, j)?;
        let truth = scaled_law(&plant_base, j, scale.get(j).copied().unwrap_or(1.0))?;
        let (fit, law) = installed(&first, &controller, j)?;
        if !fit.fitted {
            out.notes.push(format!(
                "joint {}: not fitted ({}); its metrics are NaN",
                j + 1,
                fit.reasons.join("; ")
            ));
        }
        let v_limit = model.joints[j].velocity_limit;
        let v_rec = rec.iter().map(|s| s.qd.abs()).fold(0.0, f64::max);
        let grid = |v: f64| p.range_spec(&rec, v);
        let (spec, map, ff_map) = range_maps(&p, &rec, &law, &truth, v_limit, j)?;
        let v_max = spec.velocity_max;
        let fitted_law = FrictionLaw::MotorTorque(law);
        let true_law = FrictionLaw::MotorTorque(truth);
        let pts = point_errors(&fitted_law, &true_law, &fit.samples, 1.0);
        let ok = |v: f64| if fit.fitted { v } else { f64::NAN };
        let a = law.alphas();
        let ta = truth.alphas();
        for i in 0..4 {
            out.metric(format!("alpha{}.{name}", i + 1), ok(a[i]), ALPHA_UNITS[i]);
            out.metric(format!("true_alpha{}.{name}", i + 1), ta[i], ALPHA_UNITS[i]);
        }
        out.metric(format!("fit_error_pct_mean.{name}"), ok(pts.pct_mean), "%");
        out.metric(format!("fit_error_pct_max.{name}"), ok(pts.pct_max), "%");
        out.metric(format!("fit_error_nm_mean.{name}"), ok(pts.abs_mean), "N·m");
        out.metric(format!("fit_error_nm_max.{name}"), ok(pts.abs_max), "N·m");
        out.metric(format!("range_error_pct_min.{name}"), ok(map.min), "%");
        out.metric(format!("range_error_pct_max.{name}"), ok(map.max), "%");
        out.metric(format!("range_error_pct_mean.{name}"), ok(map.mean), "%");
        out.metric(
            format!("ff_range_error_pct_min.{name}"),
            ok(ff_map.min),
            "%",
        );
        out.metric(
            format!("ff_range_error_pct_max.{name}"),
            ok(ff_map.max),
            "%",
        );
        out.metric(
            format!("range_torque_max_nm.{name}"),
            spec.torque_max,
            "N·m",
        );
        out.metric(format!("range_velocity_max_rad_s.{name}"), v_max, "rad/s");
        out.metric(
            format!("recorded_velocity_max_rad_s.{name}"),
            v_rec,
            "rad/s",
        );
        // The other reading of the velocity range (module doc).
        let (other, v_other) = match p.range.velocity {
            VelocityRange::Recorded => ("limit", v_limit),
            VelocityRange::Limit => ("recorded", p.range.velocity_factor * v_rec),
        };
        let alt = range_error(&fitted_law, &true_law, &grid(v_other), 1.0)
            .map_err(|e| RunError::Failed(format!("joint {} range: {e}", j + 1)))?;
        out.metric(
            format!("{other}_range_error_pct_min.{name}"),
            ok(alt.min),
            "%",
        );
        out.metric(
            format!("{other}_range_error_pct_max.{name}"),
            ok(alt.max),
            "%",
        );
        out.metric(
            format!("{other}_range_error_pct_mean.{name}"),
            ok(alt.mean),
            "%",
        );
        out.metric(
            format!("fit_points.{name}"),
            fit.samples.len() as f64,
            "count",
        );
        out.metric(format!("recorded_points.{name}"), rec.len() as f64, "count");
        if let Some(Some(st)) = fit.stats.first() {
            out.metric(
                format!("fit_residual_rms_nm.{name}"),
                st.residual_rms,
                "N·m",
            );
            out.metric(format!("fit_condition.{name}"), st.condition_jtj, "1");
            // Standard errors (0 where a parameter ended on a bound): how well the data
            // determine each parameter.
            for (i, se) in st.std_errors.iter().enumerate().take(4) {
                out.metric(
                    format!("alpha{}_std_error.{name}", i + 1),
                    *se,
                    ALPHA_UNITS[i],
                );
                let at = st.at_bound.get(i).copied().unwrap_or(false);
                out.flag(format!("alpha{}_at_bound.{name}", i + 1), at);
            }
        }
        // How good the observers' estimates themselves were at the fitted points.
        let est: Vec<f64> = fit
            .samples
            .iter()
            .filter_map(|s| {
                let t = mag(&truth, s);
                (t > 0.0).then(|| 100.0 * (s.estimate - t).abs() / t)
            })
            .collect();
        out.metric(
            format!("estimate_error_pct_mean.{name}"),
            crate::metrics::mean(&est),
            "%",
        );
        results.push(JointResult {
            joint: j,
            truth,
            fit,
            law,
            map,
            ff_map,
            spec,
        });
    }

    // 4. Drift run.
    let total = drift_task.duration_s;
    let drift_per_s = p.drift.increase / total;
    let hook = |pp: &mut PlantParams| {
        pp.gripper = gripper;
        for &j in &JOINTS {
            if let Some(d) = pp.friction.drift_per_s.get_mut(j) {
                *d = drift_per_s;
            }
        }
    };
    let mut drift_ctrl = representative_task::simulate_run(
        &drift_task,
        task.runs.compensated,
        &hook,
        (share, 1.0 - share),
    )?;
    crate::progress::report(1.0);
    let recorder_len = drift_ctrl.config().recorder.duration_s;
    if p.drift.window_s > recorder_len + 1e-9 {
        out.notes.push(format!(
            "drift.window_s = {} s exceeds the controller's recorder ({recorder_len} s): the refit used the whole recorder",
            p.drift.window_s
        ));
    }
    let mut drift_series = Vec::new();
    let mut j6_drift: Option<(Vec<Sample>, MotorTorqueFriction, f64)> = None;
    let mut drift_fits = Vec::new();
    let first_laws = [results[0].law, results[1].law, results[2].law];
    let drift_out = controller_refit(&mut drift_ctrl, &p, first_laws, p.drift.window_s)?;
    for r in results.iter() {
        let j = r.joint;
        let name = format!("j{}", j + 1);
        let rec = recording(&drift_ctrl, j)?;
        let t_end = rec.last().map_or(total, |s| s.t);
        let s0 = scale.get(j).copied().unwrap_or(1.0);
        let truth_end = scaled_law(&plant_base, j, s0 * (1.0 + drift_per_s * t_end))?;
        let (fit, law) = installed(&drift_out, &drift_ctrl, j)?;
        if !fit.fitted {
            out.notes.push(format!(
                "drift joint {}: not refitted ({}); the first fit stays",
                j + 1,
                fit.reasons.join("; ")
            ));
        }
        let fl = FrictionLaw::MotorTorque(law);
        let tl = FrictionLaw::MotorTorque(truth_end);
        let map = range_error(&fl, &tl, &r.spec, 1.0)
            .map_err(|e| RunError::Failed(format!("drift joint {}: {e}", j + 1)))?;
        let ff_map = range_error(&fl, &tl, &r.spec, gain)
            .map_err(|e| RunError::Failed(format!("drift joint {}: {e}", j + 1)))?;
        let stale = range_error(&FrictionLaw::MotorTorque(r.law), &tl, &r.spec, 1.0)
            .map_err(|e| RunError::Failed(format!("drift joint {}: {e}", j + 1)))?;
        let ok = |v: f64| if fit.fitted { v } else { f64::NAN };
        out.metric(
            format!("drift_range_error_pct_min.{name}"),
            ok(map.min),
            "%",
        );
        out.metric(
            format!("drift_range_error_pct_max.{name}"),
            ok(map.max),
            "%",
        );
        out.metric(
            format!("drift_range_error_pct_mean.{name}"),
            ok(map.mean),
            "%",
        );
        out.metric(
            format!("drift_ff_range_error_pct_min.{name}"),
            ok(ff_map.min),
            "%",
        );
        out.metric(
            format!("drift_ff_range_error_pct_max.{name}"),
            ok(ff_map.max),
            "%",
        );
        out.metric(
            format!("drift_stale_range_error_pct_min.{name}"),
            stale.min,
            "%",
        );
        out.metric(
            format!("drift_stale_range_error_pct_max.{name}"),
            stale.max,
            "%",
        );
        let a = law.alphas();
        let ta = truth_end.alphas();
        for i in 0..4 {
            out.metric(
                format!("drift_alpha{}.{name}", i + 1),
                ok(a[i]),
                ALPHA_UNITS[i],
            );
            out.metric(
                format!("drift_true_alpha{}.{name}", i + 1),
                ta[i],
                ALPHA_UNITS[i],
            );
        }
        out.metric(
            format!("drift_fit_points.{name}"),
            fit.samples.len() as f64,
            "count",
        );
        out.metric(
            format!("drift_friction_scale_end.{name}"),
            s0 * (1.0 + drift_per_s * t_end),
            "1",
        );
        let mut s = Series::new(
            &format!("drift_cropped_{name}"),
            &[
                "t_s",
                "qd_rad_s",
                "tau_motor_nm",
                "estimate_magnitude_nm",
                "true_friction_magnitude_nm",
                "refit_magnitude_nm",
            ],
        );
        for x in &fit.samples {
            let sc = s0 * (1.0 + drift_per_s * x.t);
            let tr = scaled_law(&plant_base, j, sc)?;
            s.push(&[
                x.t,
                x.qd,
                x.tau_motor,
                x.estimate,
                mag(&tr, x),
                mag(&law, x),
            ]);
        }
        drift_series.push(s);
        if j == 5 {
            j6_drift = Some((rec, r.law, s0));
        }
        drift_fits.push((j, law, map, stale));
    }
    out.metric("drift_per_s", drift_per_s, "1/s");
    out.metric("drift_duration_s", total, "s");
    out.metric("compensation_gain", gain, "1");

    // Checks.
    for r in &results {
        let name = format!("j{}", r.joint + 1);
        out.check(
            &format!("range_error_pct_min.{name}"),
            ">=",
            p.checks.min_range_error_pct,
        );
        out.check(
            &format!("ff_range_error_pct_max.{name}"),
            "<=",
            p.checks.max_ff_over_pct,
        );
    }
    for (j, _, map, stale) in &drift_fits {
        let name = format!("j{}", j + 1);
        out.check(
            &format!("drift_range_error_pct_min.{name}"),
            ">=",
            p.checks.min_range_error_pct,
        );
        out.check(
            &format!("drift_ff_range_error_pct_max.{name}"),
            "<=",
            p.checks.max_ff_over_pct,
        );
        let refit_worst = map.min.abs().max(map.max.abs());
        let stale_worst = stale.min.abs().max(stale.max.abs());
        out.check_custom(
            &format!("drift refit tracks: worst |drift_range_error_pct| < stale worst ({name})"),
            refit_worst,
            "<",
            stale_worst,
            refit_worst < stale_worst,
        );
    }

    // Notes: the numbers beside Tables 2-4.
    let num = |k: &str| {
        out.metrics
            .get(k)
            .and_then(|v| v.as_f64())
            .unwrap_or(f64::NAN)
    };
    let mut lines = Vec::new();
    for (jn, th) in [
        (
            "j4",
            "(9.78, 484.4, 0.184, -7.2e-7); Table 3 1.03/1.4 %; Table 4 -2.6/+5.9 %",
        ),
        (
            "j5",
            "(12.03, 122.6, 0.160, -2.6e-6); Table 3 8.9/16.8 %; Table 4 -18.3 %/none",
        ),
        (
            "j6",
            "(10.7, 335, 0.177, -1.3e-6); Table 3 2.8/4.8 %; Table 4 -9.6/+3.2 %",
        ),
    ] {
        lines.push(format!(
            "{jn}: alpha = ({:.3}, {:.1}, {:.4}, {:.2e}) vs true ({}, {}, {}, {:.1e}); fit error {:.2}/{:.2} % ({:.1}/{:.1} N·m); range {:.1}/{:+.1} % (with gain {:.1}/{:+.1} %); drift refit {:.1}/{:+.1} % vs stale {:.1}/{:+.1} %. Thesis {th}",
            num(&format!("alpha1.{jn}")),
            num(&format!("alpha2.{jn}")),
            num(&format!("alpha3.{jn}")),
            num(&format!("alpha4.{jn}")),
            num(&format!("true_alpha1.{jn}")),
            num(&format!("true_alpha2.{jn}")),
            num(&format!("true_alpha3.{jn}")),
            num(&format!("true_alpha4.{jn}")),
            num(&format!("fit_error_pct_mean.{jn}")),
            num(&format!("fit_error_pct_max.{jn}")),
            num(&format!("fit_error_nm_mean.{jn}")),
            num(&format!("fit_error_nm_max.{jn}")),
            num(&format!("range_error_pct_min.{jn}")),
            num(&format!("range_error_pct_max.{jn}")),
            num(&format!("ff_range_error_pct_min.{jn}")),
            num(&format!("ff_range_error_pct_max.{jn}")),
            num(&format!("drift_range_error_pct_min.{jn}")),
            num(&format!("drift_range_error_pct_max.{jn}")),
            num(&format!("drift_stale_range_error_pct_min.{jn}")),
            num(&format!("drift_stale_range_error_pct_max.{jn}")),
        ));
    }
    out.notes.extend(lines);
    out.notes.push(format!(
        "Drift: +{:.0} % over {total:.0} s ({}), refit on the last {} s; the refit estimates the friction averaged over its window, lagging the end of the run by about {:.1} % of the initial friction.",
        100.0 * p.drift.increase,
        if p.drift.round_trip { "the recorded run there and back" } else { "the recorded run once more" },
        p.drift.window_s.min(recorder_len),
        100.0 * drift_per_s * 0.5 * p.drift.window_s.min(recorder_len),
    ));

    // Series and plots.
    for r in &results {
        let jn = format!("j{}", r.joint + 1);
        let mut s = Series::new(
            &format!("cropped_{jn}"),
            &[
                "t_s",
                "qd_rad_s",
                "tau_motor_nm",
                "estimate_magnitude_nm",
                "true_friction_magnitude_nm",
                "fit_magnitude_nm",
            ],
        );
        for x in &r.fit.samples {
            s.push(&[
                x.t,
                x.qd,
                x.tau_motor,
                x.estimate,
                mag(&r.truth, x),
                mag(&r.law, x),
            ]);
        }
        out.series.push(s);
        out.series
            .push(map_series(&format!("range_error_{jn}"), &r.map));
        let pts: Vec<(f64, f64)> = r.fit.samples.iter().map(|s| (s.qd, s.tau_motor)).collect();
        let fig = match r.joint {
            3 => "Figure 22",
            4 => "Figure 23",
            _ => "Figure 24",
        };
        out.plots.push(Plot {
            file: format!("range_error_{jn}.svg"),
            caption: format!(
                "{fig}: percent error of the extracted joint {} model from the true friction over velocity × motor torque (negative: under-compensation); dots: fitted points",
                r.joint + 1
            ),
            svg: heatmap_svg(
                &format!(
                    "Joint {}: (fit − true)/true, % (raw model; with gain {gain}: {:.1} … {:+.1} %)",
                    r.joint + 1,
                    r.ff_map.min,
                    r.ff_map.max
                ),
                &r.map,
                &pts,
            ),
        });
        let est_fit: Vec<(f64, f64)> = r
            .fit
            .samples
            .iter()
            .map(|s| (s.estimate, mag(&r.law, s)))
            .collect();
        let est_ff: Vec<(f64, f64)> = r
            .fit
            .samples
            .iter()
            .map(|s| (s.estimate, gain * mag(&r.law, s)))
            .collect();
        let est_true: Vec<(f64, f64)> = r
            .fit
            .samples
            .iter()
            .map(|s| (s.estimate, mag(&r.truth, s)))
            .collect();
        let lo = est_fit
            .iter()
            .map(|p| p.0.min(p.1))
            .fold(f64::INFINITY, f64::min);
        let hi = est_fit
            .iter()
            .map(|p| p.0.max(p.1))
            .fold(f64::NEG_INFINITY, f64::max);
        // The true friction first, so the fitted model's points are drawn over it.
        let mut series = vec![
            PlotSeries::points("true friction |F| at the same (q̇, τ_m)", est_true),
            PlotSeries::points("fitted model |F̂|", est_fit),
            PlotSeries::points(&format!("{gain} × fitted model (applied)"), est_ff),
        ];
        if lo.is_finite() && hi.is_finite() {
            series.push(PlotSeries::line("y = x", vec![(lo, lo), (hi, hi)]));
        }
        out.plots.push(Plot {
            file: format!("estimate_vs_fit_{jn}.svg"),
            caption: format!(
                "Figure 88 style, joint {}: the fitted model (and {gain} × it) against the observer estimate at the cropped points",
                r.joint + 1
            ),
            svg: render(&Chart {
                title: format!(
                    "Joint {}: fitted model vs observer estimate at the fitted points",
                    r.joint + 1
                ),
                x_label: "observer estimate â (N·m)".into(),
                y_label: "friction magnitude (N·m)".into(),
                series,
                ..Chart::default()
            }),
        });
        // Figure 88 as the thesis draws it: the estimates used in the fit, the fitted model
        // at the same inputs and the gain × it, here against the joint velocity.
        let by_v = |f: &dyn Fn(&Sample) -> f64| -> Vec<(f64, f64)> {
            r.fit.samples.iter().map(|s| (s.qd, f(s))).collect()
        };
        out.plots.push(Plot {
            file: format!("fit_vs_velocity_{jn}.svg"),
            caption: format!(
                "Figure 88, joint {}: the observer estimates used in the fit, the fitted model at the same inputs and {gain} × it, against the joint velocity (both signs; the spread at one velocity is the motor-torque dependence)",
                r.joint + 1
            ),
            svg: render(&Chart {
                title: format!(
                    "Joint {}: observer estimates and the fitted model at the fitted points (Fig. 88)",
                    r.joint + 1
                ),
                x_label: "joint velocity q̇ (rad/s)".into(),
                y_label: "friction magnitude (N·m)".into(),
                series: vec![
                    PlotSeries::points("observer estimate â (fitted data)", by_v(&|s| s.estimate)),
                    PlotSeries::points("fitted model |F̂|", by_v(&|s| mag(&r.law, s))),
                    PlotSeries::points(
                        &format!("{gain} × fitted model (applied)"),
                        by_v(&|s| gain * mag(&r.law, s)),
                    ),
                ],
                ..Chart::default()
            }),
        });
    }
    for (r, (_, _, map, _)) in results.iter().zip(&drift_fits) {
        out.series.push(map_series(
            &format!("drift_range_error_j{}", r.joint + 1),
            map,
        ));
    }
    out.series.extend(drift_series);
    if let Some((rec, first, s0)) = j6_drift {
        // Figure 21 for the drift run: joint-6 estimate against the true friction (the law at
        // the recorded q̇, τ_m and the drifted scale), 20 Hz.
        let step = 50usize;
        let mut s = Series::new(
            "drift_joint6_friction",
            &[
                "t_s",
                "qd6_rad_s",
                "estimate_magnitude_nm",
                "true_friction_magnitude_nm",
                "first_fit_magnitude_nm",
            ],
        );
        let mut est = Vec::new();
        let mut tru = Vec::new();
        let mut first_fit = Vec::new();
        for x in rec.iter().step_by(step) {
            let tr = scaled_law(&plant_base, 5, s0 * (1.0 + drift_per_s * x.t))?;
            let moving = x.qd.abs() >= p.crop.velocity_threshold_rad_s[2];
            let t = if moving { mag(&tr, x) } else { f64::NAN };
            let f = if moving { mag(&first, x) } else { f64::NAN };
            s.push(&[x.t, x.qd, x.estimate, t, f]);
            est.push((x.t, x.estimate));
            tru.push((x.t, t));
            first_fit.push((x.t, f));
        }
        out.series.push(s);
        out.plots.push(Plot {
            file: "drift_joint6_friction.svg".into(),
            caption: "Figure 21 for the drift run (last 60 s recorded): joint-6 observer estimate against the true (drifting) friction and the first fit".into(),
            svg: render(&Chart {
                title: "Joint 6, drift run: observer estimate vs true friction (Fig. 21)".into(),
                x_label: "time (s)".into(),
                y_label: "friction magnitude (N·m)".into(),
                series: vec![
                    PlotSeries::points("true friction (law at recorded q̇, τ_m; moving)", tru),
                    PlotSeries::line("estimate â6", est),
                    PlotSeries::points("first fit (stale) at the same inputs", first_fit),
                ],
                ..Chart::default()
            }),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Params {
        let cfg = ExperimentConfig::parse("friction-extraction", TOML).unwrap();
        cfg.typed().unwrap()
    }

    #[test]
    fn embedded_toml_parses_and_validates() {
        let cfg = ExperimentConfig::parse("friction-extraction", TOML).unwrap();
        let p: Params = cfg.typed().unwrap();
        p.validate().unwrap();
        let th = crate::thesis::thesis_section(&cfg).unwrap();
        assert!(th
            .values
            .iter()
            .any(|v| v.metric == "range_error_pct_min.j5" && v.value == Some(-18.3)));
        let task = task_params(&p).unwrap();
        assert_eq!(task.seed, p.seed);
    }

    #[test]
    fn bad_values_name_their_key() {
        let mut p = params();
        p.start_alphas[1] = -1.0;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("start_alphas"));
        let mut p = params();
        p.compensation.gain = 1.2;
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .contains("compensation.gain"));
        let mut p = params();
        p.task_overrides = vec!["no_such_key=1".into()];
        assert!(task_params(&p)
            .unwrap_err()
            .to_string()
            .contains("task_overrides"));
    }

    #[test]
    fn round_trip_returns_to_the_start() {
        // Without the training (with it, twice the run exceeds the task's 120 s).
        let mut p = params();
        p.training.enabled = false;
        let task = task_params(&p).unwrap();
        let rt = round_trip(&task);
        assert_eq!(rt.duration_s, 2.0 * task.duration_s);
        assert_eq!(rt.segments.len(), 2 * task.segments.len());
        let model = heavylift_model::load(&rt.robot).unwrap();
        let (_, _, segs) = rt.validate(&model).unwrap();
        // Every displacement is undone: the sums over both trips vanish.
        let mut sum = [0.0; 6];
        for s in &segs {
            for (a, d) in sum.iter_mut().zip(s.displacement) {
                *a += d;
            }
        }
        assert!(sum.iter().all(|v| v.abs() < 1e-12), "{sum:?}");
        // The return trip starts where the task ends and mirrors it in time.
        let first_return = segs.iter().find(|s| s.start_s >= task.duration_s).unwrap();
        assert_eq!(first_return.start_s, task.duration_s);
        assert!(segs.last().unwrap().end_s <= rt.duration_s);
    }

    #[test]
    fn scaled_truth_scales_the_load_polynomial() {
        let model = heavylift_model::load("heavy-lift-light").unwrap();
        let pp = PlantParams::for_model(&model);
        let l = scaled_law(&pp, 5, 1.3).unwrap();
        let base = scaled_law(&pp, 5, 1.0).unwrap();
        let x = Sample {
            qd: 0.2,
            tau_motor: 300.0,
            ..Sample::default()
        };
        assert!((mag(&l, &x) - 1.3 * mag(&base, &x)).abs() < 1e-9 * mag(&l, &x));
        assert!(scaled_law(&pp, 0, 1.0).is_err());
    }
}
