//! Benchmarks of one contact evaluation (`ContactModel::step`) on the thesis geometries.
//!
//! Run: `cargo bench -p heavylift-sim --bench contact`.

use heavylift_sim::contact::{ContactModel, ContactParams, PayloadState};
use heavylift_sim::environment::Environment;
use heavylift_sim::scenes::{FlatWingParams, LightPayloadParams, PegHoleParams, SlottedWingParams};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

fn main() {
    divan::main();
}

fn run(m: &mut ContactModel, state: &PayloadState) -> usize {
    let out = m
        .step(divan::black_box(state), &Point3::origin(), 1e-4)
        .map(|o| o.contact_count)
        .unwrap_or(0);
    divan::black_box(out)
}

/// Light payload, both lugs 10 mm into the slot, pressed up on the slot ceiling and against
/// one slot wall (28 contacts), small sliding twist so friction is exercised.
#[divan::bench]
fn slotted_wing_light_payload_in_slot(bencher: divan::Bencher) {
    let wing = SlottedWingParams {
        rear_chamfer_m: 3.18e-3,
        ..Default::default()
    };
    let p = LightPayloadParams::default();
    let mut m = ContactModel::new(
        Environment::new().with(wing.build(Isometry3::identity()).unwrap()),
        p.build().unwrap(),
        ContactParams::default(),
    )
    .unwrap();
    let pose = Isometry3::from_parts(
        nalgebra::Translation3::new(0.0022, -p.lug_top_y() + wing.slot_depth_m + 2e-5, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.001, 0.0),
    );
    let state = PayloadState {
        pose_world: pose,
        linear_velocity_world: Vector3::new(0.0, 0.0, 0.01),
        angular_velocity_world: Vector3::zeros(),
    };
    let n = run(&mut m, &state);
    assert!(n > 0);
    bencher.bench_local(|| run(&mut m, &state));
}

/// Light payload below the slotted wing, not touching (broad phase only).
#[divan::bench]
fn slotted_wing_light_payload_free(bencher: divan::Bencher) {
    let p = LightPayloadParams::default();
    let mut m = ContactModel::new(
        Environment::new().with(
            SlottedWingParams::default()
                .build(Isometry3::identity())
                .unwrap(),
        ),
        p.build().unwrap(),
        ContactParams::default(),
    )
    .unwrap();
    let state = PayloadState::at_rest(Isometry3::translation(0.1, -p.lug_top_y() - 0.02, 0.0));
    bencher.bench_local(|| run(&mut m, &state));
}

/// Light payload pressed flat on the flat wing (24 contacts).
#[divan::bench]
fn flat_wing_press(bencher: divan::Bencher) {
    let p = LightPayloadParams::default();
    let mut m = ContactModel::new(
        Environment::new().with(
            FlatWingParams::default()
                .build(Isometry3::identity())
                .unwrap(),
        ),
        p.build().unwrap(),
        ContactParams::default(),
    )
    .unwrap();
    let state = PayloadState::at_rest(Isometry3::translation(0.0, -p.lug_top_y() + 1e-5, 0.0));
    bencher.bench_local(|| run(&mut m, &state));
}

/// Adept peg 10 mm into the chamfered hole, against one side.
#[divan::bench]
fn peg_in_hole(bencher: divan::Bencher) {
    let p = PegHoleParams::default();
    let mut m = ContactModel::new(
        Environment::new().with(p.build_hole(Isometry3::identity()).unwrap()),
        p.build_peg().unwrap(),
        ContactParams::adept_peg(),
    )
    .unwrap();
    let state = PayloadState::at_rest(Isometry3::translation(1.6e-4, -p.peg_length_m + 0.01, 0.0));
    bencher.bench_local(|| run(&mut m, &state));
}
