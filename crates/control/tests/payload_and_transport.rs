//! The 5.1 additions to the controller against the plant: a live payload change
//! ([`Controller::set_payload`]) is bumpless and removes the integral's share of the gravity
//! error; a watched autonomous move ([`heavylift_control::autonomy`]) tracks its plan and a
//! handle push stops it on its path; and neither allocates on the real-time path (a
//! thread-local counting allocator, counting only while a flag is set).
#![allow(unsafe_code)] // a GlobalAlloc implementation is unsafe by definition

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use heavylift_control::autonomy::{
    plan_transport, PlanParams, StopReason, TransportExecutor, TransportState, WatchInput,
    WatchdogParams,
};
use heavylift_control::{Controller, ControllerConfig, Joystick, OperatorInput};
use heavylift_model::io::{Commands, Hardware, Measurements, Wrench};
use heavylift_model::{builtin, Inertia, Model};
use heavylift_sim::{Plant, PlantParams};
use nalgebra::{Isometry3, Vector3};

struct Counting;
thread_local! {
    static ACTIVE: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<usize> = const { Cell::new(0) };
}
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ACTIVE.with(|a| a.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ACTIVE.with(|a| a.get()) {
            COUNT.with(|c| c.set(c.get() + 1));
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

const DT: f64 = 1e-3;
const Q_A: [f64; 6] = [0.0, -1.047, 1.05, 1.047, std::f64::consts::FRAC_PI_6, 0.0];

/// The light payload 10 % heavier, its centre of mass 4 cm off.
fn true_payload(nominal: &Inertia) -> Inertia {
    Inertia {
        mass: nominal.mass * 1.1,
        com: nominal.com + Vector3::new(0.04, -0.03, 0.02),
        inertia_com: nominal.inertia_com * 1.1,
    }
}

fn rig(plant_model: &Model, friction: bool) -> (Plant, Measurements, Commands) {
    let mut p = PlantParams::for_model(plant_model);
    p.friction.enabled = friction;
    let mut plant = Plant::new(plant_model.clone(), p, None, Isometry3::identity()).unwrap();
    plant.set_state(&Q_A, &[0.0; 6]).unwrap();
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    plant.step().unwrap();
    (
        plant,
        Measurements::new(plant_model, 3),
        Commands::new(plant_model),
    )
}

fn counted<T>(f: impl FnOnce() -> T) -> (T, usize) {
    COUNT.with(|c| c.set(0));
    ACTIVE.with(|a| a.set(true));
    let r = f();
    ACTIVE.with(|a| a.set(false));
    (r, COUNT.with(|c| c.get()))
}

#[test]
fn a_live_payload_change_is_bumpless_and_allocation_free() {
    let nominal = builtin("heavy-lift-light").unwrap();
    let truth = nominal.with_payload(true_payload(&nominal.payload));
    // Frictionless: at rest the integrals alone take up the gravity error (with joint
    // friction a stuck joint's friction holds part of it).
    let (mut plant, mut m, mut cmd) = rig(&truth, false);
    // Without the friction observers: at rest they would take up part of a steady gravity
    // error too (and, frictionless, trade it slowly with the integrals), which would blur
    // what this test measures.
    let mut config = ControllerConfig::heavy_lift_light();
    config.compensation.observers = false;
    let mut c = Controller::configure(nominal.clone(), config).unwrap();
    plant.read(&mut m);
    c.activate(&m).unwrap();
    let input = OperatorInput::default();
    let step = |plant: &mut Plant, c: &mut Controller, m: &mut Measurements, cmd: &mut Commands| {
        plant.read(m);
        c.update(m.time_s, DT, m, &input, cmd);
        plant.write(cmd);
        plant.advance(DT).unwrap();
    };
    // Hold with the wrong payload: the integrals take up the gravity error.
    for _ in 0..4000 {
        step(&mut plant, &mut c, &mut m, &mut cmd);
    }
    // What the feedback supplies beyond the gravity model (PID + friction compensation).
    let correction = |c: &Controller| -> [f64; 6] {
        let t = c.telemetry();
        std::array::from_fn(|j| t.tau_pid[j] + t.tau_friction[j])
    };
    let integral_before = c.telemetry().tau_pid;
    let correction_before = correction(&c);
    let torque_before = cmd.motor_torque.clone();
    plant.read(&mut m);
    let ((), allocs) = counted(|| {
        c.set_payload(truth.payload, &m).unwrap();
    });
    assert_eq!(allocs, 0, "set_payload allocated");
    assert_eq!(c.model().payload, truth.payload);
    assert_eq!(c.model().bodies(), truth.bodies());
    c.update(m.time_s, DT, &m, &input, &mut cmd);
    // Bumpless: the command moved by far less than the compensation changed.
    let gravity_change = (c.telemetry().tau_pid[1] - integral_before[1]).abs();
    assert!(gravity_change > 100.0, "{gravity_change}");
    for k in 0..6 {
        let d = (cmd.motor_torque[k] - torque_before[k]).abs();
        assert!(
            d <= 0.02 * torque_before[k].abs().max(50.0),
            "actuator {k}: {d}"
        );
    }
    plant.write(&cmd);
    plant.advance(DT).unwrap();
    // With the right model the correction is gone: what the feedback supplies on the loaded
    // joints is a small fraction of what it was after 2 s.
    for k in 0..2000 {
        if k == 0 || k == 1999 {
            let after = correction(&c);
            for j in 0..6 {
                if correction_before[j].abs() > 20.0 {
                    let (a, b) = (after[j], correction_before[j]);
                    // At once the integrals' share is gone (joint 6, soft in Table 11, is
                    // still settling after 4 s: its P term keeps ~20 % for a moment).
                    let bound = if k == 0 { 0.25 } else { 0.05 };
                    assert!(
                        a.abs() < bound * b.abs(),
                        "joint {} at {k}: {a} vs {b}",
                        j + 1
                    );
                }
            }
        }
        step(&mut plant, &mut c, &mut m, &mut cmd);
    }
    // Refused: a non-physical payload changes nothing.
    let bad = Inertia {
        mass: -1.0,
        ..truth.payload
    };
    assert!(c.set_payload(bad, &m).is_err());
    assert_eq!(c.model().payload, truth.payload);
}

#[test]
fn a_watched_move_tracks_its_plan_and_a_push_stops_it() {
    let model = builtin("heavy-lift-light").unwrap();
    let config = ControllerConfig::heavy_lift_light();
    let goal = [0.3, -0.95, 1.1, 1.2, 0.4, 1.5];
    let plan = plan_transport(
        &model,
        &config.actuation,
        &Q_A,
        &goal,
        &PlanParams::default(),
    )
    .unwrap();
    let duration = plan.duration_s();
    assert!(duration > 2.0 && duration < 60.0, "{duration}");
    for (push, expect) in [
        (false, TransportState::Done),
        (
            true,
            TransportState::Stopped {
                reason: StopReason::HandlePush,
            },
        ),
    ] {
        let (mut plant, mut m, mut cmd) = rig(&model, true);
        let mut c = Controller::configure(model.clone(), config.clone()).unwrap();
        plant.read(&mut m);
        c.activate(&m).unwrap();
        let mut ex = TransportExecutor::new(plan.clone(), WatchdogParams::default()).unwrap();
        assert!(ex.start(m.time_s, &m));
        let t0 = m.time_s;
        let mut worst: f64 = 0.0;
        let mut allocs = 0;
        let steps = ((duration + 3.0) / DT) as usize;
        for _ in 0..steps {
            plant.read(&mut m);
            let t = m.time_s - t0;
            if push && t > 0.5 * duration {
                plant.set_handle_wrench(Wrench {
                    force: Vector3::new(0.0, 0.0, 80.0),
                    torque: Vector3::zeros(),
                });
            }
            let q_des: [f64; 6] = c.q_des().try_into().unwrap();
            let fault = c.status().fault.is_some();
            let (joy, n) =
                counted(|| ex.update(m.time_s, DT, &m, &WatchInput::default(), &q_des, fault));
            allocs += n;
            let input = OperatorInput {
                joystick: if ex.has_control() {
                    joy
                } else {
                    Joystick::None
                },
                ..OperatorInput::default()
            };
            c.update(m.time_s, DT, &m, &input, &mut cmd);
            assert!(c.status().fault.is_none());
            plant.write(&cmd);
            plant.advance(DT).unwrap();
            if ex.has_control() {
                for j in 0..6 {
                    worst = worst.max((plant.q()[j] - ex.q_plan()[j]).abs());
                }
            }
        }
        assert_eq!(allocs, 0, "the executor allocated");
        assert_eq!(ex.state(), expect);
        // The observers start from zero: joint 6's friction (Table 24) against Table 11's
        // soft joint 6 lags the plan by up to ~0.15 rad while they learn.
        assert!(worst < 0.2, "joint tracking {worst}");
        if push {
            let s = ex.path_position();
            assert!(s > 0.5 && s < 1.0, "{s}");
        } else {
            // The plan ends at the goal (the resolved-rate integration: within 0.1 mrad); the joints settle within the position
            // loops' friction band: joint 4's static friction (Table 24) against Table 11's
            // integral gain holds it ~10 mrad past the goal for many seconds (measured
            // 10.3 mrad, unchanged from 1 s to 8 s after the end).
            for j in 0..6 {
                assert!(
                    (c.q_des()[j] - goal[j]).abs() < 1e-4,
                    "plan end {}: {}",
                    j + 1,
                    c.q_des()[j]
                );
                assert!(
                    (plant.q()[j] - goal[j]).abs() < 0.02,
                    "joint {}: {}",
                    j + 1,
                    plant.q()[j]
                );
            }
        }
    }
}
