//! The controller against the plant of `heavylift-sim` (an independent implementation of
//! the actuation: the plant maps motor torques to joint torques through its own
//! transmission rows and solves `Gᵀτ_m = g(q)` for its gravity hold).

mod common;

use common::{DT, Q_A};
use heavylift_control::{Controller, ControllerConfig, Joystick, OperatorInput};
use heavylift_model::io::{Commands, Hardware, Measurements};
use heavylift_model::{builtin, forward_kinematics, Data};
use heavylift_sim::{Plant, PlantParams};
use nalgebra::Isometry3;

fn plant_at(robot: &str, q: &[f64], friction: bool) -> Plant {
    let model = builtin(robot).unwrap();
    let mut p = PlantParams::for_model(&model);
    p.friction.enabled = friction && p.friction.enabled;
    let mut plant = Plant::new(model, p, None, Isometry3::identity()).unwrap();
    plant.set_state(q, &vec![0.0; q.len()]).unwrap();
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    // The plant computes its load-cell forces in `step`; one physics step at the hold makes
    // the first reading consistent (it reads 0 N before any step).
    plant.step().unwrap();
    plant
}

/// Runs `secs` of closed loop at 1 kHz; `input(t)` gives the operator input.
fn run(
    plant: &mut Plant,
    c: &mut Controller,
    m: &mut Measurements,
    cmd: &mut Commands,
    secs: f64,
    input: impl Fn(f64) -> OperatorInput,
    mut each: impl FnMut(&Plant, &Controller),
) {
    let steps = (secs / DT).round() as usize;
    for _ in 0..steps {
        plant.read(m);
        let t = m.time_s;
        c.update(t, DT, m, &input(t), cmd);
        plant.write(cmd);
        plant.advance(DT).unwrap();
        each(plant, c);
    }
}

#[test]
fn activation_is_bumpless_first_command_is_the_gravity_hold() {
    for (robot, q) in [
        ("heavy-lift-light", Q_A.to_vec()),
        ("heavy-lift-heavy", Q_A.to_vec()),
        ("adept-one", vec![0.4, 1.2, 0.05, 0.3]),
    ] {
        let mut plant = plant_at(robot, &q, true);
        let hold = plant.hold_torques();
        let model = plant.model().clone();
        let cells = ControllerConfig::for_robot(robot)
            .unwrap()
            .actuation
            .load_cells();
        let mut m = Measurements::new(&model, cells);
        let mut cmd = Commands::new(&model);
        let mut c =
            Controller::configure(model, ControllerConfig::for_robot(robot).unwrap()).unwrap();
        plant.read(&mut m);
        c.activate(&m).unwrap();
        assert_eq!(c.q_des(), m.q.as_slice(), "{robot}: q_des = q");
        c.update(m.time_s, DT, &m, &OperatorInput::default(), &mut cmd);
        assert!(!cmd.brake);
        for k in 0..hold.len() {
            let scale = hold.amax().max(1.0);
            assert!(
                (cmd.motor_torque[k] - hold[k]).abs() <= 1e-9 * scale,
                "{robot}: actuator {k}: {} vs hold {}",
                cmd.motor_torque[k],
                hold[k]
            );
        }
        if robot == "adept-one" {
            // Constant gravity compensation on joints 3 and 4 only (4.2.2): the SCARA's
            // vertical axes carry no gravity, so the hold is exactly that.
            assert_eq!(c.telemetry().tau_gravity[0], 0.0);
            assert!(c.telemetry().tau_gravity[2].abs() > 1.0);
        }
    }
}

#[test]
fn holds_still_with_friction_and_without() {
    for friction in [true, false] {
        let mut plant = plant_at("heavy-lift-light", &Q_A, friction);
        let model = plant.model().clone();
        let mut m = Measurements::new(&model, 3);
        let mut cmd = Commands::new(&model);
        let mut c =
            Controller::configure(model.clone(), ControllerConfig::heavy_lift_light()).unwrap();
        plant.read(&mut m);
        c.activate(&m).unwrap();
        let mut data = Data::new(&model);
        forward_kinematics(&model, &mut data, &Q_A).unwrap();
        let p0 = data.endpoint.translation.vector;
        let mut worst: f64 = 0.0;
        run(
            &mut plant,
            &mut c,
            &mut m,
            &mut cmd,
            2.0,
            |_| OperatorInput::default(),
            |p, _| {
                forward_kinematics(&model, &mut data, p.q()).unwrap();
                worst = worst.max((data.endpoint.translation.vector - p0).norm());
            },
        );
        assert!(c.status().fault.is_none());
        assert!(worst < 1e-4, "friction {friction}: drift {worst} m");
    }
}

#[test]
fn observer_learns_joint6_friction_and_recorder_keeps_magnitudes() {
    // Joint 6 driven back and forth by joint joystick commands; Table 24's joint 6 law.
    let mut plant = plant_at("heavy-lift-light", &Q_A, true);
    let model = plant.model().clone();
    let mut m = Measurements::new(&model, 3);
    let mut cmd = Commands::new(&model);
    let mut c = Controller::configure(model, ControllerConfig::heavy_lift_light()).unwrap();
    plant.read(&mut m);
    c.activate(&m).unwrap();
    let input = |t: f64| {
        let mut v = [0.0; 6];
        v[5] = 0.25 * (2.0 * core::f64::consts::PI * t / 6.0).sin();
        OperatorInput {
            joystick: Joystick::Joint(v),
            ..OperatorInput::default()
        }
    };
    let mut errs = Vec::new();
    run(&mut plant, &mut c, &mut m, &mut cmd, 9.0, input, |p, c| {
        let t = p.time_s();
        let qd = p.qd()[5];
        if t > 4.0 && qd.abs() > 0.1 {
            let truth = p.true_state().friction[5].abs();
            let est = c.observer_estimates()[5];
            errs.push((est - truth).abs() / truth);
        }
    });
    assert!(c.status().fault.is_none(), "{:?}", c.status());
    assert!(errs.len() > 2000, "{}", errs.len());
    errs.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let median = errs[errs.len() / 2];
    eprintln!(
        "joint 6 estimate vs true friction: median {median:.4}, 90th pct {:.4}",
        errs[errs.len() * 9 / 10]
    );
    assert!(median < 0.05, "median relative error {median}");
    let rec = c.recorder(5).unwrap();
    assert_eq!(rec.len(), 9000);
    assert!(c.recorder(0).is_none(), "no observer on joint 1");
    let last = rec.latest().unwrap();
    assert!(last.estimate_nm >= 0.0, "a magnitude");
    assert_eq!(last.tau_motor_nm, c.telemetry().motor_torque[5]);
    // â is the magnitude estimate (τ_fc = â·sgn q̇); it may undershoot below 0 while it
    // learns, but is positive once learnt.
    assert!(rec.iter().all(|s| s.estimate_nm.is_finite()));
    assert!(rec
        .iter()
        .filter(|s| s.t_s > 4.0)
        .all(|s| s.estimate_nm > 0.0));
}
