//! AdeptOne forms: (C.1)/(4.6) per sign, (4.7), (4.8) per sign.

mod common;

use common::{add_relative_noise, adept_joint1_recording, rel_err};
use heavylift_identify::{
    crop_samples, fit_adept_joint1, fit_asymmetric_coulomb_viscous, fit_coulomb,
    AdeptJoint1FitConfig, CropConfig, FitConfig, FitOutcome, Sample,
};
use heavylift_model::friction::{
    AdeptJoint1Branch, AdeptJoint1Friction, AsymmetricCoulombViscous, CoulombFriction,
    CoulombViscous, FrictionLaw,
};
use std::f64::consts::TAU;

fn far_branch() -> AdeptJoint1Branch {
    AdeptJoint1Branch {
        a1: 1.0,
        a2: 0.0,
        a3: 0.5,
        a4: 0.0,
        a5: 0.0,
    }
}

fn assert_branch_close(g: &AdeptJoint1Branch, t: &AdeptJoint1Branch, tol: f64) {
    for (name, a, b) in [
        ("a1", g.a1, t.a1),
        ("a2", g.a2, t.a2),
        ("a4", g.a4, t.a4),
        ("a5", g.a5, t.a5),
    ] {
        assert!(rel_err(a, b) < tol, "{name}: {a} vs {b}");
    }
    assert!((g.a3 - t.a3).abs() < tol, "a3: {} vs {}", g.a3, t.a3);
}

#[test]
fn joint1_c1_recovered_per_sign_from_clean_data() {
    let truth = AdeptJoint1Friction::table8();
    let rec = adept_joint1_recording(&FrictionLaw::AdeptJoint1(truth), 94.0);
    let data = crop_samples(&rec, &CropConfig::with_threshold(0.02)).unwrap();
    let start = AdeptJoint1Friction {
        positive: far_branch(),
        negative: far_branch(),
    };
    let out = fit_adept_joint1(&data, &start, &AdeptJoint1FitConfig::default()).unwrap();
    assert!(out.both_fitted(), "{out:?}");
    let law = out.law();
    assert_branch_close(&law.positive, &truth.positive, 1e-6);
    assert_branch_close(&law.negative, &truth.negative, 1e-6);
    let s = &out.positive.report().unwrap().stats;
    println!("C.1 clean: n={} cond={:.3e}", s.points, s.condition_jtj);
}

#[test]
fn joint1_c1_normalises_the_equivalent_parametrisation() {
    // a2 < 0 with a3 + π describes the same curve; the fit must return a2 ≥ 0, a3 ∈ (−π, π]
    let truth = AdeptJoint1Friction::table8();
    let rec = adept_joint1_recording(&FrictionLaw::AdeptJoint1(truth), 94.0);
    let data = crop_samples(&rec, &CropConfig::with_threshold(0.02)).unwrap();
    let flipped = AdeptJoint1Branch {
        a1: 3.0,
        a2: -0.2,
        a3: 3.0,
        a4: 0.3,
        a5: -0.3,
    };
    let start = AdeptJoint1Friction {
        positive: flipped,
        negative: flipped,
    };
    let out = fit_adept_joint1(&data, &start, &AdeptJoint1FitConfig::default()).unwrap();
    let law = out.law();
    assert_branch_close(&law.positive, &truth.positive, 1e-6);
    assert_branch_close(&law.negative, &truth.negative, 1e-6);
}

/// 3 % noise (the thesis's C.1 fits report 2.6-3.3 % mean error). Bound: 4 standard errors.
#[test]
fn joint1_c1_noisy_within_four_standard_errors() {
    let truth = AdeptJoint1Friction::table8();
    let mut rec = adept_joint1_recording(&FrictionLaw::AdeptJoint1(truth), 94.0);
    add_relative_noise(&mut rec, 0.03, 11);
    let data = crop_samples(&rec, &CropConfig::with_threshold(0.02)).unwrap();
    let out = fit_adept_joint1(&data, &truth, &AdeptJoint1FitConfig::default()).unwrap();
    for (o, t) in [
        (&out.positive, truth.positive),
        (&out.negative, truth.negative),
    ] {
        let r = o.report().expect("fitted");
        let g = r.law;
        let se = &r.stats.std_errors;
        for (k, (a, b)) in [g.a1, g.a2, g.a3, g.a4, g.a5]
            .into_iter()
            .zip([t.a1, t.a2, t.a3, t.a4, t.a5])
            .enumerate()
        {
            assert!(
                (a - b).abs() <= 4.0 * se[k],
                "a{}: {a} vs {b} (se {})",
                k + 1,
                se[k]
            );
        }
        // the thesis's mean fit error was ~3 % with ~3 % scatter: ours ≈ the noise level
        assert!(r.stats.error_pct_mean < 3.5, "{}", r.stats.error_pct_mean);
        println!("C.1 noisy: {g:?} se {se:?}");
    }
}

#[test]
fn joint1_without_q2_motion_is_refused_per_sign() {
    let truth = AdeptJoint1Friction::table8();
    let mut rec = adept_joint1_recording(&FrictionLaw::AdeptJoint1(truth), 40.0);
    for s in &mut rec {
        s.q2 = 0.3;
        s.estimate = truth.magnitude(s.qd, s.q2);
    }
    let data = crop_samples(&rec, &CropConfig::with_threshold(0.02)).unwrap();
    let out = fit_adept_joint1(&data, &truth, &AdeptJoint1FitConfig::default()).unwrap();
    for o in [&out.positive, &out.negative] {
        assert!(
            matches!(o, FitOutcome::NotEnoughExcitation { reason, .. } if reason.contains("joint 2")),
            "{o:?}"
        );
    }
    assert_eq!(out.law(), truth);
    // a tiny q2 range passes the range test but is caught by the condition number
    let mut rec = adept_joint1_recording(&FrictionLaw::AdeptJoint1(truth), 40.0);
    for s in &mut rec {
        s.q2 = 0.3 + 1e-4 * (s.t * 0.7).sin();
        s.estimate = truth.magnitude(s.qd, s.q2);
    }
    let data = crop_samples(&rec, &CropConfig::with_threshold(0.02)).unwrap();
    let cfg = AdeptJoint1FitConfig {
        min_q2_spread: 0.0,
        ..AdeptJoint1FitConfig::default()
    };
    let out = fit_adept_joint1(&data, &truth, &cfg).unwrap();
    assert!(
        matches!(&out.positive, FitOutcome::NotEnoughExcitation { reason, .. } if reason.contains("cond")),
        "{:?}",
        out.positive
    );
}

fn joint_recording(f: impl Fn(f64) -> f64, duration: f64) -> Vec<Sample> {
    let n = (duration * 200.0) as usize;
    (0..n)
        .map(|k| {
            let t = k as f64 / 200.0;
            let qd = 0.08 * (TAU * t / 6.0).sin() + 0.03 * (TAU * t / 2.3).sin();
            Sample {
                t,
                estimate: f(qd),
                qd,
                tau_motor: 0.0,
                q2: 0.0,
            }
        })
        .collect()
}

#[test]
fn joint2_coulomb_is_the_mean_estimate() {
    let law = CoulombFriction::default();
    let mut rec = joint_recording(|_| law.a1, 30.0);
    add_relative_noise(&mut rec, 0.05, 5);
    let data = crop_samples(&rec, &CropConfig::default()).unwrap();
    let out = fit_coulomb(&data, &CoulombFriction { a1: 1.0 }, &FitConfig::default()).unwrap();
    let mean = data.iter().map(|s| s.estimate).sum::<f64>() / data.len() as f64;
    let a1 = out.law().a1;
    assert!(rel_err(a1, mean) < 1e-10, "{a1} vs mean {mean}");
    assert!(rel_err(a1, 3.34) < 0.02);
    let se = out.report().unwrap().stats.std_errors[0];
    assert!((a1 - 3.34).abs() < 4.0 * se);
    // too few points
    let out = fit_coulomb(&data[..3], &law, &FitConfig::default()).unwrap();
    assert!(!out.is_fitted() && out.law() == law);
}

#[test]
fn joint3_asymmetric_coulomb_viscous_recovered_and_matches_closed_form() {
    let truth = AsymmetricCoulombViscous::table9();
    let law = FrictionLaw::AsymmetricCoulombViscous(truth);
    let clean = joint_recording(
        |qd| {
            law.magnitude(&heavylift_model::friction::FrictionInput {
                velocity: qd,
                ..Default::default()
            })
        },
        60.0,
    );
    let start = AsymmetricCoulombViscous {
        positive: CoulombViscous::default(),
        negative: CoulombViscous::default(),
    };
    let data = crop_samples(&clean, &CropConfig::default()).unwrap();
    let out = fit_asymmetric_coulomb_viscous(&data, &start, &FitConfig::default()).unwrap();
    let got = out.law();
    for (g, t) in [
        (got.positive, truth.positive),
        (got.negative, truth.negative),
    ] {
        assert!(rel_err(g.coulomb, t.coulomb) < 1e-9 && rel_err(g.viscous, t.viscous) < 1e-9);
    }
    // noisy: equals the ordinary least-squares line through each sign's points
    let mut noisy = clean.clone();
    add_relative_noise(&mut noisy, 0.05, 6);
    let data = crop_samples(&noisy, &CropConfig::default()).unwrap();
    let out = fit_asymmetric_coulomb_viscous(&data, &start, &FitConfig::default()).unwrap();
    for (branch, positive) in [(out.law().positive, true), (out.law().negative, false)] {
        let pts: Vec<(f64, f64)> = data
            .iter()
            .filter(|s| (s.qd > 0.0) == positive)
            .map(|s| (s.qd.abs(), s.estimate))
            .collect();
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let slope = sxy / sxx;
        assert!(
            rel_err(branch.viscous, slope) < 1e-8,
            "{} vs {slope}",
            branch.viscous
        );
        assert!(rel_err(branch.coulomb, my - slope * mx) < 1e-8);
    }
}

#[test]
fn joint3_negative_slope_is_pinned_at_zero_viscous() {
    // friction falling with speed (Stribeck-like): the bounded optimum has viscous = 0 and
    // coulomb = mean estimate
    let rec = joint_recording(|qd| 10.0 - 20.0 * qd.abs(), 30.0);
    let data = crop_samples(&rec, &CropConfig::default()).unwrap();
    let out = fit_asymmetric_coulomb_viscous(
        &data,
        &AsymmetricCoulombViscous::table9(),
        &FitConfig::default(),
    )
    .unwrap();
    let r = out.positive.report().unwrap();
    assert_eq!(r.law.viscous, 0.0);
    assert_eq!(r.stats.at_bound, vec![false, true]);
    let pos: Vec<f64> = data
        .iter()
        .filter(|s| s.qd > 0.0)
        .map(|s| s.estimate)
        .collect();
    let mean = pos.iter().sum::<f64>() / pos.len() as f64;
    assert!(rel_err(r.law.coulomb, mean) < 1e-9);
}

#[test]
fn joint3_constant_speed_is_refused() {
    let rec: Vec<Sample> = (0..2000)
        .map(|k| Sample {
            t: k as f64 * 0.005,
            estimate: 20.0,
            qd: if k < 1000 { 0.05 } else { -0.05 },
            ..Sample::default()
        })
        .collect();
    let data = crop_samples(&rec, &CropConfig::default()).unwrap();
    let prev = AsymmetricCoulombViscous::table9();
    let out = fit_asymmetric_coulomb_viscous(&data, &prev, &FitConfig::default()).unwrap();
    assert!(!out.positive.is_fitted() && !out.negative.is_fitted());
    assert_eq!(out.law(), prev);
}
