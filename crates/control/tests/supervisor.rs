//! The safety supervisor's rules (`heavylift_control::supervisor`, issue 14) against the
//! plant of `heavylift-sim` (physically consistent measurements: the joints follow the
//! torques, the sensors read weight and inertia), one test per rule: force limit and relief
//! in every mode, the joint-side channel, the cross-check, plausibility, timing, stops,
//! acknowledge rules, the mode-switch validation, the actuator ratings, the plant's command
//! watchdog, and no allocation with all of it on. A few simulated seconds each.

use heavylift_control::faults::{Fault, Implausibility, Signal};
use heavylift_control::supervisor::{AckRefusal, EStop, ForceChannel, SafeState, SafetyEvent};
use heavylift_control::{
    Controller, ControllerConfig, Joystick, Mode, OperatorInput, Refusal, SafeAction, Status,
};
use heavylift_model::io::{Commands, Hardware, Measurements, Wrench};
use heavylift_model::{builtin, Model};
use heavylift_sim::{Plant, PlantParams};
use nalgebra::{Isometry3, Vector3};

const DT: f64 = 1e-3;

/// Point A of the representative task.
const Q_A: [f64; 6] = [
    0.0,
    -1.0471975511965976,
    1.05,
    1.0471975511965976,
    0.5235987755982988,
    0.0,
];

/// Plant + controller at `q`, closed loop at 1 kHz; `inject` edits each reading.
struct Loop {
    plant: Plant,
    c: Controller,
    m: Measurements,
    cmd: Commands,
    model: Model,
}

impl Loop {
    fn new(
        robot: &str,
        q: &[f64],
        adjust: impl FnOnce(&mut ControllerConfig, &mut PlantParams),
    ) -> Self {
        let model = builtin(robot).unwrap();
        let mut config = ControllerConfig::for_robot(robot).unwrap();
        config.rate_hz = 1.0 / DT;
        let mut p = PlantParams::for_model(&model);
        p.physics_dt_s = 5e-4;
        adjust(&mut config, &mut p);
        let mut plant = Plant::new(model.clone(), p, None, Isometry3::identity()).unwrap();
        plant.set_state(q, &vec![0.0; q.len()]).unwrap();
        let hold = plant.hold_torques();
        plant.preset_motor_torques(hold.as_slice());
        plant.step().unwrap();
        let cells = config.actuation.load_cells();
        let mut m = Measurements::new(&model, cells);
        let cmd = Commands::new(&model);
        let mut c = Controller::configure(model.clone(), config).unwrap();
        plant.read(&mut m);
        c.activate(&m).unwrap();
        Self {
            plant,
            c,
            m,
            cmd,
            model,
        }
    }

    fn heavy(adjust: impl FnOnce(&mut ControllerConfig, &mut PlantParams)) -> Self {
        Self::new("heavy-lift-light", &Q_A, adjust)
    }

    /// One sample: read, `inject`, update (time and period from the plant), write, step.
    fn step_with(
        &mut self,
        input: &OperatorInput,
        inject: impl FnOnce(&mut Measurements),
    ) -> Status {
        self.plant.read(&mut self.m);
        inject(&mut self.m);
        let t = self.m.time_s;
        let s = *self.c.update(t, DT, &self.m, input, &mut self.cmd);
        self.plant.write(&self.cmd);
        self.plant.advance(DT).unwrap();
        s
    }

    fn step(&mut self, input: &OperatorInput) -> Status {
        self.step_with(input, |_| {})
    }

    fn run(&mut self, secs: f64, input: &OperatorInput) -> Status {
        let mut s = *self.c.status();
        for _ in 0..(secs / DT).round() as usize {
            s = self.step(input);
        }
        s
    }
}

fn input(mode: Mode) -> OperatorInput {
    OperatorInput {
        mode,
        ..OperatorInput::default()
    }
}

fn ack() -> OperatorInput {
    OperatorInput {
        acknowledge: true,
        ..OperatorInput::default()
    }
}

fn cartesian(v: [f64; 6]) -> OperatorInput {
    OperatorInput {
        joystick: Joystick::Cartesian(v),
        ..OperatorInput::default()
    }
}

fn quiet(s: &Status) -> bool {
    s.fault.is_none() && s.safety.event.is_none() && s.safety.state == SafeState::Normal
}

#[test]
fn nominal_motion_raises_nothing_and_the_channels_agree() {
    let mut l = Loop::heavy(|_, _| {});
    let jog = cartesian([0.05, 0.0, 0.03, 0.0, 0.0, 0.0]);
    let mut worst = 0.0f64;
    for _ in 0..1500 {
        let s = l.step(&jog);
        assert!(quiet(&s), "{s:?}");
        worst = worst.max(s.safety.cross_check_ratio);
        assert!(s.safety.joint_channel_valid);
    }
    assert!(worst < 1.0, "cross-check ratio {worst}");
    // No contact: the joint side proves no force (its estimate is within its bound).
    let s = l.c.status().safety;
    assert!(s.joint_force_n < s.joint_force_bound_n, "{s:?}");
    assert!(s.contact_force_n < 50.0, "{s:?}");
}

#[test]
fn over_force_in_position_mode_relieves_along_the_force_then_holds() {
    let mut l = Loop::heavy(|_, _| {});
    l.run(0.2, &OperatorInput::default());
    // The contact sensor reports 3000 N more along its +x (the environment pushes the
    // payload that way): over the 2500 N limit in position mode too.
    let push = Vector3::new(3000.0, 0.0, 0.0);
    let extra = |m: &mut Measurements| m.contact_wrench.force += push;
    let p0 = l.c.desired_endpoint_pose().translation.vector;
    let mut at = None;
    for k in 0..20 {
        let s = l.step_with(&cartesian([0.0, 0.0, 0.02, 0.0, 0.0, 0.0]), extra);
        if let Some(SafetyEvent::OverForce { channel, force_n }) = s.safety.event {
            assert_eq!(channel, ForceChannel::ContactSensor);
            assert!(force_n > 2500.0);
            at.get_or_insert(k);
        }
    }
    let at = at.expect("over-force latched");
    assert!(at <= 5, "after {at} samples (persistence 4 ms)");
    assert_eq!(l.c.status().safety.state, SafeState::Relieving);
    // The relief moves the payload along the environment's force (sensor +x, base frame).
    let mut moved = Vector3::zeros();
    for _ in 0..200 {
        let s = l.step_with(&cartesian([0.0, 0.0, 0.02, 0.0, 0.0, 0.0]), extra);
        assert_eq!(s.safety.state, SafeState::Relieving);
        moved = l.c.desired_endpoint_pose().translation.vector - p0;
    }
    let along = l.c.measured_endpoint_pose().rotation * Vector3::x();
    assert!(moved.dot(&along) > 0.005, "relief moved {moved:?}");
    // An acknowledge while the force is above the relief level is refused.
    let s = l.step_with(&ack(), extra);
    assert_eq!(
        s.safety
            .ack_refused
            .map(|r| matches!(r, AckRefusal::ForceAboveRelief { .. })),
        Some(true)
    );
    // The force goes away: the supervisor holds with power (no brake), latched.
    let s = l.run(0.1, &OperatorInput::default());
    assert_eq!(s.safety.state, SafeState::Holding);
    assert!(!l.cmd.brake);
    // The operator's joystick does not move it while holding.
    let q_hold = l.c.q_des().to_vec();
    l.run(0.2, &cartesian([0.0, 0.0, 0.05, 0.0, 0.0, 0.0]));
    assert_eq!(l.c.q_des(), q_hold.as_slice());
    // A mode toggle neither clears it nor is accepted.
    let s = l.step(&input(Mode::Insertion));
    assert_eq!(s.mode_refused, Some(Refusal::Stopped));
    assert!(s.safety.event.is_some());
    l.step(&OperatorInput::default());
    let s = l.step(&ack());
    assert!(quiet(&s), "{s:?}");
}

#[test]
fn the_joint_side_catches_an_over_force_the_contact_sensor_misses() {
    // A large force acts on the arm through the handle (which the controller believes is
    // not on the arm, and whose sensor reads nothing), while the contact sensor keeps its
    // free-payload reading: only the joint side can see it.
    let mut l = Loop::heavy(|_, p| p.apply_handle_wrench = true);
    l.run(0.2, &OperatorInput::default());
    let free = l.m.contact_wrench;
    l.plant.set_handle_wrench(Wrench {
        force: Vector3::new(0.0, 0.0, 12000.0),
        torque: Vector3::zeros(),
    });
    let blind = |m: &mut Measurements| {
        m.handle_wrench = Wrench::zero();
        m.contact_wrench = free;
    };
    let mut caught = None;
    for k in 0..240 {
        let s = l.step_with(&OperatorInput::default(), blind);
        if s.safety.event.is_some() || s.fault.is_some() {
            caught = Some((k, s));
            break;
        }
    }
    let (k, s) = caught.expect("the joint side saw it");
    assert!(k < 100, "after {k} ms");
    assert!(
        matches!(
            s.safety.event,
            Some(SafetyEvent::OverForce {
                channel: ForceChannel::JointSide,
                ..
            })
        ),
        "{s:?}"
    );
    assert!(s.safety.joint_force_n - s.safety.joint_force_bound_n > 2500.0);
}

#[test]
fn a_dead_or_frozen_contact_sensor_is_implausible() {
    // Dead: zeros while the joint side says it carries the payload.
    let mut l = Loop::heavy(|_, _| {});
    l.run(0.1, &OperatorInput::default());
    let mut found = None;
    for k in 0..100 {
        let s = l.step_with(&OperatorInput::default(), |m| {
            m.contact_wrench = Wrench::zero()
        });
        if let Some(f) = s.fault {
            found = Some((k, f));
            break;
        }
    }
    let (k, f) = found.unwrap();
    assert_eq!(
        f,
        Fault::Implausible {
            signal: Signal::ContactWrench,
            reason: Implausibility::ZeroUnderLoad
        }
    );
    assert!((49..=52).contains(&k), "after {k} ms (rule: 50 ms)");
    // Frozen: bit-for-bit the same while the arm moves.
    let mut l = Loop::heavy(|_, p| p.sensors.force_noise_n = 0.5);
    let jog = OperatorInput {
        joystick: Joystick::Joint([0.0, 0.0, 0.0, 0.0, 0.0, 0.2]),
        ..OperatorInput::default()
    };
    // (Joint 6 breaks away from its friction and reaches speed within a second.)
    l.run(1.0, &jog);
    assert!(quiet(l.c.status()));
    assert!(l.m.qd[5].abs() > 0.05, "moving: {}", l.m.qd[5]);
    let frozen = l.m.contact_wrench;
    let mut found = None;
    for k in 0..400 {
        let s = l.step_with(&jog, |m| m.contact_wrench = frozen);
        if let Some(f) = s.fault {
            found = Some((k, f));
            break;
        }
    }
    let (k, f) = found.unwrap_or_else(|| panic!("{:?} qd {:?}", l.c.status(), l.m.qd));
    assert!(matches!(
        f,
        Fault::Implausible {
            signal: Signal::ContactWrench,
            reason: Implausibility::Frozen
        }
    ));
    assert!((240..=260).contains(&k), "after {k} ms (rule: 0.25 s)");
    assert_eq!(l.c.status().safe_action, SafeAction::Hold);
}

#[test]
fn a_handle_force_beyond_a_person_and_a_biased_accelerometer_are_implausible() {
    let mut l = Loop::heavy(|_, _| {});
    l.run(0.1, &input(Mode::Insertion));
    assert_eq!(l.c.mode(), Mode::Insertion);
    let mut found = None;
    for k in 0..1500 {
        let s = l.step_with(&input(Mode::Insertion), |m| {
            m.handle_wrench.force = Vector3::new(0.0, 900.0, 0.0)
        });
        if let Some(f) = s.fault {
            found = Some((k, f));
            break;
        }
    }
    let (k, f) = found.unwrap();
    assert_eq!(
        f,
        Fault::Implausible {
            signal: Signal::HandleWrench,
            reason: Implausibility::BeyondPerson
        },
        "{f:?}"
    );
    assert!(
        (995..=1005).contains(&k),
        "after {k} ms (rule: 1 s above 800 N)"
    );

    let mut l = Loop::heavy(|_, _| {});
    l.run(0.1, &OperatorInput::default());
    let mut found = None;
    for k in 0..300 {
        let s = l.step_with(&OperatorInput::default(), |m| {
            m.base_specific_force += Vector3::new(3.0, 0.0, 0.0)
        });
        if let Some(f) = s.fault {
            found = Some((k, f));
            break;
        }
    }
    let (k, f) = found.unwrap();
    assert_eq!(
        f,
        Fault::Implausible {
            signal: Signal::Accelerometer,
            reason: Implausibility::Gravity
        }
    );
    assert!((95..=105).contains(&k), "after {k} ms (rule: 0.1 s)");
    // The compensation no longer uses it.
    assert!(!l.c.status().compensations.gravity_from_accelerometer);
}

#[test]
fn timing_faults_hold_and_a_long_period_makes_no_long_step() {
    for bad in [1.0, 1e300, 1e-4, f64::NAN, -1e-3] {
        let mut l = Loop::heavy(|_, _| {});
        let jog = OperatorInput {
            joystick: Joystick::Joint([0.0, 0.0, 0.0, 0.0, 0.0, 0.5]),
            ..OperatorInput::default()
        };
        l.run(0.05, &jog);
        let before = l.c.q_des()[5];
        l.plant.read(&mut l.m);
        let t = l.m.time_s;
        let s = *l.c.update(t, bad, &l.m, &jog, &mut l.cmd);
        let step = (l.c.q_des()[5] - before).abs();
        assert!(step <= 0.5 * DT * (1.0 + 1e-9), "period {bad}: step {step}");
        assert!(
            matches!(
                s.fault,
                Some(Fault::OutOfRange {
                    signal: Signal::Period,
                    ..
                }) | Some(Fault::NonFinite {
                    signal: Signal::Period
                })
            ),
            "period {bad}: {:?}",
            s.fault
        );
        assert_eq!(s.safe_action, SafeAction::Hold);
    }
    // The clock: frozen, backwards, jumping.
    for (dt_clock, want) in [(0.0, "frozen"), (-1e-3, "backward"), (1.0, "jump")] {
        let mut l = Loop::heavy(|_, _| {});
        l.run(0.02, &OperatorInput::default());
        l.plant.read(&mut l.m);
        let t = l.c.status().time_s + dt_clock;
        l.m.time_s = t;
        let s =
            *l.c.update(t, DT, &l.m, &OperatorInput::default(), &mut l.cmd);
        let ok = match want {
            "frozen" => matches!(
                s.fault,
                Some(Fault::Frozen {
                    signal: Signal::Clock,
                    ..
                })
            ),
            "backward" => matches!(
                s.fault,
                Some(Fault::OutOfOrder {
                    signal: Signal::Clock
                })
            ),
            _ => matches!(
                s.fault,
                Some(Fault::OutOfRange {
                    signal: Signal::Clock,
                    ..
                })
            ),
        };
        assert!(ok, "{want}: {:?}", s.fault);
    }
}

#[test]
fn stop_categories_0_1_2() {
    let transport = cartesian([0.0, 0.0, -0.2, 0.0, 0.0, 0.0]);
    // Category 0: brakes at once.
    let mut l = Loop::heavy(|_, _| {});
    l.run(0.5, &transport);
    let s = l.step(&OperatorInput {
        emergency_stop: Some(EStop::Category0),
        ..transport
    });
    assert_eq!(s.safety.state, SafeState::Braked);
    assert!(l.cmd.brake && l.cmd.motor_torque.iter().all(|t| *t == 0.0));
    // Released but not acknowledged: still braked; acknowledge while pressed is refused.
    let s = l.step(&OperatorInput {
        emergency_stop: Some(EStop::Category0),
        acknowledge: true,
        ..OperatorInput::default()
    });
    assert_eq!(s.safety.ack_refused, Some(AckRefusal::StopInputActive));
    let s = l.run(0.05, &OperatorInput::default());
    assert_eq!(s.safety.state, SafeState::Braked);
    let s = l.step(&ack());
    assert!(quiet(&s) && !l.cmd.brake, "{s:?}");

    // Category 1: the desired rates ramp down (never up) within the ramp, then the brakes.
    let mut l = Loop::heavy(|_, _| {});
    l.run(0.5, &transport);
    let v0: f64 = l.c.qd_des().iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(v0 > 0.0);
    let stop = OperatorInput {
        emergency_stop: Some(EStop::Category1),
        ..transport
    };
    let mut prev = v0;
    let mut braked_at = None;
    for k in 0..2500 {
        let s = l.step(&stop);
        let v: f64 = l.c.qd_des().iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(v <= prev + 1e-12, "sample {k}: {v} > {prev}");
        prev = v;
        if s.safety.state == SafeState::Braked {
            braked_at = Some(k);
            break;
        }
        assert!(!l.cmd.brake, "power on while ramping");
    }
    let k = braked_at.expect("braked");
    assert!(
        (500..=2001).contains(&k),
        "braked after {k} ms (ramp 0.5 s, at most 2 s)"
    );

    // Category 2 (protective): ramps down and holds with power.
    let mut l = Loop::heavy(|_, _| {});
    l.run(0.5, &transport);
    let stop = OperatorInput {
        protective_stop: true,
        ..transport
    };
    let s = l.run(0.7, &stop);
    assert_eq!(s.safety.state, SafeState::Holding);
    assert!(!l.cmd.brake);
    assert!(l.c.qd_des().iter().all(|v| *v == 0.0));
    assert_eq!(s.safety.event, Some(SafetyEvent::ProtectiveStop));
    let s = l.step(&ack());
    assert!(quiet(&s));
}

/// A category 1 or 2 stop starts from where the arm is: the servos' lag behind `q_des`
/// (`K_nd/K_p × q̇`, about 0.2 s of travel) is not travelled after the ramp, so the stop
/// takes little more than the ramp's own distance `v·ramp_s/2` (without the reset: 1.7 ×).
#[test]
fn a_controlled_stop_travels_about_its_ramp() {
    let v = 0.2;
    let transport = cartesian([0.0, 0.0, -v, 0.0, 0.0, 0.0]);
    for stop in [
        OperatorInput {
            emergency_stop: Some(EStop::Category1),
            ..transport
        },
        OperatorInput {
            protective_stop: true,
            ..transport
        },
    ] {
        let mut l = Loop::heavy(|_, _| {});
        l.run(1.5, &transport);
        let ramp_s = l.c.config().supervisor.stops.ramp_s;
        let before = l.plant.endpoint_pose().translation.vector;
        l.step(&transport);
        let p0 = l.plant.endpoint_pose().translation.vector;
        let speed = (p0 - before).norm() / DT;
        assert!(speed > 0.5 * v, "transport at {speed} m/s");
        let mut travel: f64 = 0.0;
        for _ in 0..(2.0 / DT) as usize {
            l.step(&stop);
            let p = l.plant.endpoint_pose().translation.vector;
            travel = travel.max((p - p0).norm());
        }
        let ramp_m = speed * ramp_s / 2.0;
        assert!(
            travel > 0.8 * ramp_m && travel < 1.25 * ramp_m,
            "{stop:?}: travelled {travel:.4} m from {speed:.3} m/s, the ramp alone {ramp_m:.4} m"
        );
    }
}

/// A period the timing rules accept (up to `max_period_factor` × nominal) integrates with
/// that period, and the step stays within the joint's speed limit × the period: a joystick
/// far over the limit is scaled down, never stepped.
#[test]
fn an_accepted_long_period_steps_within_the_speed_limit() {
    let j = 5;
    for (rate, factor) in [
        (0.5, 1.9),
        (0.5, 2.0),
        (100.0, 1.9),
        (100.0, 2.0),
        (100.0, 0.5),
    ] {
        let mut l = Loop::heavy(|_, _| {});
        let limit = l.c.config().joints[j]
            .speed_limit
            .min(l.model.joints[j].velocity_limit);
        let mut r = [0.0; 6];
        r[j] = rate;
        let jog = OperatorInput {
            joystick: Joystick::Joint(r),
            ..OperatorInput::default()
        };
        l.run(0.05, &jog);
        let before = l.c.q_des()[j];
        l.plant.read(&mut l.m);
        let period = factor * DT;
        let t = l.c.status().time_s + period;
        l.m.time_s = t;
        let s = *l.c.update(t, period, &l.m, &jog, &mut l.cmd);
        assert_eq!(s.fault, None, "period {factor} × nominal refused");
        let step = (l.c.q_des()[j] - before).abs();
        let want = rate.min(limit) * period;
        assert!(
            (step - want).abs() <= 1e-12 + 1e-9 * want,
            "rate {rate}, period {factor} × nominal: step {step}, want {want}"
        );
        assert!(step <= limit * period * (1.0 + 1e-9));
    }
}

/// The cross-check: a contact-sensor reading the joints do not feel (a 1500 N bias, under
/// the force limit, nothing touching) disagrees with the joint side on joints 1-3 beyond
/// their bound: `ChannelDisagreement`, hold. The same reading felt by the joints too (a real
/// push) is no disagreement: the nominal test above.
#[test]
fn a_contact_sensor_reading_the_joints_do_not_feel_is_a_channel_disagreement() {
    let mut l = Loop::heavy(|_, _| {});
    let still = OperatorInput::default();
    let s = l.run(0.3, &still);
    assert!(quiet(&s), "{s:?}");
    let mut s = s;
    let mut at = None;
    for k in 0..(0.5 / DT) as usize {
        s = l.step_with(&still, |m| {
            m.contact_wrench.force += Vector3::new(0.0, 0.0, 1500.0);
        });
        if s.fault.is_some() {
            at = Some(k);
            break;
        }
    }
    let k = at.expect("no fault in 0.5 s");
    assert!(
        matches!(s.fault, Some(Fault::ChannelDisagreement { joint, residual, bound })
            if joint < 3 && residual.abs() > bound),
        "after {k} ms: {:?}",
        s.fault
    );
    assert!(s.safety.cross_check_ratio > 1.0);
    assert_eq!(s.safe_action, SafeAction::Hold);
}

#[test]
fn a_non_finite_joystick_on_the_switch_frame_is_a_fault() {
    let mut l = Loop::heavy(|_, _| {});
    l.run(0.1, &input(Mode::Insertion));
    assert_eq!(l.c.mode(), Mode::Insertion);
    let s = l.step(&OperatorInput {
        mode: Mode::Position,
        joystick: Joystick::Cartesian([f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ..OperatorInput::default()
    });
    assert_eq!(
        s.fault,
        Some(Fault::NonFinite {
            signal: Signal::Joystick
        })
    );
    assert!(l.c.q_des().iter().all(|q| q.is_finite()));
    assert_eq!(s.mode, Mode::Insertion, "the switch was refused");
    let q = l.c.q_des().to_vec();
    l.run(0.5, &input(Mode::Position));
    assert_eq!(l.c.q_des(), q.as_slice(), "held");
}

#[test]
fn actuator_commands_stay_within_the_robot_files_rating() {
    // A huge demand on joint 2 (the plant held by its brakes while the controller pushes):
    // the base actuators' force command stops at their 150 kN rating, not at the torque
    // loops' 200 kN default.
    let mut config = ControllerConfig::heavy_lift_light();
    config.supervisor.enabled = false;
    let model = builtin("heavy-lift-light").unwrap();
    assert_eq!(model.joints[0].actuator_rating, Some(150_000.0));
    let mut c = Controller::configure(model.clone(), config).unwrap();
    let mut m = Measurements::new(&model, 3);
    m.q.copy_from_slice(&Q_A);
    c.activate(&m).unwrap();
    let mut cmd = Commands::new(&model);
    let mut max_f: f64 = 0.0;
    let mut saturated = false;
    for k in 1..=4000u64 {
        // The measured joint 2 creeps away from q_des (a stalled, overloaded arm).
        m.q[1] = Q_A[1] - 0.5 * (k as f64 * DT).min(1.0);
        m.seq = k;
        m.time_s = k as f64 * DT;
        let s = *c.update(m.time_s, DT, &m, &OperatorInput::default(), &mut cmd);
        for f in c.telemetry().actuator_force_cmd {
            max_f = max_f.max(f.abs());
        }
        saturated |= s.torque_saturated;
        for k in 0..3 {
            m.load_cell_force[k] = c.telemetry().actuator_force_cmd[k];
        }
    }
    assert!(saturated);
    assert!(max_f <= 150_000.0 * (1.0 + 1e-12), "{max_f}");
    assert!(max_f > 140_000.0, "the demand reached the rating: {max_f}");
}

#[test]
fn the_plant_brakes_when_no_command_arrives_within_its_deadline() {
    let mut l = Loop::heavy(|_, _| {});
    assert!(l.plant.set_command_deadline(Some(5.0 * DT)));
    l.run(0.1, &OperatorInput::default());
    assert!(!l.plant.command_deadline_tripped());
    // The controller stalls: the plant keeps stepping without writes.
    let q0 = l.plant.q().to_vec();
    for _ in 0..200 {
        l.plant.advance(DT).unwrap();
    }
    assert!(l.plant.command_deadline_tripped());
    let drift: f64 = l
        .plant
        .q()
        .iter()
        .zip(&q0)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-3, "braked arm drifted {drift}");
    // The next update sees the clock jump (a timing fault: hold), and its write releases.
    let s = l.step(&OperatorInput::default());
    assert!(matches!(
        s.fault,
        Some(Fault::OutOfRange {
            signal: Signal::Clock,
            ..
        })
    ));
    // Default: no watchdog (every experiment's figures are those without it).
    let mut l = Loop::heavy(|_, _| {});
    for _ in 0..200 {
        l.plant.advance(DT).unwrap();
    }
    assert!(!l.plant.command_deadline_tripped());
    let _ = &l.model;
}
