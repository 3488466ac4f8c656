//! `environment-step` round trip: experiment → CSV → `heavylift-tune` identification recovers
//! the plant's configured contact stiffness and damping (issue 8), for the default contact
//! and for another one; the run is deterministic; the force controller holds the commanded
//! force at equilibrium.

use heavylift_experiments::output::write_outcome;
use heavylift_experiments::{run_experiment, MetricValue, Outcome};
use heavylift_tune::environment::{
    identify_environment, read_step_log_csv, CsvColumns, EnvironmentIdParams,
};

fn metric(o: &Outcome, name: &str) -> f64 {
    match o.metrics.get(name) {
        Some(MetricValue::Number(v)) => *v,
        other => panic!("metric {name}: {other:?}"),
    }
}

fn run(overrides: &[&str]) -> (heavylift_experiments::ExperimentConfig, Outcome) {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    run_experiment("environment-step", &o).expect("environment-step runs")
}

#[test]
fn csv_round_trip_recovers_the_configured_contact() {
    let (config, outcome) = run(&[]);
    assert!(outcome.pass(), "{:?}", outcome.checks);
    let dir = std::env::temp_dir().join(format!("heavylift-envstep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    write_outcome(&dir, &outcome, &config).unwrap();
    for f in [
        "environment_step.csv",
        "step_response.svg",
        "quasi_static_press.svg",
        "decay_envelope.svg",
        "result.json",
    ] {
        assert!(dir.join(f).exists(), "{f}");
    }
    // the CSV alone, default column names and parameters (what `heavylift tune environment`
    // does), with M_P given as the experiment does
    let log = read_step_log_csv(&dir.join("environment_step.csv"), &CsvColumns::default()).unwrap();
    let id = identify_environment(
        &log.as_log(),
        &EnvironmentIdParams {
            payload_mass: metric(&outcome, "payload_mass_kg"),
            ..Default::default()
        },
    )
    .unwrap();
    let (k, b) = (2.7e6, 5.0e3);
    assert_eq!(metric(&outcome, "configured_stiffness_n_per_m"), k);
    assert_eq!(metric(&outcome, "configured_damping_n_s_per_m"), b);
    assert!((id.stiffness / k - 1.0).abs() < 0.10, "k {}", id.stiffness);
    assert!(
        (id.environment_damping / b - 1.0).abs() < 0.10,
        "b {}",
        id.environment_damping
    );
    // the CSV keeps full precision: the experiment's metrics are the same computation
    assert_eq!(
        id.stiffness,
        metric(&outcome, "identified_stiffness_n_per_m")
    );
    assert_eq!(
        id.environment_damping,
        metric(&outcome, "identified_damping_n_s_per_m")
    );
    assert_eq!(id.robot_mass, metric(&outcome, "identified_robot_mass_kg"));
    assert_eq!(
        id.natural_frequency_hz,
        metric(&outcome, "natural_frequency_hz")
    );
    // (B.1) against the model: the pad's mass along the press with the rest free
    let m_pad = metric(&outcome, "model_pad_mass_kg");
    assert!((id.oscillating_mass / m_pad - 1.0).abs() < 0.10);
    let f_model = (k / m_pad).sqrt() / (2.0 * std::f64::consts::PI);
    assert!((id.natural_frequency_hz / f_model - 1.0).abs() < 0.05);
    // Jᵀ·F force control: at equilibrium the contact force is the commanded step force
    // (2000 N), to within the 0.5 N recording noise averaged over the settled tail
    assert!(
        (id.steady_force - 2000.0).abs() < 0.5,
        "{}",
        id.steady_force
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn another_contact_is_recovered_and_runs_are_deterministic() {
    let set = [
        "contact.stiffness_n_per_m=6e5",
        "contact.damping_n_s_per_m=1500",
        "timing.ramp_s=0.6",
        "timing.hold_s=0.4",
        "timing.after_step_s=1.2",
    ];
    let (_, a) = run(&set);
    assert!(a.pass(), "{:?}", a.checks);
    assert!((metric(&a, "identified_stiffness_n_per_m") / 6e5 - 1.0).abs() < 0.10);
    assert!((metric(&a, "identified_damping_n_s_per_m") / 1500.0 - 1.0).abs() < 0.10);
    let (_, b) = run(&set);
    assert_eq!(
        a.series[0].to_csv(),
        b.series[0].to_csv(),
        "same inputs, same bits"
    );
    let mut other = set.to_vec();
    other.push("seed=99");
    let (_, c) = run(&other);
    assert_ne!(
        a.series[0].to_csv(),
        c.series[0].to_csv(),
        "the seed drives the noise"
    );
    assert!(c.pass());
}
