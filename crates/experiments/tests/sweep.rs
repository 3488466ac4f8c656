//! Sweeps: deterministic, shardable, and the perceiving operator inserts over the default
//! envelope (the 200-trial figures are in the README and the report, from `heavylift sweep
//! NAME --trials 200`; here 10 trials each, at least 9 of them inserted: the 95 % of issue
//! 13's 19-of-20 in half the test time).

use heavylift_experiments::sweep::{run_sweep, SweepOptions, SweepResult};
use serde_json::Value;

fn opts(
    experiment: &str,
    trials: usize,
    shard: Option<(usize, usize)>,
    set: &[&str],
) -> SweepOptions {
    SweepOptions {
        experiment: experiment.into(),
        trials,
        seed: 11,
        jobs: 2,
        shard,
        set: set.iter().map(|s| s.to_string()).collect(),
    }
}

/// The JSON without the wall time (the only field that may differ between runs).
fn without_wall(mut v: Value) -> Value {
    v.as_object_mut().unwrap().remove("wall_s");
    v
}

#[test]
fn sweeps_are_deterministic_and_three_shards_merge_into_the_whole() {
    // Short trials (3 s of the approach): what is compared is every drawn value and outcome.
    let set = ["envelope.max_duration_s=3"];
    let whole = run_sweep(&opts("misaligned-insertion", 4, None, &set), &|_| {}).unwrap();
    let again = run_sweep(&opts("misaligned-insertion", 4, None, &set), &|_| {}).unwrap();
    assert_eq!(without_wall(whole.to_json()), without_wall(again.to_json()));
    let parts: Vec<SweepResult> = (0..3)
        .map(|i| {
            let p = run_sweep(
                &opts("misaligned-insertion", 4, Some((i, 3)), &set),
                &|_| {},
            )
            .unwrap();
            // Through JSON, as `heavylift sweep merge` reads the shard files.
            SweepResult::from_json(&p.to_json()).unwrap()
        })
        .collect();
    assert_eq!(parts[0].trials.len(), 2);
    let merged = SweepResult::merge(parts).unwrap();
    assert_eq!(
        without_wall(merged.to_json()),
        without_wall(whole.to_json())
    );
    // Another seed draws other trials.
    let mut other = opts("misaligned-insertion", 4, None, &set);
    other.seed = 12;
    let other = run_sweep(&other, &|_| {}).unwrap();
    assert_ne!(other.trials[0].sampled, whole.trials[0].sampled);
    // Every drawn start is within the envelope (offset ±0.1 m across around −0.1 m, either
    // side; lowered only to clear the wing).
    for t in &whole.trials {
        let x = t.sampled["offset_x_m"].abs();
        assert!((0.0..=0.2 + 1e-12).contains(&x), "{x}");
        assert!(t.sampled["operator_delay_s"] >= 0.15 && t.sampled["operator_delay_s"] <= 0.35);
    }
}

fn at_least_9_of_10(experiment: &str) {
    let r = run_sweep(&opts(experiment, 10, None, &[]), &|_| {}).unwrap();
    let fails: Vec<String> = r
        .trials
        .iter()
        .filter(|t| !t.outcome.success)
        .map(|t| {
            format!(
                "trial {}: {:?} ({})",
                t.index, t.outcome.failure, t.outcome.note
            )
        })
        .collect();
    assert!(
        r.successes() >= 9,
        "{experiment}: {} of 10; {fails:?}",
        r.successes()
    );
}

#[test]
fn the_operator_inserts_the_aligned_payload_over_the_envelope() {
    at_least_9_of_10("aligned-insertion");
}

#[test]
fn the_operator_inserts_the_misaligned_payload_over_the_envelope() {
    at_least_9_of_10("misaligned-insertion");
}
