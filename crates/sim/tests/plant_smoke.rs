//! Smoke tests of the plant: holding torques keep the arm still; friction holds it.

use heavylift_model::{builtin, Commands, Hardware, Measurements};
use heavylift_sim::{Plant, PlantParams};

#[test]
fn holding_torques_keep_the_arm_still() {
    let model = builtin("heavy-lift-light").unwrap();
    let mut params = PlantParams::for_model(&model);
    params.friction.enabled = false;
    let mut plant =
        Plant::new(model.clone(), params, None, nalgebra::Isometry3::identity()).unwrap();
    let q0 = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3];
    plant.set_state(&q0, &[0.0; 6]).unwrap();
    let hold = plant.hold_torques();
    let mut cmd = Commands::new(&model);
    cmd.motor_torque.copy_from(&hold);
    plant.preset_motor_torques(hold.as_slice());
    plant.write(&cmd);
    plant.advance(1.0).unwrap();
    for (a, b) in plant.q().iter().zip(q0) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
    let mut m = Measurements::new(&model, 3);
    plant.read(&mut m);
    // the load cells carry the arm
    assert!(
        m.load_cell_force.iter().any(|f| f.abs() > 100.0),
        "{:?}",
        m.load_cell_force
    );
    // the contact sensor reads the payload weight (156 kg · 9.81) in magnitude
    assert!(
        (m.contact_wrench.force.norm() - 156.0 * 9.81).abs() < 1.0,
        "{}",
        m.contact_wrench.force.norm()
    );
}

#[test]
fn friction_holds_an_unpowered_arm_joint_and_released_it_falls() {
    let model = builtin("heavy-lift-light").unwrap();
    let params = PlantParams::for_model(&model);
    let mut plant =
        Plant::new(model.clone(), params, None, nalgebra::Isometry3::identity()).unwrap();
    let q0 = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3];
    plant.set_state(&q0, &[0.0; 6]).unwrap();
    let hold = plant.hold_torques();
    let mut cmd = Commands::new(&model);
    cmd.motor_torque.copy_from(&hold);
    // Joint 6 unpowered: its gravity torque (~2.5 kN·m) exceeds its breakaway (~50 N·m at
    // zero motor torque) so it must fall; joint 5 with only a small gravity load sticks.
    cmd.motor_torque[5] = 0.0;
    plant.write(&cmd);
    plant.advance(0.5).unwrap();
    assert!((plant.q()[5] - q0[5]).abs() > 1e-3, "joint 6 should move");
}

#[test]
fn preset_torques_reach_the_load_cells_before_the_first_step() {
    let model = builtin("heavy-lift-light").unwrap();
    let params = PlantParams::for_model(&model);
    let s = params.actuation.shaft_rad_per_m();
    let mut plant =
        Plant::new(model.clone(), params, None, nalgebra::Isometry3::identity()).unwrap();
    let q0 = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3];
    plant.set_state(&q0, &[0.0; 6]).unwrap();
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    let mut m = Measurements::new(&model, 3);
    plant.read(&mut m);
    // Before any step the load cells read the transmitted s·τ_m (friction still zero) ...
    for k in 0..3 {
        let want = s * hold[k];
        assert!(want.abs() > 100.0, "actuator {k} carries load: {want}");
        assert!(
            (m.load_cell_force[k] - want).abs() <= 1e-9 * want.abs(),
            "{k}: {} vs {want}",
            m.load_cell_force[k]
        );
    }
    // ... which is what a step at rest with the same torques transmits (the hold balances
    // gravity, so the sticking friction carries next to nothing).
    let mut cmd = Commands::new(&model);
    cmd.motor_torque.copy_from(&hold);
    plant.write(&cmd);
    plant.step().unwrap();
    let mut m2 = Measurements::new(&model, 3);
    plant.read(&mut m2);
    for k in 0..3 {
        let d = (m2.load_cell_force[k] - m.load_cell_force[k]).abs();
        assert!(
            d <= 1e-3 * m.load_cell_force[k].abs(),
            "{k}: {} after a step vs {}",
            m2.load_cell_force[k],
            m.load_cell_force[k]
        );
    }
}

#[test]
fn motor_commands_saturate_at_the_effort_limits() {
    let model = builtin("heavy-lift-light").unwrap();
    let params = PlantParams::for_model(&model);
    let mut plant =
        Plant::new(model.clone(), params, None, nalgebra::Isometry3::identity()).unwrap();
    plant
        .set_state(&[0.0, -1.2, 1.1, 0.8, 0.5, 0.3], &[0.0; 6])
        .unwrap();
    let limits = plant.motor_torque_limits().to_vec();
    assert_eq!(limits[5], model.joints[5].effort_limit);
    // 150 kN through 2π·5/0.01 rad/m: ≈ 47.7 N·m at the motor
    let s = 2.0 * std::f64::consts::PI * 5.0 / 0.01;
    assert!((limits[0] - heavylift_sim::plant::LINEAR_ACTUATOR_FORCE_LIMIT_N / s).abs() < 1e-9);
    let mut cmd = Commands::new(&model);
    cmd.motor_torque.fill(1e9);
    plant.write(&cmd);
    plant.advance(0.05).unwrap(); // five actuator lags (10 ms)
    let mut m = Measurements::new(&model, 3);
    plant.read(&mut m);
    // the load cells see at most the rated force (plus friction, which opposes)
    let rated = heavylift_sim::plant::LINEAR_ACTUATOR_FORCE_LIMIT_N;
    assert!(
        m.load_cell_force.iter().all(|f| f.abs() <= rated + 1e-6),
        "{:?}",
        m.load_cell_force
    );
    assert!(
        m.load_cell_force.iter().any(|f| f.abs() > 0.5 * rated),
        "saturated, not zero"
    );
}
