//! The plant's breakaway (static) friction factor and the AdeptOne's chapter-4 friction
//! (`PlantParams::adept_one_friction`): a resting joint holds up to `static_factor ×` its
//! law's value at rest and reports exactly zero velocity while it does; once sliding, the
//! kinetic law applies, so a force between the kinetic and the static level keeps a moving
//! joint moving but cannot start a resting one (stick-slip hysteresis).

use heavylift_model::builtin;
use heavylift_model::friction::{FrictionInput, FrictionLaw};
use heavylift_model::io::{Commands, Hardware};
use heavylift_sim::{Plant, PlantParams};
use nalgebra::Isometry3;

const Q0: [f64; 4] = [0.3, 1.0, 0.1, 0.0];
const FACTOR: [f64; 4] = [1.2, 1.08, 1.4, 1.3];

fn plant() -> (Plant, Vec<f64>) {
    let model = builtin("adept-one").unwrap();
    let mut p = PlantParams::for_model(&model);
    p.friction.static_factor = FACTOR.to_vec();
    let mut plant = Plant::new(model, p, None, Isometry3::identity()).unwrap();
    plant.set_state(&Q0, &[0.0; 4]).unwrap();
    let hold: Vec<f64> = plant.hold_torques().iter().copied().collect();
    plant.preset_motor_torques(&hold);
    (plant, hold)
}

/// The law's value at rest for a push in direction `dir`, at `Q0`.
fn at_rest(law: &FrictionLaw, dir: f64) -> f64 {
    law.magnitude(&FrictionInput {
        velocity: dir * f64::MIN_POSITIVE,
        q2: Q0[1],
        ..FrictionInput::default()
    })
}

fn push(plant: &mut Plant, hold: &[f64], j: usize, extra: f64) {
    let mut cmd = Commands::new(plant.model());
    for k in 0..4 {
        cmd.motor_torque[k] = hold[k];
    }
    cmd.motor_torque[j] += extra;
    plant.write(&cmd);
}

#[test]
fn adept_defaults_are_the_chapter_4_laws() {
    let model = builtin("adept-one").unwrap();
    let p = PlantParams::for_model(&model);
    p.validate(&model).unwrap();
    assert!(p.friction.enabled);
    assert_eq!(p.friction.static_factor, vec![1.0; 4]);
    let f = &p.friction.laws;
    // Joint 3: Table 9's mean Coulomb level both ways, its viscous terms per sign.
    let j3 = |v: f64| {
        f[2].magnitude(&FrictionInput {
            velocity: v,
            ..FrictionInput::default()
        })
    };
    assert!((j3(1e-12) - 10.295).abs() < 1e-9 && (j3(-1e-12) - 10.295).abs() < 1e-9);
    assert!((j3(0.1) - (10.295 + 28.9)).abs() < 1e-9);
    assert!((j3(-0.1) - (10.295 + 24.0)).abs() < 1e-9);
    // The Table 9 branches are F ∓ δ with δ = 4.285 N.
    assert!((10.295 - 4.285 - 6.01f64).abs() < 1e-12 && (10.295 + 4.285 - 14.58f64).abs() < 1e-12);
    assert!((at_rest(&f[1], 1.0) - 3.34).abs() < 1e-12);
    assert!((at_rest(&f[3], -1.0) - 0.1).abs() < 1e-12);
    assert!(matches!(f[0], FrictionLaw::AdeptJoint1(_)));
}

#[test]
fn static_factor_is_validated() {
    let model = builtin("adept-one").unwrap();
    let mut p = PlantParams::for_model(&model);
    p.friction.static_factor = vec![1.0, 0.9, 1.0, 1.0];
    assert!(p
        .validate(&model)
        .unwrap_err()
        .to_string()
        .contains("static_factor"));
    p.friction.static_factor = vec![1.0; 3];
    assert!(p
        .validate(&model)
        .unwrap_err()
        .to_string()
        .contains("static_factor"));
    p.friction.static_factor = vec![1.0, f64::NAN, 1.0, 1.0];
    assert!(p.validate(&model).is_err());
    // Empty: 1 everywhere (the serde default of older files).
    p.friction.static_factor.clear();
    p.validate(&model).unwrap();
}

/// Each joint, both directions: 0.97 × the static level holds it still with exactly zero
/// velocity for 1 s; 1.03 × breaks it free.
#[test]
fn resting_joint_holds_up_to_the_static_level_with_exactly_zero_velocity() {
    let laws = PlantParams::adept_one_friction().laws;
    for j in 0..4 {
        for dir in [1.0, -1.0] {
            let level = FACTOR[j] * at_rest(&laws[j], dir);
            for (frac, moves) in [(0.97, false), (1.03, true)] {
                let (mut p, hold) = plant();
                push(&mut p, &hold, j, dir * frac * level);
                let mut still = true;
                for _ in 0..2000 {
                    p.step().unwrap();
                    still &= p.qd()[j] == 0.0;
                }
                let moved = (p.q()[j] - Q0[j]).abs();
                if moves {
                    assert!(
                        moved > 1e-5,
                        "joint {} dir {dir}: moved {moved} at 1.03x",
                        j + 1
                    );
                } else {
                    assert!(
                        still && moved == 0.0,
                        "joint {} dir {dir}: moved {moved} at 0.97x",
                        j + 1
                    );
                }
            }
        }
    }
}

/// Joint 3 (factor 1.4): once sliding, 1.2 × the kinetic level keeps it moving; stopped
/// (0.5 ×), the same 1.2 × cannot start it again.
#[test]
fn a_force_between_kinetic_and_static_keeps_a_moving_joint_moving_only() {
    let laws = PlantParams::adept_one_friction().laws;
    let kinetic = at_rest(&laws[2], 1.0);
    let (mut p, hold) = plant();
    push(&mut p, &hold, 2, 1.5 * kinetic);
    p.advance(0.05).unwrap();
    assert!(p.qd()[2] > 0.0);
    push(&mut p, &hold, 2, 1.2 * kinetic);
    p.advance(0.3).unwrap();
    // Steady sliding where the viscous term takes the excess: v = 0.2·F_c / 289 N·s/m (the
    // mass/viscous time constant is 13 ms, 0.3 s is 23 of them).
    let v_expect = 0.2 * kinetic / 289.0;
    let v = p.qd()[2];
    assert!(
        (v - v_expect).abs() < 0.01 * v_expect,
        "sliding at {v} m/s, expected {v_expect} m/s"
    );
    push(&mut p, &hold, 2, 0.5 * kinetic);
    p.advance(1.0).unwrap();
    assert_eq!(p.qd()[2], 0.0, "not stuck after decelerating");
    let q_stuck = p.q()[2];
    push(&mut p, &hold, 2, 1.2 * kinetic);
    p.advance(1.0).unwrap();
    assert_eq!(p.q()[2], q_stuck, "restarted below the static level");
    assert_eq!(p.qd()[2], 0.0);
}
