//! `fault-campaign` end to end, as the report runs it (about 10 s in the test profile: the
//! over-force and update-gap scenarios need their 2.5 s after the fault): every metric has its unit
//! (including the ones chosen at run time), every scenario reports its figures, and the
//! supervisor's guarantees hold: the peak under 1.1 × the limit, at most 50 ms over it, every
//! due fault detected, no false alarm, and a controlled stop that travels about its ramp.

use heavylift_experiments::{run_experiment, MetricValue, Outcome};

fn num(o: &Outcome, k: &str) -> f64 {
    match o.metrics.get(k) {
        Some(MetricValue::Number(v)) => *v,
        other => panic!("metric {k}: {other:?}"),
    }
}

fn flag(o: &Outcome, k: &str) -> bool {
    match o.metrics.get(k) {
        Some(MetricValue::Bool(v)) => *v,
        other => panic!("flag {k}: {other:?}"),
    }
}

#[test]
fn the_fault_campaign_keeps_the_force_under_its_limit() {
    let (_, o) = run_experiment("fault-campaign", &[]).unwrap();
    assert!(o.unit_problems().is_empty(), "{:?}", o.unit_problems());
    let failed: Vec<_> = o
        .checks
        .iter()
        .filter(|c| !c.pass)
        .map(|c| &c.name)
        .collect();
    assert!(failed.is_empty(), "failed checks: {failed:?}");
    let scenarios: Vec<String> = o
        .metrics
        .keys()
        .filter_map(|k| k.strip_prefix("peak_ratio.").map(str::to_string))
        .collect();
    assert!(scenarios.len() >= 18, "{scenarios:?}");
    for n in &scenarios {
        assert!(num(&o, &format!("peak_ratio.{n}")) <= 1.1, "{n}");
        assert!(num(&o, &format!("time_over_limit_s.{n}")) <= 0.05, "{n}");
        assert!(!flag(&o, &format!("false_alarm.{n}")), "{n}");
    }
    for n in ["estop-cat1", "protective-stop"] {
        let r = num(&o, &format!("stop_overrun_ratio.{n}"));
        assert!((0.8..=1.25).contains(&r), "{n}: {r}");
    }
    assert!(flag(&o, "over_force_survives_mode_toggle"));
    assert!(flag(&o, "over_force_cleared_by_acknowledge"));
    assert!(flag(&o, "slipped_encoder_ack_refused"));
    assert!(num(&o, "relieved_force_n") < num(&o, "relief_level_n"));
}
