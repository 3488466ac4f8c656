//! `ContactModel::step`, `ContactModel::evaluate`, `ShipMotion::eval` and the sensor models
//! allocate nothing after construction (counted with a wrapping global allocator).
//!
//! `unsafe` is allowed in this test binary only: implementing `GlobalAlloc` requires it.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};

use heavylift_sim::contact::{ContactModel, ContactParams, PayloadState};
use heavylift_sim::environment::Environment;
use heavylift_sim::scenes::{LightPayloadParams, SlottedWingParams, TippingWallParams};
use heavylift_sim::sensors::{sensor_rng, AccelerometerModel, ForceTorqueModel};
use heavylift_sim::ship::{SeaStateParams, ShipMotion, ShipMotionKind, ShipMotionParams};
use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

struct Counting;

// Counted per thread: only the test's own thread (the real-time path under test) counts, so
// the test harness's other threads cannot make the test flaky.
thread_local! {
    static ALLOCS_THREAD: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn count_alloc() {
    let _ = ALLOCS_THREAD.try_with(|c| c.set(c.get() + 1));
}

fn allocs_so_far() -> usize {
    ALLOCS_THREAD.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count_alloc();
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_alloc();
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn real_time_paths_do_not_allocate() {
    let wing = SlottedWingParams {
        rear_chamfer_m: 3.18e-3,
        ..Default::default()
    };
    let p = LightPayloadParams::default();
    let mut env = Environment::new().with(wing.build(Isometry3::identity()).unwrap());
    env.add(
        TippingWallParams::default()
            .build(Isometry3::translation(0.6, 0.0, 0.0))
            .unwrap(),
    );
    let mut m = ContactModel::new(env, p.build().unwrap(), ContactParams::default()).unwrap();
    let ship = ShipMotion::new(&ShipMotionParams {
        kind: ShipMotionKind::SeaState,
        sea_state: SeaStateParams {
            roll_significant_rad: 0.1,
            heave_significant_m: 0.5,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    let mut rng = sensor_rng(3, 1);
    let ft = ForceTorqueModel::jr3_67m25a();
    let acc = AccelerometerModel::typical();
    let before = allocs_so_far();
    let mut sum = 0.0;
    let mut contacts = 0usize;
    for i in 0..2000 {
        let t = i as f64 * 1e-4;
        let pose = Isometry3::from_parts(
            nalgebra::Translation3::new(
                0.002 * (t * 30.0).sin(),
                -p.lug_top_y() + 0.01 + 0.02 * t,
                0.01 * t,
            ),
            UnitQuaternion::from_euler_angles(0.0, 0.002 * t, 0.0),
        );
        let s = PayloadState {
            pose_world: pose,
            linear_velocity_world: Vector3::new(0.0, 0.02, 0.01),
            angular_velocity_world: Vector3::zeros(),
        };
        let out = m.step(&s, &Point3::origin(), 1e-4).unwrap();
        let _ = m.evaluate(&s, &Point3::origin()).unwrap();
        let b = ship.eval(t);
        let (f, _) = ft.apply(&mut rng, &out.wrench_world.force, &out.wrench_world.torque);
        let a = acc.apply(&mut rng, &b.specific_force_base(&Vector3::zeros()));
        sum += f.x + a.z;
        contacts += out.contact_count;
    }
    let after = allocs_so_far();
    assert!(
        sum.is_finite() && contacts > 1000,
        "the loop did real work ({contacts})"
    );
    assert_eq!(after - before, 0, "allocations in the real-time path");
}
