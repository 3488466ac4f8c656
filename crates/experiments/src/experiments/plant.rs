//! The two plant experiments of issue 3 (thesis section 3.1's simulated system):
//!
//! - `plant-friction-breakaway` ([`run_breakaway`]): ramp one joint's torque at a time, the
//!   others held by their gravity torques, and measure where the joint starts to move; compare
//!   with the friction law's static value mapped to the joint;
//! - `plant-contact-press` ([`run_contact_press`]): press the light payload's lugs up against
//!   the flat wing with a constant force, then load it tangentially below and above μs·N.
//!
//! # Joint torques and motor torques
//! The plant is driven through its hardware interface with motor torques. A joint torque `τ`
//! maps to motor torques `τ_m = G⁻ᵀ τ` ([`MotorMap`]): for the heavy-lift robots the base
//! actuator forces `F = (∂l/∂q)⁻ᵀ (τ1, τ2)` of eq. 2.5 divided by the screw's shaft ratio
//! `2π·R_g/L` of eq. 2.7, joint 3's force divided by the same ratio, and the direct drives'
//! torques unchanged — the plant's own transmission ([`heavylift_sim::ActuationParams`]).
//!
//! # The model breakaway torque ([`model_breakaway`])
//! An extra joint torque `Δ·d·e_j` (direction `d = ±1`) adds `Δ·u` with `u = G⁻ᵀ d·e_j` to the
//! motor torques. While every element sticks, friction cancels `Δ·u` exactly, so each linear
//! actuator's load (what its load cell reads, the input of eq. E.1) stays its gravity-holding
//! load `s·τ_hold,k`. Element `k` reaches its static level — the law at ±0 velocity in the
//! direction of `u_k`, times the plant's scale — when `Δ·|u_k| = F_k(τ_hold,k + Δ·u_k)`; for
//! eq. 2.19 the level depends on the motor torque itself (slope `α3 < 1`), so the equation is
//! solved by fixed-point iteration. The joint breaks away at the smallest such `Δ` over the
//! elements (`limiting_actuator.jN` names which).
//!
//! # Resolution of the measured breakaway
//! The ramp rises by `rate·T_c` per control period `T_c`, and a joint released with a torque
//! excess growing at `rate` reaches the detection speed `v_th` after about
//! `√(2·M_jj·v_th/rate)`, i.e. `√(2·M_jj·v_th·rate)` more torque (`M_jj` the joint's effective
//! inertia). Their sum is reported as `resolution.jN`; the measured breakaway lies within it
//! above the true one.
//!
//! # The press controller ([`PressController`], written here; the real controller is a
//! separate crate)
//! `τ = g(q) + Jᵀ·W − D·q̇` with `g` the gravity hold for the measured apparent gravity, `J`
//! the endpoint Jacobian (base frame) and `W` the wrench of the commanded force applied at the
//! centre of the lug tops (so it has no tipping moment) plus a payload-orientation hold
//! `K_r·θ_err − D_r·ω` (a pure moment). At rest with the payload level on the level wing only
//! the force remains: the contact must carry it exactly. `D_j = 2·ω_d·M_jj(q0)`.
//! [`PressController::update`] allocates nothing.

use heavylift_control::base_actuators::BaseActuators;
use heavylift_model::friction::FrictionInput;
use heavylift_model::{
    crba, gravity_torques, jacobians, Commands, Data, Hardware, Measurements, Model,
};
use heavylift_sim::scenes::{FlatWingParams, LightPayloadParams};
use heavylift_sim::{
    ActuationParams, ContactModel, ContactParams, Environment, Plant, PlantParams,
};
use nalgebra::{DVector, Isometry3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::experiments::common::plot;
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot, Series};

/// The embedded TOML of `plant-friction-breakaway`.
pub const BREAKAWAY_TOML: &str =
    include_str!("../../../../experiments/plant-friction-breakaway.toml");
/// The embedded TOML of `plant-contact-press`.
pub const PRESS_TOML: &str = include_str!("../../../../experiments/plant-contact-press.toml");

/// Registry entry of `plant-friction-breakaway`.
pub const BREAKAWAY_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "plant-friction-breakaway",
    section: "3.1",
    title: "Joint friction breakaway of the plant against the friction laws (Tables 23-24)",
    toml: BREAKAWAY_TOML,
    run: run_breakaway,
};

/// Registry entry of `plant-contact-press`.
pub const PRESS_ENTRY: ExperimentEntry = ExperimentEntry {
    name: "plant-contact-press",
    section: "3.1",
    title: "Payload pressed on the flat wing: normal force, penetration, stick and slide (3.3)",
    toml: PRESS_TOML,
    run: run_contact_press,
};

/// `q0` of both experiments: mid reach, payload level (q4 = −q2), end yaw 0.5 rad (away from
/// the wrist singularity at 0), roll π (lugs up).
const Q0: [f64; 6] = [0.0, -1.0, 1.1, 1.0, 0.5, std::f64::consts::PI];

fn invalid(key: &str, problem: impl std::fmt::Display) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        problem: problem.to_string(),
    }
}

fn failed(what: &str, e: impl std::fmt::Display) -> RunError {
    RunError::Failed(format!("{what}: {e}"))
}

fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(key, format!("{v} is outside [{lo}, {hi}]")))
    }
}

fn positive(key: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(key, format!("{v} must be finite and > 0")))
    }
}

/// Physics step and control period: `dt ∈ (0, 0.01]`, `T_c ∈ [dt, 0.01]` a whole multiple.
fn check_rates(physics_dt_s: f64, control_period_s: f64) -> Result<usize, ConfigError> {
    if !(physics_dt_s.is_finite() && physics_dt_s > 0.0 && physics_dt_s <= 0.01) {
        return Err(invalid(
            "timing.physics_dt_s",
            format!("{physics_dt_s} is outside (0, 0.01]"),
        ));
    }
    in_range(
        "timing.control_period_s",
        control_period_s,
        physics_dt_s,
        0.01,
    )?;
    let ratio = control_period_s / physics_dt_s;
    if (ratio - ratio.round()).abs() > 1e-6 {
        return Err(invalid(
            "timing.control_period_s",
            "must be a whole multiple of timing.physics_dt_s",
        ));
    }
    Ok(ratio.round() as usize)
}

fn check_q0(q0: &[f64], model: &Model) -> Result<(), ConfigError> {
    if q0.len() != model.dof() {
        return Err(invalid(
            "q0",
            format!(
                "{} values for the {} joints of {}",
                q0.len(),
                model.dof(),
                model.name
            ),
        ));
    }
    if !model.within_limits(q0) {
        return Err(invalid("q0", "outside the robot's joint limits"));
    }
    Ok(())
}

fn to_isometry(p: &heavylift_model::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.translation.vector),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    )
}

// -----------------------------------------------------------------------------------------
// Joint torques to motor torques
// -----------------------------------------------------------------------------------------

/// `τ_m = G⁻ᵀ τ`: the motor torques that produce joint torques `τ` through the plant's
/// transmission (see the module doc). Built once; [`MotorMap::map`] allocates nothing.
#[derive(Clone, Debug)]
pub struct MotorMap {
    base: Option<BaseActuators>,
    shaft_rad_per_m: f64,
}

impl MotorMap {
    /// The map of `params.actuation`.
    pub fn new(params: &PlantParams) -> Result<Self, ConfigError> {
        let base = match &params.actuation {
            ActuationParams::HeavyLift { base, .. } => {
                Some(BaseActuators::new(*base).map_err(|e| invalid("plant.actuation.base", e))?)
            }
            ActuationParams::Direct => None,
        };
        Ok(Self {
            base,
            shaft_rad_per_m: params.actuation.shaft_rad_per_m(),
        })
    }

    /// Motor torques for joint torques `tau` at `q` into `out` (all the same length).
    /// `false` (and `out` zero) near the base actuators' singularity or on non-finite input.
    pub fn map(&self, q: &[f64], tau: &[f64], out: &mut [f64]) -> bool {
        out.fill(0.0);
        if out.len() != tau.len() || tau.iter().any(|v| !v.is_finite()) {
            return false;
        }
        out.copy_from_slice(tau);
        if let Some(b) = &self.base {
            if q.len() < 3 || tau.len() < 3 {
                out.fill(0.0);
                return false;
            }
            match b.forces_from_torques(q[0], q[1], [tau[0], tau[1]]) {
                Ok(f) => {
                    out[0] = f[0] / self.shaft_rad_per_m;
                    out[1] = f[1] / self.shaft_rad_per_m;
                    out[2] = tau[2] / self.shaft_rad_per_m;
                }
                Err(_) => {
                    out.fill(0.0);
                    return false;
                }
            }
        }
        true
    }
}

/// The model breakaway of joint `j` pushed in direction `dir` (±1) at rest at `q` under the
/// holding motor torques `hold` (see the module doc): `(Δ, limiting actuator)`, `Δ` in joint
/// units; `(∞, None)` when no element with friction drives the joint.
pub fn model_breakaway(
    params: &PlantParams,
    map: &MotorMap,
    q: &[f64],
    hold: &[f64],
    j: usize,
    dir: f64,
) -> (f64, Option<usize>) {
    let n = q.len();
    let mut e = vec![0.0; n];
    if let Some(v) = e.get_mut(j) {
        *v = dir.signum();
    }
    let mut u = vec![0.0; n];
    if !map.map(q, &e, &mut u) {
        return (f64::NAN, None);
    }
    let heavy = matches!(params.actuation, ActuationParams::HeavyLift { .. });
    let s = params.actuation.shaft_rad_per_m();
    let umax = u.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut best = (f64::INFINITY, None);
    for k in 0..n {
        if u[k].abs() <= 1e-12 * umax || !params.friction.enabled {
            continue;
        }
        let law = &params.friction.laws[k];
        let scale = params.friction.scale[k];
        let load = if heavy && k < 3 { s * hold[k] } else { 0.0 };
        let level = |delta: f64| {
            let input = FrictionInput {
                velocity: u[k].signum() * f64::MIN_POSITIVE,
                motor_torque: hold[k] + delta * u[k],
                load_force: load,
                q2: q.get(1).copied().unwrap_or(0.0),
            };
            law.magnitude(&input) * scale
        };
        let mut delta = 0.0;
        for _ in 0..200 {
            delta = level(delta) / u[k].abs();
        }
        if delta > 0.0 && delta < best.0 {
            best = (delta, Some(k));
        }
    }
    best
}

// -----------------------------------------------------------------------------------------
// plant-friction-breakaway
// -----------------------------------------------------------------------------------------

/// Timing of the breakaway ramps.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreakawayTiming {
    /// Physics step, s. Range (0, 0.01]. Default 5e-4.
    pub physics_dt_s: f64,
    /// Control period, s; a whole multiple of `physics_dt_s`. Range [physics_dt_s, 0.01].
    /// Default 1e-3.
    pub control_period_s: f64,
    /// Hold at the gravity torques before each ramp, s. Range [0.002, 10]. Default 0.05.
    pub settle_s: f64,
    /// Longest ramp, s. Range (0, 60]. Default 3.
    pub max_ramp_s: f64,
    /// Recording after the detection, s. Range [0, 1]. Default 0.05.
    pub after_s: f64,
}

impl Default for BreakawayTiming {
    fn default() -> Self {
        Self {
            physics_dt_s: 5e-4,
            control_period_s: 1e-3,
            settle_s: 0.05,
            max_ramp_s: 3.0,
            after_s: 0.05,
        }
    }
}

/// The torque ramps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RampParams {
    /// Ramp rate of each joint's extra torque, N·m/s (N/s prismatic), one per joint, > 0.
    /// Default (700, 750, 750, 240, 19, 225).
    pub rate: Vec<f64>,
    /// Direction of the extra torque, +1 or −1. Default +1.
    pub direction: f64,
    /// Measured joint speed above which a joint is moving, rad/s (m/s), > 0. Default 1e-6.
    pub velocity_threshold: f64,
}

impl Default for RampParams {
    fn default() -> Self {
        Self {
            rate: vec![700.0, 750.0, 750.0, 240.0, 19.0, 225.0],
            direction: 1.0,
            velocity_threshold: 1e-6,
        }
    }
}

/// Plant settings of the breakaway experiment.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreakawayPlant {
    /// Multiplier of each actuator's friction law, ≥ 0, one per actuator. Default 1.
    pub friction_scale: Vec<f64>,
    /// First-order lag of each actuator, s, ≥ 0, one per actuator. Default 0 (section 3.1
    /// assumption 5).
    pub actuator_lag_s: Vec<f64>,
}

impl Default for BreakawayPlant {
    fn default() -> Self {
        Self {
            friction_scale: vec![1.0; 6],
            actuator_lag_s: vec![0.0; 6],
        }
    }
}

/// Pass limits of the breakaway experiment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreakawayChecks {
    /// Largest accepted breakaway error, %. Range (0, 100]. Default 3.
    pub tolerance_pct: f64,
    /// Largest accepted displacement below 95 % of the model breakaway, rad (m), > 0.
    /// Default 1e-6.
    pub creep_limit: f64,
}

impl Default for BreakawayChecks {
    fn default() -> Self {
        Self {
            tolerance_pct: 3.0,
            creep_limit: 1e-6,
        }
    }
}

/// Every parameter of `plant-friction-breakaway` (the TOML without its descriptive keys).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreakawayParams {
    /// Seed of the plant's sensor-noise generator (no noise configured). Default 1.
    pub seed: u64,
    /// Robot file: built-in name or path. Default `heavy-lift-light`.
    pub robot: String,
    /// Start configuration of every ramp, joint units.
    pub q0: Vec<f64>,
    /// Timing.
    pub timing: BreakawayTiming,
    /// Ramps.
    pub ramp: RampParams,
    /// Plant settings.
    pub plant: BreakawayPlant,
    /// Pass limits.
    pub checks: BreakawayChecks,
}

impl Default for BreakawayParams {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "heavy-lift-light".into(),
            q0: Q0.to_vec(),
            timing: BreakawayTiming::default(),
            ramp: RampParams::default(),
            plant: BreakawayPlant::default(),
            checks: BreakawayChecks::default(),
        }
    }
}

impl BreakawayParams {
    /// Checks every field that does not need the robot (see [`Self::validate_for`]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let t = &self.timing;
        check_rates(t.physics_dt_s, t.control_period_s)?;
        in_range("timing.settle_s", t.settle_s, 0.002, 10.0)?;
        if !(t.max_ramp_s.is_finite() && t.max_ramp_s > 0.0 && t.max_ramp_s <= 60.0) {
            return Err(invalid(
                "timing.max_ramp_s",
                format!("{} is outside (0, 60]", t.max_ramp_s),
            ));
        }
        in_range("timing.after_s", t.after_s, 0.0, 1.0)?;
        for (i, r) in self.ramp.rate.iter().enumerate() {
            positive(&format!("ramp.rate[{i}]"), *r)?;
        }
        if self.ramp.direction != 1.0 && self.ramp.direction != -1.0 {
            return Err(invalid("ramp.direction", "must be 1.0 or -1.0"));
        }
        positive("ramp.velocity_threshold", self.ramp.velocity_threshold)?;
        for (i, s) in self.plant.friction_scale.iter().enumerate() {
            in_range(&format!("plant.friction_scale[{i}]"), *s, 0.0, 1e6)?;
        }
        for (i, s) in self.plant.actuator_lag_s.iter().enumerate() {
            in_range(&format!("plant.actuator_lag_s[{i}]"), *s, 0.0, 10.0)?;
        }
        let c = &self.checks;
        if !(c.tolerance_pct.is_finite() && c.tolerance_pct > 0.0 && c.tolerance_pct <= 100.0) {
            return Err(invalid(
                "checks.tolerance_pct",
                format!("{} is outside (0, 100]", c.tolerance_pct),
            ));
        }
        positive("checks.creep_limit", c.creep_limit)
    }

    /// [`Self::validate`] plus the lengths against the robot's joint count and `q0`'s limits.
    pub fn validate_for(&self, model: &Model) -> Result<(), ConfigError> {
        self.validate()?;
        check_q0(&self.q0, model)?;
        let n = model.dof();
        for (key, len) in [
            ("ramp.rate", self.ramp.rate.len()),
            ("plant.friction_scale", self.plant.friction_scale.len()),
            ("plant.actuator_lag_s", self.plant.actuator_lag_s.len()),
        ] {
            if len != n {
                return Err(invalid(
                    key,
                    format!("{len} values for the {n} joints of {}", model.name),
                ));
            }
        }
        Ok(())
    }
}

/// What one ramp found.
#[derive(Clone, Copy, Debug)]
struct RampResult {
    measured: f64,
    model: f64,
    limiting: Option<usize>,
    resolution: f64,
    creep: f64,
}

/// Runs `plant-friction-breakaway`.
pub fn run_breakaway(cfg: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: BreakawayParams = cfg.typed()?;
    let model = heavylift_model::load(&p.robot).map_err(|e| invalid("robot", e))?;
    p.validate_for(&model)?;
    let n = model.dof();
    let mut params = PlantParams::for_model(&model);
    params.gripper = cfg.gripper()?;
    if !params.friction.enabled {
        return Err(invalid(
            "robot",
            format!("the plant of {} has no joint friction", model.name),
        )
        .into());
    }
    params.physics_dt_s = p.timing.physics_dt_s;
    params.friction.scale = p.plant.friction_scale.clone();
    params.actuator_lag_s = p.plant.actuator_lag_s.clone();
    params.sensors.seed = p.seed;
    params.validate(&model).map_err(|e| invalid("plant", e))?;
    let map = MotorMap::new(&params)?;
    let substeps = check_rates(p.timing.physics_dt_s, p.timing.control_period_s)?;
    let tc = p.timing.control_period_s;
    let dir = p.ramp.direction;

    let new_plant = || -> Result<(Plant, DVector<f64>), RunError> {
        let mut plant = Plant::new(model.clone(), params.clone(), None, Isometry3::identity())
            .map_err(|e| failed("plant", e))?;
        plant
            .set_state(&p.q0, &vec![0.0; n])
            .map_err(|e| failed("initial state", e))?;
        let hold = plant.hold_torques();
        plant.preset_motor_torques(hold.as_slice());
        Ok((plant, hold))
    };
    let (_, hold) = new_plant()?;
    let mut data = Data::new(&model);
    crba(&model, &mut data, &p.q0).map_err(|e| failed("mass matrix", e))?;

    let mut series = Series::new(
        "breakaway",
        &[
            "joint",
            "t_s",
            "extra_torque_joint_units",
            "extra_over_model_breakaway",
            "displacement_joint_units",
            "velocity_joint_units_per_s",
            "stuck_actuators",
        ],
    );
    let mut results: Vec<Option<RampResult>> = vec![None; n];
    let ramp_periods = (p.timing.max_ramp_s / tc).ceil() as usize;
    let after_periods = (p.timing.after_s / tc).round() as usize;
    let mut cmd = Commands::new(&model);
    let mut m = Measurements::new(&model, 3);
    let mut extra = vec![0.0; n];
    let mut extra_motor = vec![0.0; n];
    for j in 0..n {
        let (model_b, limiting) = model_breakaway(&params, &map, &p.q0, hold.as_slice(), j, dir);
        if !model_b.is_finite() {
            continue; // no friction drives this joint
        }
        let rate = p.ramp.rate[j];
        let resolution =
            rate * tc + (2.0 * data.effective_inertia[j] * p.ramp.velocity_threshold * rate).sqrt();
        let (mut plant, hold) = new_plant()?;
        cmd.motor_torque.copy_from(&hold);
        plant.write(&cmd);
        plant
            .advance(p.timing.settle_s)
            .map_err(|e| failed("settle", e))?;
        let mut detected: Option<(f64, usize)> = None;
        let mut creep = 0.0f64;
        for i in 0..ramp_periods {
            let t_ramp = i as f64 * tc;
            let x = dir * rate * t_ramp;
            extra.fill(0.0);
            extra[j] = x;
            plant.read(&mut m);
            if !map.map(m.q.as_slice(), &extra, &mut extra_motor) {
                return Err(RunError::Failed(format!(
                    "joint {}: base actuators near singular",
                    j + 1
                )));
            }
            for k in 0..n {
                cmd.motor_torque[k] = hold[k] + extra_motor[k];
            }
            plant.write(&cmd);
            for _ in 0..substeps {
                plant
                    .step()
                    .map_err(|e| failed(&format!("joint {} ramp", j + 1), e))?;
            }
            plant.read(&mut m);
            let disp = m.q[j] - p.q0[j];
            let ts = plant.true_state();
            let stuck = ts.stuck.iter().filter(|s| **s).count() as f64;
            series.push(&[
                (j + 1) as f64,
                t_ramp,
                x,
                x.abs() / model_b,
                disp,
                m.qd[j],
                stuck,
            ]);
            if detected.is_none() {
                if x.abs() < 0.95 * model_b {
                    creep = creep.max(disp.abs());
                }
                if m.qd[j].abs() > p.ramp.velocity_threshold {
                    detected = Some((x.abs(), i));
                }
            } else if let Some((_, i0)) = detected {
                if i >= i0 + after_periods {
                    break;
                }
            }
            if i % 250 == 0 {
                crate::progress::report(
                    (j as f64 + (i as f64 / ramp_periods as f64).min(1.0)) / n as f64,
                );
            }
        }
        results[j] = Some(RampResult {
            measured: detected.map(|d| d.0).unwrap_or(f64::NAN),
            model: model_b,
            limiting,
            resolution,
            creep,
        });
    }

    let mut out = Outcome::new("plant-friction-breakaway");
    let tol = p.checks.tolerance_pct;
    let unit = |j: usize| {
        if model.joints[j].is_angular() {
            "N·m"
        } else {
            "N"
        }
    };
    let displacement_unit = |j: usize| {
        if model.joints[j].is_angular() {
            "rad"
        } else {
            "m"
        }
    };
    for (j, r) in results.iter().enumerate() {
        let Some(r) = r else { continue };
        let name = |m: &str| format!("{m}.j{}", j + 1);
        let err = 100.0 * (r.measured - r.model) / r.model;
        out.metric(name("breakaway_torque"), r.measured, unit(j));
        out.metric(name("model_breakaway_torque"), r.model, unit(j));
        out.metric(name("breakaway_error_pct"), err, "%");
        out.metric(name("resolution"), r.resolution, unit(j));
        out.metric(name("resolution_pct"), 100.0 * r.resolution / r.model, "%");
        out.metric(name("creep_below_breakaway"), r.creep, displacement_unit(j));
        if let Some(k) = r.limiting {
            out.metric(name("limiting_actuator"), (k + 1) as f64, "index");
        }
        let abs_err = err.abs();
        out.check_custom(
            &format!("|breakaway_error_pct.j{}| < {tol}", j + 1),
            abs_err,
            "<",
            tol,
            abs_err.is_finite() && abs_err < tol,
        );
        out.check(&name("creep_below_breakaway"), "<", p.checks.creep_limit);
        out.notes.push(format!(
            "joint {}: breakaway {:.4} {u} measured vs {:.4} {u} model (actuator {}); resolution {:.3} {u} ({:.2} %)",
            j + 1,
            r.measured,
            r.model,
            r.limiting.map(|k| k + 1).unwrap_or(0),
            r.resolution,
            100.0 * r.resolution / r.model,
            u = unit(j),
        ));
    }
    out.notes.push(
        "breakaway = extra joint torque (beyond the gravity hold) at the first control period whose \
         measured joint speed exceeds ramp.velocity_threshold; the model value is the friction \
         law's static level mapped to the joint (module doc of experiments/plant.rs)"
            .into(),
    );
    out.plots = breakaway_plots(&series, n);
    out.series.push(series);
    crate::progress::report(1.0);
    Ok(out)
}

fn breakaway_plots(s: &Series, n: usize) -> Vec<Plot> {
    let joint = s.column("joint").unwrap_or_default();
    let x = s.column("extra_over_model_breakaway").unwrap_or_default();
    let d = s.column("displacement_joint_units").unwrap_or_default();
    let series = (1..=n)
        .map(|j| {
            let pts = joint
                .iter()
                .zip(x.iter().zip(&d))
                .filter(|(jj, _)| (**jj - j as f64).abs() < 0.5)
                .map(|(_, (a, b))| (*a, 1e3 * b.abs()))
                .collect();
            PlotSeries::line(&format!("joint {j}"), pts)
        })
        .collect();
    let chart = Chart {
        title: "Friction breakaway: joint displacement against the ramped torque".into(),
        x_label: "extra joint torque / model breakaway torque (1)".into(),
        y_label: "|joint displacement| (mrad; mm for joint 3)".into(),
        series,
        vlines: vec![("model breakaway".into(), 1.0)],
        ..Default::default()
    };
    vec![plot(
        "breakaway.svg",
        "Each joint stays put until its torque reaches the friction law's static level, then moves",
        &chart,
    )]
}

// -----------------------------------------------------------------------------------------
// plant-contact-press
// -----------------------------------------------------------------------------------------

/// Timing of the press.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressTiming {
    /// Physics step, s. Range (0, 0.01]. Default 5e-4.
    pub physics_dt_s: f64,
    /// Control period, s; a whole multiple of `physics_dt_s`. Default 1e-3.
    pub control_period_s: f64,
    /// Phase 1 (press only), s. Range [0.1, 60]. Default 0.6.
    pub press_s: f64,
    /// Phase 2 (tangential load below μs·N), s. Range [0.2, 60]. Default 1.5.
    pub stick_s: f64,
    /// Transient at the start of phase 2 not counted as creep, s. Range [0, stick_s).
    /// Default 0.5.
    pub stick_settle_s: f64,
    /// Phase 3 (tangential load above μs·N), s. Range [0.05, 10]. Default 0.3.
    pub slide_s: f64,
}

impl Default for PressTiming {
    fn default() -> Self {
        Self {
            physics_dt_s: 5e-4,
            control_period_s: 1e-3,
            press_s: 0.6,
            stick_s: 1.5,
            stick_settle_s: 0.5,
            slide_s: 0.3,
        }
    }
}

/// Forces of the press.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressForce {
    /// Press force, world +z, N. Range (0, 1e5]. Default 2000.
    pub press_n: f64,
    /// Phase-2 tangential load as a fraction of μs·F. Range [0, 1). Default 0.8.
    pub stick_fraction: f64,
    /// Phase-3 tangential load as a fraction of μs·F. Range (1, 10]. Default 1.3.
    pub slide_fraction: f64,
}

impl Default for PressForce {
    fn default() -> Self {
        Self {
            press_n: 2000.0,
            stick_fraction: 0.8,
            slide_fraction: 1.3,
        }
    }
}

/// The press controller's gains.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressControllerParams {
    /// Joint damping `D_j = 2·ω·M_jj(q0)`, rad/s. Range [0, 100]. Default 5.
    pub joint_damping_rad_s: f64,
    /// Payload-orientation stiffness, N·m/rad. Range [0, 1e8]. Default 2e5.
    pub rotation_stiffness: f64,
    /// Payload-orientation damping, N·m·s/rad. Range [0, 1e7]. Default 5e3.
    pub rotation_damping: f64,
    /// Lag of every actuator, s. Range [0, 0.1]. Default 0 (section 3.1 assumption 5).
    pub actuator_lag_s: f64,
}

impl Default for PressControllerParams {
    fn default() -> Self {
        Self {
            joint_damping_rad_s: 5.0,
            rotation_stiffness: 2e5,
            rotation_damping: 5e3,
            actuator_lag_s: 0.0,
        }
    }
}

/// Pass limits of the press.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressChecks {
    /// Largest accepted normal-force error, %. Range (0, 100]. Default 0.01.
    pub normal_force_tolerance_pct: f64,
    /// Largest accepted penetration error against F/k, %. Range (0, 100]. Default 0.1.
    pub penetration_tolerance_pct: f64,
    /// Largest accepted creep in phase 2, m, > 0. Default 1e-6.
    pub creep_limit_m: f64,
    /// Smallest phase-3 displacement that counts as sliding, m, > 0. Default 1e-3.
    pub slide_min_m: f64,
    /// Largest accepted error of the sliding friction ratio against μd, %. Range (0, 100].
    /// Default 0.1.
    pub friction_ratio_tolerance_pct: f64,
}

impl Default for PressChecks {
    fn default() -> Self {
        Self {
            normal_force_tolerance_pct: 0.01,
            penetration_tolerance_pct: 0.1,
            creep_limit_m: 1e-6,
            slide_min_m: 1e-3,
            friction_ratio_tolerance_pct: 0.1,
        }
    }
}

/// Every parameter of `plant-contact-press` (the TOML without its descriptive keys).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PressParams {
    /// Seed of the plant's sensor-noise generator (no noise configured). Default 1.
    pub seed: u64,
    /// Robot file: built-in name or path. Default `heavy-lift-light`.
    pub robot: String,
    /// Configuration at which the lug tops touch the wing (payload +Y vertical).
    pub q0: Vec<f64>,
    /// Timing.
    pub timing: PressTiming,
    /// Forces.
    pub force: PressForce,
    /// Controller.
    pub controller: PressControllerParams,
    /// The two-lug light payload (contact geometry).
    pub payload: LightPayloadParams,
    /// The flat wing.
    pub wing: FlatWingParams,
    /// Penalty contact.
    pub contact: ContactParams,
    /// Pass limits.
    pub checks: PressChecks,
}

impl Default for PressParams {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "heavy-lift-light".into(),
            q0: Q0.to_vec(),
            timing: PressTiming::default(),
            force: PressForce::default(),
            controller: PressControllerParams::default(),
            // Spelled out (the scenes' defaults may move): the section 3.1 light payload.
            payload: LightPayloadParams {
                lug_spacing_m: 1.36,
                front_lug_width_m: 0.04719,
                rear_lug_width_m: 0.04606,
                lug_length_m: 0.0762,
                lug_height_m: 0.0762,
                body_radius_m: 0.1905,
                body_length_m: 1.8,
                include_body: false,
                lug_sampling: heavylift_sim::SamplingParams {
                    max_spacing_m: 0.0254,
                    circle_points: 16,
                },
                body_sampling: heavylift_sim::SamplingParams {
                    max_spacing_m: 0.1,
                    circle_points: 16,
                },
            },
            wing: FlatWingParams::default(),
            contact: ContactParams {
                max_contacts: 256,
                ..ContactParams::default()
            },
            checks: PressChecks::default(),
        }
    }
}

impl PressParams {
    /// Checks every field that does not need the robot (see [`Self::validate_for`]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let t = &self.timing;
        check_rates(t.physics_dt_s, t.control_period_s)?;
        in_range("timing.press_s", t.press_s, 0.1, 60.0)?;
        in_range("timing.stick_s", t.stick_s, 0.2, 60.0)?;
        if !(t.stick_settle_s.is_finite()
            && t.stick_settle_s >= 0.0
            && t.stick_settle_s < t.stick_s)
        {
            return Err(invalid(
                "timing.stick_settle_s",
                "must be in [0, timing.stick_s)",
            ));
        }
        in_range("timing.slide_s", t.slide_s, 0.05, 10.0)?;
        let f = &self.force;
        if !(f.press_n.is_finite() && f.press_n > 0.0 && f.press_n <= 1e5) {
            return Err(invalid(
                "force.press_n",
                format!("{} is outside (0, 1e5]", f.press_n),
            ));
        }
        if !(f.stick_fraction.is_finite() && (0.0..1.0).contains(&f.stick_fraction)) {
            return Err(invalid("force.stick_fraction", "must be in [0, 1)"));
        }
        if !(f.slide_fraction.is_finite() && f.slide_fraction > 1.0 && f.slide_fraction <= 10.0) {
            return Err(invalid("force.slide_fraction", "must be in (1, 10]"));
        }
        let c = &self.controller;
        in_range(
            "controller.joint_damping_rad_s",
            c.joint_damping_rad_s,
            0.0,
            100.0,
        )?;
        in_range(
            "controller.rotation_stiffness",
            c.rotation_stiffness,
            0.0,
            1e8,
        )?;
        in_range("controller.rotation_damping", c.rotation_damping, 0.0, 1e7)?;
        in_range("controller.actuator_lag_s", c.actuator_lag_s, 0.0, 0.1)?;
        self.payload.validate().map_err(|e| invalid("payload", e))?;
        self.wing.validate().map_err(|e| invalid("wing", e))?;
        self.contact.validate().map_err(|e| invalid("contact", e))?;
        let k = &self.checks;
        for (key, v) in [
            (
                "checks.normal_force_tolerance_pct",
                k.normal_force_tolerance_pct,
            ),
            (
                "checks.penetration_tolerance_pct",
                k.penetration_tolerance_pct,
            ),
            (
                "checks.friction_ratio_tolerance_pct",
                k.friction_ratio_tolerance_pct,
            ),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= 100.0) {
                return Err(invalid(key, format!("{v} is outside (0, 100]")));
            }
        }
        positive("checks.creep_limit_m", k.creep_limit_m)?;
        positive("checks.slide_min_m", k.slide_min_m)
    }

    /// [`Self::validate`] plus `q0` against the robot.
    pub fn validate_for(&self, model: &Model) -> Result<(), ConfigError> {
        self.validate()?;
        check_q0(&self.q0, model)
    }
}

/// The press controller (see the module doc). [`PressController::new`] allocates;
/// [`PressController::update`] does not.
#[derive(Clone, Debug)]
pub struct PressController {
    model: Model,
    data: Data,
    map: MotorMap,
    damping: Vec<f64>,
    rotation_stiffness: f64,
    rotation_damping: f64,
    rotation_des: Rotation3<f64>,
    payload_rotation_in_endpoint: Rotation3<f64>,
    contact_in_endpoint: Vector3<f64>,
    tau: Vec<f64>,
}

impl PressController {
    /// For `model` at `q0`, holding the payload at `rotation_des` (base frame), the press
    /// wrench applied at `contact_in_endpoint` (endpoint frame, m).
    pub fn new(
        model: &Model,
        map: MotorMap,
        q0: &[f64],
        gains: &PressControllerParams,
        payload_in_endpoint: &Isometry3<f64>,
        rotation_des: Rotation3<f64>,
        contact_in_endpoint: Vector3<f64>,
    ) -> Result<Self, RunError> {
        let mut data = Data::new(model);
        crba(model, &mut data, q0).map_err(|e| failed("mass matrix", e))?;
        let damping = data
            .effective_inertia
            .iter()
            .map(|m| 2.0 * gains.joint_damping_rad_s * m)
            .collect();
        Ok(Self {
            model: model.clone(),
            data,
            map,
            damping,
            rotation_stiffness: gains.rotation_stiffness,
            rotation_damping: gains.rotation_damping,
            rotation_des,
            payload_rotation_in_endpoint: payload_in_endpoint.rotation.to_rotation_matrix(),
            contact_in_endpoint,
            tau: vec![0.0; model.dof()],
        })
    }

    /// Motor-torque commands for the press force `force_base` (N, base frame) from the
    /// measurements. On a non-finite input or a kinematics failure the brake is engaged.
    pub fn update(&mut self, m: &Measurements, force_base: &Vector3<f64>, cmd: &mut Commands) {
        let n = self.model.dof();
        let q = m.q.as_slice();
        let ok = q.len() == n
            && m.qd.len() == n
            && q.iter().chain(m.qd.iter()).all(|v| v.is_finite())
            && force_base.iter().all(|v| v.is_finite())
            && gravity_torques(&self.model, &mut self.data, q, &m.apparent_gravity_base()).is_ok()
            && jacobians(&self.model, &mut self.data, q).is_ok();
        if !ok {
            cmd.motor_torque.fill(0.0);
            cmd.brake = true;
            return;
        }
        let e = self.data.endpoint;
        let j = &self.data.jacobian_base;
        let r = e.rotation * self.contact_in_endpoint;
        let rotation = e.rotation * self.payload_rotation_in_endpoint;
        // Through a quaternion: the matrix form goes through acos, NaN when rounding puts the
        // cosine of a tiny angle above 1.
        let error =
            UnitQuaternion::from_rotation_matrix(&(self.rotation_des * rotation.transpose()))
                .scaled_axis();
        let mut omega = Vector3::zeros();
        for c in 0..n {
            for k in 0..3 {
                omega[k] += j[(k + 3, c)] * m.qd[c];
            }
        }
        let torque =
            r.cross(force_base) + error * self.rotation_stiffness - omega * self.rotation_damping;
        for c in 0..n {
            let mut s = self.data.gravity_torque[c] - self.damping[c] * m.qd[c];
            for k in 0..3 {
                s += j[(k, c)] * force_base[k] + j[(k + 3, c)] * torque[k];
            }
            self.tau[c] = s;
        }
        cmd.brake = !self.map.map(q, &self.tau, cmd.motor_torque.as_mut_slice());
    }
}

/// Runs `plant-contact-press`.
pub fn run_contact_press(cfg: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: PressParams = cfg.typed()?;
    let model = heavylift_model::load(&p.robot).map_err(|e| invalid("robot", e))?;
    p.validate_for(&model)?;
    let n = model.dof();
    let substeps = check_rates(p.timing.physics_dt_s, p.timing.control_period_s)?;
    let mut params = PlantParams::for_model(&model);
    params.gripper = cfg.gripper()?;
    params.physics_dt_s = p.timing.physics_dt_s;
    params.friction.enabled = false;
    params.actuator_lag_s = vec![p.controller.actuator_lag_s; n];
    params.sensors.seed = p.seed;
    params.validate(&model).map_err(|e| invalid("plant", e))?;

    // Contact body = the robot file's payload frame; the wing's underside on the lug tops.
    let payload_in_endpoint = to_isometry(&model.endpoint.pose_in_last_link).inverse()
        * to_isometry(&model.payload_frame.pose_in_last_link);
    let mut probe = Plant::new(model.clone(), params.clone(), None, payload_in_endpoint)
        .map_err(|e| failed("plant", e))?;
    probe
        .set_state(&p.q0, &vec![0.0; n])
        .map_err(|e| failed("initial state", e))?;
    let payload_world = probe.payload_pose();
    let up = payload_world.rotation * Vector3::y();
    if (up - Vector3::z()).norm() > 1e-6 {
        return Err(invalid(
            "q0",
            format!(
                "the payload's +Y (lug) axis must point up (world +z) at q0; it is {:?}",
                up.as_slice()
            ),
        )
        .into());
    }
    let top = p.payload.lug_top_y();
    let mating = payload_world * Translation3::new(0.0, top, 0.0);
    let wing = p.wing.build(mating).map_err(|e| invalid("wing", e))?;
    let geometry = p.payload.build().map_err(|e| invalid("payload", e))?;
    let contact = ContactModel::new(Environment::new().with(wing), geometry, p.contact)
        .map_err(|e| invalid("contact", e))?;
    let mut plant = Plant::new(
        model.clone(),
        params.clone(),
        Some(contact),
        payload_in_endpoint,
    )
    .map_err(|e| failed("plant", e))?;
    plant
        .set_state(&p.q0, &vec![0.0; n])
        .map_err(|e| failed("initial state", e))?;
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());

    let contact_in_endpoint = (payload_in_endpoint * Point3::new(0.0, top, 0.0)).coords;
    let mut controller = PressController::new(
        &model,
        MotorMap::new(&params)?,
        &p.q0,
        &p.controller,
        &payload_in_endpoint,
        payload_world.rotation.to_rotation_matrix(),
        contact_in_endpoint,
    )?;
    let along = payload_world.rotation * Vector3::z();
    let f = p.force.press_n;
    let (mu_s, mu_d) = (p.contact.static_friction, p.contact.dynamic_friction);
    let t_stick = mu_s * f * p.force.stick_fraction;
    let t_slide = mu_s * f * p.force.slide_fraction;
    let tc = p.timing.control_period_s;
    let periods = |s: f64| (s / tc).round() as usize;
    let (n_press, n_stick, n_slide) = (
        periods(p.timing.press_s),
        periods(p.timing.stick_s),
        periods(p.timing.slide_s),
    );
    let n_settle = periods(p.timing.stick_settle_s);
    let total = n_press + n_stick + n_slide;

    let mut series = Series::new(
        "press",
        &[
            "t_s",
            "phase",
            "applied_normal_n",
            "applied_tangential_along_wing_n",
            "contact_normal_force_n",
            "contact_friction_along_wing_n",
            "payload_displacement_along_wing_m",
            "penetration_m",
            "contacts",
            "sliding_contacts",
        ],
    );
    series.rows.reserve(total);
    let mut m = Measurements::new(&model, 3);
    let mut cmd = Commands::new(&model);
    let origin = payload_world.translation.vector;
    let mut press_end = None;
    let (mut stick_start, mut stick_end, mut stick_sliding, mut stick_friction) =
        (0.0, 0.0, 0usize, f64::NAN);
    let (mut slide_start, mut slide_end) = (0.0, 0.0);
    for i in 0..total {
        let (phase, tangential) = if i < n_press {
            (1.0, 0.0)
        } else if i < n_press + n_stick {
            (2.0, t_stick)
        } else {
            (3.0, t_slide)
        };
        plant.read(&mut m);
        let force = Vector3::new(0.0, 0.0, f) + along * tangential;
        controller.update(&m, &force, &mut cmd);
        if cmd.brake {
            return Err(RunError::Failed(format!(
                "press controller fault at t = {:.4} s",
                plant.time_s()
            )));
        }
        plant.write(&cmd);
        for _ in 0..substeps {
            plant
                .step()
                .map_err(|e| failed(&format!("plant step at t = {:.4} s", plant.time_s()), e))?;
        }
        let c = plant
            .last_contact()
            .copied()
            .ok_or_else(|| RunError::Failed("no contact model".into()))?;
        let disp = (plant.payload_pose().translation.vector - origin).dot(&along);
        let friction_along = -c.wrench_world.force.dot(&along);
        series.push(&[
            plant.time_s(),
            phase,
            f,
            tangential,
            c.total_normal_force_n,
            friction_along,
            disp,
            c.max_depth_m,
            c.contact_count as f64,
            c.sliding_count as f64,
        ]);
        if i + 1 == n_press {
            press_end = Some(c);
        }
        if i + 1 == n_press + n_settle {
            stick_start = disp;
        }
        if i >= n_press + n_settle && i < n_press + n_stick {
            stick_sliding = stick_sliding.max(c.sliding_count);
        }
        if i + 1 == n_press + n_stick {
            stick_end = disp;
            stick_friction = friction_along;
            slide_start = disp;
        }
        if i + 1 == total {
            slide_end = disp;
        }
        if i % 200 == 0 {
            crate::progress::report(i as f64 / total as f64);
        }
    }
    let c_end = plant
        .last_contact()
        .copied()
        .ok_or_else(|| RunError::Failed("no contact model".into()))?;
    let contacts = plant.contact_model().map(|cm| cm.contacts()).unwrap_or(&[]);
    let magnitude: f64 = contacts
        .iter()
        .map(|cp| cp.friction_force_world.norm())
        .sum();
    let net: Vector3<f64> = contacts.iter().map(|cp| cp.friction_force_world).sum();
    let ratio = magnitude / c_end.total_normal_force_n;
    let ratio_net = -net.dot(&along) / c_end.total_normal_force_n;
    let pe = press_end.ok_or_else(|| RunError::Failed("press phase did not run".into()))?;
    let expected_pen = f / pe.normal_stiffness_n_per_m;
    let creep = (stick_end - stick_start).abs();
    let slide = slide_end - slide_start;

    let mut out = Outcome::new("plant-contact-press");
    out.metric("applied_force_n", f, "N");
    out.metric("steady_normal_force_n", pe.total_normal_force_n, "N");
    out.metric(
        "normal_force_error_pct",
        100.0 * (pe.total_normal_force_n - f).abs() / f,
        "%",
    );
    out.metric("penetration_m", pe.max_depth_m, "m");
    out.metric("expected_penetration_m", expected_pen, "m");
    out.metric(
        "penetration_error_pct",
        100.0 * (pe.max_depth_m - expected_pen).abs() / expected_pen,
        "%",
    );
    out.metric("press_contacts", pe.contact_count as f64, "count");
    out.metric(
        "contact_stiffness_n_per_m",
        p.contact.stiffness_n_per_m,
        "N/m",
    );
    out.metric(
        "total_contact_stiffness_n_per_m",
        pe.normal_stiffness_n_per_m,
        "N/m",
    );
    out.metric("static_friction_coefficient", mu_s, "1");
    out.metric("mu_s_times_n", mu_s * f, "N");
    out.metric("stick_tangential_load_n", t_stick, "N");
    out.metric("stick_friction_force_n", stick_friction, "N");
    out.metric("stick_creep_m", creep, "m");
    out.metric("stick_sliding_contacts", stick_sliding as f64, "count");
    out.flag(
        "stick_holds",
        creep < p.checks.creep_limit_m && stick_sliding == 0,
    );
    out.metric("slide_tangential_load_n", t_slide, "N");
    out.metric("slide_distance_m", slide, "m");
    out.metric(
        "slide_sliding_contacts",
        c_end.sliding_count as f64,
        "count",
    );
    out.metric("slide_contacts", c_end.contact_count as f64, "count");
    out.flag(
        "slides",
        slide > p.checks.slide_min_m
            && c_end.contact_count > 0
            && c_end.sliding_count == c_end.contact_count,
    );
    out.metric("dynamic_friction_coefficient", mu_d, "1");
    out.metric("sliding_friction_ratio", ratio, "1");
    out.metric(
        "sliding_friction_ratio_error_pct",
        100.0 * (ratio - mu_d).abs() / mu_d,
        "%",
    );
    out.metric("sliding_friction_ratio_net", ratio_net, "1");
    out.check(
        "normal_force_error_pct",
        "<",
        p.checks.normal_force_tolerance_pct,
    );
    out.check(
        "penetration_error_pct",
        "<",
        p.checks.penetration_tolerance_pct,
    );
    out.check_flag("stick_holds", true);
    out.check_flag("slides", true);
    out.check(
        "sliding_friction_ratio_error_pct",
        "<",
        p.checks.friction_ratio_tolerance_pct,
    );
    out.notes.push(format!(
        "steady normal force and penetration at the end of the press phase ({} contacts of {} N/m each); \
         expected penetration = F / (sum of the active contacts' stiffness)",
        pe.contact_count, p.contact.stiffness_n_per_m
    ));
    out.notes.push(format!(
        "sliding friction ratio = sum of |friction| / sum of normal force over the contacts at the end of \
         the slide; the net friction along the wing over N is {ratio_net:.5} (the payload yaws slightly \
         while sliding, so the contacts' friction vectors are not exactly parallel)"
    ));
    out.plots = press_plots(&series, mu_s * f, mu_d * f);
    out.series.push(series);
    crate::progress::report(1.0);
    Ok(out)
}

fn press_plots(s: &Series, mu_s_n: f64, mu_d_n: f64) -> Vec<Plot> {
    let t = s.column("t_s").unwrap_or_default();
    let col = |c: &str| s.column(c).unwrap_or_default();
    let zip = |a: &[f64], b: &[f64]| a.iter().copied().zip(b.iter().copied()).collect::<Vec<_>>();
    let forces = Chart {
        title: "Payload pressed on the flat wing: contact forces".into(),
        x_label: "time (s)".into(),
        y_label: "force (N)".into(),
        series: vec![
            PlotSeries::line(
                "contact normal force",
                zip(&t, &col("contact_normal_force_n")),
            ),
            PlotSeries::line(
                "contact friction along the wing",
                zip(&t, &col("contact_friction_along_wing_n")),
            ),
            PlotSeries::line(
                "applied tangential load",
                zip(&t, &col("applied_tangential_along_wing_n")),
            ),
        ],
        hlines: vec![("μs·F".into(), mu_s_n), ("μd·F".into(), mu_d_n)],
        ..Default::default()
    };
    let disp: Vec<f64> = col("payload_displacement_along_wing_m")
        .iter()
        .map(|d| 1e3 * d)
        .collect();
    let motion = Chart {
        title: "Payload displacement along the wing (stick below μs·N, slide above)".into(),
        x_label: "time (s)".into(),
        y_label: "displacement along the wing (mm)".into(),
        series: vec![PlotSeries::line("payload", zip(&t, &disp))],
        ..Default::default()
    };
    vec![
        plot("press_forces.svg", "Normal force equals the press; friction carries the tangential load up to μs·N, then μd·N", &forces),
        plot("press_displacement.svg", "The payload does not creep below μs·N and slides above it", &motion),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::common::testing::{assert_err_names, assert_toml_is_default};

    #[test]
    fn embedded_tomls_match_the_parameter_types_and_defaults() {
        assert_toml_is_default::<BreakawayParams>(
            "plant-friction-breakaway",
            BREAKAWAY_TOML,
            BreakawayParams::validate,
        );
        assert_toml_is_default::<PressParams>(
            "plant-contact-press",
            PRESS_TOML,
            PressParams::validate,
        );
    }

    #[test]
    fn validation_names_the_key() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let mut p = BreakawayParams::default();
        p.ramp.rate.pop();
        assert_err_names(p.validate_for(&model), "ramp.rate");
        let mut p = BreakawayParams::default();
        p.ramp.direction = 0.5;
        assert_err_names(p.validate(), "ramp.direction");
        let mut p = PressParams::default();
        p.force.slide_fraction = 0.9;
        assert_err_names(p.validate(), "force.slide_fraction");
        let mut p = PressParams::default();
        p.timing.stick_settle_s = p.timing.stick_s;
        assert_err_names(p.validate(), "stick_settle_s");
        // An override the schema does not know is an error naming the key.
        let mut c = ExperimentConfig::parse("plant-contact-press", PRESS_TOML).unwrap();
        assert_err_names(c.set("force.pres_n=3"), "force.pres_n");
        // q0 that does not put the lugs up is refused with the key named.
        c.set("q0=[0.0, -1.0, 1.1, 1.0, 0.5, 0.0]").unwrap();
        let e = run_contact_press(&c).unwrap_err().to_string();
        assert!(e.contains("q0"), "{e}");
    }

    #[test]
    fn motor_map_inverts_the_plant_transmission() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let params = PlantParams::for_model(&model);
        let map = MotorMap::new(&params).unwrap();
        // hold_torques solves Gᵀ τ_m = g with the plant's own G: the map of g is the same.
        let mut plant = Plant::new(model.clone(), params, None, Isometry3::identity()).unwrap();
        plant.set_state(&Q0, &[0.0; 6]).unwrap();
        let hold = plant.hold_torques();
        let mut data = Data::new(&model);
        gravity_torques(&model, &mut data, &Q0, &model.gravity).unwrap();
        let mut out = [0.0; 6];
        assert!(map.map(&Q0, data.gravity_torque.as_slice(), &mut out));
        for k in 0..6 {
            assert!(
                (out[k] - hold[k]).abs() <= 1e-9 * hold[k].abs().max(1.0),
                "{k}: {} vs {}",
                out[k],
                hold[k]
            );
        }
    }

    #[test]
    fn both_experiments_pass_their_checks() {
        for (name, toml, run) in [
            (
                "plant-friction-breakaway",
                BREAKAWAY_TOML,
                run_breakaway as crate::registry::RunFn,
            ),
            ("plant-contact-press", PRESS_TOML, run_contact_press),
        ] {
            let c = ExperimentConfig::parse(name, toml).unwrap();
            let out = run(&c).unwrap();
            for ch in &out.checks {
                assert!(ch.pass, "{name}: {} failed ({:?})", ch.name, ch.value);
            }
            assert!(!out.checks.is_empty() && !out.series.is_empty() && !out.plots.is_empty());
        }
    }
}
