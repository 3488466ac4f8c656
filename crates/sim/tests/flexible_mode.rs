//! The structural mode of the plant (`heavylift_sim::flexible_mode`): off by default, rings
//! at its configured frequency and damping with the arm held, is preloaded by the payload's
//! weight, and the payload sensor reads the force the structure carries.
//!
//! Expected values are closed forms (ω = √(k/m_p), the logarithmic decrement of ζ, the
//! static preload); tolerances bound the 0.5 ms semi-implicit Euler step and the sensor's
//! one-step finite difference, as each comment says.

use heavylift_model::{builtin, Commands, Hardware, Measurements, Model};
use heavylift_sim::{FlexibleModeParams, Gripper, GripperParams, Plant, PlantParams};
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// Lugs up (link-6 y vertical), nonsingular wrist.
const Q_UP: [f64; 6] = [0.0, -1.0, 1.1, 1.0, 0.5, std::f64::consts::PI];

fn payload_frame_in_endpoint(model: &Model) -> Isometry3<f64> {
    let rel = model.endpoint.pose_in_last_link.inverse() * model.payload_frame.pose_in_last_link;
    Isometry3::from_parts(
        Translation3::from(rel.translation.vector),
        UnitQuaternion::from_rotation_matrix(&rel.rotation),
    )
}

fn flex(frequency_hz: f64, damping_ratio: f64) -> FlexibleModeParams {
    FlexibleModeParams {
        enabled: true,
        frequency_hz,
        damping_ratio,
        ..FlexibleModeParams::default()
    }
}

fn plant(mode: FlexibleModeParams) -> (Model, Plant) {
    let model = builtin("heavy-lift-light").unwrap();
    let params = PlantParams {
        flexible_mode: mode,
        ..PlantParams::for_model(&model)
    };
    let mut plant = Plant::new(
        model.clone(),
        params,
        None,
        payload_frame_in_endpoint(&model),
    )
    .unwrap();
    plant.set_state(&Q_UP, &[0.0; 6]).unwrap();
    (model, plant)
}

#[test]
fn off_by_default_and_every_field_is_validated() {
    let model = builtin("heavy-lift-light").unwrap();
    let p = PlantParams::for_model(&model);
    assert!(!p.flexible_mode.enabled);
    let (_, pl) = plant(FlexibleModeParams::default());
    assert!(pl.flexible_mode().is_none());
    let build = |m: FlexibleModeParams, g: Gripper| {
        let params = PlantParams {
            flexible_mode: m,
            gripper: g,
            ..PlantParams::for_model(&model)
        };
        Plant::new(
            model.clone(),
            params,
            None,
            payload_frame_in_endpoint(&model),
        )
        .err()
        .map(|e| e.to_string())
    };
    let e = build(
        flex(7.0, 0.02),
        Gripper::Compliant(GripperParams::default()),
    )
    .unwrap();
    assert!(
        e.contains("flexible_mode") && e.contains("rigid gripper"),
        "{e}"
    );
    let e = build(flex(0.1, 0.02), Gripper::Rigid).unwrap();
    assert!(e.contains("flexible_mode.frequency_hz"), "{e}");
    let e = build(flex(7.0, f64::NAN), Gripper::Rigid).unwrap();
    assert!(e.contains("flexible_mode.damping_ratio"), "{e}");
    let zero = FlexibleModeParams {
        direction_base: [0.0; 3],
        ..flex(7.0, 0.02)
    };
    let e = build(zero, Gripper::Rigid).unwrap();
    assert!(e.contains("flexible_mode.direction_base"), "{e}");
    // A bad value is refused even while the mode is off (a typo in a file fails at once).
    let off_bad = FlexibleModeParams {
        enabled: false,
        ..flex(1000.0, 0.02)
    };
    assert!(build(off_bad, Gripper::Rigid).is_some());
    assert!(build(flex(7.0, 0.02), Gripper::Rigid).is_none());
}

#[test]
fn with_the_arm_held_the_payload_rings_at_the_mode_frequency_and_damping() {
    let (f, zeta) = (7.0, 0.02);
    let (model, mut pl) = plant(flex(f, zeta));
    // Brakes on: the joint friction holds every actuator, so the arm is the rigid structure
    // the mode's frequency is defined against.
    let mut cmd = Commands::new(&model);
    cmd.brake = true;
    pl.write(&cmd);
    let u0 = 1e-3;
    assert!(pl.set_flexible_mode_state(u0, 0.0));
    let mut meas = Measurements::new(&model, 3);
    let q0 = pl.q().to_vec();
    let (k, c) = pl.flexible_mode().unwrap().stiffness_damping();
    let m = model.payload.mass;
    assert!((k - m * (2.0 * std::f64::consts::PI * f).powi(2)).abs() < 1e-9 * k);
    // static preload: the payload's weight, which the sensor reads at u = 0
    let preload = m * -9.81;
    let mut crossings = Vec::new();
    let mut peaks = Vec::new();
    let (mut prev_u, mut prev_ud) = (u0, 0.0);
    // the state two steps back (see the sensor check)
    let mut prev2 = (u0, 0.0);
    let dt = pl.params().physics_dt_s;
    let mut worst_sensor = 0.0f64;
    for step in 1..=4000 {
        pl.step().unwrap();
        let (u, ud) = pl.flexible_mode().unwrap().state();
        let t = step as f64 * dt;
        if prev_u > 0.0 && u <= 0.0 {
            crossings.push(t - dt * u / (u - prev_u));
        }
        if prev_ud > 0.0 && ud <= 0.0 {
            peaks.push(u);
        }
        if step > 10 {
            // The sensor (contact + weight − m·a of the payload) reads the force the structure
            // carries, P + k u + c u̇, along n = base z; its acceleration is finite-differenced
            // at the start of the last step (the velocity change of the step before it), so
            // the force is the one two states back.
            pl.read(&mut meas);
            let r = pl.endpoint_pose().rotation * meas.contact_wrench.force;
            let expect = preload + k * prev2.0 + c * prev2.1;
            worst_sensor = worst_sensor.max((r.z - expect).abs());
        }
        prev2 = (prev_u, prev_ud);
        (prev_u, prev_ud) = (u, ud);
    }
    // the joints did not move: the brakes and friction held
    for (a, b) in pl.q().iter().zip(&q0) {
        assert!((a - b).abs() < 1e-12);
    }
    let periods: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
    let period = periods.iter().sum::<f64>() / periods.len() as f64;
    let fd = f * (1.0 - zeta * zeta).sqrt();
    assert!(
        (1.0 / period / fd - 1.0).abs() < 1e-3,
        "{} Hz vs {fd}",
        1.0 / period
    );
    // logarithmic decrement between the first and the last positive peak
    let n = (peaks.len() - 1) as f64;
    let delta = (peaks[0] / peaks[peaks.len() - 1]).ln() / n;
    let zeta_meas = delta / (4.0 * std::f64::consts::PI.powi(2) + delta * delta).sqrt();
    assert!((zeta_meas / zeta - 1.0).abs() < 0.01, "ζ {zeta_meas}");
    assert!(
        worst_sensor < 1e-6 * k * u0,
        "sensor error {worst_sensor} N"
    );
}

#[test]
fn at_rest_the_preloaded_mode_stays_undeflected() {
    let (model, mut pl) = plant(flex(7.0, 0.02));
    let hold = pl.hold_torques();
    pl.preset_motor_torques(hold.as_slice());
    let mut cmd = Commands::new(&model);
    cmd.motor_torque.copy_from(&hold);
    pl.write(&cmd);
    let p0 = pl.payload_pose().translation.vector;
    pl.advance(0.5).unwrap();
    let (u, ud) = pl.flexible_mode().unwrap().state();
    assert!(u.abs() < 1e-9 && ud.abs() < 1e-9, "u {u}, u̇ {ud}");
    let p1 = pl.payload_pose().translation.vector;
    assert!((p1 - p0).norm() < 1e-8, "{:?}", p1 - p0);
    // a displaced mode moves the payload (and only it) along n
    assert!(pl.set_flexible_mode_state(2e-3, 0.0));
    let p2 = pl.payload_pose().translation.vector;
    assert!((p2 - p1 - Vector3::new(0.0, 0.0, 2e-3)).norm() < 1e-12);
    assert!(!pl.set_flexible_mode_state(f64::NAN, 0.0));
}
