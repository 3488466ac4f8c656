//! `adept-friction-extraction` (thesis 4.4, Appendix C; Figures 57-59, 85-88; Tables 8, 9):
//! record the friction observers during joint sinusoids, crop the recordings and fit the
//! feed-forward models (4.6)/(C.1) for joint 1, (4.7) for joint 2 and (4.8) for joint 3.
//!
//! # Protocol
//! * **Joint 1** (Appendix C): one sinusoid run of joint 1 per joint-2 angle of
//!   `joint1.q2_angles` ("data was collected from sinusoidal tests at several angles of joint
//!   2"), with the discontinuous (two-sided, 4.4.2) composite law on joint 1 and the friction
//!   compensation of every other joint off ("in order to reduce the sympathetic motion,
//!   friction compensation to that joint was deactivated"; joint 2 is held by its PD and its
//!   own friction). All runs' cropped samples are fitted together with (C.1), per velocity
//!   sign; each angle is also fitted alone with the Coulomb + viscous form (4.8) for the
//!   coefficient-vs-angle plots (Figures 86-87).
//! * **Joint 2** (4.3.4.2): a sinusoid with the one-sided composite law (the estimate is a
//!   symmetric function of velocity, Figure 56); fit (4.7).
//! * **Joint 3** (4.3.4.3): a sinusoid with the two-sided composite law; fit (4.8) per sign.
//!   The controller's joint-3 gravity compensation carries the error of the module doc of
//!   [`super`], so the fit finds the asymmetry of Table 9 although the plant's Coulomb level
//!   is symmetric.
//! * Joint 4 is not fitted (4.3.4.4: the estimate is too noisy and the friction negligible).
//!
//! Each run records the observer of the joint at the control rate (the controller's
//! recorder: `(t, q̇, â, τ_motor, q2)`). Cropping (`heavylift_identify::crop`): resampled to
//! `crop.rate_hz`, points slower than the joint's `crop.velocity_threshold` dropped, points
//! within `crop.transient_s` of a start from rest or a direction change dropped, and the first
//! `crop.skip_cycles` periods of every run dropped (the observers start from zero; "the
//! friction estimate converges ... after less than one full sinusoidal oscillation", 4.4.1).
//!
//! # Metrics
//! * `fit_error_pct_mean.jN`, `fit_error_pct_max.jN`: the thesis's modelling error, the
//!   percent difference between the fitted model and the observer estimates at the fitted
//!   points (both signs together; `.positive` / `.negative` per sign for joints 1 and 3).
//! * The coefficients: `j1.positive.a1 … a5` (a1 N·m, a2 N·m, a3 rad, a4 and a5 N·m·s/rad;
//!   also `a3_deg`), `j1.negative.*`, `j2.a1` (N·m), `j3.positive.a1` (N), `j3.positive.a2`
//!   (N·s/m), `j3.negative.*`, `j3.coulomb_asymmetry_n` (negative minus positive a1).
//! * `truth_error_pct_mean.jN`, `truth_error_pct_max.jN`: the fitted model against the
//!   friction the observer should see (the plant's law; for joint 3 shifted by the gravity
//!   error: `F_c ∓ δ`) at the fitted points: how well the extraction recovers the plant.
//! * `points.jN`: number of fitted points.

use heavylift_control::{Joystick, OperatorInput};
use heavylift_identify::{
    crop_samples, fit_adept_joint1, fit_asymmetric_coulomb_viscous, fit_coulomb, point_errors,
    AdeptJoint1FitConfig, CropConfig, FitConfig, FitOutcome, FitStats, Sample,
};
use heavylift_model::friction::{
    AdeptJoint1Branch, AdeptJoint1Friction, AsymmetricCoulombViscous, CoulombFriction,
    CoulombViscous, FrictionLaw,
};
use serde::{Deserialize, Serialize};

use super::{
    four, in_range, invalid, recorded_samples, ControllerSettings, ObserverSettings, PlantSettings,
    Rig, Setup, Timing, Variant, N,
};
use crate::experiments::common::plot;
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../../experiments/adept-friction-extraction.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "adept-friction-extraction",
    section: "4.4",
    title: "AdeptOne feed-forward friction models (4.6)-(4.8) fitted to the observers' estimates",
    toml: TOML,
    run,
};

/// One joint's sinusoid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sinusoid {
    /// Centre of the sinusoid, rad (m joint 3). Must leave `centre ± amplitude` in range.
    pub centre: f64,
    /// Amplitude, rad (m). Range (0, 2].
    pub amplitude: f64,
    /// Period, s. Range [1, 120].
    pub period_s: f64,
    /// Number of periods. Range [1, 20].
    pub cycles: f64,
}

/// Joint 1's runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Joint1Runs {
    /// Joint-2 angles of the runs, rad (one run each). At least 3, spread ≥ 0.2 rad.
    /// Default (−1.8, −1.0, −0.4, 0.2, 0.8, 1.6).
    pub q2_angles: Vec<f64>,
    /// Joint 1's sinusoid (centre rad). Default centre 0, 1.5 rad, 30 s, 3 cycles (slow: the
    /// k = 1 observer converges at kμ|q̇|^(μ−1) ≈ 0.8 1/s, so a faster sinusoid flattens the
    /// recorded velocity dependence; with 8 s the fitted viscous terms fall to a third).
    pub sinusoid: Sinusoid,
}

impl Default for Joint1Runs {
    fn default() -> Self {
        Self {
            q2_angles: vec![-1.8, -1.0, -0.4, 0.2, 0.8, 1.6],
            sinusoid: Sinusoid {
                centre: 0.0,
                amplitude: 1.5,
                period_s: 30.0,
                cycles: 3.0,
            },
        }
    }
}

/// Cropping before the fits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CropSettings {
    /// Resampling rate, Hz. Range (0, 200]. Default 20 (3.2.2).
    pub rate_hz: f64,
    /// Slowest speed kept, per joint, rad/s (m/s joint 3). Range [0, 1]. Default
    /// (0.05, 0.05, 0.005, 0.05) (thesis silent for the AdeptOne; 3.2.2 used 0.03 and
    /// 0.005 rad/s).
    pub velocity_threshold: Vec<f64>,
    /// Points within this time after a start from rest or a direction change are dropped,
    /// s. Range [0, 10]. Default 1 (3.2.2).
    pub transient_s: f64,
    /// Periods dropped at the start of every run (observer learning). Range [0, cycles).
    /// Default 1.
    pub skip_cycles: f64,
}

impl Default for CropSettings {
    fn default() -> Self {
        Self {
            rate_hz: 20.0,
            velocity_threshold: vec![0.05, 0.05, 0.005, 0.05],
            transient_s: 1.0,
            skip_cycles: 1.0,
        }
    }
}

/// Check limits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Checks {
    /// Largest accepted percent error of a fitted model against the friction the observer
    /// should see, at every fitted point, joints 1-3. Default 10 (the thesis's fits reach
    /// about 10 % at worst against the estimates, Table 8, 4.3.4.2).
    pub truth_error_pct_max: f64,
    /// Largest accepted relative error of the recovered joint-3 Coulomb asymmetry against
    /// twice the gravity-compensation error, %. Default 20.
    pub asymmetry_tolerance_pct: f64,
}

impl Default for Checks {
    fn default() -> Self {
        Self {
            truth_error_pct_max: 10.0,
            asymmetry_tolerance_pct: 20.0,
        }
    }
}

/// Every parameter of `adept-friction-extraction`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Seed (deterministic runs; kept for the convention).
    pub seed: u64,
    /// Robot file: built-in name or path. Default `adept-one`.
    pub robot: String,
    /// Timing.
    pub timing: Timing,
    /// Plant friction settings.
    pub plant: PlantSettings,
    /// Controller settings.
    pub controller: ControllerSettings,
    /// Observer gains.
    pub observer: ObserverSettings,
    /// Configuration the joints not moving hold, rad (m joint 3); joint 1's runs replace q2
    /// by each angle. Default (0, 1.0, 0.1, 0).
    pub q_hold: Vec<f64>,
    /// Joint 1's runs.
    pub joint1: Joint1Runs,
    /// Joint 2's sinusoid. Default centre 1.0 rad, 0.5 rad, 10 s, 3 cycles.
    pub joint2: Sinusoid,
    /// Joint 3's sinusoid. Default centre 0.1 m, 0.08 m, 10 s, 3 cycles.
    pub joint3: Sinusoid,
    /// Cropping.
    pub crop: CropSettings,
    /// Check limits.
    pub checks: Checks,
}

impl Default for Params {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "adept-one".into(),
            timing: Timing::default(),
            plant: PlantSettings::default(),
            controller: ControllerSettings::default(),
            observer: ObserverSettings::default(),
            q_hold: vec![0.0, 1.0, 0.1, 0.0],
            joint1: Joint1Runs::default(),
            joint2: Sinusoid {
                centre: 1.0,
                amplitude: 0.5,
                period_s: 10.0,
                cycles: 3.0,
            },
            joint3: Sinusoid {
                centre: 0.1,
                amplitude: 0.08,
                period_s: 10.0,
                cycles: 3.0,
            },
            crop: CropSettings::default(),
            checks: Checks::default(),
        }
    }
}

fn validate_sinusoid(key: &str, s: &Sinusoid, skip: f64) -> Result<(), ConfigError> {
    in_range(&format!("{key}.centre"), s.centre, -10.0, 10.0)?;
    in_range(&format!("{key}.amplitude"), s.amplitude, 1e-6, 2.0)?;
    in_range(&format!("{key}.period_s"), s.period_s, 1.0, 120.0)?;
    in_range(&format!("{key}.cycles"), s.cycles, 1.0, 20.0)?;
    if skip >= s.cycles {
        return Err(invalid(
            "crop.skip_cycles",
            format!("must be below {key}.cycles ({})", s.cycles),
        ));
    }
    Ok(())
}

impl Params {
    /// Checks every field that does not need the robot.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.timing.validate()?;
        self.plant.validate()?;
        self.controller.validate()?;
        self.observer.validate()?;
        four("q_hold", &self.q_hold, -10.0, 10.0)?;
        let a = &self.joint1.q2_angles;
        if a.len() < 3 {
            return Err(invalid("joint1.q2_angles", "needs at least 3 angles"));
        }
        for (i, v) in a.iter().enumerate() {
            in_range(&format!("joint1.q2_angles[{i}]"), *v, -10.0, 10.0)?;
        }
        let c = &self.crop;
        in_range("crop.rate_hz", c.rate_hz, 1e-3, 200.0)?;
        four("crop.velocity_threshold", &c.velocity_threshold, 0.0, 1.0)?;
        in_range("crop.transient_s", c.transient_s, 0.0, 10.0)?;
        in_range("crop.skip_cycles", c.skip_cycles, 0.0, 20.0)?;
        validate_sinusoid("joint1.sinusoid", &self.joint1.sinusoid, c.skip_cycles)?;
        validate_sinusoid("joint2", &self.joint2, c.skip_cycles)?;
        validate_sinusoid("joint3", &self.joint3, c.skip_cycles)?;
        in_range(
            "checks.truth_error_pct_max",
            self.checks.truth_error_pct_max,
            0.0,
            1000.0,
        )?;
        in_range(
            "checks.asymmetry_tolerance_pct",
            self.checks.asymmetry_tolerance_pct,
            0.0,
            1000.0,
        )
    }
}

/// One recorded run of joint `j`: the observer samples after the skipped cycles, cropped.
struct Recording {
    raw: Vec<Sample>,
    cropped: Vec<Sample>,
    gravity_error: f64,
}

fn record(
    p: &Params,
    setup: &Setup,
    j: usize,
    q0: &[f64],
    s: &Sinusoid,
    two_sided: bool,
    progress: (f64, f64),
) -> Result<Recording, RunError> {
    let mut variants = [Variant::None; N];
    variants[j] = Variant::Composite;
    let mut two = [false; N];
    two[j] = two_sided;
    let mut config = setup.controller_config(&p.observer, variants, two);
    let t_end = s.cycles * s.period_s;
    config.recorder.duration_s = t_end + 1.0;
    let mut rig = Rig::new(setup, q0, config)?;
    let dt = rig.period_s();
    let steps = (t_end / dt).round() as usize;
    let target = |t: f64| q0[j] + s.amplitude * (2.0 * std::f64::consts::PI * t / s.period_s).sin();
    for i in 0..steps {
        let t = rig.time_s();
        let mut v = [0.0; heavylift_control::MAX_JOINTS];
        v[j] = super::rate_to(target(t + dt), rig.controller.q_des()[j], dt);
        rig.step(&OperatorInput {
            joystick: Joystick::Joint(v),
            ..OperatorInput::default()
        })?;
        if i % 256 == 0 {
            crate::progress::report(
                progress.0 + (progress.1 - progress.0) * i as f64 / steps as f64,
            );
        }
    }
    let t_skip = p.crop.skip_cycles * s.period_s;
    let raw: Vec<Sample> = recorded_samples(&rig.controller, j)
        .into_iter()
        .filter(|x| x.t >= t_skip)
        .collect();
    let crop = CropConfig {
        rate_hz: p.crop.rate_hz,
        velocity_threshold: p.crop.velocity_threshold[j],
        rest_velocity: p.crop.velocity_threshold[j],
        transient_s: p.crop.transient_s,
        record_start_is_start: false,
    };
    let cropped = crop_samples(&raw, &crop).map_err(|e| super::failed("crop", e))?;
    Ok(Recording {
        raw,
        cropped,
        gravity_error: rig.gravity_error_j3_n,
    })
}

fn check_range(
    setup: &Setup,
    j: usize,
    key: &str,
    centre: f64,
    amplitude: f64,
) -> Result<(), ConfigError> {
    let jl = &setup.model.joints[j];
    if centre - amplitude < jl.lower || centre + amplitude > jl.upper {
        return Err(invalid(
            key,
            format!(
                "[{}, {}] leaves joint {}'s range [{}, {}]",
                centre - amplitude,
                centre + amplitude,
                j + 1,
                jl.lower,
                jl.upper
            ),
        ));
    }
    Ok(())
}

/// Mean and max of the percent errors of per-sign stats, weighted by their points.
fn combined(stats: &[&FitStats]) -> (f64, f64, usize) {
    let n: usize = stats.iter().map(|s| s.points).sum();
    if n == 0 {
        return (f64::NAN, f64::NAN, 0);
    }
    let mean = stats
        .iter()
        .map(|s| s.error_pct_mean * s.points as f64)
        .sum::<f64>()
        / n as f64;
    let max = stats
        .iter()
        .map(|s| s.error_pct_max)
        .fold(f64::NAN, f64::max);
    (mean, max, n)
}

fn fitted<L: Copy>(o: &FitOutcome<L>, what: &str) -> Result<(), RunError> {
    match o.reason() {
        None => Ok(()),
        Some(r) => Err(RunError::Failed(format!(
            "{what}: the fit was refused: {r}"
        ))),
    }
}

/// Runs the experiment.
pub fn run(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = config.typed()?;
    p.validate()?;
    let setup = Setup::new(&p.robot, p.timing, p.plant.clone(), p.controller.clone())?;
    if !setup.model.within_limits(&p.q_hold) {
        return Err(invalid("q_hold", "outside the robot's joint limits").into());
    }
    let s1 = p.joint1.sinusoid;
    check_range(&setup, 0, "joint1.sinusoid", s1.centre, s1.amplitude)?;
    check_range(&setup, 1, "joint2", p.joint2.centre, p.joint2.amplitude)?;
    check_range(&setup, 2, "joint3", p.joint3.centre, p.joint3.amplitude)?;
    for (i, a) in p.joint1.q2_angles.iter().enumerate() {
        check_range(&setup, 1, &format!("joint1.q2_angles[{i}]"), *a, 0.0)?;
    }
    let n_runs = p.joint1.q2_angles.len() as f64 + 2.0;
    let mut out = Outcome::new("adept-friction-extraction");
    let fit_cfg = FitConfig::default();

    // ---- joint 1 at several joint-2 angles (Appendix C)
    let mut j1_all = Vec::new();
    let mut j1_runs = Vec::new();
    for (i, q2) in p.joint1.q2_angles.iter().enumerate() {
        let mut q0 = p.q_hold.clone();
        q0[0] = s1.centre;
        q0[1] = *q2;
        let prog = (i as f64 / n_runs, (i as f64 + 1.0) / n_runs);
        let rec = record(&p, &setup, 0, &q0, &s1, true, prog)?;
        j1_all.extend_from_slice(&rec.cropped);
        j1_runs.push((*q2, rec));
    }
    let neutral = AdeptJoint1Branch {
        a1: 1.0,
        a2: 0.0,
        a3: 0.0,
        a4: 0.0,
        a5: 0.0,
    };
    let start1 = AdeptJoint1Friction {
        positive: neutral,
        negative: neutral,
    };
    let fit1 = fit_adept_joint1(&j1_all, &start1, &AdeptJoint1FitConfig::default())
        .map_err(|e| super::failed("joint 1 fit", e))?;
    fitted(&fit1.positive, "joint 1, positive velocity")?;
    fitted(&fit1.negative, "joint 1, negative velocity")?;
    let law1 = fit1.law();
    let plant = setup.plant_params();
    let scale = |j: usize| plant.friction.scale[j];
    let truth1 = match plant.friction.laws[0] {
        FrictionLaw::AdeptJoint1(l) => {
            let sc = |b: AdeptJoint1Branch| AdeptJoint1Branch {
                a1: b.a1 * scale(0),
                a2: b.a2 * scale(0),
                a4: b.a4 * scale(0),
                a5: b.a5 * scale(0),
                ..b
            };
            FrictionLaw::AdeptJoint1(AdeptJoint1Friction {
                positive: sc(l.positive),
                negative: sc(l.negative),
            })
        }
        other => other,
    };
    let (sp, sn) = (
        fit1.positive.report().map(|r| &r.stats),
        fit1.negative.report().map(|r| &r.stats),
    );
    if let (Some(sp), Some(sn)) = (sp, sn) {
        let (m, x, n) = combined(&[sp, sn]);
        out.metric("fit_error_pct_mean.j1", m, "%");
        out.metric("fit_error_pct_max.j1", x, "%");
        out.metric("points.j1", n as f64, "count");
        for (name, s) in [("positive", sp), ("negative", sn)] {
            out.metric(
                format!("fit_error_pct_mean.j1.{name}"),
                s.error_pct_mean,
                "%",
            );
            out.metric(format!("fit_error_pct_max.j1.{name}"), s.error_pct_max, "%");
        }
    }
    for (name, b) in [("positive", law1.positive), ("negative", law1.negative)] {
        out.metric(format!("j1.{name}.a1"), b.a1, "N·m");
        out.metric(format!("j1.{name}.a2"), b.a2, "N·m");
        out.metric(format!("j1.{name}.a3"), b.a3, "rad");
        out.metric(format!("j1.{name}.a3_deg"), b.a3.to_degrees(), "deg");
        out.metric(format!("j1.{name}.a4"), b.a4, "N·m·s/rad");
        out.metric(format!("j1.{name}.a5"), b.a5, "N·m·s/rad");
    }
    let t1 = point_errors(&FrictionLaw::AdeptJoint1(law1), &truth1, &j1_all, 1.0);
    out.metric("truth_error_pct_mean.j1", t1.pct_mean, "%");
    out.metric("truth_error_pct_max.j1", t1.pct_max, "%");
    // Per-angle Coulomb + viscous fits (Figures 86-87).
    let mut per_angle = Vec::new();
    for (q2, rec) in &j1_runs {
        let start = AsymmetricCoulombViscous {
            positive: CoulombViscous {
                coulomb: 1.0,
                viscous: 0.0,
            },
            negative: CoulombViscous {
                coulomb: 1.0,
                viscous: 0.0,
            },
        };
        if let Ok(f) = fit_asymmetric_coulomb_viscous(&rec.cropped, &start, &fit_cfg) {
            if f.both_fitted() {
                per_angle.push((*q2, f.law()));
            }
        }
    }

    // ---- joint 2 (4.3.4.2)
    let base = n_runs - 2.0;
    let mut q0 = p.q_hold.clone();
    q0[1] = p.joint2.centre;
    let rec2 = record(
        &p,
        &setup,
        1,
        &q0,
        &p.joint2,
        false,
        (base / n_runs, (base + 1.0) / n_runs),
    )?;
    let fit2 = fit_coulomb(&rec2.cropped, &CoulombFriction { a1: 1.0 }, &fit_cfg)
        .map_err(|e| super::failed("joint 2 fit", e))?;
    fitted(&fit2, "joint 2")?;
    let law2 = fit2.law();
    if let Some(r) = fit2.report() {
        out.metric("fit_error_pct_mean.j2", r.stats.error_pct_mean, "%");
        out.metric("fit_error_pct_max.j2", r.stats.error_pct_max, "%");
        out.metric("points.j2", r.stats.points as f64, "count");
    }
    out.metric("j2.a1", law2.a1, "N·m");
    let truth2 = match plant.friction.laws[1] {
        FrictionLaw::Coulomb(c) => FrictionLaw::Coulomb(CoulombFriction {
            a1: c.a1 * scale(1),
        }),
        other => other,
    };
    let t2 = point_errors(&FrictionLaw::Coulomb(law2), &truth2, &rec2.cropped, 1.0);
    out.metric("truth_error_pct_mean.j2", t2.pct_mean, "%");
    out.metric("truth_error_pct_max.j2", t2.pct_max, "%");

    // ---- joint 3 (4.3.4.3)
    let mut q0 = p.q_hold.clone();
    q0[2] = p.joint3.centre;
    let rec3 = record(
        &p,
        &setup,
        2,
        &q0,
        &p.joint3,
        true,
        ((base + 1.0) / n_runs, 1.0),
    )?;
    let start3 = AsymmetricCoulombViscous {
        positive: CoulombViscous {
            coulomb: 1.0,
            viscous: 0.0,
        },
        negative: CoulombViscous {
            coulomb: 1.0,
            viscous: 0.0,
        },
    };
    let fit3 = fit_asymmetric_coulomb_viscous(&rec3.cropped, &start3, &fit_cfg)
        .map_err(|e| super::failed("joint 3 fit", e))?;
    fitted(&fit3.positive, "joint 3, positive velocity")?;
    fitted(&fit3.negative, "joint 3, negative velocity")?;
    let law3 = fit3.law();
    if let (Some(sp), Some(sn)) = (fit3.positive.report(), fit3.negative.report()) {
        let (m, x, n) = combined(&[&sp.stats, &sn.stats]);
        out.metric("fit_error_pct_mean.j3", m, "%");
        out.metric("fit_error_pct_max.j3", x, "%");
        out.metric("points.j3", n as f64, "count");
        for (name, s) in [("positive", &sp.stats), ("negative", &sn.stats)] {
            out.metric(
                format!("fit_error_pct_mean.j3.{name}"),
                s.error_pct_mean,
                "%",
            );
            out.metric(format!("fit_error_pct_max.j3.{name}"), s.error_pct_max, "%");
        }
    }
    for (name, b) in [("positive", law3.positive), ("negative", law3.negative)] {
        out.metric(format!("j3.{name}.a1"), b.coulomb, "N");
        out.metric(format!("j3.{name}.a2"), b.viscous, "N·s/m");
    }
    let delta = rec3.gravity_error;
    out.metric("gravity_error_j3_n", delta, "N");
    let asym = law3.negative.coulomb - law3.positive.coulomb;
    out.metric("j3.coulomb_asymmetry_n", asym, "N");
    // The friction the joint-3 observer should see: the plant's law with the gravity error
    // moved into it (F − δ moving +, F + δ moving −).
    let truth3 = match plant.friction.laws[2] {
        FrictionLaw::AsymmetricCoulombViscous(l) => {
            FrictionLaw::AsymmetricCoulombViscous(AsymmetricCoulombViscous {
                positive: CoulombViscous {
                    coulomb: (l.positive.coulomb * scale(2) - delta).max(0.0),
                    viscous: l.positive.viscous * scale(2),
                },
                negative: CoulombViscous {
                    coulomb: (l.negative.coulomb * scale(2) + delta).max(0.0),
                    viscous: l.negative.viscous * scale(2),
                },
            })
        }
        other => other,
    };
    let t3 = point_errors(
        &FrictionLaw::AsymmetricCoulombViscous(law3),
        &truth3,
        &rec3.cropped,
        1.0,
    );
    out.metric("truth_error_pct_mean.j3", t3.pct_mean, "%");
    out.metric("truth_error_pct_max.j3", t3.pct_max, "%");

    // ---- checks: at least as good as the thesis's fits (Table 8, 4.3.4.2), and the plant
    // friction recovered.
    out.check("fit_error_pct_mean.j1.positive", "<=", 3.3);
    out.check("fit_error_pct_max.j1.positive", "<=", 10.1);
    out.check("fit_error_pct_mean.j1.negative", "<=", 2.6);
    out.check("fit_error_pct_max.j1.negative", "<=", 9.0);
    out.check("fit_error_pct_max.j2", "<=", 10.2);
    for j in 1..=3 {
        out.check(
            &format!("truth_error_pct_max.j{j}"),
            "<",
            p.checks.truth_error_pct_max,
        );
    }
    let want = 2.0 * delta;
    let rel = if want != 0.0 {
        100.0 * (asym - want).abs() / want.abs()
    } else {
        f64::NAN
    };
    out.metric("j3.coulomb_asymmetry_error_pct", rel, "%");
    out.check(
        "j3.coulomb_asymmetry_error_pct",
        "<",
        p.checks.asymmetry_tolerance_pct,
    );
    out.notes.push(format!(
        "joint 1: {} runs at q2 = {:?} rad, {} fitted points; the plant's joint-1 law is Table 8 as restored, \
         so the fitted coefficients should approach it (truth_error_*); thesis Table 8: positive 3.18, .142, \
         -2.1 deg, .28, .27; negative 4.12, .42, -7.4 deg, .77, .62",
        p.joint1.q2_angles.len(),
        p.joint1.q2_angles,
        j1_all.len()
    ));
    out.notes.push(format!(
        "joint 3: the plant's Coulomb level is symmetric; the controller's gravity compensation is off by \
         {delta:.3} N, so the observer sees F - delta moving down (+) and F + delta moving up: recovered \
         asymmetry {asym:.3} N vs 2 delta = {want:.3} N (thesis Table 9: 14.58 - 6.01 = 8.57 N)"
    ));
    out.notes.push(
        "joint 4 is not fitted (4.3.4.4: its estimate is too noisy for a model and its ~0.1 N·m friction is \
         negligible against the user's forces)"
            .into(),
    );

    let (series, plots) = outputs(
        &j1_runs, &j1_all, &law1, &per_angle, &rec2, &law2, &rec3, &law3,
    );
    out.series = series;
    out.plots = plots;
    crate::progress::report(1.0);
    Ok(out)
}

#[allow(clippy::too_many_arguments)]
fn outputs(
    j1_runs: &[(f64, Recording)],
    j1_all: &[Sample],
    law1: &AdeptJoint1Friction,
    per_angle: &[(f64, AsymmetricCoulombViscous)],
    rec2: &Recording,
    law2: &CoulombFriction,
    rec3: &Recording,
    law3: &AsymmetricCoulombViscous,
) -> (Vec<Series>, Vec<Plot>) {
    let mut series = Vec::new();
    let mut plots = Vec::new();
    // Samples with the fitted model at each point.
    let mut s1 = Series::new(
        "joint1_samples",
        &[
            "t_s",
            "q2_rad",
            "qd1_rad_s",
            "estimate_nm",
            "fit_nm",
            "fit_x0.9_nm",
        ],
    );
    for s in j1_all {
        let f = law1.magnitude(s.qd, s.q2);
        s1.push(&[s.t, s.q2, s.qd, s.estimate, f, 0.9 * f]);
    }
    series.push(s1);
    let mut s2 = Series::new(
        "joint2_samples",
        &["t_s", "qd2_rad_s", "estimate_nm", "fit_nm"],
    );
    for s in &rec2.cropped {
        s2.push(&[s.t, s.qd, s.estimate, law2.magnitude()]);
    }
    series.push(s2);
    let mut s3 = Series::new("joint3_samples", &["t_s", "qd3_m_s", "estimate_n", "fit_n"]);
    for s in &rec3.cropped {
        s3.push(&[s.t, s.qd, s.estimate, law3.magnitude(s.qd)]);
    }
    series.push(s3);

    // Figure 57/85: joint 1's estimate against time (first angle), the whole recording.
    if let Some((q2, rec)) = j1_runs.first() {
        let est: Vec<(f64, f64)> = rec.raw.iter().map(|s| (s.t, s.estimate)).collect();
        let vel: Vec<(f64, f64)> = rec.raw.iter().map(|s| (s.t, s.qd)).collect();
        plots.push(plot("joint1_estimate.svg", &format!(
                "Figures 57/85: joint 1 friction estimate during its sinusoid (q2 = {q2} rad), discontinuous composite law, other joints uncompensated"
            ), &Chart {
                title: format!("Figures 57/85: joint 1 friction estimate (q2 = {q2} rad)"),
                x_label: "time (s)".into(),
                y_label: "estimate (N·m), joint 1 velocity (rad/s)".into(),
                series: vec![PlotSeries::line("friction estimate", est), PlotSeries::line("joint 1 velocity", vel)],
                ..Default::default()
            }));
    }
    // Figures 86-87: per-angle Coulomb and viscous coefficients with the (C.1) curves.
    let grid: Vec<f64> = (0..=100).map(|i| -2.2 + 4.4 * i as f64 / 100.0).collect();
    let c1 = |b: &AdeptJoint1Branch, q2: f64| b.a1 + b.a2 * (q2 - b.a3).cos();
    let v1 = |b: &AdeptJoint1Branch, q2: f64| b.a4 + b.a5 * (q2 - b.a3).cos();
    let pts = |f: &dyn Fn(&AsymmetricCoulombViscous) -> f64| {
        per_angle
            .iter()
            .map(|(q2, l)| (*q2, f(l)))
            .collect::<Vec<_>>()
    };
    plots.push(plot("joint1_coulomb_vs_q2.svg", "Figure 86: joint 1 Coulomb coefficient against the joint 2 angle (per-angle fits and eq. C.1)", &Chart {
            title: "Figure 86: joint 1 Coulomb coefficient vs joint 2 angle".into(),
            x_label: "joint 2 angle (rad)".into(),
            y_label: "Coulomb coefficient (N·m)".into(),
            series: vec![
                PlotSeries::points("per-angle fit, positive", pts(&|l| l.positive.coulomb)),
                PlotSeries::points("per-angle fit, negative", pts(&|l| l.negative.coulomb)),
                PlotSeries::line("C.1, positive", grid.iter().map(|q| (*q, c1(&law1.positive, *q))).collect()),
                PlotSeries::line("C.1, negative", grid.iter().map(|q| (*q, c1(&law1.negative, *q))).collect()),
            ],
            ..Default::default()
        }));
    plots.push(plot("joint1_viscous_vs_q2.svg", "Figure 87: joint 1 viscous coefficient against the joint 2 angle (per-angle fits and eq. C.1)", &Chart {
            title: "Figure 87: joint 1 viscous coefficient vs joint 2 angle".into(),
            x_label: "joint 2 angle (rad)".into(),
            y_label: "viscous coefficient (N·m·s/rad)".into(),
            series: vec![
                PlotSeries::points("per-angle fit, positive", pts(&|l| l.positive.viscous)),
                PlotSeries::points("per-angle fit, negative", pts(&|l| l.negative.viscous)),
                PlotSeries::line("C.1, positive", grid.iter().map(|q| (*q, v1(&law1.positive, *q))).collect()),
                PlotSeries::line("C.1, negative", grid.iter().map(|q| (*q, v1(&law1.negative, *q))).collect()),
            ],
            ..Default::default()
        }));
    // Figure 88: estimate vs fit, negative velocity, point by point.
    let neg: Vec<&Sample> = j1_all.iter().filter(|s| s.qd < 0.0).collect();
    let idx = |f: &dyn Fn(&Sample) -> f64| {
        neg.iter()
            .enumerate()
            .map(|(i, s)| (i as f64, f(s)))
            .collect::<Vec<_>>()
    };
    plots.push(plot("joint1_fit_accuracy.svg", "Figure 88: curve-fit accuracy of the joint 1 model, negative velocity: estimates, the fit and 90 % of it", &Chart {
            title: "Figure 88: joint 1 model accuracy, negative velocity".into(),
            x_label: "fitted point".into(),
            y_label: "friction magnitude (N·m)".into(),
            series: vec![
                PlotSeries::points("observer estimate", idx(&|s| s.estimate)),
                PlotSeries::line("curve fit", idx(&|s| law1.magnitude(s.qd, s.q2))),
                PlotSeries::line("90 % of the curve fit", idx(&|s| 0.9 * law1.magnitude(s.qd, s.q2))),
            ],
            ..Default::default()
        }));
    let scatter: Vec<(f64, f64)> = j1_all
        .iter()
        .map(|s| (law1.magnitude(s.qd, s.q2), s.estimate))
        .collect();
    let (lo, hi) = scatter
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
            (l.min(p.0), h.max(p.0))
        });
    plots.push(plot("joint1_estimate_vs_fit.svg", "Figure 88 (scatter): joint 1 observer estimate against the fitted model at every fitted point", &Chart {
            title: "Joint 1: observer estimate vs fitted model".into(),
            x_label: "fitted model (N·m)".into(),
            y_label: "observer estimate (N·m)".into(),
            series: vec![
                PlotSeries::points("fitted points", scatter),
                PlotSeries::line("estimate = fit", vec![(lo, lo), (hi, hi)]),
            ],
            ..Default::default()
        }));
    // Figure 58: joint 2.
    let vmax2 = rec2.cropped.iter().map(|s| s.qd.abs()).fold(0.0, f64::max);
    plots.push(plot(
        "joint2_friction_model.svg",
        "Figure 58: joint 2 friction estimate against velocity and the Coulomb model (4.7)",
        &Chart {
            title: "Figure 58: friction model extraction for joint 2".into(),
            x_label: "joint 2 velocity (rad/s)".into(),
            y_label: "friction estimate (N·m)".into(),
            series: vec![
                PlotSeries::points(
                    "observer estimate",
                    rec2.cropped.iter().map(|s| (s.qd, s.estimate)).collect(),
                ),
                PlotSeries::line(
                    "Coulomb model (4.7)",
                    vec![(-vmax2, law2.a1), (vmax2, law2.a1)],
                ),
            ],
            ..Default::default()
        },
    ));
    // Figure 59: joint 3.
    let vmax3 = rec3.cropped.iter().map(|s| s.qd.abs()).fold(0.0, f64::max);
    let line = |sign: f64| {
        (0..=20)
            .map(|i| sign * vmax3 * i as f64 / 20.0)
            .map(|v| (v, law3.magnitude(v)))
            .collect::<Vec<_>>()
    };
    plots.push(plot("joint3_friction_model.svg", "Figure 59: joint 3 friction estimate against velocity and the asymmetric Coulomb + viscous model (4.8)", &Chart {
            title: "Figure 59: friction model extraction for joint 3".into(),
            x_label: "joint 3 velocity (m/s)".into(),
            y_label: "friction estimate (N)".into(),
            series: vec![
                PlotSeries::points("observer estimate", rec3.cropped.iter().map(|s| (s.qd, s.estimate)).collect()),
                PlotSeries::line("model (4.8), positive", line(1.0)),
                PlotSeries::line("model (4.8), negative", line(-1.0)),
            ],
            ..Default::default()
        }));
    (series, plots)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::common::testing::{assert_err_names, assert_toml_is_default};

    #[test]
    fn embedded_toml_matches_the_defaults() {
        assert_toml_is_default::<Params>(ENTRY.name, TOML, Params::validate);
    }

    #[test]
    fn validation_names_the_key() {
        let mut p = Params::default();
        p.joint1.q2_angles.truncate(2);
        assert_err_names(p.validate(), "joint1.q2_angles");
        let mut p = Params::default();
        p.crop.skip_cycles = 3.0;
        assert_err_names(p.validate(), "crop.skip_cycles");
    }
}
