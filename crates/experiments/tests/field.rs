//! The 5.1 experiments end to end on shortened runs (the representative task without the
//! wrist training): every metric has its unit, and the closed-loop estimators meet their
//! goals where the shortening does not matter.

use heavylift_experiments::{run_experiment, MetricValue, Outcome};

fn num(o: &Outcome, k: &str) -> f64 {
    match o.metrics.get(k) {
        Some(MetricValue::Number(v)) => *v,
        other => panic!("metric {k}: {other:?}"),
    }
}

#[test]
fn payload_identification_meets_its_goals_in_closed_loop() {
    let (_, o) = run_experiment(
        "payload-identification",
        &["extraction_overrides=[\"training.enabled=false\"]".to_string()],
    )
    .unwrap();
    assert!(o.unit_problems().is_empty(), "{:?}", o.unit_problems());
    // The static procedure with realistic sensors (noise, bias, 17-bit encoders) against the
    // plant's payload (10 % heavier, several cm off).
    assert!(num(&o, "nominal_mass_error_pct").abs() > 9.0);
    assert!(num(&o, "nominal_com_error_m") > 0.02);
    for s in ["ideal", "realistic"] {
        assert!(num(&o, &format!("static_mass_error_pct.{s}")).abs() <= 1.0);
        assert!(num(&o, &format!("static_com_error_m.{s}")) <= 0.005);
    }
    // The online estimate during the (short) task.
    assert!(num(&o, "online_mass_error_pct").abs() <= 1.0);
    assert!(num(&o, "online_com_error_m") <= 0.005);
    // The weight removal with the identified payload is near the true one's and far better
    // than the nominal one's.
    let n = num(&o, "weight_removal_force_rest_max_n.nominal");
    let i = num(&o, "weight_removal_force_rest_max_n.identified");
    let t = num(&o, "weight_removal_force_rest_max_n.true");
    assert!(i < 0.2 * n && i < t + 15.0, "{n} {i} {t}");
}

#[test]
fn disturbance_study_runs_its_grid() {
    let (_, o) = run_experiment(
        "disturbance-study",
        &[
            "extraction_overrides=[\"training.enabled=false\"]".to_string(),
            "levels.sea_state=[0]".into(),
            "levels.payload_error=[0.0]".into(),
            "levels.sensor_error=[0.0]".into(),
            "levels.encoder_counts=[0, 4096]".into(),
        ],
    )
    .unwrap();
    assert!(o.unit_problems().is_empty(), "{:?}", o.unit_problems());
    assert_eq!(num(&o, "grid_points"), 2.0);
    for p in ["baseline", "enc4096"] {
        let t = num(&o, &format!("max_tracking_error_m.{p}"));
        assert!(t > 0.0 && t < 0.05, "{p}: {t}");
    }
    let grid = o.series.iter().find(|s| s.name == "grid").unwrap();
    assert_eq!(grid.rows.len(), 2);
}

#[test]
fn autonomous_transport_moves_stops_and_hands_back() {
    // The lift A → B (5 s of the task) as the leg: short, and no joint-6 crossover.
    let (_, o) = run_experiment(
        "autonomous-transport",
        &["leg.from_s=0".to_string(), "leg.to_s=5".into()],
    )
    .unwrap();
    assert!(o.unit_problems().is_empty(), "{:?}", o.unit_problems());
    assert_eq!(num(&o, "manual_time_s"), 5.0);
    for r in ["time", "power"] {
        assert_eq!(
            o.metrics.get(&format!("done.{r}")),
            Some(&MetricValue::Bool(true))
        );
        assert!(num(&o, &format!("autonomous_time_s.{r}")) < 5.0);
        assert!(num(&o, &format!("peak_speed_fraction_max.{r}")) <= 1.0);
        assert!(num(&o, &format!("peak_effort_fraction_max.{r}")) <= 1.0);
        assert!(num(&o, &format!("max_tracking_error_m.{r}")) <= 0.025);
        assert!(num(&o, &format!("final_error_m.{r}")) <= 0.01);
    }
    for s in ["push", "deadman", "estop"] {
        assert_eq!(
            o.metrics.get(&format!("stopped_by_reason.{s}")),
            Some(&MetricValue::Bool(true)),
            "{s}"
        );
        let d = num(&o, &format!("stop_distance_m.{s}"));
        let pr = num(&o, &format!("predicted_stop_distance_m.{s}"));
        assert!(d > 0.0 && d <= pr + 0.02, "{s}: {d} vs {pr}");
        let h = num(&o, &format!("handback_ratio.{s}"));
        assert!((h - 1.0).abs() < 0.05, "{s}: {h}");
    }
}
