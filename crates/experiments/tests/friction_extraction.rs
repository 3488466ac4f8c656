//! `friction-extraction` end to end (one run, ~3 s optimised): the metrics named by issue 5
//! exist, the true parameters are Table 24's, the reported errors agree with the written
//! samples, the cropping rules hold on them, and with the training motion every joint is
//! identified within ±10 % over the expected range and the drift refit beats the stale law.

use heavylift_experiments::{run_experiment, MetricValue, Outcome, Series};
use heavylift_model::friction::MotorTorqueFriction;

fn num(o: &Outcome, k: &str) -> f64 {
    match o.metrics.get(k) {
        Some(MetricValue::Number(v)) => *v,
        other => panic!("metric {k}: {other:?}"),
    }
}

fn series<'a>(o: &'a Outcome, name: &str) -> &'a Series {
    o.series
        .iter()
        .find(|s| s.name == name)
        .unwrap_or_else(|| panic!("series {name}"))
}

fn col(s: &Series, c: &str) -> Vec<f64> {
    s.column(c)
        .unwrap_or_else(|| panic!("{}: column {c}", s.name))
}

#[test]
fn friction_extraction_runs_and_reports_tables_2_to_4() {
    let (_, o) = run_experiment("friction-extraction", &[]).unwrap();
    assert!(o.unit_problems().is_empty(), "{:?}", o.unit_problems());
    assert_eq!(o.unit("alpha2.j4"), Some("in·lbf"));
    let table24 = [
        MotorTorqueFriction::joint4(),
        MotorTorqueFriction::joint5(),
        MotorTorqueFriction::joint6(),
    ];
    for (k, j) in ["j4", "j5", "j6"].iter().enumerate() {
        // Stable names of issue 5, all present.
        for m in [
            "fit_error_pct_mean",
            "fit_error_pct_max",
            "range_error_pct_min",
            "range_error_pct_max",
            "drift_range_error_pct_min",
            "drift_range_error_pct_max",
        ] {
            assert!(o.metrics.contains_key(&format!("{m}.{j}")), "{m}.{j}");
        }
        // Table 2's simulated column is Table 24 (the task's friction scale is 1).
        let t = table24[k].alphas();
        for i in 0..4 {
            assert_eq!(num(&o, &format!("true_alpha{}.{j}", i + 1)), t[i]);
            assert!(o.metrics.contains_key(&format!("alpha{}.{j}", i + 1)));
        }
        // The drift run ends 30 % up.
        let end = num(&o, &format!("drift_friction_scale_end.{j}"));
        assert!((end - 1.3).abs() < 1e-3, "{end}");

        // The written cropped samples obey the 3.2.2 rules and reproduce Table 3's numbers.
        let s = series(&o, &format!("cropped_{j}"));
        let thr = if k == 0 { 0.03 } else { 0.005 };
        let t_s = col(s, "t_s");
        let qd = col(s, "qd_rad_s");
        assert_eq!(s.rows.len() as f64, num(&o, &format!("fit_points.{j}")));
        assert!(
            qd.iter().all(|v| v.abs() >= thr),
            "{j}: a point below {thr} rad/s"
        );
        // 20 Hz: kept points are at least one period apart.
        assert!(
            t_s.windows(2).all(|w| w[1] - w[0] >= 0.05 - 1e-6),
            "{j}: resampling"
        );
        let truth = col(s, "true_friction_magnitude_nm");
        let fit = col(s, "fit_magnitude_nm");
        let pct: Vec<f64> = truth
            .iter()
            .zip(&fit)
            .map(|(t, f)| 100.0 * (f - t).abs() / t)
            .collect();
        let mean = pct.iter().sum::<f64>() / pct.len() as f64;
        let max = pct.iter().copied().fold(0.0, f64::max);
        assert!((mean - num(&o, &format!("fit_error_pct_mean.{j}"))).abs() < 1e-9 * mean.max(1.0));
        assert!((max - num(&o, &format!("fit_error_pct_max.{j}"))).abs() < 1e-9 * max.max(1.0));

        // The range map's extremes are the reported ones, and the gain scales the errors:
        // 100·(g·F̂ − F)/F = g·e + 100·(g − 1) for every grid point.
        let map = series(&o, &format!("range_error_{j}"));
        let e: Vec<f64> = col(map, "error_pct")
            .into_iter()
            .filter(|v| v.is_finite())
            .collect();
        let lo = e.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = e.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(lo, num(&o, &format!("range_error_pct_min.{j}")));
        assert_eq!(hi, num(&o, &format!("range_error_pct_max.{j}")));
        let g = num(&o, "compensation_gain");
        let ff_hi = num(&o, &format!("ff_range_error_pct_max.{j}"));
        assert!((ff_hi - (g * hi + 100.0 * (g - 1.0))).abs() < 1e-9 * ff_hi.abs().max(1.0));
        // The velocity grid spans the joint's limit (0.5 rad/s) and the torque grid 1.5 × the
        // largest recorded motor torque.
        // (The grid is a linspace: its last point equals the end up to rounding.)
        let v = col(map, "velocity_rad_s");
        assert!((v.iter().copied().fold(0.0, f64::max) - 0.5).abs() < 1e-12);
        let tq = col(map, "motor_torque_nm");
        let t_max = num(&o, &format!("range_torque_max_nm.{j}"));
        assert!((tq.iter().copied().fold(0.0, f64::max) - t_max).abs() < 1e-12 * t_max);
    }
    // With the training motion every joint is identified within the thesis's aim (±10 % over
    // the range; Table 4: -2.6/+5.9, -18.3/none, -9.6/+3.2 %), the gain keeps the
    // compensation below the friction everywhere but for at most the 6 % of the check, and
    // the points the law was fitted to are as close as Table 3's (1.03, 8.9, 2.8 % mean).
    for (j, table3_mean) in [("j4", 1.03), ("j5", 8.9), ("j6", 2.8)] {
        assert!(num(&o, &format!("range_error_pct_min.{j}")) >= -10.0, "{j}");
        assert!(num(&o, &format!("range_error_pct_max.{j}")) <= 10.0, "{j}");
        assert!(
            num(&o, &format!("ff_range_error_pct_max.{j}")) <= 6.0,
            "{j}"
        );
        assert!(
            num(&o, &format!("fit_error_pct_mean.{j}")) < table3_mean,
            "{j}"
        );
        // The training sweeps each joint in both directions.
        let qd = col(series(&o, &format!("cropped_{j}")), "qd_rad_s");
        assert!(
            qd.iter().any(|v| *v > 0.1) && qd.iter().any(|v| *v < -0.1),
            "{j}"
        );
    }
    assert!(o.pass(), "{:?}", o.checks);
    // Refitting on the drifted data beats keeping the first fit, on every joint.
    let worst = |a: f64, b: f64| a.abs().max(b.abs());
    for j in ["j4", "j5", "j6"] {
        assert!(
            worst(
                num(&o, &format!("drift_range_error_pct_min.{j}")),
                num(&o, &format!("drift_range_error_pct_max.{j}"))
            ) < worst(
                num(&o, &format!("drift_stale_range_error_pct_min.{j}")),
                num(&o, &format!("drift_stale_range_error_pct_max.{j}"))
            ),
            "{j}"
        );
    }
    // The plots of Figures 22-24 and 88 are there.
    for f in [
        "range_error_j4.svg",
        "range_error_j5.svg",
        "range_error_j6.svg",
        "estimate_vs_fit_j6.svg",
        "drift_joint6_friction.svg",
    ] {
        let p = o
            .plots
            .iter()
            .find(|p| p.file == f)
            .unwrap_or_else(|| panic!("{f}"));
        assert!(
            p.svg.starts_with("<svg") && !p.svg.contains("plot failed"),
            "{f}"
        );
    }
    // The checks of issue 5 are made.
    for c in [
        "range_error_pct_min.j5 >= -20",
        "ff_range_error_pct_max.j4 <= 6",
        "drift_range_error_pct_min.j6 >= -20",
        "drift_ff_range_error_pct_max.j6 <= 6",
    ] {
        assert!(o.checks.iter().any(|x| x.name == c), "{c}");
    }
}
