//! `Controller::update` allocates nothing with the safety supervisor on (both force
//! channels, the cross-check, plausibility, relief, stops, timing faults, acknowledge),
//! against the plant: a counting global allocator counts this thread's allocations around
//! the `update` calls only (the plant and the test's bookkeeping are not counted).
#![allow(unsafe_code)] // a GlobalAlloc implementation is unsafe by definition

use std::alloc::{GlobalAlloc, Layout, System};

use heavylift_control::supervisor::EStop;
use heavylift_control::{Controller, ControllerConfig, Joystick, Mode, OperatorInput};
use heavylift_model::builtin;
use heavylift_model::io::{Commands, Hardware, Measurements, Wrench};
use heavylift_sim::{Plant, PlantParams};
use nalgebra::{Isometry3, Vector3};

struct Counting;
thread_local! {
    static ALLOCS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocs() -> usize {
    ALLOCS.with(|c| c.get())
}

#[test]
fn supervised_update_does_not_allocate() {
    for (robot, q) in [
        (
            "heavy-lift-light",
            vec![
                0.0,
                -std::f64::consts::FRAC_PI_3,
                1.05,
                std::f64::consts::FRAC_PI_3,
                std::f64::consts::FRAC_PI_6,
                0.0,
            ],
        ),
        ("adept-one", vec![0.3, 1.0, 0.05, 0.2]),
    ] {
        let model = builtin(robot).unwrap();
        let mut config = ControllerConfig::for_robot(robot).unwrap();
        let dt = 1.0 / config.rate_hz;
        config.supervisor.joint_channel.handle_on_arm = true;
        let mut p = PlantParams::for_model(&model);
        p.apply_handle_wrench = true;
        p.sensors.force_noise_n = 0.5;
        let mut plant = Plant::new(model.clone(), p, None, Isometry3::identity()).unwrap();
        plant.set_state(&q, &vec![0.0; q.len()]).unwrap();
        let hold = plant.hold_torques();
        plant.preset_motor_torques(hold.as_slice());
        plant.step().unwrap();
        let cells = config.actuation.load_cells();
        let mut m = Measurements::new(&model, cells);
        let mut cmd = Commands::new(&model);
        let mut c = Controller::configure(model.clone(), config).unwrap();
        plant.read(&mut m);
        c.activate(&m).unwrap();
        let n = model.dof();
        let mut jv = [0.0; 6];
        jv[n - 1] = 0.2;
        let joint = OperatorInput {
            joystick: Joystick::Joint(jv),
            ..OperatorInput::default()
        };
        let ins = OperatorInput {
            mode: Mode::Insertion,
            ..OperatorInput::default()
        };
        let ack = OperatorInput {
            acknowledge: true,
            ..OperatorInput::default()
        };
        // (input, contact-sensor offset N, period factor, samples)
        let script: Vec<(OperatorInput, f64, f64, usize)> = vec![
            (joint, 0.0, 1.0, 300),
            (ins, 0.0, 1.0, 200),
            (ins, 1.0e4, 1.0, 100), // over-force: relief, hold
            (ins, 0.0, 1.0, 50),
            (OperatorInput::default(), 0.0, 1.0, 5),
            (ack, 0.0, 1.0, 2),
            (OperatorInput::default(), 0.0, 1.0, 5),
            (joint, 0.0, 1000.0, 1), // timing fault
            (ack, 0.0, 1.0, 2),
            (OperatorInput::default(), 0.0, 1.0, 5),
            (
                OperatorInput {
                    emergency_stop: Some(EStop::Category1),
                    ..joint
                },
                0.0,
                1.0,
                800,
            ),
            (OperatorInput::default(), 0.0, 1.0, 5),
            (ack, 0.0, 1.0, 2),
            (
                OperatorInput {
                    protective_stop: true,
                    ..joint
                },
                0.0,
                1.0,
                700,
            ),
            (OperatorInput::default(), 0.0, 1.0, 5),
            (ack, 0.0, 1.0, 2),
            (joint, 0.0, 1.0, 100),
        ];
        let mut counted = 0;
        let (mut relieved, mut braked, mut timing) = (false, false, false);
        let mut t = m.time_s;
        for (input, extra, factor, samples) in script {
            for _ in 0..samples {
                plant.read(&mut m);
                m.contact_wrench.force += Vector3::new(extra, 0.0, 0.0);
                plant.set_handle_wrench(Wrench::zero());
                t = m.time_s;
                let before = allocs();
                c.update(t, dt * factor, &m, &input, &mut cmd);
                counted += allocs() - before;
                let st = c.status();
                relieved |= st.safety.state == heavylift_control::supervisor::SafeState::Relieving;
                braked |= st.safety.state == heavylift_control::supervisor::SafeState::Braked;
                timing |= st.fault.is_some();
                plant.write(&cmd);
                plant.advance(dt).unwrap();
            }
        }
        let _ = t;
        assert!(
            relieved && braked && timing,
            "{robot}: the script reached every path"
        );
        assert_eq!(counted, 0, "{robot}: update allocated {counted} times");
    }
}
