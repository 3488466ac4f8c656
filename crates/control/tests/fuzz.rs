//! A short run of the fuzz example (`examples/fuzz`, 10^5 frames per robot in the release
//! figures of the README, 10^7): nothing it counts may happen.

#[path = "../examples/fuzz/engine.rs"]
#[allow(dead_code)]
mod engine;

#[test]
fn fuzzed_frames_break_nothing() {
    for (robot, seed) in [("heavy-lift-light", 11), ("adept-one", 12)] {
        let counts = engine::run(&engine::Settings {
            frames: 50_000,
            seed,
            robot: robot.into(),
            plant_share: 0.05,
            toml_mutations: 300,
        })
        .unwrap();
        assert_eq!(counts.failures(), 0, "{robot}: {counts:?}");
        assert!(
            counts.faulted_frames > 1000,
            "{robot}: the fuzz reaches the faults: {counts:?}"
        );
        assert!(counts.plant_frames > 0, "{robot}: {counts:?}");
    }
}
