//! Development aid: contact count and wall time per `ContactModel::step` of the light payload
//! pressed into the slotted wing (the benchmark scenario), without the bench harness.
//!
//! `cargo run --release -p heavylift-sim --example contact_timing`

use heavylift_sim::contact::{ContactModel, ContactParams, PayloadState};
use heavylift_sim::environment::Environment;
use heavylift_sim::scenes::{LightPayloadParams, SlottedWingParams};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

fn main() {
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
        Translation3::new(0.0022, -p.lug_top_y() + wing.slot_depth_m + 2e-5, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.001, 0.0),
    );
    let state = PayloadState {
        pose_world: pose,
        linear_velocity_world: Vector3::new(0.0, 0.0, 0.01),
        angular_velocity_world: Vector3::zeros(),
    };
    let out = m.step(&state, &Point3::origin(), 1e-4).unwrap();
    let n = 100_000;
    let t = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(
            m.step(std::hint::black_box(&state), &Point3::origin(), 1e-4)
                .ok(),
        );
    }
    println!(
        "samples {} contacts {} : {:?} per step",
        m.payload().points().len(),
        out.contact_count,
        t.elapsed() / n
    );
}
