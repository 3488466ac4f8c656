//! Benchmarks of the plant for development (the figures users compare are `heavylift bench`'s,
//! which times the same scenes): one physics step of heavy-lift-light with the light payload's
//! lugs pressed into the slotted wing, and one simulated second of each scene of
//! [`heavylift_sim::bench_scenes`] (the plant alone, a trivial PD + gravity at 1 kHz).
//!
//! Run: `cargo bench -p heavylift-sim --bench plant`.

use divan::{black_box, Bencher};
use heavylift_sim::bench_scenes::{Scene, SimulatedSecond};

fn main() {
    divan::main();
}

/// The scenes benchmarked.
const SCENES: [&str; 3] = ["free-arm", "slot-rigid", "slot-compliant"];

fn scene(name: &str) -> SimulatedSecond {
    SimulatedSecond::new(Scene::from_name(name).unwrap()).unwrap()
}

/// One physics step (0.5 ms) from the scene's start state (every iteration steps a copy of the
/// same state, so each measures the same work).
#[divan::bench(args = SCENES, sample_count = 200, sample_size = 32)]
fn step(bencher: Bencher, name: &str) {
    let warm = scene(name);
    bencher
        .with_inputs(|| warm.plant.clone())
        .bench_local_refs(|plant| black_box(plant.step()).unwrap());
}

/// One simulated second of the scene from its start state.
#[divan::bench(args = SCENES, sample_count = 20)]
fn one_simulated_second(bencher: Bencher, name: &str) {
    let warm = scene(name);
    bencher
        .with_inputs(|| warm.clone())
        .bench_local_values(|mut s| {
            s.run().unwrap();
            black_box(s.plant.q()[0])
        });
}
