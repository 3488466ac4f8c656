//! Eq. (2.19) fits: exact recovery, noise, bounds, per-sign fits and refusals.

mod common;

use common::{add_relative_noise, heavy_joint_recording, rel_err};
use heavylift_identify::evaluate::{point_errors, range_error, RangeSpec};
use heavylift_identify::{
    crop_samples, fit_motor_torque, fit_motor_torque_per_sign, CropConfig, FitOutcome,
    MotorTorqueFitConfig, Sample, SignSelection, Weighting,
};
use heavylift_model::friction::{FrictionLaw, MotorTorqueFriction, MotorTorqueFrictionPerSign};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn cropped(law: &MotorTorqueFriction, crop: &CropConfig) -> Vec<Sample> {
    let rec = heavy_joint_recording(&FrictionLaw::MotorTorque(*law), 60.0);
    crop_samples(&rec, crop).unwrap()
}

/// A start far from the truth (as after a first fit of a drifted joint).
fn far_start() -> MotorTorqueFriction {
    MotorTorqueFriction::new(3.0, 200.0, 0.05, 0.0)
}

#[test]
fn clean_data_recovers_table24_to_1e6_for_all_three_joints() {
    for (truth, crop) in [
        (MotorTorqueFriction::joint4(), CropConfig::joint4()),
        (MotorTorqueFriction::joint5(), CropConfig::joint5()),
        (MotorTorqueFriction::joint6(), CropConfig::joint6()),
    ] {
        let data = cropped(&truth, &crop);
        assert!(data.len() > 800, "{}", data.len());
        let out = fit_motor_torque(
            &data,
            &far_start(),
            SignSelection::Both,
            &MotorTorqueFitConfig::default(),
        )
        .unwrap();
        let r = out.report().expect("fitted");
        let a = r.law.alphas();
        let t = truth.alphas();
        for k in 0..4 {
            assert!(
                rel_err(a[k], t[k]) < 1e-6,
                "alpha{}: {} vs {} (stats {:?})",
                k + 1,
                a[k],
                t[k],
                r.stats
            );
        }
        assert_eq!(r.law.c, 8.8504);
        assert!(r.stats.converged);
        assert!(r.stats.residual_rms < 1e-6 * r.stats.error_abs_max.max(1.0) + 1e-8);
        assert!(r.stats.error_pct_max < 1e-5);
        assert!(r.stats.condition_jtj.is_finite() && r.stats.condition_jtj > 1.0);
        println!(
            "clean alpha2={} n={} cond={:.3e} evals={}",
            t[1], r.stats.points, r.stats.condition_jtj, r.stats.evaluations
        );
    }
}

/// 2 % multiplicative Gaussian noise on the estimate (seeded), fitted with both weightings.
/// The justified bounds are statistical:
/// * each parameter lies within 4 of its own reported standard errors (a 4σ band, ~6·10⁻⁵
///   two-sided per parameter for Gaussian errors), and those standard errors are small (the
///   ~1000 cropped points average the noise);
/// * with relative weighting (the maximum-likelihood fit for multiplicative noise) the
///   leverages sum to p = 4, so the RMS over the N points of the relative error of the fitted
///   model is σ·√(p/N) in expectation; we assert the *mean* error ≤ 2σ√(p/N) (mean ≤ RMS, and
///   RMS > 2σ√(p/N) means χ²₄ > 16: probability 0.003).
///
/// Consequence checked against the target (range error within ±10 %, here with
/// margin ±5 %): over the full velocity range × 150 % of the largest recorded torque.
#[test]
fn noisy_data_within_four_standard_errors() {
    for (seed, truth, crop) in [
        (1u64, MotorTorqueFriction::joint4(), CropConfig::joint4()),
        (2, MotorTorqueFriction::joint5(), CropConfig::joint5()),
        (3, MotorTorqueFriction::joint6(), CropConfig::joint6()),
    ] {
        let mut rec = heavy_joint_recording(&FrictionLaw::MotorTorque(truth), 60.0);
        add_relative_noise(&mut rec, 0.02, seed);
        let data = crop_samples(&rec, &crop).unwrap();
        for weighting in [Weighting::Absolute, Weighting::Relative] {
            let mut cfg = MotorTorqueFitConfig::default();
            cfg.fit.weighting = weighting;
            let out = fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).unwrap();
            let r = out.report().expect("fitted");
            let (a, t, se) = (r.law.alphas(), truth.alphas(), &r.stats.std_errors);
            for k in 0..4 {
                assert!(
                    (a[k] - t[k]).abs() <= 4.0 * se[k],
                    "{weighting:?} alpha{}: {} vs {} (se {})",
                    k + 1,
                    a[k],
                    t[k],
                    se[k]
                );
            }
            // standard errors: α1..α3 known to better than 3 %, α4 to better than 30 %
            for k in 0..3 {
                assert!(se[k] / t[k].abs() < 0.03, "se alpha{} = {}", k + 1, se[k]);
            }
            assert!(se[3] / t[3].abs() < 0.3, "se alpha4 = {}", se[3]);
            let (f, tr) = (
                FrictionLaw::MotorTorque(r.law),
                FrictionLaw::MotorTorque(truth),
            );
            let pe = point_errors(&f, &tr, &data, 1.0);
            let spec = RangeSpec::from_samples(&data, -0.45, 0.45, 1.5);
            let re = range_error(&f, &tr, &spec, 1.0).unwrap();
            let g = range_error(&f, &tr, &spec, 0.94).unwrap();
            println!(
                "noisy alpha2={} {weighting:?}: alphas {a:?} se {se:?} n={} points {:.3}% mean \
                 {:.3}% max; range [{:.3}, {:.3}]%, with 0.94 [{:.3}, {:.3}]%",
                t[1], pe.points, pe.pct_mean, pe.pct_max, re.min, re.max, g.min, g.max
            );
            if weighting == Weighting::Relative {
                let bound = 100.0 * 2.0 * 0.02 * (4.0 / data.len() as f64).sqrt();
                assert!(pe.pct_mean <= bound, "{} > {bound}", pe.pct_mean);
                // residual ≈ the noise: relative residual RMS ≈ 2 %
                let rel_rms = (data
                    .iter()
                    .map(|s| {
                        ((r.law.magnitude(s.qd, s.tau_motor) - s.estimate) / s.estimate).powi(2)
                    })
                    .sum::<f64>()
                    / data.len() as f64)
                    .sqrt();
                assert!(
                    (0.018..0.022).contains(&rel_rms),
                    "relative residual {rel_rms}"
                );
            }
            assert!(re.min > -5.0 && re.max < 5.0, "{} {}", re.min, re.max);
            // with the 0.94 gain nothing is over-compensated
            assert!(g.max < 0.0, "{}", g.max);
        }
    }
}

#[test]
fn start_from_previous_fit_is_cheaper() {
    let truth = MotorTorqueFriction::joint6();
    let data = cropped(&truth, &CropConfig::joint6());
    let cfg = MotorTorqueFitConfig::default();
    let far = fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).unwrap();
    let near = fit_motor_torque(&data, &truth, SignSelection::Both, &cfg).unwrap();
    let (fe, ne) = (
        far.report().unwrap().stats.evaluations,
        near.report().unwrap().stats.evaluations,
    );
    assert!(ne <= fe, "near {ne} far {fe}");
    assert!(rel_err(near.law().alpha2, truth.alpha2) < 1e-9);
}

#[test]
fn bounds_are_respected_and_reported() {
    let truth = MotorTorqueFriction::joint4();
    let data = cropped(&truth, &CropConfig::joint4());
    let mut cfg = MotorTorqueFitConfig::default();
    cfg.upper[0] = 5.0; // α1 truly 10
    let out = fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).unwrap();
    let r = out.report().unwrap();
    assert_eq!(r.law.alpha1, 5.0);
    assert_eq!(r.stats.at_bound, vec![true, false, false, false]);
    assert_eq!(r.stats.std_errors[0], 0.0);
    // the constrained optimum is worse than the free one but the rest adapted
    assert!(r.stats.residual_rms > 0.0);
    // a truly zero α3 with noise: estimate pinned on 0 or tiny positive, never negative
    let truth = MotorTorqueFriction::new(10.0, 350.0, 0.0, 2e-7);
    let mut rec = heavy_joint_recording(&FrictionLaw::MotorTorque(truth), 60.0);
    add_relative_noise(&mut rec, 0.02, 9);
    let data = crop_samples(&rec, &CropConfig::joint6()).unwrap();
    let out = fit_motor_torque(
        &data,
        &far_start(),
        SignSelection::Both,
        &MotorTorqueFitConfig::default(),
    )
    .unwrap();
    let l = out.law();
    assert!(l.alpha3 >= 0.0 && l.alpha1 >= 0.0 && l.alpha2 >= 0.0);
    l.validate().unwrap();
}

#[test]
fn fixed_parameters_allow_constant_torque_data() {
    // constant motor torque: α3, α4 not identifiable → refused unless fixed
    let truth = MotorTorqueFriction::joint5();
    let mut data = cropped(&truth, &CropConfig::joint5());
    for s in &mut data {
        s.tau_motor = 200.0;
        s.estimate = truth.magnitude(s.qd, s.tau_motor);
    }
    let mut cfg = MotorTorqueFitConfig::default();
    let out = fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).unwrap();
    assert!(
        matches!(&out, FitOutcome::NotEnoughExcitation { reason, previous }
            if reason.contains("torque spread") && *previous == far_start()),
        "{out:?}"
    );
    cfg.fixed = [false, false, true, true];
    let prev = truth.with_alphas([1.0, 10.0, truth.alpha3, truth.alpha4]);
    let out = fit_motor_torque(&data, &prev, SignSelection::Both, &cfg).unwrap();
    let l = out.report().expect("fitted with α3, α4 fixed").law;
    assert!(rel_err(l.alpha1, truth.alpha1) < 1e-6 && rel_err(l.alpha2, truth.alpha2) < 1e-6);
    assert_eq!((l.alpha3, l.alpha4), (truth.alpha3, truth.alpha4));
}

#[test]
fn per_sign_fit_recovers_asymmetric_friction() {
    let pos = MotorTorqueFriction::new(8.0, 420.0, 0.2, -1.5e-6);
    let neg = MotorTorqueFriction::new(12.0, 300.0, 0.15, -0.5e-6);
    let law = FrictionLaw::MotorTorquePerSign(MotorTorqueFrictionPerSign {
        positive: pos,
        negative: neg,
    });
    let rec = heavy_joint_recording(&law, 60.0);
    let data = crop_samples(&rec, &CropConfig::joint4()).unwrap();
    let cfg = MotorTorqueFitConfig::default();
    let start = MotorTorqueFrictionPerSign {
        positive: far_start(),
        negative: far_start(),
    };
    let ps = fit_motor_torque_per_sign(&data, &start, &cfg).unwrap();
    assert!(ps.both_fitted());
    let got = ps.law();
    for (g, t) in [(got.positive, pos), (got.negative, neg)] {
        for (a, b) in g.alphas().iter().zip(t.alphas()) {
            assert!(rel_err(*a, b) < 1e-6, "{a} vs {b}");
        }
    }
    let sym = fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).unwrap();
    assert!(ps.preferred_over(&sym, 0.1));
    // symmetric data: the per-sign fit is not worth it (with noise, no 10 % RMS gain)
    let mut rec = heavy_joint_recording(&FrictionLaw::MotorTorque(pos), 60.0);
    add_relative_noise(&mut rec, 0.02, 4);
    let data = crop_samples(&rec, &CropConfig::joint4()).unwrap();
    let ps = fit_motor_torque_per_sign(&data, &start, &cfg).unwrap();
    let sym = fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).unwrap();
    assert!(ps.both_fitted() && !ps.preferred_over(&sym, 0.1));
}

fn assert_refused(out: &FitOutcome<MotorTorqueFriction>, prev: &MotorTorqueFriction, key: &str) {
    match out {
        FitOutcome::NotEnoughExcitation { reason, previous } => {
            assert_eq!(previous, prev);
            assert!(reason.contains(key), "reason {reason:?} lacks {key:?}");
        }
        other => panic!("expected refusal ({key}), got {other:?}"),
    }
    assert_eq!(out.law(), *prev);
}

#[test]
fn degenerate_data_is_refused_and_keeps_the_previous_model() {
    let truth = MotorTorqueFriction::joint4();
    let prev = far_start();
    let cfg = MotorTorqueFitConfig::default();
    let good = cropped(&truth, &CropConfig::joint4());
    let fit = |d: &[Sample]| fit_motor_torque(d, &prev, SignSelection::Both, &cfg).unwrap();

    assert_refused(&fit(&[]), &prev, "points");
    assert_refused(&fit(&good[..10]), &prev, "points");

    let mut constant_speed = good.clone();
    for s in &mut constant_speed {
        s.qd = 0.2 * s.qd.signum();
        s.estimate = truth.magnitude(s.qd, s.tau_motor);
    }
    assert_refused(&fit(&constant_speed), &prev, "speed spread");

    let mut nan = good.clone();
    nan[37].estimate = f64::NAN;
    assert_refused(&fit(&nan), &prev, "non-finite");
    let mut inf = good.clone();
    inf[3].tau_motor = f64::INFINITY;
    assert_refused(&fit(&inf), &prev, "non-finite");

    let mut zero = good.clone();
    for s in &mut zero {
        s.estimate = 0.0;
    }
    assert_refused(&fit(&zero), &prev, "zero");

    // only two torque magnitudes: α2, α3, α4 on two levels of |Cτ| are collinear
    let mut two_levels = good.clone();
    for (i, s) in two_levels.iter_mut().enumerate() {
        s.tau_motor = if i % 2 == 0 { 100.0 } else { -600.0 };
        s.estimate = truth.magnitude(s.qd, s.tau_motor);
    }
    assert_refused(&fit(&two_levels), &prev, "cond");

    // all samples at rest (sign undefined) are not used
    let mut rest = good.clone();
    for s in &mut rest {
        s.qd = 0.0;
    }
    assert_refused(&fit(&rest), &prev, "points");

    // zero-mean noise as the "estimate": excitation is fine but no law explains it
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut noise = good.clone();
    for s in &mut noise {
        s.estimate = 50.0 * rng.gen_range(-1.0..1.0);
    }
    let out = fit(&noise);
    assert!(
        matches!(&out, FitOutcome::PoorFit { reason, previous } if reason.contains("residual RMS") && *previous == prev),
        "{out:?}"
    );

    // one-sign data asked for the other sign
    let pos_only: Vec<Sample> = good.iter().copied().filter(|s| s.qd > 0.0).collect();
    let out = fit_motor_torque(&pos_only, &prev, SignSelection::Negative, &cfg).unwrap();
    assert_refused(&out, &prev, "points");
}

#[test]
fn invalid_configuration_or_previous_is_an_error() {
    let data = cropped(&MotorTorqueFriction::joint5(), &CropConfig::joint5());
    let mut cfg = MotorTorqueFitConfig::default();
    cfg.lower[1] = -1.0;
    assert!(fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).is_err());
    let mut cfg = MotorTorqueFitConfig::default();
    cfg.lower[2] = 1.0;
    cfg.upper[2] = 0.5;
    assert!(fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).is_err());
    let mut cfg = MotorTorqueFitConfig::default();
    cfg.fit.tolerance = 0.0;
    assert!(fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).is_err());
    let mut prev = far_start();
    prev.alpha2 = f64::NAN;
    assert!(fit_motor_torque(
        &data,
        &prev,
        SignSelection::Both,
        &MotorTorqueFitConfig::default()
    )
    .is_err());
}

/// Garbage in: random estimates (negative, huge, tiny), random velocities and torques. The fit
/// may refuse or fit, but never panics and always returns a law that validates.
#[test]
fn garbage_never_panics_nor_gives_nan() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let cfg = MotorTorqueFitConfig::default();
    let mut fitted = 0;
    for trial in 0..40 {
        let n = rng.gen_range(0..120);
        let scale = 10f64.powi(rng.gen_range(-6..7));
        let data: Vec<Sample> = (0..n)
            .map(|k| Sample {
                t: k as f64 * 0.05,
                // odd trials: positive estimates with ±50 % scatter (fit, poorly but
                // within max_relative_rms); even trials: zero-mean noise (PoorFit)
                estimate: scale
                    * if trial % 2 == 1 {
                        rng.gen_range(0.5..1.5)
                    } else {
                        rng.gen_range(-1.0..1.0)
                    },
                qd: rng.gen_range(-2.0..2.0) * if trial % 3 == 0 { 1e-9 } else { 1.0 },
                tau_motor: rng.gen_range(-5000.0..5000.0),
                q2: 0.0,
            })
            .collect();
        let out = fit_motor_torque(&data, &far_start(), SignSelection::Both, &cfg).unwrap();
        let l = out.law();
        l.validate().unwrap();
        assert!(l.alphas().iter().all(|v| v.is_finite()));
        if let Some(r) = out.report() {
            fitted += 1;
            assert!(r.stats.residual_rms.is_finite());
            for (k, &a) in l.alphas().iter().enumerate() {
                assert!(a >= cfg.lower[k] && a <= cfg.upper[k]);
            }
        }
    }
    println!("garbage trials fitted: {fitted}/40");
    // zero-mean random estimates are explained by no law (residual RMS ≈ estimate RMS)
    assert!(fitted > 0 && fitted <= 20, "{fitted}");
}

#[test]
fn outcome_serializes_to_json() {
    let data = cropped(&MotorTorqueFriction::joint6(), &CropConfig::joint6());
    let out = fit_motor_torque(
        &data,
        &far_start(),
        SignSelection::Both,
        &MotorTorqueFitConfig::default(),
    )
    .unwrap();
    let j = serde_json::to_string(&out).unwrap();
    assert!(
        j.contains("\"outcome\":\"fitted\"") && j.contains("condition_jtj"),
        "{j}"
    );
    let refused = fit_motor_torque(
        &data[..5],
        &far_start(),
        SignSelection::Both,
        &MotorTorqueFitConfig::default(),
    )
    .unwrap();
    let j = serde_json::to_string(&refused).unwrap();
    assert!(j.contains("not-enough-excitation"), "{j}");
}

/// Drift run (issue 5): joint friction rises 30 % linearly over a 120 s recording. A refit on
/// the last 30 s window, started from the fit of the first 30 s, tracks the end-of-run law.
/// Expected bias: the window averages the drift over its span, i.e. a law 3.75 % (of the
/// initial level) below the final one, −2.9 % relative to it on average (the in-window drift
/// also correlates with the trajectory, which spreads the error over the range: measured
/// −5.4 % .. −0.1 %); the refit's range error must lie in [−6 %, +1 %] while the stale model
/// (fitted on 0-30 s, mean level 1.0375) under-compensates by ≈ 20 % (1.0375/1.3 − 1).
#[test]
fn refit_on_the_last_window_tracks_drifting_friction() {
    let base = MotorTorqueFriction::joint6();
    let duration = 120.0;
    let steady = heavy_joint_recording(&FrictionLaw::MotorTorque(base), duration);
    let drifted: Vec<Sample> = steady
        .iter()
        .map(|s| Sample {
            estimate: s.estimate * (1.0 + 0.3 * s.t / duration),
            ..*s
        })
        .collect();
    let cfg = MotorTorqueFitConfig::default();
    let first: Vec<Sample> = drifted.iter().copied().filter(|s| s.t < 30.0).collect();
    let first = crop_samples(&first, &CropConfig::joint6()).unwrap();
    let old = fit_motor_torque(&first, &far_start(), SignSelection::Both, &cfg)
        .unwrap()
        .law();
    let window = heavylift_identify::last_window(&drifted, 30.0);
    let recent = crop_samples(window, &CropConfig::joint6()).unwrap();
    let new = fit_motor_torque(&recent, &old, SignSelection::Both, &cfg).unwrap();
    assert!(new.is_fitted());
    let end_truth = base.with_alphas([
        base.alpha1,
        1.3 * base.alpha2,
        1.3 * base.alpha3,
        1.3 * base.alpha4,
    ]);
    let spec = RangeSpec::from_samples(&recent, -0.45, 0.45, 1.5);
    let tr = FrictionLaw::MotorTorque(end_truth);
    let stale = range_error(&FrictionLaw::MotorTorque(old), &tr, &spec, 1.0).unwrap();
    let fresh = range_error(&FrictionLaw::MotorTorque(new.law()), &tr, &spec, 1.0).unwrap();
    println!(
        "drift: stale [{:.2}, {:.2}]%, refit [{:.2}, {:.2}]%",
        stale.min, stale.max, fresh.min, fresh.max
    );
    assert!(stale.min < -18.0 && stale.max < -15.0);
    assert!(
        fresh.min > -6.0 && fresh.max < 1.0,
        "{} {}",
        fresh.min,
        fresh.max
    );
}
