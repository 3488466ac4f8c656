//! Behaviour of the assembled controller on synthetic measurements: singularity refusal,
//! joint limits without windup, the software band, every fault case and its safe action,
//! acknowledgement, let-go stop, the jam watchdog, bumpless mode switching, feed-forward
//! installation, deactivation.

mod common;

use common::{Rig, DT, Q_A};
use heavylift_control::contact_estimate::{
    ContactEstimator, ContactEstimatorParams, PayloadParams,
};
use heavylift_control::faults::{Fault, Signal};
use heavylift_control::pid::PidParams;
use heavylift_control::supervisor::AckRefusal;
use heavylift_control::watchdog::{JamWatchdogParams, WatchdogEvent};
use heavylift_control::{ControllerConfig, Joystick, Mode, OperatorInput, Refusal, SafeAction};
use heavylift_model::friction::{FrictionInput, FrictionLaw, MotorTorqueFriction};
use heavylift_model::{forward_kinematics, gravity_torques, Data, Wrench};
use nalgebra::{DVector, Vector3};

fn cart(x: [f64; 6]) -> OperatorInput {
    OperatorInput {
        joystick: Joystick::Cartesian(x),
        ..OperatorInput::default()
    }
}

fn joint(j: usize, v: f64) -> OperatorInput {
    let mut a = [0.0; 6];
    a[j] = v;
    OperatorInput {
        joystick: Joystick::Joint(a),
        ..OperatorInput::default()
    }
}

fn insertion() -> OperatorInput {
    OperatorInput {
        mode: Mode::Insertion,
        ..OperatorInput::default()
    }
}

/// The contact-sensor reading of a free payload at the measured pose (its weight), so the
/// contact estimate is zero: computed with the model (endpoint = sensor frame).
fn set_weight_reading(r: &mut Rig, env_force_endpoint: Vector3<f64>) {
    let mut data = Data::new(&r.model);
    forward_kinematics(&r.model, &mut data, r.m.q.as_slice()).unwrap();
    let est = ContactEstimator::new(ContactEstimatorParams {
        payload: PayloadParams {
            mass_kg: r.model.payload.mass,
            com_in_sensor_m: [
                r.model.payload.com.x,
                r.model.payload.com.y,
                r.model.payload.com.z,
            ],
        },
        ..ContactEstimatorParams::default()
    })
    .unwrap();
    let g = r.m.apparent_gravity_base();
    let load = est.payload_load(&data.endpoint.rotation, &g, &Vector3::zeros());
    r.m.contact_wrench = Wrench {
        force: load.force + env_force_endpoint,
        torque: load.torque,
    };
}

fn desired_position(r: &Rig) -> Vector3<f64> {
    r.c.desired_endpoint_pose().translation.vector
}

// ---------------------------------------------------------------- resolved rate, singularity

#[test]
fn resolved_rate_moves_the_desired_endpoint_along_the_twist() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    r.activate();
    let p0 = desired_position(&r);
    let v = Vector3::new(0.02, -0.05, 0.1);
    let n = 200;
    for _ in 0..n {
        r.step(&cart([v.x, v.y, v.z, 0.0, 0.0, 0.0]));
    }
    let dp = desired_position(&r) - p0;
    let expect = v * (n as f64 * DT);
    assert!(
        (dp - expect).norm() < 1e-4 * expect.norm(),
        "{dp:?} vs {expect:?}"
    );
    // The orientation did not change (zero angular velocity).
    let mut data = Data::new(&r.model);
    forward_kinematics(&r.model, &mut data, &Q_A).unwrap();
    let rel = data.endpoint.rotation.inverse() * r.c.desired_endpoint_pose().rotation;
    assert!(rel.angle() < 1e-6, "{}", rel.angle());
    assert!(r.c.status().cartesian_refused.is_none());
}

#[test]
fn near_singularity_cartesian_is_refused_joint_commands_act() {
    let mut q = Q_A;
    q[4] = 0.0; // joint 5 at 0: the wrist singularity
    let mut r = Rig::new("heavy-lift-light", &q);
    r.activate();
    assert!(r.c.status().singular);
    let before = r.c.q_des().to_vec();
    let s = r.step(&cart([0.0, 0.0, 0.05, 0.0, 0.0, 0.0]));
    assert!(matches!(
        s.cartesian_refused,
        Some(Refusal::NearSingularity { .. })
    ));
    assert_eq!(r.c.q_des(), before.as_slice());
    assert!(r.c.qd_des().iter().all(|v| *v == 0.0));
    // Joint commands act (the way out of the singularity).
    let s = r.step(&joint(4, 0.2));
    assert!(s.cartesian_refused.is_none());
    assert!((r.c.q_des()[4] - 0.2 * DT).abs() < 1e-15);
    // Insertion mode is refused here (assumption 5 of 2.1.4).
    let s = r.step(&insertion());
    assert_eq!(s.mode, Mode::Position);
    assert!(matches!(
        s.mode_refused,
        Some(Refusal::NearSingularity { .. })
    ));
    // Leaving the singular region by joint motion (past the hysteresis) re-enables both.
    for _ in 0..2000 {
        r.step(&joint(4, 0.3));
        r.m.q[4] = r.c.q_des()[4];
    }
    assert!(
        !r.c.status().singular,
        "{}",
        r.c.status().singularity_measure
    );
    assert!(r
        .step(&cart([0.0, 0.0, 0.05, 0.0, 0.0, 0.0]))
        .cartesian_refused
        .is_none());
    assert_eq!(r.step(&insertion()).mode, Mode::Insertion);
}

#[test]
fn joint_limits_hold_q_des_without_windup() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    r.activate();
    let hi = r.model.joints[3].upper - 0.005;
    for _ in 0..3000 {
        r.step(&joint(3, 0.5));
    }
    assert_eq!(r.c.q_des()[3], hi, "stops exactly at the limit");
    assert!(r.c.status().joint_limit_active);
    // Reversal acts on the very next sample: nothing was wound up.
    r.step(&joint(3, -0.5));
    assert!((r.c.q_des()[3] - (hi - 0.5 * DT)).abs() < 1e-12);
}

#[test]
fn cartesian_motion_stops_at_a_joint_limit_keeping_its_direction() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    r.activate();
    let v = Vector3::new(0.0, 0.0, 0.2); // straight up: joint 2 runs to its −95° limit
    let mut prev = desired_position(&r);
    let mut stopped = false;
    for _ in 0..8000 {
        let s = r.step(&cart([v.x, v.y, v.z, 0.0, 0.0, 0.0]));
        let p = desired_position(&r);
        let d = p - prev;
        if d.norm() > 1e-9 {
            assert!(d.normalize().dot(&v.normalize()) > 0.999, "bent path {d:?}");
        }
        for (j, mj) in r.model.joints.iter().enumerate() {
            let x = r.c.q_des()[j];
            assert!(x >= mj.lower && x <= mj.upper, "joint {j} out: {x}");
        }
        if s.joint_limit_active && d.norm() < 1e-12 {
            stopped = true;
            break;
        }
        prev = p;
    }
    assert!(stopped, "the motion stopped at a limit");
}

#[test]
fn adept_software_block_keeps_joint2_off_full_extension() {
    let q = [0.3, 0.4, 0.05, 0.0];
    let mut r = Rig::new("adept-one", &q);
    r.activate();
    let band = 10f64.to_radians();
    // Radially outward in the horizontal plane: extends the arm (joint 2 toward 0).
    let p = desired_position(&r);
    let out = Vector3::new(p.x, p.y, 0.0).normalize() * 0.05;
    let mut refused = false;
    for _ in 0..20_000 {
        let s = r.step(&cart([out.x, out.y, 0.0, 0.0, 0.0, 0.0]));
        assert!(r.c.q_des()[1] >= band - 1e-12, "{}", r.c.q_des()[1]);
        if let Some(Refusal::SoftwareBlock { joint }) = s.cartesian_refused {
            assert_eq!(joint, 1);
            refused = true;
            break;
        }
    }
    assert!(refused);
    assert!((r.c.q_des()[1] - band).abs() < 1e-3);
    // Joint commands are not blocked.
    for _ in 0..100 {
        r.step(&joint(1, -1.0));
    }
    assert!(r.c.q_des()[1] < band);
}

// ---------------------------------------------------------------- faults

struct Case {
    name: &'static str,
    corrupt: fn(&mut Rig),
    expect: fn(&Fault) -> bool,
    action: SafeAction,
    mode: Mode,
}

fn run_case(c: &Case) {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    set_weight_reading(&mut r, Vector3::zeros());
    r.activate();
    let input = if c.mode == Mode::Insertion {
        insertion()
    } else {
        cart([0.0, 0.0, 0.02, 0.0, 0.0, 0.0])
    };
    for _ in 0..20 {
        r.step(&input);
    }
    assert_eq!(r.c.mode(), c.mode, "{}", c.name);
    assert!(
        r.c.status().fault.is_none(),
        "{}: {:?}",
        c.name,
        r.c.status()
    );
    (c.corrupt)(&mut r);
    let s = r.step(&input);
    let f = s.fault.unwrap_or_else(|| panic!("{}: no fault", c.name));
    assert!((c.expect)(&f), "{}: {f:?}", c.name);
    assert_eq!(s.safe_action, c.action, "{}", c.name);
    assert!(
        r.cmd.motor_torque.iter().all(|v| v.is_finite()),
        "{}",
        c.name
    );
    match c.action {
        SafeAction::Brake => {
            assert!(r.cmd.brake, "{}", c.name);
            assert!(r.cmd.motor_torque.iter().all(|v| *v == 0.0), "{}", c.name);
        }
        SafeAction::Hold => {
            assert!(!r.cmd.brake, "{}", c.name);
            // q_des frozen despite the command; no friction compensation; force loops
            // bypassed (command = desired force).
            let frozen = r.c.q_des().to_vec();
            r.step(&input);
            assert_eq!(r.c.q_des(), frozen.as_slice(), "{}", c.name);
            let t = r.c.telemetry();
            assert!(t.tau_friction.iter().all(|v| *v == 0.0), "{}", c.name);
            assert_eq!(t.actuator_force_cmd, t.actuator_force_des, "{}", c.name);
            assert!(!r.c.status().compensations.torque_loops);
            assert!(!r.c.status().compensations.observers);
            assert!(r.c.status().compensations.gravity);
        }
        SafeAction::None => unreachable!(),
    }
    // Latched: stays after more samples.
    let s = r.step(&input);
    assert!(s.fault.is_some(), "{}: latched", c.name);
}

#[test]
fn every_fault_latches_its_safe_action_and_never_nan() {
    use Mode::{Insertion, Position};
    use SafeAction::{Brake, Hold};
    let cases = [
        Case {
            name: "joint position NaN",
            corrupt: |r| r.m.q[2] = f64::NAN,
            expect: |f| {
                matches!(
                    f,
                    Fault::NonFinite {
                        signal: Signal::JointPosition(2)
                    }
                )
            },
            action: Brake,
            mode: Position,
        },
        Case {
            name: "joint position out of range",
            corrupt: |r| r.m.q[2] = 2.0,
            expect: |f| {
                matches!(
                    f,
                    Fault::OutOfRange {
                        signal: Signal::JointPosition(2),
                        ..
                    }
                )
            },
            action: Brake,
            mode: Position,
        },
        Case {
            name: "encoder jump",
            corrupt: |r| r.m.q[3] += 0.05,
            expect: |f| matches!(f, Fault::EncoderJump { joint: 3, .. }),
            action: Brake,
            mode: Position,
        },
        Case {
            name: "joint velocity NaN",
            corrupt: |r| r.m.qd[0] = f64::NAN,
            expect: |f| {
                matches!(
                    f,
                    Fault::NonFinite {
                        signal: Signal::JointVelocity(0)
                    }
                )
            },
            action: Brake,
            mode: Position,
        },
        Case {
            name: "joint velocity out of range",
            corrupt: |r| r.m.qd[4] = 10.0,
            expect: |f| {
                matches!(
                    f,
                    Fault::OutOfRange {
                        signal: Signal::JointVelocity(4),
                        ..
                    }
                )
            },
            action: Brake,
            mode: Position,
        },
        Case {
            name: "sequence counter frozen",
            corrupt: |r| {
                for _ in 0..5 {
                    r.m.seq -= 1; // `step` adds 1: the counter repeats
                    r.step(&OperatorInput::default());
                }
                r.m.seq -= 1;
            },
            expect: |f| {
                matches!(
                    f,
                    Fault::Frozen {
                        signal: Signal::Measurement,
                        ..
                    }
                )
            },
            action: Brake,
            mode: Position,
        },
        Case {
            name: "sequence counter backwards",
            corrupt: |r| r.m.seq -= 3,
            expect: |f| {
                matches!(
                    f,
                    Fault::OutOfOrder {
                        signal: Signal::Measurement
                    }
                )
            },
            action: Brake,
            mode: Position,
        },
        Case {
            name: "stale timestamp",
            corrupt: |r| {
                // The stamp stops advancing while the controller clock runs on.
                for _ in 0..6 {
                    r.stamp_lag += DT;
                    r.step(&OperatorInput::default());
                }
            },
            expect: |f| {
                matches!(
                    f,
                    Fault::Stale {
                        signal: Signal::Measurement,
                        ..
                    }
                )
            },
            action: Brake,
            mode: Position,
        },
        Case {
            name: "wrong joint buffer length",
            corrupt: |r| r.m.q = DVector::zeros(5),
            expect: |f| {
                matches!(
                    f,
                    Fault::WrongLength {
                        got: 5,
                        expected: 6,
                        ..
                    }
                )
            },
            action: Brake,
            mode: Position,
        },
        Case {
            name: "wrong command buffer length",
            corrupt: |r| r.cmd.motor_torque = DVector::zeros(4),
            expect: |f| {
                matches!(
                    f,
                    Fault::WrongLength {
                        signal: Signal::MotorCommand(0),
                        ..
                    }
                )
            },
            action: Brake,
            mode: Position,
        },
        Case {
            name: "load cell NaN",
            corrupt: |r| r.m.load_cell_force[1] = f64::NAN,
            expect: |f| {
                matches!(
                    f,
                    Fault::NonFinite {
                        signal: Signal::LoadCell(1)
                    }
                )
            },
            action: Hold,
            mode: Position,
        },
        Case {
            name: "load cell saturated",
            corrupt: |r| r.m.load_cell_force[2] = 4.0e5,
            expect: |f| {
                matches!(
                    f,
                    Fault::Saturated {
                        signal: Signal::LoadCell(2),
                        ..
                    }
                )
            },
            action: Hold,
            mode: Position,
        },
        Case {
            name: "accelerometer NaN",
            corrupt: |r| r.m.base_specific_force.y = f64::NAN,
            expect: |f| {
                matches!(
                    f,
                    Fault::NonFinite {
                        signal: Signal::Accelerometer
                    }
                )
            },
            action: Hold,
            mode: Position,
        },
        Case {
            name: "accelerometer out of range",
            corrupt: |r| r.m.base_specific_force.z = 80.0,
            expect: |f| {
                matches!(
                    f,
                    Fault::OutOfRange {
                        signal: Signal::Accelerometer,
                        ..
                    }
                )
            },
            action: Hold,
            mode: Position,
        },
        Case {
            name: "joystick NaN",
            corrupt: |r| {
                let mut bad = cart([0.0; 6]);
                bad.joystick = Joystick::Cartesian([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]);
                r.step(&bad);
                // keep the fault for the generic checks
                r.t -= DT;
                r.m.seq -= 1;
                r.m.time_s -= DT;
            },
            expect: |f| {
                matches!(
                    f,
                    Fault::NonFinite {
                        signal: Signal::Joystick
                    }
                )
            },
            action: Hold,
            mode: Position,
        },
        Case {
            name: "contact sensor NaN in insertion mode",
            corrupt: |r| r.m.contact_wrench.force.x = f64::NAN,
            expect: |f| {
                matches!(
                    f,
                    Fault::NonFinite {
                        signal: Signal::ContactWrench
                    }
                )
            },
            action: Hold,
            mode: Insertion,
        },
        Case {
            name: "contact sensor saturated in insertion mode",
            corrupt: |r| r.m.contact_wrench.force.z = -2.5e4,
            expect: |f| {
                matches!(
                    f,
                    Fault::Saturated {
                        signal: Signal::ContactWrench,
                        ..
                    }
                )
            },
            action: Hold,
            mode: Insertion,
        },
        Case {
            name: "handle sensor saturated in insertion mode",
            corrupt: |r| r.m.handle_wrench.torque.y = 5000.0,
            expect: |f| {
                matches!(
                    f,
                    Fault::Saturated {
                        signal: Signal::HandleWrench,
                        ..
                    }
                )
            },
            action: Hold,
            mode: Insertion,
        },
    ];
    for c in &cases {
        run_case(c);
    }
}

#[test]
fn period_fault_holds() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    r.activate();
    r.t += DT;
    r.m.time_s = r.t;
    r.m.seq += 1;
    let s =
        *r.c.update(r.t, f64::NAN, &r.m, &OperatorInput::default(), &mut r.cmd);
    assert!(matches!(
        s.fault,
        Some(Fault::NonFinite {
            signal: Signal::Period
        })
    ));
    assert_eq!(s.safe_action, SafeAction::Hold);
    assert!(r.cmd.motor_torque.iter().all(|v| v.is_finite()) && !r.cmd.brake);
}

#[test]
fn an_overflowing_command_brakes_instead_of_sending_inf() {
    // Finite but absurd gains: K_P·e overflows once the joint has drifted 1.5 rad (slowly,
    // so no encoder jump) from q_des. The torque is checked before any clipping.
    for j in [0usize, 5] {
        let mut cfg = ControllerConfig::heavy_lift_light();
        cfg.joints[j].pid = PidParams {
            kp: f64::MAX,
            ..cfg.joints[j].pid
        };
        let mut r = Rig::with_config("heavy-lift-light", &Q_A, cfg);
        r.activate();
        let mut fault = None;
        for _ in 0..150 {
            r.m.q[j] += 0.015;
            let s = r.step(&OperatorInput::default());
            if s.fault.is_some() {
                fault = s.fault;
                break;
            }
            assert!(r.cmd.motor_torque.iter().all(|v| v.is_finite()));
        }
        assert!(
            matches!(fault, Some(Fault::NonFinite { signal: Signal::MotorCommand(k) }) if k as usize == j),
            "joint {j}: {fault:?}"
        );
        assert!(r.cmd.brake && r.cmd.motor_torque.iter().all(|v| *v == 0.0));
    }
}

#[test]
fn contact_sensor_problems_in_position_mode_are_warnings() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    r.activate();
    r.m.contact_wrench.force.x = f64::NAN;
    let s = r.step(&OperatorInput::default());
    assert!(s.fault.is_none());
    assert!(matches!(
        s.sensor_warning,
        Some(Fault::NonFinite {
            signal: Signal::ContactWrench
        })
    ));
    // …and block the switch into insertion mode, which needs the sensor.
    let s = r.step(&insertion());
    assert_eq!(s.mode, Mode::Position);
    assert_eq!(s.mode_refused, Some(Refusal::SensorInvalid));
    assert!(s.fault.is_none());
}

#[test]
fn activation_refuses_unusable_measurements() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    r.m.q[0] = f64::NAN;
    assert!(r.c.activate(&r.m).is_err());
    let mut cfg = ControllerConfig::heavy_lift_light();
    if let heavylift_control::ActuationConfig::HeavyLift { base, .. } = &mut cfg.actuation {
        base.min_lever_arm_m = 10.0; // every configuration counts as near-singular
    }
    let mut r = Rig::with_config("heavy-lift-light", &Q_A, cfg);
    let e = r.c.activate(&r.m).unwrap_err();
    assert!(matches!(e.0, Fault::ActuatorsNearSingular { .. }), "{e:?}");
}

#[test]
fn acknowledge_clears_only_when_the_measurements_are_valid() {
    let ack = OperatorInput {
        acknowledge: true,
        ..OperatorInput::default()
    };
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    r.ideal_load_cells = false;
    r.activate();
    r.m.load_cell_force[0] = f64::NAN;
    r.step(&OperatorInput::default());
    assert_eq!(r.c.status().safe_action, SafeAction::Hold);
    // Still bad: acknowledge does nothing.
    assert!(r.step(&ack).fault.is_some());
    r.step(&OperatorInput::default());
    r.m.load_cell_force[0] = 0.0;
    let s = r.step(&ack);
    assert!(s.fault.is_none() && s.safe_action == SafeAction::None);
    assert_eq!(
        r.c.q_des(),
        r.m.q.as_slice(),
        "re-seeded from the measurement"
    );
    // A brake fault (encoder jump): the slipped reading is not taken as true on a plain
    // acknowledge (issue 14: "+0.1 rad encoder slip, then acknowledge") ...
    r.m.q[5] += 0.1;
    assert_eq!(
        r.step(&OperatorInput::default()).safe_action,
        SafeAction::Brake
    );
    r.step(&OperatorInput::default());
    let s = r.step(&ack);
    assert_eq!(s.safe_action, SafeAction::Brake);
    assert_eq!(
        s.safety.ack_refused,
        Some(AckRefusal::EncoderUnconfirmed { joint: 5 })
    );
    assert!(r.cmd.brake);
    r.step(&OperatorInput::default());
    // ... only when the operator confirms it (checked by other means) ...
    let confirm = OperatorInput {
        confirm_encoders: true,
        ..ack
    };
    let s = r.step(&confirm);
    assert_eq!(s.safe_action, SafeAction::None);
    assert_eq!(s.safety.ack_refused, None);
    assert!(!r.cmd.brake);
    assert_eq!(r.c.q_des()[5], r.m.q[5]);
    // ... or when the reading came back (a glitch).
    r.step(&OperatorInput::default());
    r.m.q[5] += 0.1;
    r.step(&OperatorInput::default());
    r.m.q[5] -= 0.1;
    r.step(&OperatorInput::default());
    let s = r.step(&ack);
    assert_eq!(s.safe_action, SafeAction::None, "{s:?}");
}

// ---------------------------------------------------------------- insertion mode

#[test]
fn insertion_moves_with_the_handle_and_stops_when_let_go() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    set_weight_reading(&mut r, Vector3::zeros());
    r.activate();
    assert_eq!(r.step(&insertion()).mode, Mode::Insertion);
    let p0 = desired_position(&r);
    // 100 N along the handle's z (link-6 axes: the payload's long axis).
    r.m.handle_wrench.force = Vector3::new(0.0, 0.0, 100.0);
    for _ in 0..300 {
        r.step(&insertion());
    }
    let dp = desired_position(&r) - p0;
    let z_e =
        r.c.desired_endpoint_pose()
            .rotation
            .matrix()
            .column(2)
            .into_owned();
    // k_U·K_At·(|F| − dead band) = 5·7e-5·97 m/s for 0.3 s, along the push.
    let expect = 5.0 * 7.0e-5 * 97.0 * 0.3;
    assert!((dp.dot(&z_e) - expect).abs() < 0.02 * expect, "{dp:?}");
    assert!(dp.norm() < 1.02 * expect);
    // Let go: the desired motion stops at once and stays stopped.
    r.m.handle_wrench = Wrench::zero();
    r.step(&insertion());
    assert!(r.c.qd_des().iter().all(|v| *v == 0.0));
    let held = r.c.q_des().to_vec();
    for _ in 0..200 {
        r.step(&insertion());
    }
    assert_eq!(r.c.q_des(), held.as_slice());
    assert!(!r.c.status().compensations.integral);
    assert!(r.c.status().compensations.feedforward);
}

#[test]
fn jam_watchdog_stops_desired_motion() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    set_weight_reading(&mut r, Vector3::zeros());
    r.activate();
    r.step(&insertion());
    // The user pushes; the contact force keeps rising while the payload does not move.
    r.m.handle_wrench.force = Vector3::new(0.0, 0.0, 100.0);
    let mut stopped_at = None;
    for i in 0..4000 {
        let f = 300.0 + 500.0 * (i as f64 * DT);
        set_weight_reading(&mut r, Vector3::new(0.0, 0.0, -f));
        let s = r.step(&insertion());
        if s.watchdog.is_some() {
            stopped_at = Some(i);
            assert!(
                matches!(s.watchdog, Some(WatchdogEvent::Jam { .. })),
                "{s:?}"
            );
            assert_eq!(s.cartesian_refused, Some(Refusal::Watchdog));
            assert!(r.c.qd_des().iter().all(|v| *v == 0.0));
            break;
        }
    }
    assert!(stopped_at.is_some(), "jam detected");
    let ack = OperatorInput {
        mode: Mode::Insertion,
        acknowledge: true,
        ..OperatorInput::default()
    };
    set_weight_reading(&mut r, Vector3::zeros());
    assert!(r.step(&ack).watchdog.is_none());
    // One sample over the force limit (a noise spike) does not stop the motion ...
    set_weight_reading(&mut r, Vector3::new(0.0, 0.0, -3000.0));
    assert!(r.step(&insertion()).watchdog.is_none());
    set_weight_reading(&mut r, Vector3::zeros());
    assert!(r.step(&insertion()).watchdog.is_none());
    // ... an over-force held for the persistence time (50 ms = 50 samples) does.
    let hold = (JamWatchdogParams::default().persistence_s / DT).round() as usize;
    set_weight_reading(&mut r, Vector3::new(0.0, 0.0, -3000.0));
    for i in 0..hold {
        let s = r.step(&insertion());
        assert_eq!(s.watchdog.is_some(), i + 1 == hold, "sample {i}");
    }
    assert!(matches!(
        r.c.status().watchdog,
        Some(WatchdogEvent::ForceLimit { .. })
    ));
}

#[test]
fn mode_switches_are_bumpless() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    set_weight_reading(&mut r, Vector3::zeros());
    r.activate();
    // Build up a tracking error: q_des moves while the (synthetic) measurement stays.
    for _ in 0..150 {
        r.step(&joint(3, 0.1));
    }
    for _ in 0..5 {
        r.step(&OperatorInput::default());
    }
    let before = r.motor();
    let tol = |k: usize| 1e-3 * before[k].abs().max(1.0);
    let s = r.step(&insertion());
    assert_eq!(s.mode, Mode::Insertion);
    assert_eq!(r.c.q_des(), r.m.q.as_slice(), "q_des re-seeded from q");
    let after = r.motor();
    for k in 0..6 {
        assert!(
            (after[k] - before[k]).abs() < tol(k),
            "to insertion: actuator {k}: {} → {}",
            before[k],
            after[k]
        );
    }
    assert!(
        r.c.telemetry().tau_transfer[3] > 0.0,
        "P torque carried over"
    );
    // The carried torque decays (time constant 1 s): after 3 s little is left.
    for _ in 0..3000 {
        r.step(&insertion());
    }
    assert!(r.c.telemetry().tau_transfer[3].abs() < 0.06 * 6500.0 * 0.015);
    let before = r.motor();
    let s = r.step(&OperatorInput::default());
    assert_eq!(s.mode, Mode::Position);
    let after = r.motor();
    for k in 0..6 {
        assert!(
            (after[k] - before[k]).abs() < 1e-3 * before[k].abs().max(1.0),
            "to position: actuator {k}: {} → {}",
            before[k],
            after[k]
        );
    }
    assert!(r.c.status().compensations.integral);
}

#[test]
fn friction_compensation_crossfades_and_observers_freeze_in_insertion() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    set_weight_reading(&mut r, Vector3::zeros());
    r.m.qd[5] = 0.2; // joint 6 moving (synthetic)
    r.activate();
    for _ in 0..500 {
        r.step(&OperatorInput::default());
    }
    let learnt = r.c.observer(5).unwrap().estimates();
    let rec_len = r.c.recorder(5).unwrap().len();
    r.step(&insertion());
    for _ in 0..300 {
        r.step(&insertion());
    }
    // Frozen: estimate unchanged; not recorded in insertion mode.
    assert_eq!(r.c.observer(5).unwrap().estimates(), learnt);
    assert_eq!(r.c.recorder(5).unwrap().len(), rec_len);
    // Fully faded to the feed-forward model: gain·|F(q̇, τ_m)|·sgn(q̇).
    let prev_motor = r.c.telemetry().motor_torque[5];
    r.step(&insertion());
    let ff = r.c.feedforward(5).unwrap();
    let expect = ff.torque(&FrictionInput {
        velocity: 0.2,
        motor_torque: prev_motor,
        ..FrictionInput::default()
    });
    assert!((r.c.telemetry().tau_friction[5] - expect).abs() < 1e-9);
    // Installing a fitted law changes it; bad installs are refused.
    let law =
        FrictionLaw::MotorTorque(MotorTorqueFriction::joint6().with_alphas([5.0, 300.0, 0.1, 0.0]));
    r.c.set_feedforward(5, law, 0.9).unwrap();
    assert!(
        r.c.set_feedforward(0, law, 0.9).is_err(),
        "force-loop joint"
    );
    assert!(r.c.set_feedforward(5, law, 1.2).is_err(), "gain > 1");
    assert!(r.c.set_feedforward(9, law, 0.5).is_err());
    let prev_motor = r.c.telemetry().motor_torque[5];
    r.step(&insertion());
    let expect = 0.9
        * law.magnitude(&FrictionInput {
            velocity: 0.2,
            motor_torque: prev_motor,
            ..FrictionInput::default()
        });
    assert!((r.c.telemetry().tau_friction[5] - expect).abs() < 1e-9);
}

#[test]
fn observer_estimates_survive_a_power_cycle_when_saved() {
    // Session 1: joint 6 commanded forward and moving (synthetic velocity, held position:
    // the PID pushes forward against "friction"), its observer learns.
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    r.m.qd[5] = 0.2;
    r.activate();
    assert_eq!(
        r.c.observer_state(),
        [[0.0; 2]; 6],
        "thesis default: from zero"
    );
    for _ in 0..500 {
        r.step(&joint(5, 0.2));
    }
    let saved = r.c.observer_state();
    assert!(saved[5][0] > 1.0, "joint 6 learnt something: {saved:?}");
    assert_eq!(saved[0], [0.0; 2], "no observer on the force-loop joints");
    // Re-activation without the option starts from zero again (the thesis).
    r.activate();
    assert_eq!(r.c.observer_state()[5], [0.0; 2]);
    // Session 2 (a new controller) started from the saved estimates: they are there at
    // activation and the first sample already compensates with them (standard law,
    // τ_fc = â·sgn q̇, and q̇ > 0).
    let mut config = ControllerConfig::heavy_lift_light();
    config.set_observer_initial_estimates(&saved);
    let mut r2 = Rig::with_config("heavy-lift-light", &Q_A, config);
    r2.m.qd[5] = 0.2;
    r2.activate();
    assert_eq!(r2.c.observer_state(), saved);
    r2.step(&OperatorInput::default());
    assert!((r2.c.telemetry().tau_friction[5] - saved[5][0]).abs() < 1e-9);
    // Every activation returns to them.
    for _ in 0..200 {
        r2.step(&OperatorInput::default());
    }
    assert_ne!(r2.c.observer_state()[5], saved[5]);
    r2.activate();
    assert_eq!(r2.c.observer_state(), saved);
    // Unusable saved values start from 0 (negative, non-finite) or the estimate limit.
    let mut config = ControllerConfig::heavy_lift_light();
    if let Some(o) = &mut config.joints[4].observer {
        o.estimate_limit_nm = Some(50.0);
    }
    let mut bad = [[0.0; 2]; 6];
    bad[3] = [-5.0, -5.0];
    bad[4] = [80.0, 80.0];
    bad[5] = [f64::NAN, f64::NAN];
    config.set_observer_initial_estimates(&bad);
    let mut r3 = Rig::with_config("heavy-lift-light", &Q_A, config);
    r3.activate();
    let s = r3.c.observer_state();
    assert_eq!([s[3], s[4], s[5]], [[0.0; 2], [50.0; 2], [0.0; 2]]);
}

#[test]
fn gravity_compensation_uses_the_apparent_gravity() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    r.activate();
    // A tilted / accelerating deck: apparent gravity off vertical.
    r.m.base_specific_force = Vector3::new(0.9, -0.4, 9.7);
    r.step(&OperatorInput::default());
    let mut data = Data::new(&r.model);
    gravity_torques(&r.model, &mut data, &Q_A, &Vector3::new(-0.9, 0.4, -9.7)).unwrap();
    for j in 0..6 {
        assert!((r.c.telemetry().tau_gravity[j] - data.gravity_torque[j]).abs() < 1e-9);
    }
    assert!(r.c.status().compensations.gravity_from_accelerometer);
}

#[test]
fn deactivated_controller_brakes() {
    let mut r = Rig::new("heavy-lift-light", &Q_A);
    let s = r.step(&OperatorInput::default());
    assert!(r.cmd.brake, "never activated");
    assert_eq!(s.lifecycle, heavylift_control::Lifecycle::Inactive);
    r.activate();
    r.step(&OperatorInput::default());
    assert!(!r.cmd.brake);
    r.c.deactivate();
    r.step(&OperatorInput::default());
    assert!(r.cmd.brake && r.cmd.motor_torque.iter().all(|v| *v == 0.0));
    r.activate();
    r.step(&OperatorInput::default());
    assert!(!r.cmd.brake);
}
