//! The AdeptOne configuration of chapter 4 and the closed loop of the position-mode
//! experiments: Table 17 gains giving ~1 Hz, ζ ≈ 0.7 loops on the robot model and in closed
//! loop with the plant, the joint limits, the joint-2 software block, joint 3 sticking
//! against 6 cm of PD error (4.3.1), and the physics step of the experiments.

use heavylift_control::friction_observer::{CompensationLaw, FrictionObserverParams};
use heavylift_control::{ControllerConfig, GravityMode, Joystick, OperatorInput, Refusal};
use heavylift_experiments::experiments::adept_position::{
    ControllerSettings, ObserverSettings, PlantSettings, Rig, Setup, Timing, Variant,
};
use heavylift_model::{builtin, crba, forward_kinematics, Data};

const Q0: [f64; 4] = [0.0, 1.0, 0.1, 0.0];

fn setup(friction: bool, gravity_error: f64) -> Setup {
    let plant = PlantSettings {
        friction_enabled: friction,
        ..PlantSettings::default()
    };
    Setup::new(
        "adept-one",
        Timing::default(),
        plant,
        ControllerSettings {
            gravity_error_j3_n: gravity_error,
        },
    )
    .unwrap()
}

fn joint_input(v: [f64; 4]) -> OperatorInput {
    let mut w = [0.0; 6];
    w[..4].copy_from_slice(&v);
    OperatorInput {
        joystick: Joystick::Joint(w),
        ..OperatorInput::default()
    }
}

#[test]
fn configuration_is_that_of_chapter_4() {
    let c = ControllerConfig::adept_one();
    let model = builtin("adept-one").unwrap();
    c.validate(&model).unwrap();
    assert_eq!(c.rate_hz, 200.0, "4.1: 200 Hz");
    // Table 17: P and D (natural damping on the measured velocity), no integral (4.2.2).
    let table17 = [(400.0, 90.0), (50.0, 11.0), (160.0, 36.0), (5.0, 1.2)];
    for (j, (kp, kd)) in table17.iter().enumerate() {
        let pid = c.joints[j].pid;
        assert_eq!(
            (pid.kp, pid.knd, pid.ki),
            (*kp, *kd, 0.0),
            "joint {}",
            j + 1
        );
    }
    // Constant gravity compensation on joints 3 and 4 only (4.2.2).
    assert_eq!(c.compensation.gravity, GravityMode::Constant);
    let g: Vec<bool> = c.joints.iter().map(|j| j.gravity).collect();
    assert_eq!(g, [false, false, true, true]);
    // Table 7 gains; composite on joints 1-3, standard on joint 4 (end of 4.3.2).
    let table7 = [(1.0, 1.5), (1.0, 1.5), (50.0, 1.1), (10.0, 1.5)];
    for (j, (k, mu)) in table7.iter().enumerate() {
        let o: FrictionObserverParams = c.joints[j].observer.unwrap();
        assert_eq!((o.k, o.mu), (*k, *mu), "joint {}", j + 1);
        let composite = matches!(o.law, CompensationLaw::Composite { .. });
        assert_eq!(composite, j < 3, "joint {}", j + 1);
    }
    // Feed-forward of insertion mode: 0.9, 0.9, 0.8, none (4.3.4).
    let gains: Vec<Option<f64>> = c
        .joints
        .iter()
        .map(|j| j.feedforward.map(|f| f.gain))
        .collect();
    assert_eq!(gains, [Some(0.9), Some(0.9), Some(0.8), None]);
    // One software band, on joint 2, around the extended position q2 = 0.
    assert_eq!(c.cartesian_bands.len(), 1);
    let b = c.cartesian_bands[0];
    assert_eq!(b.joint, 1);
    assert!(b.lower < 0.0 && b.upper > 0.0, "{b:?}");
}

/// Table 17's gains on the model's worst-case inertias give loops of about 1 Hz with
/// ζ ≈ 0.7 (App. B: "tuned for 1 Hz bandwidth, ζ = 0.707"). Closed loop `I s² + K_D s + K_P`:
/// ω_n = √(K_P/I), ζ = K_D/(2√(K_P I)).
#[test]
fn table17_gains_give_one_hertz_loops_on_the_model() {
    let model = builtin("adept-one").unwrap();
    let c = ControllerConfig::adept_one();
    let mut d = Data::new(&model);
    let mut worst = [0.0f64; 4];
    for i in 0..=60 {
        let q2 = -2.3 + 4.6 * i as f64 / 60.0;
        crba(&model, &mut d, &[0.0, q2, 0.1, 0.0]).unwrap();
        for j in 0..4 {
            worst[j] = worst[j].max(d.mass_matrix[(j, j)]);
        }
    }
    // Table 17's effective inertias (max over q2: 6.23 + 1.69 at q2 = 0).
    let table = [6.23 + 1.69, 1.48, 3.85, 0.161];
    for j in 0..4 {
        assert!(
            (worst[j] - table[j]).abs() < 0.01 * table[j],
            "joint {}: {} vs {}",
            j + 1,
            worst[j],
            table[j]
        );
        let (kp, kd) = (c.joints[j].pid.kp, c.joints[j].pid.knd);
        let f = (kp / worst[j]).sqrt() / (2.0 * std::f64::consts::PI);
        let zeta = kd / (2.0 * (kp * worst[j]).sqrt());
        assert!((0.85..1.2).contains(&f), "joint {}: {f} Hz", j + 1);
        assert!((0.6..0.85).contains(&zeta), "joint {}: zeta {zeta}", j + 1);
    }
}

/// In closed loop with the frictionless plant, a small step of each joint overshoots as the
/// linear model `M ẍ + K_D ẋ + K_P x = K_P q_des` predicts (M the mass matrix at the start
/// configuration, all four joints coupled, driven by the same `q_des` samples; ±0.3 points),
/// and settles on the target: the controller applies Table 17 as configured at 200 Hz.
#[test]
fn closed_loop_steps_match_the_linear_prediction() {
    let s = setup(false, 0.0);
    let c = ControllerConfig::adept_one();
    let model = builtin("adept-one").unwrap();
    let mut d = Data::new(&model);
    crba(&model, &mut d, &Q0).unwrap();
    let m_inv = d.mass_matrix.clone().try_inverse().unwrap();
    let kp: Vec<f64> = c.joints.iter().map(|j| j.pid.kp).collect();
    let kd: Vec<f64> = c.joints.iter().map(|j| j.pid.knd).collect();
    let step = [0.02, 0.02, 0.005, 0.05];
    for j in 0..4 {
        let cfg = s.controller_config(&ObserverSettings::default(), [Variant::None; 4], [false; 4]);
        let mut rig = Rig::new(&s, &Q0, cfg).unwrap();
        let dt = rig.period_s();
        let target = Q0[j] + step[j];
        let (mut peak, mut peak_ref): (f64, f64) = (0.0, 0.0);
        // The linear reference, integrated at dt/50 with the controller's q_des held over each
        // sample.
        let mut x = nalgebra::DVector::from_column_slice(&Q0);
        let mut xd = nalgebra::DVector::zeros(4);
        for _ in 0..(4.0 / dt) as usize {
            let mut v = [0.0; 4];
            v[j] = (target - rig.controller.q_des()[j]) / dt;
            rig.step(&joint_input(v)).unwrap();
            peak = peak.max(rig.plant.q()[j] - Q0[j]);
            let qd = rig.controller.q_des().to_vec();
            let h = dt / 50.0;
            for _ in 0..50 {
                let f =
                    nalgebra::DVector::from_fn(4, |i, _| kp[i] * (qd[i] - x[i]) - kd[i] * xd[i]);
                xd += h * (&m_inv * f);
                x += h * &xd;
            }
            peak_ref = peak_ref.max(x[j] - Q0[j]);
        }
        let overshoot = 100.0 * (peak - step[j]) / step[j];
        let expect = 100.0 * (peak_ref - step[j]) / step[j];
        eprintln!(
            "joint {}: overshoot {overshoot:.2} % (linear model {expect:.2} %)",
            j + 1
        );
        assert!(
            expect > 0.5,
            "joint {}: the loop should overshoot (ζ < 1): {expect}",
            j + 1
        );
        assert!(
            (overshoot - expect).abs() < 0.3,
            "joint {}: overshoot {overshoot:.2} % vs {expect:.2} %",
            j + 1
        );
        let err = (rig.plant.q()[j] - target).abs();
        assert!(err < 1e-3 * step[j], "joint {}: final error {err}", j + 1);
    }
}

/// The software block (4.1): a Cartesian command that stretches the arm stops joint 2's
/// desired angle at the band edge and reports it; a joint command crosses the band.
#[test]
fn software_block_keeps_joint2_away_from_full_extension() {
    for sign in [1.0, -1.0] {
        let s = setup(false, 0.0);
        let q0 = [0.0, sign * 0.6, 0.1, 0.0];
        let cfg = ControllerConfig::adept_one();
        let band = cfg.cartesian_bands[0];
        let mut rig = Rig::new(&s, &q0, cfg).unwrap();
        let model = builtin("adept-one").unwrap();
        let mut d = Data::new(&model);
        forward_kinematics(&model, &mut d, &q0).unwrap();
        let p = d.endpoint.translation.vector;
        let radial = nalgebra::Vector2::new(p.x, p.y).normalize() * 0.05;
        let input = OperatorInput {
            joystick: Joystick::Cartesian([radial.x, radial.y, 0.0, 0.0, 0.0, 0.0]),
            ..OperatorInput::default()
        };
        let mut blocked = false;
        for _ in 0..(12.0 / rig.period_s()) as usize {
            rig.step(&input).unwrap();
            let q2 = rig.controller.q_des()[1];
            assert!(
                q2 <= band.lower + 1e-12 || q2 >= band.upper - 1e-12,
                "q2_des {q2} inside the band"
            );
            blocked |= rig.controller.status().cartesian_refused
                == Some(Refusal::SoftwareBlock { joint: 1 });
        }
        let q2 = rig.controller.q_des()[1];
        let edge = if sign > 0.0 { band.upper } else { band.lower };
        assert!(blocked, "no software-block report");
        assert!(
            (q2 - edge).abs() < 1e-3,
            "q2_des {q2} should rest at the band edge {edge}"
        );
        // Joint commands are the way out: they cross the band.
        let goal = -sign * 0.4;
        for _ in 0..(3.0 / rig.period_s()) as usize {
            let dt = rig.period_s();
            let v = [
                0.0,
                ((goal - rig.controller.q_des()[1]) / dt).clamp(-0.5, 0.5),
                0.0,
                0.0,
            ];
            rig.step(&joint_input(v)).unwrap();
        }
        assert!(
            (rig.controller.q_des()[1] - goal).abs() < 1e-6,
            "joint command blocked: {}",
            rig.controller.q_des()[1]
        );
    }
}

/// Joint commands stop `q_des` inside the joint limits (joint 3: 0-0.2 m).
#[test]
fn joint_limits_clip_the_desired_position() {
    let s = setup(false, 0.0);
    let cfg = ControllerConfig::adept_one();
    let margin = cfg.joints[2].limit_margin;
    let mut rig = Rig::new(&s, &Q0, cfg).unwrap();
    for _ in 0..(2.0 / rig.period_s()) as usize {
        rig.step(&joint_input([0.0, 0.0, 0.2, 0.0])).unwrap();
        assert!(rig.controller.q_des()[2] <= 0.2 - margin + 1e-12);
    }
    assert!((rig.controller.q_des()[2] - (0.2 - margin)).abs() < 1e-12);
    assert!(rig.controller.status().joint_limit_active);
}

/// 4.3.1: "a joint error of 6 cm is insufficient to break the joint free of the static
/// friction". With the plant's joint-3 breakaway and the controller's gravity error, a 6 cm
/// error without compensation moves joint 3 in neither direction, while 7 cm downwards
/// (PD 11.2 N + 4.3 N > 14.4 N) does.
#[test]
fn joint3_sticks_against_six_centimetres_of_error() {
    for (offset, moves) in [(0.06, false), (-0.06, false), (0.07, true)] {
        let s = setup(true, 4.285);
        let cfg = s.controller_config(&ObserverSettings::default(), [Variant::None; 4], [false; 4]);
        let mut rig = Rig::new(&s, &Q0, cfg).unwrap();
        assert!(
            (rig.gravity_error_j3_n - 4.285).abs() < 1e-9,
            "{}",
            rig.gravity_error_j3_n
        );
        let dt = rig.period_s();
        for _ in 0..(3.0 / dt) as usize {
            let v = [
                0.0,
                0.0,
                (Q0[2] + offset - rig.controller.q_des()[2]) / dt,
                0.0,
            ];
            rig.step(&joint_input(v)).unwrap();
        }
        let moved = (rig.plant.q()[2] - Q0[2]).abs();
        if moves {
            assert!(moved > 1e-3, "offset {offset}: moved only {moved}");
        } else {
            assert!(moved < 1e-9, "offset {offset}: moved {moved}");
        }
    }
}

/// The physics step of the position experiments: halving it changes the Cartesian-square
/// metrics by far less than the differences between the compensation variants.
#[test]
fn halving_the_physics_step_leaves_the_square_metrics() {
    let run = |dt: &str| {
        let (_, out) = heavylift_experiments::run_experiment(
            "adept-cartesian-square",
            &[
                format!("timing.physics_dt_s={dt}"),
                "warmup.duration_s=6".into(),
                "square.side_m=0.075".into(),
            ],
        )
        .unwrap();
        out.metrics
    };
    let a = run("5e-4");
    let b = run("2.5e-4");
    let get = |m: &std::collections::BTreeMap<String, heavylift_experiments::MetricValue>,
               k: &str| { m[k].as_f64().unwrap() };
    for kind in ["mean", "max"] {
        let spread = get(&a, &format!("{kind}_tracking_error_m.none"))
            - get(&a, &format!("{kind}_tracking_error_m.composite"));
        assert!(spread > 0.0);
        for v in ["none", "standard", "composite"] {
            let k = format!("{kind}_tracking_error_m.{v}");
            let d = (get(&a, &k) - get(&b, &k)).abs();
            eprintln!(
                "{k}: {:.6} m at 5e-4 s, {:.6} m at 2.5e-4 s (variant spread {spread:.6} m)",
                get(&a, &k),
                get(&b, &k)
            );
            assert!(
                d < 0.05 * spread,
                "{k}: {} vs {} (spread {spread})",
                get(&a, &k),
                get(&b, &k)
            );
        }
    }
}
