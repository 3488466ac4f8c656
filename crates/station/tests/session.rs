//! The session stepped period by period (no server, no clock): parameter changes are
//! bumpless, an e-stop brakes, runs are deterministic, and the success detection agrees
//! with the experiments' own metrics when the station is driven by the experiment's
//! scripted user.

use heavylift_experiments::experiments::insertion;
use heavylift_experiments::ExperimentConfig;
use heavylift_station::api::{HandleInput, InputRequest, JoystickInput, StopRequest, WrenchFrame};
use heavylift_station::{ScenarioName, ScenarioSpec, Session};

fn session(name: ScenarioName) -> Session {
    Session::new(ScenarioSpec::new(name)).unwrap()
}

fn handle(f: [f64; 3]) -> InputRequest {
    InputRequest {
        handle: Some(HandleInput {
            force_n: f,
            torque_nm: [0.0; 3],
            frame: WrenchFrame::Handle,
        }),
        hold_s: Some(60.0),
        ..InputRequest::default()
    }
}

fn steps(s: &mut Session, n: usize) {
    for _ in 0..n {
        s.step(0.0).unwrap();
    }
}

fn motor(s: &Session) -> Vec<f64> {
    s.commands().motor_torque.iter().copied().collect()
}

/// Largest per-sample change of the motor torques over `n` periods.
fn max_rate(s: &mut Session, n: usize) -> Vec<f64> {
    let mut prev = motor(s);
    let mut worst = vec![0.0; prev.len()];
    for _ in 0..n {
        s.step(0.0).unwrap();
        let m = motor(s);
        for j in 0..m.len() {
            worst[j] = f64::max(worst[j], (m[j] - prev[j]).abs());
        }
        prev = m;
    }
    worst
}

#[test]
fn switching_the_feedforward_on_and_off_does_not_step_the_torque() {
    // Force impact, pushing up with 100 N: the wrist joints move, so the feed-forward
    // friction model (gain 0.94 of Table 24 on joints 4-6, on sgn q̇) has a torque to add.
    let mut s = session(ScenarioName::ForceImpact);
    // The sensors are tared at the start (as the experiment does): push after it.
    steps(&mut s, 500);
    s.input(&handle([0.0, 100.0, 0.0]), 0.0);
    steps(&mut s, 300);
    let background = max_rate(&mut s, 50);
    // The feed-forward acts on sgn q̇: the switch is tested on the wrist joints that move
    // steadily (a joint at rest chatters with the law itself, switched or not).
    let moving: Vec<usize> = (3..6).filter(|&j| s.plant().qd()[j].abs() > 1e-3).collect();
    assert!(
        !moving.is_empty(),
        "no wrist joint moves: {:?}",
        s.plant().qd()
    );
    let mut ff = serde_json::Map::new();
    for on in [true, false] {
        ff.insert("compensation.feedforward".into(), on.into());
        let before = motor(&s);
        let tau_before = s.controller().telemetry().tau_friction;
        s.set_params(&ff).unwrap();
        s.step(0.0).unwrap();
        let after = motor(&s);
        // What the switch changed in the friction compensation (a switch without the
        // transfer torque would step the motor torque by this much in one sample).
        let tau_after = s.controller().telemetry().tau_friction;
        for &j in &moving {
            let change = (tau_after[j] - tau_before[j]).abs();
            assert!(
                change > 5.0,
                "joint {}: no feed-forward to switch {} ({change})",
                j + 1,
                if on { "on" } else { "off" }
            );
            let jump = (after[j] - before[j]).abs();
            assert!(
                jump < 0.05 * change + 2.0 * background[j],
                "joint {}: switching the feed-forward {} stepped the torque by {jump:.2} N·m \
                 (compensation changed by {change:.2}, background {:.3})",
                j + 1,
                if on { "on" } else { "off" },
                background[j]
            );
        }
        steps(&mut s, 5);
    }
}

#[test]
fn changing_the_admittance_and_user_gain_live_is_bumpless() {
    let mut s = session(ScenarioName::ForceImpact);
    steps(&mut s, 500);
    s.input(&handle([0.0, 100.0, 0.0]), 0.0);
    steps(&mut s, 400);
    let v0 = s.controller().status().desired_twist[1];
    assert!(v0 > 0.01, "not moving: {v0}");
    let background = max_rate(&mut s, 50);
    let mut p = serde_json::Map::new();
    p.insert("controller.user_gain".into(), 1.0.into());
    p.insert(
        "controller.translational_admittance".into(),
        serde_json::json!([2e-5, 2e-5, 2e-5]),
    );
    s.set_params(&p).unwrap();
    // The desired twist eases to its new value (rate-limited gains): no sample changes it
    // by more than a small fraction, and it ends at k_U·K_At·F.
    let mut prev = s.controller().status().desired_twist[1];
    let mut worst = 0.0f64;
    let rates = max_rate(&mut s, 1);
    for _ in 0..1500 {
        s.step(0.0).unwrap();
        let v = s.controller().status().desired_twist[1];
        worst = worst.max((v - prev).abs());
        prev = v;
    }
    assert!(
        worst < 0.01 * v0,
        "the desired speed jumped by {worst} (of {v0})"
    );
    let target = 1.0 * 2e-5 * 100.0;
    assert!((prev - target).abs() < 0.05 * target, "{prev} vs {target}");
    for j in 0..6 {
        assert!(
            rates[j] <= 3.0 * background[j] + 1.0,
            "joint {}: {} vs {}",
            j + 1,
            rates[j],
            background[j]
        );
    }
    assert_eq!(s.params()["controller.user_gain"], 1.0);
}

fn press(s: &mut Session, stop: StopRequest) {
    s.input(
        &InputRequest {
            stop: Some(stop),
            ..Default::default()
        },
        0.0,
    );
}

fn acknowledge(s: &mut Session) {
    s.input(
        &InputRequest {
            acknowledge: true,
            ..Default::default()
        },
        0.0,
    );
}

/// Free transport, moving up at 5 cm/s for 1 s (the joystick held for 60 s of wall time).
fn moving_up() -> Session {
    let mut s = session(ScenarioName::FreeTransport);
    let up = InputRequest {
        joystick: Some(JoystickInput::TwistBase([0.0, 0.0, 0.05, 0.0, 0.0, 0.0])),
        hold_s: Some(60.0),
        ..InputRequest::default()
    };
    s.input(&up, 0.0);
    steps(&mut s, 1000);
    assert!(!s.commands().brake);
    assert!(s.controller().status().desired_twist[2] > 0.04);
    s
}

fn assert_still(s: &mut Session, n: usize) {
    let q = s.plant().q().to_vec();
    steps(s, n);
    for (a, b) in q.iter().zip(s.plant().q()) {
        assert!((a - b).abs() < 1e-3, "the stopped arm moved: {a} → {b}");
    }
}

#[test]
fn an_estop_brakes_and_acknowledge_restarts_from_the_measured_state() {
    let mut s = moving_up();
    s.input(
        &InputRequest {
            estop: true,
            ..Default::default()
        },
        0.0,
    );
    s.step(0.0).unwrap();
    // Category 0, through the controller's supervisor: brakes now, motors off.
    assert!(s.commands().brake, "no brakes after the e-stop");
    assert!(s.commands().motor_torque.iter().all(|t| *t == 0.0));
    assert!(s.estopped());
    let st = s.state();
    assert_eq!(st.supervisor.stop, Some(StopRequest::Category0));
    assert_eq!(st.supervisor.safe_state, "braked");
    assert_eq!(
        st.supervisor.safety_event.as_deref(),
        Some("emergency stop, category 0")
    );
    assert!(st.supervisor.estop && st.supervisor.words.starts_with("E-STOP (category 0)"));
    // The joystick is ignored while stopped; the brakes hold the arm.
    assert_still(&mut s, 200);
    acknowledge(&mut s);
    assert!(!s.estopped());
    let q = s.plant().q().to_vec();
    s.step(0.0).unwrap();
    assert!(!s.commands().brake);
    assert_eq!(s.state().supervisor.safe_state, "normal");
    assert_eq!(s.state().supervisor.safety_event, None);
    // Restarted from where the arm was, and the joystick (dropped by the stop) does not
    // move it until it is moved anew.
    for (a, b) in s.controller().q_des().iter().zip(&q) {
        assert!(
            (a - b).abs() < 1e-6,
            "not restarted from the measured state"
        );
    }
    assert_eq!(s.controller().status().desired_twist, [0.0; 6]);
    assert!(s
        .events()
        .iter()
        .any(|e| e.what == "E-STOP (category 0) pressed"));
}

#[test]
fn an_estop_category_1_decelerates_then_brakes() {
    let mut s = moving_up();
    press(&mut s, StopRequest::Category1);
    s.step(0.0).unwrap();
    // Decelerating under power first.
    assert!(!s.commands().brake, "category 1 braked at once");
    let st = s.state();
    assert_eq!(st.supervisor.safe_state, "stopping (category 1)");
    assert!(st
        .supervisor
        .words
        .starts_with("E-STOP (category 1): decelerating"));
    let speed = |s: &Session| s.plant().qd().iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(speed(&s) > 0.01, "not moving when the stop began");
    // Within the ramp (0.5 s) plus the settle (at most stops.max_stop_s = 2 s): braked.
    let dt = s.control_period_s();
    let mut braked_at = None;
    for k in 0..(2.5 / dt) as usize {
        s.step(0.0).unwrap();
        if s.commands().brake {
            braked_at = Some(k as f64 * dt);
            break;
        }
    }
    let t = braked_at.expect("category 1 never braked");
    assert!(t >= 0.45, "braked after {t} s, before the ramp ended");
    let st = s.state();
    assert_eq!(st.supervisor.safe_state, "braked");
    assert!(st
        .supervisor
        .words
        .starts_with("E-STOP (category 1): stopped, brakes on"));
    assert_still(&mut s, 100);
    // Released but not acknowledged: still braked, and the words say so.
    press(&mut s, StopRequest::Release);
    s.step(0.0).unwrap();
    assert!(s.commands().brake);
    let st = s.state();
    assert_eq!(st.supervisor.stop, None);
    assert!(
        st.supervisor
            .words
            .starts_with("Stopped (emergency stop, category 1; button released)"),
        "{}",
        st.supervisor.words
    );
    acknowledge(&mut s);
    s.step(0.0).unwrap();
    assert!(!s.commands().brake);
    assert_eq!(s.state().supervisor.safe_state, "normal");
}

#[test]
fn a_protective_stop_decelerates_and_holds_with_power() {
    let mut s = moving_up();
    press(&mut s, StopRequest::Category2);
    assert!(!s.estopped());
    steps(&mut s, 1);
    assert_eq!(s.state().supervisor.safe_state, "stopping (category 2)");
    let dt = s.control_period_s();
    steps(&mut s, (0.6 / dt) as usize);
    let st = s.state();
    assert_eq!(st.supervisor.safe_state, "holding");
    // Settled (the servo's lag behind q_des runs out within about 0.5 s), then still.
    steps(&mut s, (1.0 / dt) as usize);
    assert_eq!(st.supervisor.stop, Some(StopRequest::Category2));
    assert!(st
        .supervisor
        .words
        .starts_with("PROTECTIVE STOP (category 2): holding"));
    // Power on, brakes off, the arm still.
    assert!(!s.commands().brake);
    assert!(s.commands().motor_torque.iter().any(|t| *t != 0.0));
    assert_still(&mut s, 200);
    // An e-stop pressed on top of it wins.
    press(&mut s, StopRequest::Category0);
    s.step(0.0).unwrap();
    assert!(s.commands().brake);
    assert_eq!(s.state().supervisor.stop, Some(StopRequest::Category0));
    acknowledge(&mut s);
    s.step(0.0).unwrap();
    assert!(!s.commands().brake);
    assert_eq!(s.state().supervisor.stop, None);
}

#[test]
fn the_same_inputs_give_the_same_states_bit_for_bit() {
    let run = || {
        let mut s = session(ScenarioName::AlignedInsertion);
        s.input(&handle([5.0, 60.0, 0.0]), 0.0);
        steps(&mut s, 300);
        let mut p = serde_json::Map::new();
        p.insert("controller.user_gain".into(), 3.0.into());
        s.set_params(&p).unwrap();
        steps(&mut s, 300);
        let st = s.state();
        (st.q, st.payload_pose, st.contact_wrench.force_n)
    };
    assert_eq!(run(), run());
}

#[test]
fn the_joystick_and_handle_expire_without_new_input() {
    let mut s = session(ScenarioName::FreeTransport);
    let up = InputRequest {
        joystick: Some(JoystickInput::TwistBase([0.0, 0.0, 0.05, 0.0, 0.0, 0.0])),
        hold_s: Some(0.5),
        ..InputRequest::default()
    };
    s.input(&up, 10.0);
    s.step(10.2).unwrap();
    assert!(s.controller().status().desired_twist[2] > 0.0);
    s.step(10.6).unwrap();
    assert_eq!(s.controller().status().desired_twist, [0.0; 6]);
}

/// The force-impact experiment's push through the station: the station's success (both
/// lugs on the wing, force within the band for the window) happens, at the force the
/// experiment reports.
#[test]
fn force_impact_success_matches_the_experiment() {
    let entry = heavylift_experiments::find("force-impact").unwrap();
    let cfg = ExperimentConfig::parse(entry.name, entry.toml).unwrap();
    let p: insertion::force_impact::ForceImpactParams = cfg.typed().unwrap();
    let mut s = session(ScenarioName::ForceImpact);
    let dt = s.control_period_s();
    let n = (16.0 / dt) as usize;
    for _ in 0..n {
        let f = p.user_force(s.time_s());
        s.input(&handle([f.x, f.y, f.z]), 0.0);
        s.step(0.0).unwrap();
    }
    let st = s.scenario_status();
    assert!(st.inserted, "both lugs should be on the wing: {}", st.score);
    assert!(st.success, "{}", st.score);
    // Contact settles at k_U × 100 N (the experiment's check: within 5 %).
    assert!(
        (st.contact_force_n - 500.0).abs() < 25.0,
        "{}",
        st.contact_force_n
    );
    // The first input is the push's start (3 s); settling takes seconds after contact.
    let t = st.time_to_success_s.unwrap();
    assert!(t > 1.0 && t < 13.0, "{t}");
}

/// The aligned insertion's scripted user through the station: inserted, at the time the
/// experiment's own metric gives.
#[test]
fn aligned_insertion_success_matches_the_experiment() {
    let entry = heavylift_experiments::find("aligned-insertion").unwrap();
    let cfg = ExperimentConfig::parse(entry.name, entry.toml).unwrap();
    let mut p: insertion::slot::SlotParams = cfg.typed().unwrap();
    p.gripper = cfg.gripper().unwrap();
    let rec =
        insertion::setup::run_scene(&p.scene(&p.pose), &|t| p.user_force(&p.pose, t), (0.0, 1.0))
            .unwrap();
    let m = insertion::slot::slot_metrics(&p, &rec);
    assert!(m.inserted);
    let expected = m.insertion_time_s;
    let mut s = session(ScenarioName::AlignedInsertion);
    let dt = s.control_period_s();
    let mut first = None;
    let n = ((expected + 1.0) / dt) as usize;
    for _ in 0..n {
        let t = s.time_s();
        let f = p.user_force(&p.pose, t);
        if first.is_none() && f.norm() > 0.0 {
            first = Some(t);
        }
        s.input(&handle([f.x, f.y, f.z]), 0.0);
        s.step(0.0).unwrap();
    }
    let st = s.scenario_status();
    assert!(st.success, "{}", st.score);
    let got = st.time_to_success_s.unwrap() + first.unwrap();
    assert!(
        (got - expected).abs() < 2.0 * dt,
        "station {got} s, experiment {expected} s"
    );
}

/// The representative task's scripted joystick through the station: every waypoint A-F is
/// reached, within the experiment's 2.5 cm goal of tracking error (the compensated run).
#[test]
fn the_representative_task_script_reaches_every_waypoint() {
    use heavylift_experiments::experiments::representative_task::Params;
    let entry = heavylift_experiments::find("representative-task").unwrap();
    let cfg = ExperimentConfig::parse(entry.name, entry.toml).unwrap();
    let p: Params = cfg.typed().unwrap();
    let model = heavylift_model::builtin(&p.robot).unwrap();
    let (_, _, segments) = p.validate(&model).unwrap();
    let mut s = session(ScenarioName::FreeTransport);
    assert_eq!(s.scenario_status().reached, 1, "A is the start");
    let dt = s.control_period_s();
    for _ in 0..(54.5 / dt) as usize {
        let t = s.time_s();
        let j = segments.iter().find_map(|g| g.command(t));
        let joystick = match j {
            Some(heavylift_control::Joystick::Cartesian(v)) => JoystickInput::TwistBase(v),
            Some(heavylift_control::Joystick::Joint(v)) => JoystickInput::JointRates(v.to_vec()),
            _ => JoystickInput::TwistBase([0.0; 6]),
        };
        s.input(
            &InputRequest {
                joystick: Some(joystick),
                hold_s: Some(60.0),
                ..InputRequest::default()
            },
            0.0,
        );
        s.step(0.0).unwrap();
    }
    let st = s.scenario_status();
    assert!(st.success, "{}", st.score);
    assert_eq!(st.reached, 6);
    assert!(
        st.max_tracking_error_m > 1e-4 && st.max_tracking_error_m < 0.025,
        "{}",
        st.max_tracking_error_m
    );
}

/// The AdeptOne scenario builds the experiment's rail and two-lug payload, starts above the
/// rail, and a small downward push brings the lugs onto it.
#[test]
fn the_adept_two_lug_scenario_starts_free_and_a_push_lands_on_the_rail() {
    let mut s = session(ScenarioName::AdeptTwoLug);
    let scene = s.scene().clone();
    assert_eq!(scene.robot, "adept-one");
    assert_eq!(scene.payload.len(), 2, "two lugs");
    assert!(
        !scene.environment.is_empty() && !scene.environment[0].cuts.is_empty(),
        "rail with pockets"
    );
    // The tare runs until the experiment's settle time; then press down 3 N (base frame).
    steps(&mut s, 600);
    assert!(s.plant().last_contact().map_or(0, |c| c.contact_count) == 0);
    let down = InputRequest {
        handle: Some(HandleInput {
            force_n: [0.0, 0.0, -3.0],
            torque_nm: [0.0; 3],
            frame: WrenchFrame::Base,
        }),
        hold_s: Some(60.0),
        ..InputRequest::default()
    };
    s.input(&down, 0.0);
    let mut touched = false;
    for _ in 0..3000 {
        s.step(0.0).unwrap();
        if s.plant().last_contact().map_or(0, |c| c.contact_count) > 0 {
            touched = true;
            break;
        }
    }
    assert!(
        touched,
        "no contact after 3 s: {}",
        s.scenario_status().score
    );
    assert!(s.status().fault.is_none(), "{:?}", s.status().fault);
    assert!(!s.scenario_status().success);
}
