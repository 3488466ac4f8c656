//! `Controller::update` allocates nothing, in position mode (Cartesian and joint joystick,
//! recording), insertion mode (handle push, contact, tare, watchdog), across mode
//! switches, faults, acknowledgement and deactivation, on the heavy-lift manipulator and
//! the AdeptOne: a counting global allocator wraps the system one and the count must not
//! change across the calls (counted per thread, so the tests' threads do not disturb each
//! other). The gyro compensation (`GravityMode::AccelerometerAndGyro`) is covered too.
#![allow(unsafe_code)] // a GlobalAlloc implementation is unsafe by definition

mod common;

use std::alloc::{GlobalAlloc, Layout, System};

use common::{Rig, Q_A};
use heavylift_control::{Joystick, Mode, OperatorInput};
use nalgebra::Vector3;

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
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count_alloc();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn exercise(r: &mut Rig) {
    let cart = OperatorInput {
        joystick: Joystick::Cartesian([0.01, 0.02, 0.03, 0.0, 0.0, 0.02]),
        ..OperatorInput::default()
    };
    let mut jv = [0.0; 6];
    jv[r.model.dof() - 1] = 0.2;
    let joint = OperatorInput {
        joystick: Joystick::Joint(jv),
        ..OperatorInput::default()
    };
    let ins = OperatorInput {
        mode: Mode::Insertion,
        ..OperatorInput::default()
    };
    let tare = OperatorInput { tare: true, ..ins };
    let ack = OperatorInput {
        acknowledge: true,
        ..OperatorInput::default()
    };
    for i in 0..300 {
        r.m.qd[r.model.dof() - 1] = if i % 100 < 50 { 0.1 } else { -0.1 };
        r.step(&cart);
        r.step(&joint);
    }
    for _ in 0..150 {
        r.step(&tare);
    }
    r.m.handle_wrench.force = Vector3::new(0.0, 10.0, 60.0);
    r.m.contact_wrench.force += Vector3::new(0.0, 0.0, -200.0);
    for _ in 0..300 {
        r.step(&ins);
    }
    assert_eq!(r.c.mode(), Mode::Insertion);
    assert!(r.c.qd_des().iter().any(|v| *v != 0.0));
    r.m.handle_wrench.force = Vector3::zeros();
    for _ in 0..50 {
        r.step(&ins);
    }
    // Faults: a hold, then a brake, each acknowledged.
    let bad = OperatorInput {
        joystick: Joystick::Cartesian([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ..OperatorInput::default()
    };
    for _ in 0..20 {
        r.step(&bad);
    }
    assert_eq!(
        r.c.status().safe_action,
        heavylift_control::SafeAction::Hold
    );
    r.step(&ack);
    r.step(&OperatorInput::default());
    r.m.q[0] += 0.5;
    for _ in 0..20 {
        r.step(&OperatorInput::default());
    }
    assert_eq!(
        r.c.status().safe_action,
        heavylift_control::SafeAction::Brake
    );
    // The jumped reading needs confirming (the acknowledge rule of an encoder jump).
    r.step(&ack);
    assert!(r.c.status().safety.ack_refused.is_some());
    r.step(&OperatorInput::default());
    r.step(&OperatorInput {
        confirm_encoders: true,
        ..ack
    });
    assert!(r.c.status().fault.is_none());
    for _ in 0..50 {
        r.step(&cart);
    }
    r.c.deactivate();
    r.step(&cart);
}

#[test]
fn controller_update_does_not_allocate() {
    for (robot, q) in [
        ("heavy-lift-light", Q_A.to_vec()),
        ("adept-one", vec![0.3, 1.0, 0.05, 0.2]),
    ] {
        let mut r = Rig::new(robot, &q);
        r.activate();
        // Warm-up outside the counted region (nothing lazily allocates, but be fair).
        r.step(&OperatorInput::default());
        let before = allocs_so_far();
        exercise(&mut r);
        let after = allocs_so_far();
        assert_eq!(
            after - before,
            0,
            "{robot}: update allocated {} times",
            after - before
        );
        assert!(!r.c.recorder(q.len() - 1).unwrap().is_empty());
    }
}

#[test]
fn the_gyro_compensation_does_not_allocate() {
    let mut config = heavylift_control::ControllerConfig::for_robot("heavy-lift-light").unwrap();
    config.compensation.gravity = heavylift_control::GravityMode::AccelerometerAndGyro;
    let mut r = Rig::with_config("heavy-lift-light", &Q_A, config);
    r.activate();
    r.step(&OperatorInput::default());
    let before = allocs_so_far();
    for i in 0..200 {
        r.m.base_angular_velocity = Vector3::new(0.05 * (i as f64 * 0.01).sin(), 0.02, 0.0);
        r.step(&OperatorInput::default());
    }
    exercise(&mut r);
    assert_eq!(allocs_so_far() - before, 0, "update allocated");
}
