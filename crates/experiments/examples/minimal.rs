//! The controller against the plant in a dozen lines: the heavy-lift manipulator with its
//! light payload holds still for 1 s, the operator pushes the joystick up (+Z, 5 cm/s) for
//! 2 s (10 cm), then lets go for 5 s. Every 0.5 s it prints the desired endpoint (forward
//! kinematics of the controller's `q_des`), the plant's true endpoint, and the tracking error
//! between them: along the path (z; lag or lead) and across it (x-y), and the orientation
//! error; at the end the largest position error.
//!
//! Run: `cargo run --release -p heavylift-experiments --example minimal` for the plant's
//! default joint friction (Tables 23-24) with the default compensation (load-cell force
//! loops on joints 1-3, Friedland-Park observers on joints 4-6); add `-- frictionless` for
//! a frictionless plant.
//!
//! What it shows. Frictionless: the endpoint trails the desired one by ≤ 12 mm while moving
//! and settles within ~3 mm. With friction: ≤ 79 mm, because of joint 4. At this pose it
//! holds 3.7 kN·m of payload weight, and Table 24's load-dependent law (18.7 % of the motor
//! torque plus 56 N·m) gives it ~600 N·m of friction at rest. To lift the endpoint straight
//! up with the payload's orientation kept, the resolved rate turns joint 4 at 0.043 rad/s
//! while the other joints pitch the arm. Its observer has learnt nothing yet: it adapts only
//! while the joint moves, and the standard law (2.10) applies `â·sgn(q̇) = 0` at rest. So
//! joint 4 stays stuck until its PID error reaches ~0.09 rad (K_P = 6500 N·m/rad, Table 11),
//! 1.85 s into the 2 s move. The other joints move, so the endpoint runs up to 7.7 cm ahead
//! of the desired one and tilts 4.8°. Then joint 4 breaks away and its estimate rises to
//! ~1.1 kN·m while it catches up at 0.14 rad/s. As it slows that estimate overcompensates,
//! so the endpoint overshoots 2.5 cm the other way before it settles (< 3 mm from 7 s on).
//! This is the learning transient at the start of motion the thesis reports (3.2.1,
//! Figure 21). Started from the estimates this run ends with (a controller that keeps them
//! across power cycles, [`ControllerConfig::set_observer_initial_estimates`] with
//! [`Controller::observer_state`]: 770 N·m on joint 4), the same move stays within 12 mm.

use heavylift_control::{Controller, ControllerConfig, Joystick, OperatorInput};
use heavylift_model::{builtin, Commands, Hardware, Measurements};
use heavylift_sim::{Plant, PlantParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let model = builtin("heavy-lift-light")?;
    let mut params = PlantParams::for_model(&model);
    params.friction.enabled = std::env::args().all(|a| a != "frictionless");
    let mut plant = Plant::new(model.clone(), params, None, Default::default())?;
    plant.set_state(&[0.0, -1.2, 1.1, 0.8, 0.5, 0.3], &[0.0; 6])?;
    let hold = plant.hold_torques(); // start at rest in equilibrium (the load cells read it)
    plant.preset_motor_torques(hold.as_slice());
    let config = ControllerConfig::heavy_lift_light();
    let mut controller = Controller::configure(model.clone(), config)?;
    let (mut m, mut cmd) = (Measurements::new(&model, 3), Commands::new(&model));
    plant.read(&mut m);
    controller.activate(&m)?; // q_des := measured q, bumpless
    let p0 = plant.endpoint_pose().translation.vector;
    let friction = plant.params().friction.enabled;
    let (x, y, z) = (p0.x, p0.y, p0.z);
    println!("friction {friction}; start endpoint (base frame) {x:.4} {y:.4} {z:.4} m");
    println!("  t s   desired z m  actual z m   along (z) mm  across (xy) mm  orient. deg");
    let still = OperatorInput::default();
    let up = OperatorInput {
        joystick: Joystick::Cartesian([0.0, 0.0, 0.05, 0.0, 0.0, 0.0]), // m/s, base frame
        ..still
    };
    let (period, mut worst) = (1e-3, 0.0_f64);
    for k in 0..=8000 {
        let moving = (1000..3000).contains(&k);
        let input = if moving { &up } else { &still };
        controller.update(m.time_s, period, &m, input, &mut cmd);
        let (des, act) = (*controller.desired_endpoint_pose(), plant.endpoint_pose());
        let e = act.translation.vector - des.translation.vector;
        worst = worst.max(e.norm());
        if k % 500 == 0 {
            let (t, z_des, z_act) = (m.time_s, des.translation.z, act.translation.z);
            let (along, across) = (1e3 * e.z, 1e3 * e.xy().norm());
            let tilt = (des.rotation.inverse() * act.rotation).angle().to_degrees();
            println!("{t:5.2} {z_des:12.4} {z_act:11.4} {along:14.1} {across:15.1} {tilt:12.2}");
        }
        plant.write(&cmd);
        plant.advance(period)?;
        plant.read(&mut m);
    }
    println!("largest endpoint position error {:.1} mm", 1e3 * worst);
    Ok(())
}
