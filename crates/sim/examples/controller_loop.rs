//! `Controller::update` in closed loop with the plant, as `heavylift bench` times it (position
//! mode: a Cartesian joystick on the free arm, reversing every second; insertion mode: a handle
//! push on the lugs pressed into the slot, rigid gripper), for profilers that count
//! instructions (`valgrind --tool=callgrind --toggle-collect='*Controller*update*'`).
//!
//! Prints a fingerprint of every motor command's bits: equal before and after a change that
//! keeps the controller bit for bit.
//!
//! Run: `cargo run --release -p heavylift-sim --example controller_loop -- [position|insertion]
//! [UPDATES]` (default position, 3000 updates at 1 kHz).

use heavylift_control::{Controller, ControllerConfig, Joystick, Mode, OperatorInput};
use heavylift_model::{Commands, Hardware, Measurements, Model};
use heavylift_sim::bench_scenes::{Scene, SimulatedSecond};
use heavylift_sim::Wrench;
use nalgebra::Vector3;

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let mode = match args.next().as_deref() {
        None | Some("position") => Mode::Position,
        Some("insertion") => Mode::Insertion,
        Some(other) => return Err(format!("unknown mode `{other}`")),
    };
    let updates: usize = match args.next() {
        Some(s) => s.parse().map_err(|_| format!("bad count `{s}`"))?,
        None => 3000,
    };
    let scene = if mode == Mode::Position {
        Scene::FreeArm
    } else {
        Scene::SlotRigid
    };
    let mut s = SimulatedSecond::new(scene)?;
    let model: Model = s.plant.model().clone();
    let mut c = Controller::configure(model.clone(), ControllerConfig::heavy_lift_light())
        .map_err(|e| e.to_string())?;
    let mut m = Measurements::new(&model, 3);
    let mut cmd = Commands::new(&model);
    s.plant.read(&mut m);
    c.activate(&m).map_err(|e| e.to_string())?;
    let cartesian = |sign: f64| OperatorInput {
        joystick: Joystick::Cartesian([0.0, 0.02 * sign, 0.03 * sign, 0.0, 0.0, 0.01 * sign]),
        ..OperatorInput::default()
    };
    let (forward, back) = (cartesian(1.0), cartesian(-1.0));
    let input = if mode == Mode::Position {
        forward
    } else {
        s.plant.set_handle_wrench(Wrench {
            force: Vector3::new(5.0, 0.0, 40.0),
            torque: Vector3::zeros(),
        });
        OperatorInput {
            mode: Mode::Insertion,
            ..OperatorInput::default()
        }
    };
    let dt = 1e-3;
    let per_period = ((dt / s.plant.params().physics_dt_s).round() as usize).max(1);
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    let mut faults = 0;
    let mut t = 0.0;
    for k in 0..updates {
        t += dt;
        s.plant.read(&mut m);
        let input = if mode == Mode::Position && (k / 1000) % 2 == 1 {
            &back
        } else {
            &input
        };
        let status = c.update(t, dt, &m, input, &mut cmd);
        faults += usize::from(status.fault.is_some());
        for v in &cmd.motor_torque {
            hash = (hash ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
        }
        s.plant.write(&cmd);
        for _ in 0..per_period {
            s.plant.step().map_err(|e| e.to_string())?;
        }
    }
    eprintln!("{mode:?}: {updates} updates, {faults} faulted; command bits {hash:016x}");
    Ok(())
}
