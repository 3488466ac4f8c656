//! `autonomous-transport` (thesis 5.1: "the movement of the payload after acquisition into
//! the carrying position could be treated by the robot as a time or power optimal control
//! problem, and the user could act as a watchdog during this process instead of actively
//! controlling it"): the representative task's transport leg — from the acquisition pose B
//! (after its hold) to the low transportation pose E (3.2.1) — done manually (the task's
//! scripted joystick, `representative-task`'s friction-compensated run) and autonomously
//! ([`heavylift_control::autonomy`]: a time-optimal and a power-optimal plan within the joint
//! position, speed and acceleration limits and the actuator ratings, played by the
//! controller), and three interventions of the watching operator mid-move: a push on the
//! force handle, the release of the dead-man input, an emergency stop.
//!
//! # The runs
//! * **manual**: `representative-task`'s compensated run to the end of the leg; the leg's
//!   time, peaks and tracking error are measured over `[leg.from_s, leg.to_s]`. Its desired
//!   joints at those two times are the autonomous move's start and goal.
//! * **time**, **power**: the same plant and controller (but see *Breakaway*) run the task's
//!   scripted joystick up to `leg.from_s` (the lift to B and the acquisition hold, so the
//!   friction observers have learnt what they learn there in the manual run); then the move
//!   from the controller's
//!   desired joints (B) to the manual run's desired joints at `leg.to_s` (E) is planned with
//!   the controller's own model and played by the [`TransportExecutor`] through the joystick
//!   input until it is done, then held for `intervention.settle_s`.
//! * **push**, **deadman**, **estop**: the time-optimal move, interrupted at
//!   `intervention.at_fraction` of its duration: a handle push of `push_force_n` for
//!   `push_duration_s` (the operator's hand, handle axes), the dead-man input released, or the
//!   emergency stop pressed. The executor decelerates on the path at the plan's stop
//!   deceleration and hands control back; then the operator's joystick moves joint 1 for
//!   `handback_s` (is control really back?).
//!
//! # Breakaway
//! With `[breakaway] enabled` (default) the autonomous runs' controller differs from the
//! manual run's in one thing: the direct-drive joints' Friedland-Park observers use the
//! thesis's composite law (4.4: compensation at rest in the direction of the joint error) and
//! start from the controller's own friction model (its insertion-mode feed-forward, Table 24
//! at the 0.94 gain) at rest under the model's gravity torque at B. Without it the observers
//! start from zero (joint 6 has not moved before B) and give nothing at rest, so joint 6
//! sticks until its PID error breaks it free and then slips past the plan. A person moving
//! the joystick ramps slowly and never sees this; a time-optimal plan does.
//!
//! # The measures
//! Peak speeds are the plant's joint speeds over each joint's velocity limit (robot file);
//! peak efforts the load cells' forces over the linear actuators' rating
//! (`TransportLimits::linear_actuator_force_n`) for joints 1-3 and the commanded joint
//! torques over the robot file's `effort_limit` for the wrist. The tracking error is
//! `representative-task`'s: the true endpoint's distance to the controller's desired endpoint
//! path (lag along the path does not count). The stop distance is the farthest the endpoint
//! gets from where it was at the intervention (before the hand-back); the predicted one is
//! the endpoint's motion along the plan over the on-path braking distance `ṡ²/(2·d)` from
//! the intervention's path state (`braking_distance_m`) plus the endpoint's lag behind the
//! plan at that moment (`lag_at_stop_m`: the joint loops close it while the path stops).
//!
//! The emergency stop here is the executor's on-path stop: the controller's own e-stop
//! categories (the safety helper's `OperatorInput::emergency_stop`) are not on main yet;
//! when they land, the estop run should press them too.

use heavylift_control::autonomy::{
    plan_transport, Objective, PlanParams, StopReason, TransportExecutor, TransportState,
    WatchInput, WatchdogParams,
};
use heavylift_control::friction_observer::CompensationLaw;
use heavylift_control::{
    CompensationConfig, Controller, ControllerConfig, Joystick, OperatorInput,
};
use heavylift_model::friction::FrictionInput;
use heavylift_model::io::{Commands, Hardware, Measurements, Wrench};
use heavylift_model::{forward_kinematics, gravity_torques, Data, Model};
use heavylift_sim::{Gripper, Plant, PlantParams};
use nalgebra::{Isometry3, Vector3};
use serde::Deserialize;

use super::super::representative_task::{self as rt, CustomRun};
use super::{in_range, invalid};
use crate::metrics::perpendicular_tracking_error;
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Series};

/// The embedded TOML.
pub const TOML: &str = include_str!("../../../../../experiments/autonomous-transport.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "autonomous-transport",
    section: "5.1",
    title: "Autonomous transport with the operator as watchdog: time- and power-optimal moves within the limits, stopped by a handle push, the dead man or an e-stop",
    toml: TOML,
    run,
};

/// The leg of the representative task.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegCfg {
    /// Start of the leg in task time, s (B after the acquisition hold). Range [0, 100].
    pub from_s: f64,
    /// End of the leg, s (E, the transportation pose). Range (from_s, 100].
    pub to_s: f64,
}

/// The interventions.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InterventionCfg {
    /// When the operator intervenes, fraction of the time-optimal move's duration. Range
    /// (0, 1).
    pub at_fraction: f64,
    /// The push on the handle, N (along the handle's z axis). Range (0, 1000].
    pub push_force_n: f64,
    /// How long the push lasts, s. Range (0, 5].
    pub push_duration_s: f64,
    /// Hold after a move is done or stopped, s. Range [0.5, 20].
    pub settle_s: f64,
    /// After a stop: the operator's joystick commands joint 1 at this rate, rad/s. Range
    /// (0, 0.5].
    pub handback_rate_rad_s: f64,
    /// ... for this long, s. Range (0, 5].
    pub handback_s: f64,
}

/// How the direct-drive joints' friction observers start an autonomous move.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreakawayCfg {
    /// `true`: every direct-drive joint's Friedland-Park observer uses the thesis's composite
    /// law (4.4, [`CompensationLaw::COMPOSITE_DEFAULT`]: full compensation at rest from a
    /// 5 mrad joint error, in the error's direction) and starts from the controller's own
    /// friction model (its insertion-mode feed-forward, Table 24 at the 0.94 gain) at rest
    /// under the model's gravity torque at the move's start. `false`: the standard law (2.10)
    /// from zero, as in the manual run: the joint sticks until its PID error alone breaks
    /// it free (joint 6: ~0.1 rad), then slips past the plan. Default true.
    pub enabled: bool,
}

/// Goals.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChecksCfg {
    /// Largest tracking error of an autonomous move, m. Default 0.025 (3.2.1's position
    /// control goal).
    pub max_tracking_error_m: f64,
    /// Largest excess of a measured stop distance over the predicted one, m. Default 0.02.
    pub max_stop_excess_m: f64,
}

/// Every parameter (see the TOML for units, ranges and defaults).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Seed of the plant's sensor noise.
    pub seed: u64,
    /// `key=value` overrides of `representative-task`'s configuration.
    pub task_overrides: Vec<String>,
    /// The leg.
    pub leg: LegCfg,
    /// The planner's settings (objective overridden per run).
    #[serde(default)]
    pub plan: PlanParams,
    /// The executor's watchdog.
    #[serde(default)]
    pub watchdog: WatchdogParams,
    /// Friction at breakaway in the autonomous runs.
    pub breakaway: BreakawayCfg,
    /// The interventions.
    pub intervention: InterventionCfg,
    /// Goals.
    pub checks: ChecksCfg,
}

impl Params {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range("leg.from_s", self.leg.from_s, 0.0, 100.0)?;
        in_range("leg.to_s", self.leg.to_s, self.leg.from_s + 1e-3, 100.0)?;
        self.plan.validate().map_err(|e| invalid("plan", e))?;
        self.watchdog
            .validate()
            .map_err(|e| invalid("watchdog", e))?;
        let i = &self.intervention;
        in_range("intervention.at_fraction", i.at_fraction, 1e-3, 0.999)?;
        in_range("intervention.push_force_n", i.push_force_n, 1e-3, 1000.0)?;
        in_range("intervention.push_duration_s", i.push_duration_s, 1e-3, 5.0)?;
        in_range("intervention.settle_s", i.settle_s, 0.5, 20.0)?;
        in_range(
            "intervention.handback_rate_rad_s",
            i.handback_rate_rad_s,
            1e-6,
            0.5,
        )?;
        in_range("intervention.handback_s", i.handback_s, 1e-3, 5.0)?;
        in_range(
            "checks.max_tracking_error_m",
            self.checks.max_tracking_error_m,
            0.0,
            1.0,
        )?;
        in_range(
            "checks.max_stop_excess_m",
            self.checks.max_stop_excess_m,
            0.0,
            1.0,
        )?;
        Ok(())
    }
}

/// Peaks of a run over the limits (1 = at the limit).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Peaks {
    speed: [f64; 6],
    effort: [f64; 6],
}

impl Peaks {
    fn add(&mut self, model: &Model, rating_n: f64, qd: &[f64], load_n: &[f64], tau: &[f64]) {
        for j in 0..6 {
            let v = qd[j].abs() / model.joints[j].velocity_limit;
            self.speed[j] = self.speed[j].max(v);
            let e = if j < 3 {
                load_n.get(j).map(|f| f.abs() / rating_n).unwrap_or(0.0)
            } else {
                tau[j].abs() / model.joints[j].effort_limit
            };
            self.effort[j] = self.effort[j].max(e);
        }
    }
    fn worst_speed(&self) -> f64 {
        self.speed.iter().fold(0.0, |a, b| a.max(*b))
    }
    fn worst_effort(&self) -> f64 {
        self.effort.iter().fold(0.0, |a, b| a.max(*b))
    }
}

/// What a manual leg gives.
struct Manual {
    time_s: f64,
    peaks: Peaks,
    tracking_max_m: f64,
    tracking_mean_m: f64,
    q_start: [f64; 6],
    q_goal: [f64; 6],
}

/// What an autonomous run records.
#[derive(Default)]
struct Auto {
    duration_s: f64,
    peaks: Peaks,
    tracking_max_m: f64,
    tracking_mean_m: f64,
    final_error_m: f64,
    state: TransportState,
    stop_distance_m: f64,
    predicted_stop_m: f64,
    braking_m: f64,
    lag_m: f64,
    stop_time_s: f64,
    handback_ratio: f64,
    losses_s: f64,
    limit_scale: f64,
    /// (t, path s, endpoint speed m/s) every record period.
    trace: Vec<[f64; 7]>,
}

#[derive(Clone, Copy, PartialEq)]
enum Intervention {
    None,
    Push,
    DeadMan,
    EStop,
}

fn task_params(p: &Params) -> Result<(rt::Params, Gripper), ConfigError> {
    let mut cfg = ExperimentConfig::parse(rt::ENTRY.name, rt::TOML)?;
    cfg.set(&format!("seed={}", p.seed))
        .map_err(|e| invalid("seed", e))?;
    for o in &p.task_overrides {
        cfg.set(o).map_err(|e| invalid("task_overrides", e))?;
    }
    let task: rt::Params = cfg.typed().map_err(|e| invalid("task_overrides", e))?;
    let gripper = cfg.gripper().map_err(|e| invalid("task_overrides", e))?;
    Ok((task, gripper))
}

fn manual_leg(p: &Params, task: &rt::Params, gripper: Gripper) -> Result<Manual, RunError> {
    let model = heavylift_model::load(&task.robot).map_err(|e| invalid("robot", e))?;
    let mut t = task.clone();
    let (from, to) = (p.leg.from_s, p.leg.to_s);
    // The task up to the end of the leg (the segments after it are not run).
    t.duration_s = to + 0.5;
    t.segments.retain(|_, s| s.start_s < to);
    if let Some(s) = t.segments.values().find(|s| s.end_s > to + 1e-9) {
        return Err(RunError::Config(invalid(
            "leg.to_s",
            format!("ends inside a segment ({} to {} s)", s.start_s, s.end_s),
        )));
    }
    let rating = p.plan.limits.linear_actuator_force_n;
    let mut peaks = Peaks::default();
    let mut q_goal = [f64::NAN; 6];
    let mut q_start = [f64::NAN; 6];
    let mut hook = |tt: f64, m: &mut Measurements, plant: &mut Plant, c: &mut Controller| {
        if tt <= from {
            q_start.copy_from_slice(&c.q_des()[..6]);
        }
        if tt <= to {
            q_goal.copy_from_slice(&c.q_des()[..6]);
        }
        if tt >= from && tt <= to {
            peaks.add(
                &model,
                rating,
                plant.qd(),
                m.load_cell_force.as_slice(),
                &c.telemetry().tau_joint,
            );
        }
    };
    let (_, tracking) = rt::simulate_custom(
        &t,
        t.runs.compensated,
        CustomRun {
            plant_model: None,
            controller_model: None,
            plant_hook: &|pp: &mut PlantParams| pp.gripper = gripper,
            on_measure: Some(&mut hook),
            progress: (0.0, 0.5),
            metric_window_s: (from, to),
        },
    )?;
    Ok(Manual {
        time_s: to - from,
        peaks,
        tracking_max_m: tracking.max_m,
        tracking_mean_m: tracking.mean_m,
        q_start,
        q_goal,
    })
}

/// [`BreakawayCfg`]: the composite law on every joint that has an observer and a
/// feed-forward model, each observer's initial estimates the model's friction at rest under
/// the gravity torque at `q_start` (direct drive: the motor torque is the joint torque).
fn seed_breakaway(
    model: &Model,
    config: &mut ControllerConfig,
    q_start: &[f64; 6],
) -> Result<(), RunError> {
    let mut data = Data::new(model);
    gravity_torques(model, &mut data, q_start, &model.gravity)
        .map_err(|e| RunError::Failed(format!("gravity torques at B: {e}")))?;
    for (j, jc) in config.joints.iter_mut().enumerate() {
        let (Some(obs), Some(ff)) = (jc.observer.as_mut(), jc.feedforward.as_ref()) else {
            continue;
        };
        let at_rest = ff.gain
            * ff.law.magnitude(&FrictionInput {
                velocity: 0.0,
                motor_torque: data.gravity_torque[j],
                ..FrictionInput::default()
            });
        if !(at_rest.is_finite() && at_rest >= 0.0) {
            return Err(RunError::Failed(format!(
                "joint {}: friction model at rest gives {at_rest}",
                j + 1
            )));
        }
        let seed = obs.estimate_limit_nm.map_or(at_rest, |l| at_rest.min(l));
        obs.law = CompensationLaw::COMPOSITE_DEFAULT;
        obs.initial_estimate_nm = [seed; 2];
    }
    Ok(())
}

/// The endpoint position (base frame) of `q` in `model`.
fn endpoint(model: &Model, data: &mut Data, q: &[f64]) -> Vector3<f64> {
    match forward_kinematics(model, data, q) {
        Ok(()) => data.endpoint.translation.vector,
        Err(_) => Vector3::repeat(f64::NAN),
    }
}

#[allow(clippy::too_many_arguments)]
fn autonomous(
    p: &Params,
    task: &rt::Params,
    gripper: Gripper,
    manual: &Manual,
    plan_params: &PlanParams,
    what: Intervention,
    progress: (f64, f64),
) -> Result<Auto, RunError> {
    let failed = |what: &str, e: &dyn std::fmt::Display| RunError::Failed(format!("{what}: {e}"));
    let model = heavylift_model::load(&task.robot).map_err(|e| invalid("robot", e))?;
    let run = task.runs.compensated;
    let mut params = PlantParams::for_model(&model);
    params.physics_dt_s = task.timing.physics_dt_s;
    params.friction.enabled = run.plant_friction;
    params.friction.scale = task.plant.friction_scale.clone();
    params.actuator_lag_s = task.plant.actuator_lag_s.clone();
    params.sensors.seed = task.seed;
    params.gripper = gripper;
    params
        .validate(&model)
        .map_err(|e| RunError::Config(invalid("plant", e)))?;
    let mut plant = Plant::new(model.clone(), params, None, Isometry3::identity())
        .map_err(|e| failed("plant", &e))?;
    plant
        .set_state(&task.q_a, &[0.0; 6])
        .map_err(|e| failed("initial state", &e))?;
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());
    plant.step().map_err(|e| failed("plant step", &e))?;
    let mut config = ControllerConfig::for_robot(&model.name).ok_or_else(|| {
        RunError::Config(invalid("robot", "no built-in controller configuration"))
    })?;
    config.compensation = CompensationConfig {
        torque_loops: run.torque_loops,
        observers: run.observers,
        ..config.compensation
    };
    if p.breakaway.enabled {
        seed_breakaway(&model, &mut config, &manual.q_start)?;
    }
    let actuation = config.actuation;
    let mut c =
        Controller::configure(model.clone(), config).map_err(|e| failed("controller", &e))?;
    let mut m = Measurements::new(&model, 3);
    let mut cmd = Commands::new(&model);
    plant.read(&mut m);
    c.activate(&m).map_err(|e| failed("activation", &e))?;
    let tc = task.timing.control_period_s;
    let sub = (tc / task.timing.physics_dt_s).round() as usize;
    // The task up to the start of the leg under the scripted joystick (the lift to B and the
    // acquisition hold: the observers have learnt what they learn there in the manual run).
    let task_t0 = m.time_s;
    loop {
        plant.read(&mut m);
        let t = m.time_s - task_t0;
        if t >= p.leg.from_s - 1e-9 {
            break;
        }
        let input = OperatorInput {
            joystick: task
                .segments
                .values()
                .find_map(|s| s.command(t))
                .unwrap_or(Joystick::None),
            ..OperatorInput::default()
        };
        let status = *c.update(m.time_s, tc, &m, &input, &mut cmd);
        if let Some(f) = status.fault {
            return Err(RunError::Failed(format!(
                "controller fault at task time {t:.3} s: {f:?}"
            )));
        }
        plant.write(&cmd);
        for _ in 0..sub {
            plant.step().map_err(|e| failed("plant step", &e))?;
        }
    }
    // The plan starts at the controller's desired joints (B) and ends at E.
    let mut q_b = [0.0; 6];
    q_b.copy_from_slice(&c.q_des()[..6]);
    let plan = plan_transport(c.model(), &actuation, &q_b, &manual.q_goal, plan_params)
        .map_err(|e| failed("plan", &e))?;
    let duration = plan.duration_s();
    let mut ex = TransportExecutor::new(plan, p.watchdog).map_err(|e| failed("executor", &e))?;
    let t0 = m.time_s;
    ex.start(t0, &m);
    let iv = &p.intervention;
    let t_int = iv.at_fraction * duration;
    let rec = (task.timing.record_period_s / tc).round().max(1.0) as usize;
    let rating = p.plan.limits.linear_actuator_force_n;
    let mut out = Auto {
        duration_s: duration,
        losses_s: ex.plan().peaks().losses_s,
        limit_scale: ex.plan().limit_scale(),
        ..Auto::default()
    };
    let mut desired = Vec::new();
    let mut actual = Vec::new();
    let mut data = Data::new(c.model());
    let mut end_t = f64::INFINITY;
    let mut stop_from: Option<Vector3<f64>> = None;
    let mut farthest: f64 = 0.0;
    let mut last_ep = plant.endpoint_pose().translation.vector;
    let mut handback_q1 = f64::NAN;
    let mut k = 0usize;
    loop {
        plant.read(&mut m);
        let t = m.time_s - t0;
        if t > end_t {
            break;
        }
        if t > duration + iv.settle_s + iv.handback_s + 10.0 {
            return Err(RunError::Failed(format!(
                "the move did not end (state {:?})",
                ex.state()
            )));
        }
        let intervened = what != Intervention::None && t >= t_int;
        if what == Intervention::Push {
            let on = intervened && t < t_int + iv.push_duration_s;
            plant.set_handle_wrench(Wrench {
                force: Vector3::new(0.0, 0.0, if on { iv.push_force_n } else { 0.0 }),
                torque: Vector3::zeros(),
            });
        }
        let watch = WatchInput {
            deadman: !(what == Intervention::DeadMan && intervened),
            emergency_stop: what == Intervention::EStop && intervened,
        };
        let had = ex.has_control();
        let s_before = ex.path_position();
        let fault = c.status().fault.is_some();
        let mut q_des = [0.0; 6];
        q_des.copy_from_slice(&c.q_des()[..6]);
        let joy = ex.update(m.time_s, tc, &m, &watch, &q_des, fault);
        if intervened && stop_from.is_none() {
            // The predicted stop: the endpoint's motion along the plan over the braking
            // distance from this path state.
            let ep = plant.endpoint_pose().translation.vector;
            stop_from = Some(ep);
            let sd = ex.plan().sample(t).sd;
            let d = ex.plan().stop_deceleration() * p.watchdog.stop_deceleration_fraction;
            let s1 = (s_before + sd * sd / (2.0 * d)).min(1.0);
            let mut qa = [0.0; 6];
            let mut qb = [0.0; 6];
            ex.plan().q_at(s_before, &mut qa);
            ex.plan().q_at(s1, &mut qb);
            // Path length of the endpoint over [s_before, s1] (16 chords).
            let mut prev = endpoint(c.model(), &mut data, &qa);
            let mut len = 0.0;
            for i in 1..=16 {
                let s = s_before + (s1 - s_before) * i as f64 / 16.0;
                ex.plan().q_at(s, &mut qb);
                let e = endpoint(c.model(), &mut data, &qb);
                len += (e - prev).norm();
                prev = e;
            }
            // The joint loops also close the payload's lag behind the plan.
            let mut qp = [0.0; 6];
            ex.plan().q_at(s_before, &mut qp);
            out.lag_m = (endpoint(c.model(), &mut data, &qp) - ep).norm();
            out.braking_m = len;
            out.predicted_stop_m = len + out.lag_m;
        }
        if had && !ex.has_control() {
            // Done or stopped: hold, then (after a stop) the operator's joystick.
            out.state = ex.state();
            if what != Intervention::None {
                out.stop_time_s = t - t_int;
            }
            end_t = t
                + iv.settle_s
                + if what == Intervention::None {
                    0.0
                } else {
                    iv.handback_s
                };
        }
        let operator = if ex.has_control() {
            joy
        } else if what != Intervention::None && t >= end_t - iv.handback_s {
            if handback_q1.is_nan() {
                handback_q1 = c.q_des()[0];
            }
            let mut r = [0.0; 6];
            r[0] = iv.handback_rate_rad_s;
            Joystick::Joint(r)
        } else {
            Joystick::None
        };
        let input = OperatorInput {
            joystick: operator,
            ..OperatorInput::default()
        };
        let status = *c.update(m.time_s, tc, &m, &input, &mut cmd);
        if let Some(f) = status.fault {
            return Err(RunError::Failed(format!(
                "controller fault at t = {t:.3} s: {f:?}"
            )));
        }
        let ep = plant.endpoint_pose().translation.vector;
        if let Some(from) = stop_from {
            if t < end_t - iv.handback_s {
                farthest = farthest.max((ep - from).norm());
            }
        }
        if k % rec == 0 {
            out.trace.push([
                t,
                ex.path_position(),
                (ep - last_ep).norm() / tc,
                c.q_des()[5],
                plant.q()[5],
                plant.qd()[5],
                c.observer_estimates()[5],
            ]);
            if what == Intervention::None && t <= duration {
                desired.push(c.desired_endpoint_pose().translation.vector);
                actual.push(ep);
            }
        }
        last_ep = ep;
        if what == Intervention::None || t < t_int + 1e-9 || ex.has_control() {
            out.peaks.add(
                &model,
                rating,
                plant.qd(),
                m.load_cell_force.as_slice(),
                &cmd.motor_torque.as_slice()[..6],
            );
        }
        plant.write(&cmd);
        for _ in 0..sub {
            plant.step().map_err(|e| failed("plant step", &e))?;
        }
        k += 1;
        if k % 1000 == 0 {
            let f = (t / (duration + iv.settle_s)).min(1.0);
            crate::progress::report(progress.0 + progress.1 * f);
        }
    }
    if what == Intervention::None {
        let back = (task.metric.window_back_s / task.timing.record_period_s).round() as usize;
        let ahead = (task.metric.window_ahead_s / task.timing.record_period_s).round() as usize;
        let e = perpendicular_tracking_error(&actual, &desired, back, ahead);
        out.tracking_max_m = e.iter().fold(0.0, |a, b| a.max(*b));
        out.tracking_mean_m = e.iter().sum::<f64>() / e.len().max(1) as f64;
        let goal = endpoint(c.model(), &mut data, &manual.q_goal);
        out.final_error_m = (plant.endpoint_pose().translation.vector - goal).norm();
    } else {
        out.stop_distance_m = farthest;
        // Hand-back: joint 1's desired position moved by the operator's rate.
        let moved = c.q_des()[0] - handback_q1;
        out.handback_ratio = moved / (iv.handback_rate_rad_s * iv.handback_s);
    }
    Ok(out)
}

const AUTO: [&str; 2] = ["time", "power"];
const STOPS: [(&str, Intervention, StopReason); 3] = [
    ("push", Intervention::Push, StopReason::HandlePush),
    (
        "deadman",
        Intervention::DeadMan,
        StopReason::DeadManReleased,
    ),
    ("estop", Intervention::EStop, StopReason::EmergencyStop),
];

/// Runs the experiment.
pub fn run(cfg: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: Params = cfg.typed()?;
    p.validate()?;
    let (task, gripper) = task_params(&p)?;
    let manual = manual_leg(&p, &task, gripper)?;
    let mut out = Outcome::new(ENTRY.name);
    let mut autos = Vec::new();
    for (i, name) in AUTO.iter().enumerate() {
        let mut pp = p.plan;
        pp.objective = if i == 0 {
            Objective::Time
        } else {
            Objective::Power
        };
        let a = autonomous(
            &p,
            &task,
            gripper,
            &manual,
            &pp,
            Intervention::None,
            (0.5 + 0.1 * i as f64, 0.1),
        )?;
        autos.push((*name, a));
    }
    let mut stops = Vec::new();
    for (i, (name, what, _)) in STOPS.iter().enumerate() {
        let mut pp = p.plan;
        pp.objective = Objective::Time;
        let a = autonomous(
            &p,
            &task,
            gripper,
            &manual,
            &pp,
            *what,
            (0.7 + 0.1 * i as f64, 0.1),
        )?;
        stops.push((*name, a));
    }
    crate::progress::report(1.0);

    // Metrics.
    out.metric("manual_time_s", manual.time_s, "s");
    let record_peaks = |out: &mut Outcome, name: &str, pk: &Peaks| {
        for j in 0..6 {
            out.metric(
                format!("peak_speed_fraction.j{}.{name}", j + 1),
                pk.speed[j],
                "1",
            );
            out.metric(
                format!("peak_effort_fraction.j{}.{name}", j + 1),
                pk.effort[j],
                "1",
            );
        }
        out.metric(
            format!("peak_speed_fraction_max.{name}"),
            pk.worst_speed(),
            "1",
        );
        out.metric(
            format!("peak_effort_fraction_max.{name}"),
            pk.worst_effort(),
            "1",
        );
    };
    record_peaks(&mut out, "manual", &manual.peaks);
    out.metric("max_tracking_error_m.manual", manual.tracking_max_m, "m");
    out.metric("mean_tracking_error_m.manual", manual.tracking_mean_m, "m");
    for (name, a) in &autos {
        out.metric(format!("autonomous_time_s.{name}"), a.duration_s, "s");
        out.metric(
            format!("time_ratio.{name}"),
            a.duration_s / manual.time_s,
            "1",
        );
        record_peaks(&mut out, name, &a.peaks);
        out.metric(
            format!("max_tracking_error_m.{name}"),
            a.tracking_max_m,
            "m",
        );
        out.metric(
            format!("mean_tracking_error_m.{name}"),
            a.tracking_mean_m,
            "m",
        );
        out.metric(format!("final_error_m.{name}"), a.final_error_m, "m");
        out.metric(format!("planned_losses_s.{name}"), a.losses_s, "s");
        out.flag(format!("done.{name}"), a.state == TransportState::Done);
    }
    for ((name, a), (_, _, reason)) in stops.iter().zip(STOPS.iter()) {
        out.metric(format!("stop_distance_m.{name}"), a.stop_distance_m, "m");
        out.metric(
            format!("predicted_stop_distance_m.{name}"),
            a.predicted_stop_m,
            "m",
        );
        out.metric(format!("braking_distance_m.{name}"), a.braking_m, "m");
        out.metric(format!("lag_at_stop_m.{name}"), a.lag_m, "m");
        out.metric(
            format!("stop_excess_m.{name}"),
            a.stop_distance_m - a.predicted_stop_m,
            "m",
        );
        out.metric(format!("stop_time_s.{name}"), a.stop_time_s, "s");
        out.flag(
            format!("stopped_by_reason.{name}"),
            a.state == TransportState::Stopped { reason: *reason },
        );
        out.metric(format!("handback_ratio.{name}"), a.handback_ratio, "1");
    }

    // Checks.
    for (name, _) in &autos {
        out.check_flag(&format!("done.{name}"), true);
        out.check(&format!("peak_speed_fraction_max.{name}"), "<=", 1.0);
        out.check(&format!("peak_effort_fraction_max.{name}"), "<=", 1.0);
        out.check(
            &format!("max_tracking_error_m.{name}"),
            "<=",
            p.checks.max_tracking_error_m,
        );
    }
    out.check("autonomous_time_s.time", "<", manual.time_s);
    let t_time = autos[0].1.duration_s;
    out.check("autonomous_time_s.power", ">=", t_time - 1e-9);
    let l_time = autos[0].1.losses_s;
    out.check("planned_losses_s.power", "<=", l_time + 1e-9);
    for (name, _) in &stops {
        out.check_flag(&format!("stopped_by_reason.{name}"), true);
        out.check(
            &format!("stop_excess_m.{name}"),
            "<=",
            p.checks.max_stop_excess_m,
        );
        // Control is back: the operator's joystick moved joint 1 as commanded (± 5 %).
        out.check(&format!("handback_ratio.{name}"), ">=", 0.95);
        out.check(&format!("handback_ratio.{name}"), "<=", 1.05);
    }

    // Series and plot: path position and endpoint speed of every autonomous run.
    let mut series = Vec::new();
    for (name, a) in autos.iter().chain(stops.iter()) {
        let mut s = Series::new(
            &format!("{name}_trace"),
            &[
                "t_s",
                "path_position",
                "endpoint_speed_m_s",
                "q6_des_rad",
                "q6_rad",
                "qd6_rad_s",
                "observer6_estimate_nm",
            ],
        );
        for r in &a.trace {
            s.push(r);
        }
        out.series.push(s);
        series.push(PlotSeries::line(
            name,
            a.trace.iter().map(|r| (r[0], r[2])).collect(),
        ));
    }
    out.plots.push(super::super::common::plot(
        "endpoint_speed.svg",
        "Endpoint speed of the autonomous transport: time- and power-optimal moves, and the time-optimal move stopped mid-way by a handle push, a dead-man release and an e-stop (control back to the operator's joystick after each stop)",
        &Chart {
            title: "Autonomous transport B → E".into(),
            x_label: "time from the start of the move (s)".into(),
            y_label: "endpoint speed (m/s)".into(),
            series,
            ..Chart::default()
        },
    ));
    out.notes.push(format!(
        "Manual leg {:.1} s ({} → {} s of the task); time-optimal {:.1} s, power-optimal {:.1} s \
         (limit scale {:.3}). Start and goal: the manual run's desired joints at B and E; the \
         autonomous runs reach B by the task's own joystick.",
        manual.time_s,
        p.leg.from_s,
        p.leg.to_s,
        autos[0].1.duration_s,
        autos[1].1.duration_s,
        autos[1].1.limit_scale,
    ));
    if (autos[1].1.limit_scale - 1.0).abs() < 1e-9 {
        out.notes.push(
            "The power objective (actuator ohmic losses ∫Σ(τ/τ_max)² dt) chose the time-optimal \
             profile: holding the payload against gravity dominates the losses, so the shortest \
             move is also the most economical on this leg."
                .into(),
        );
    }
    out.notes.push(
        if p.breakaway.enabled {
            "Breakaway: the direct-drive joints' observers use the composite law (4.4) and start \
             from the controller's Table 24 model at rest under its gravity torque at B, so joint 6 \
             does not stick at the start of the move (with [breakaway] enabled = false it sticks \
             until its PID error alone, ~0.1 rad against Table 11's K_P = 1470 N·m/rad, breaks it \
             free, then slips past the plan at 1.17x its speed limit, 32 mm tracking error). \
             Joint 6's acceleration limit is 0.1 rad/s²: its friction grows fivefold with speed \
             and the observer lags a harder deceleration. The planner has no torque \
             feed-forward and no jerk limit."
        } else {
            "Breakaway compensation off: the observers use the standard law (2.10) from zero, as in \
             the manual run; joint 6 sticks at the start until its PID error alone breaks it \
             free, then slips past the plan speed (the peak joint-6 speed fraction and the \
             tracking error); the lag also adds to the stop distance (lag_at_stop_m)."
        }
            .into(),
    );
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> Params {
        ExperimentConfig::parse(ENTRY.name, TOML)
            .unwrap()
            .typed()
            .unwrap()
    }

    #[test]
    fn the_toml_parses_and_validates() {
        params().validate().unwrap();
    }

    #[test]
    fn bad_parameters_are_refused() {
        let mut p = params();
        p.intervention.at_fraction = 1.5;
        assert!(p.validate().is_err());
        let mut p = params();
        p.leg.to_s = p.leg.from_s;
        assert!(p.validate().is_err());
        let mut p = params();
        p.plan.limits.effort_fraction = 0.0;
        assert!(p.validate().is_err());
    }
}
