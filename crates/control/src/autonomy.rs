//! Autonomous transport with the operator as watchdog (thesis 5.1: "the movement of the
//! payload after acquisition into the carrying position could be treated by the robot as a
//! time or power optimal control problem, and the user could act as a watchdog during this
//! process instead of actively controlling it").
//!
//! Two parts:
//!
//! * [`plan_transport`] (not real-time; allocates): a move between two joint configurations
//!   along the straight line `q(s) = q₀ + s·Δq`, `s ∈ [0, 1]`, time-parameterised within the
//!   joint position limits (the line between two admissible configurations stays inside the
//!   box), the joint speed and acceleration limits and the actuator force limits. With the
//!   rigid-body dynamics of the controller's model along the path, every actuator load is
//!   affine in the path acceleration `u = s̈` and the squared path speed `x = ṡ²`:
//!   `τ(s) = a(s)·u + b(s)·x + g(s)` (`a = M·Δq`, `b` the Coriolis and centrifugal terms at
//!   unit path speed, `g` gravity; RNEA three times per grid point), and the heavy-lift linear
//!   actuators' forces are linear in the joint torques (eq. 2.5, the joint-3 actuator force is
//!   the prismatic joint's force). The time-optimal parameterisation is found by
//!   reachability analysis on a grid (Pham & Pham, "A new approach to time-optimal path
//!   parameterization based on reachability analysis", IEEE T-RO 2018): a backward pass
//!   computes the largest path speed from which the end can still be reached at rest, a
//!   forward pass accelerates as hard as the limits and that bound allow; each stage's
//!   feasible set is an interval in `u` for a given `x`, solved exactly (two variables, no LP
//!   solver needed), and the bounds by bisection on `x` over the convex feasible set. The
//!   **power-optimal** objective ([`Objective::Power`]) minimises the actuators' ohmic
//!   losses `∫ Σᵢ (τᵢ/τ_max,i)² dt` (copper loss ∝ torque², normalised by each actuator's
//!   rating) over the family of time-optimal profiles with the speed limits scaled by `λ`
//!   and the acceleration limits by `λ²` (golden-section search on `λ`): moving fast costs
//!   acceleration torque, moving slowly costs holding the payload against gravity for longer.
//! * [`TransportExecutor`] (real-time; allocation-free, panic-free): plays the plan as the
//!   joystick's joint rates (`q̇_plan + k·(q_plan − q_des)`, so the controller's resolved rate
//!   integrates exactly the planned path), and watches the operator: a push on the force
//!   handle above a threshold (debounced, against the handle reading taken at the start), the
//!   release of the dead-man input, an emergency stop, a deviation of the measured joints
//!   from the plan (a collision) or a controller fault stops the move **on its path** at a
//!   constant path deceleration within the acceleration limits, then hands control back
//!   ([`TransportExecutor::has_control`] turns false: the operator's own joystick acts).
//!
//! The plan has no torque feed-forward: the controller's joint PIDs, gravity and friction
//! compensation track it, so the limits should leave margin for their error (the defaults use
//! 80 % of the speed limits and 60 % of the actuator ratings).
//!
//! Written by hand: a 1-D path parameterisation with linear constraints needs no optimisation
//! library; no Rust crate provides time-optimal path parameterisation.

use heavylift_model::actuation::base_actuators::BaseActuators;
use heavylift_model::io::Measurements;
use heavylift_model::{rnea, Data, Model};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::config::ActuationConfig;
use crate::mode::{Joystick, MAX_JOINTS};
use crate::ParamError;

/// What the move minimises.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The shortest duration within the limits.
    #[default]
    Time,
    /// The smallest actuator ohmic losses `∫ Σ (τ/τ_max)² dt` over the time-optimal profiles
    /// with scaled limits (module doc).
    Power,
}

/// Limits of a planned move. Units per field.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransportLimits {
    /// Fraction of each joint's velocity limit (robot file) the plan may use. Range (0, 1].
    /// Default 0.8 (the rest for the feedback's corrections).
    pub velocity_fraction: f64,
    /// Joint acceleration limits, rad/s² (m/s² for a prismatic joint), joint order. Each > 0.
    /// Default (0.1, 0.1, 0.1, 0.3, 0.3, 0.3): chosen (the thesis gives none) by the order of
    /// what Table 11's loops follow. `autonomous-transport` gives joint 6 0.1: its Table 24
    /// friction grows fivefold with speed and the Friedland-Park observer, estimating a
    /// constant magnitude, lags a harder deceleration (with 0.3 the joint overshoots a
    /// stopping plan by ~0.06 rad); the price is a longer stop.
    pub acceleration: [f64; MAX_JOINTS],
    /// Fraction of each actuator's rating the plan may load it to. Range (0, 1]. Default 0.6
    /// (the rest for friction, which the plan does not model, and the feedback).
    pub effort_fraction: f64,
    /// Rating of each heavy-lift linear actuator, N. > 0. Default 150 kN (the plant's
    /// `LINEAR_ACTUATOR_FORCE_LIMIT_N`). Direct-drive joints use the robot file's
    /// `effort_limit`.
    pub linear_actuator_force_n: f64,
    /// Least distance of both ends from the joint limits, rad (m prismatic). ≥ 0. Default
    /// 0.005.
    pub position_margin: f64,
}

impl Default for TransportLimits {
    fn default() -> Self {
        Self {
            velocity_fraction: 0.8,
            acceleration: [0.1, 0.1, 0.1, 0.3, 0.3, 0.3],
            effort_fraction: 0.6,
            linear_actuator_force_n: 150_000.0,
            position_margin: 0.005,
        }
    }
}

fn positive(name: &str, v: f64) -> Result<(), ParamError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(name, format!("{v} must be finite and > 0")))
    }
}

fn fraction(name: &str, v: f64) -> Result<(), ParamError> {
    if v.is_finite() && v > 0.0 && v <= 1.0 {
        Ok(())
    } else {
        Err(ParamError::new(name, format!("{v} is outside (0, 1]")))
    }
}

impl TransportLimits {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        fraction("velocity_fraction", self.velocity_fraction)?;
        fraction("effort_fraction", self.effort_fraction)?;
        for (i, a) in self.acceleration.iter().enumerate() {
            positive(&format!("acceleration[{i}]"), *a)?;
        }
        positive("linear_actuator_force_n", self.linear_actuator_force_n)?;
        if !(self.position_margin.is_finite() && self.position_margin >= 0.0) {
            return Err(ParamError::new(
                "position_margin",
                "must be finite and >= 0",
            ));
        }
        Ok(())
    }
}

/// Settings of [`plan_transport`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanParams {
    /// The limits.
    pub limits: TransportLimits,
    /// Time- or power-optimal.
    pub objective: Objective,
    /// Grid intervals along the path. Range [10, 20000]. Default 400.
    pub grid_intervals: usize,
    /// Smallest limit scale `λ` the power objective searches (speeds × λ, accelerations ×
    /// λ²). Range (0, 1). Default 0.1.
    pub power_scale_min: f64,
}

impl Default for PlanParams {
    fn default() -> Self {
        Self {
            limits: TransportLimits::default(),
            objective: Objective::Time,
            grid_intervals: 400,
            power_scale_min: 0.1,
        }
    }
}

impl PlanParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.limits.validate().map_err(|e| e.within("limits"))?;
        if !(10..=20_000).contains(&self.grid_intervals) {
            return Err(ParamError::new(
                "grid_intervals",
                format!("{} is outside [10, 20000]", self.grid_intervals),
            ));
        }
        if !(self.power_scale_min > 0.0 && self.power_scale_min < 1.0) {
            return Err(ParamError::new("power_scale_min", "must be in (0, 1)"));
        }
        Ok(())
    }
}

/// Why a move cannot be planned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A parameter or input is invalid.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// An end configuration is outside the joint limits (less the margin).
    #[error("the {which} configuration is outside joint {joint}'s limits (less the margin)")]
    OutsideLimits {
        /// `start` or `goal`.
        which: &'static str,
        /// The joint (1-based).
        joint: usize,
    },
    /// The payload cannot even be held still somewhere on the path within the actuator
    /// limits.
    #[error("actuator {actuator} cannot hold the arm at rest at s = {s:.3} within its limit")]
    CannotHold {
        /// Path parameter.
        s: f64,
        /// The actuator (1-based, in `heavylift_model::io` order).
        actuator: usize,
    },
    /// The base actuators are near their singular geometry on the path.
    #[error("the base actuators are singular on the path at s = {0:.3}")]
    ActuatorSingular(f64),
}

/// One linear constraint `lo ≤ α·u + β·x + γ ≤ hi` of a grid stage.
#[derive(Clone, Copy, Debug)]
struct Row {
    alpha: f64,
    beta: f64,
    gamma: f64,
    lo: f64,
    hi: f64,
}

/// The constraints of one stage.
#[derive(Clone, Debug)]
struct Stage {
    rows: Vec<Row>,
    /// Speed bound on x = ṡ².
    x_max: f64,
}

impl Stage {
    /// The feasible interval of `u` at `x` (None: empty).
    fn u_range(&self, x: f64) -> Option<(f64, f64)> {
        if !(0.0..=self.x_max * (1.0 + 1e-12)).contains(&x) {
            return None;
        }
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for r in &self.rows {
            let rest = r.beta * x + r.gamma;
            if r.alpha.abs() < 1e-12 {
                if rest < r.lo - 1e-9 * r.hi.abs().max(1.0)
                    || rest > r.hi + 1e-9 * r.hi.abs().max(1.0)
                {
                    return None;
                }
                continue;
            }
            let (a, b) = ((r.lo - rest) / r.alpha, (r.hi - rest) / r.alpha);
            let (a, b) = if r.alpha > 0.0 { (a, b) } else { (b, a) };
            lo = lo.max(a);
            hi = hi.min(b);
        }
        (lo <= hi).then_some((lo, hi))
    }

    /// The largest `x` in `[0, cap]` with `pred(x)` true, assuming the true set is an
    /// interval containing 0 (convexity); `None` if `pred(0)` is false.
    fn largest(&self, cap: f64, pred: impl Fn(f64) -> bool) -> Option<f64> {
        let cap = cap.min(self.x_max);
        if !pred(0.0) {
            return None;
        }
        if pred(cap) {
            return Some(cap);
        }
        let (mut a, mut b) = (0.0, cap);
        for _ in 0..80 {
            let m = 0.5 * (a + b);
            if pred(m) {
                a = m;
            } else {
                b = m;
            }
        }
        Some(a)
    }
}

/// A planned move: the path and its time parameterisation on a grid.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    q0: [f64; MAX_JOINTS],
    dq: [f64; MAX_JOINTS],
    n: usize,
    /// Grid of s (N+1 points, 0..=1).
    s: Vec<f64>,
    /// Path speed ṡ at each grid point.
    sd: Vec<f64>,
    /// Path acceleration over each interval (N).
    u: Vec<f64>,
    /// Time at each grid point.
    t: Vec<f64>,
    /// Largest path deceleration the acceleration limits allow (for stops), 1/s².
    stop_decel: f64,
    /// Limit scale λ of the profile (1 for time-optimal).
    scale: f64,
    /// Predicted peaks.
    peaks: PlanPeaks,
}

/// Predicted peak loads of a plan, as fractions of the limits (1 = at the limit).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanPeaks {
    /// Peak |q̇ᵢ| over the joint's velocity limit, per joint.
    pub speed: [f64; MAX_JOINTS],
    /// Peak |q̈ᵢ| over the acceleration limit, per joint.
    pub acceleration: [f64; MAX_JOINTS],
    /// Peak |load| over the actuator's rating (not the effort fraction), per actuator.
    pub effort: [f64; MAX_JOINTS],
    /// The losses `∫ Σ (τ/τ_max)² dt`, s.
    pub losses_s: f64,
}

/// Sampled plan state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanSample {
    /// Path parameter.
    pub s: f64,
    /// Path speed, 1/s.
    pub sd: f64,
    /// Path acceleration, 1/s².
    pub sdd: f64,
}

impl Trajectory {
    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.t.last().copied().unwrap_or(0.0)
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.n
    }

    /// The start configuration.
    pub fn start(&self) -> &[f64] {
        &self.q0[..self.n]
    }

    /// The joint displacement Δq (goal − start).
    pub fn displacement(&self) -> &[f64] {
        &self.dq[..self.n]
    }

    /// The limit scale of the chosen profile (1: time-optimal; < 1: the power objective's).
    pub fn limit_scale(&self) -> f64 {
        self.scale
    }

    /// The predicted peaks.
    pub fn peaks(&self) -> &PlanPeaks {
        &self.peaks
    }

    /// The largest path deceleration the acceleration limits allow, 1/s².
    pub fn stop_deceleration(&self) -> f64 {
        self.stop_decel
    }

    /// The path state at time `t` (s; clamped to the plan). Allocation-free; a binary search.
    pub fn sample(&self, t: f64) -> PlanSample {
        let tt = if t.is_finite() { t } else { 0.0 };
        let last = self.t.len().saturating_sub(1);
        if tt >= self.t[last] {
            return PlanSample {
                s: 1.0,
                sd: 0.0,
                sdd: 0.0,
            };
        }
        if tt <= 0.0 {
            return PlanSample {
                s: 0.0,
                sd: 0.0,
                sdd: self.u.first().copied().unwrap_or(0.0),
            };
        }
        let i = match self.t.binary_search_by(|v| v.total_cmp(&tt)) {
            Ok(i) => i.min(last - 1),
            Err(i) => i.saturating_sub(1).min(last - 1),
        };
        let tau = tt - self.t[i];
        let u = self.u[i];
        PlanSample {
            s: (self.s[i] + self.sd[i] * tau + 0.5 * u * tau * tau).clamp(0.0, 1.0),
            sd: (self.sd[i] + u * tau).max(0.0),
            sdd: u,
        }
    }

    /// Joint positions at path parameter `s` into `q` (first `dof` entries).
    pub fn q_at(&self, s: f64, q: &mut [f64]) {
        for (j, v) in q.iter_mut().enumerate().take(self.n) {
            *v = self.q0[j] + s * self.dq[j];
        }
    }
}

/// Actuator loads (in `heavylift_model::io` order) of joint torques `tau` at `q`; linear in
/// `tau` at a given `q`.
fn actuator_loads(
    actuation: &ActuationConfig,
    base: Option<&BaseActuators>,
    q: &[f64],
    tau: &[f64],
    out: &mut [f64],
) -> Result<(), ()> {
    out[..tau.len()].copy_from_slice(tau);
    if let (ActuationConfig::HeavyLift { .. }, Some(b)) = (actuation, base) {
        let f = b
            .forces_from_torques(q[0], q[1], [tau[0], tau[1]])
            .map_err(|_| ())?;
        out[0] = f[0];
        out[1] = f[1];
        // Joint 3's linear actuator pushes the prismatic joint directly: force = τ3.
    }
    Ok(())
}

/// The per-stage constraints and the rated loads (for peaks and losses).
struct PathModel {
    stages: Vec<Stage>,
    /// Per grid point, per actuator: (a, b, g) of the load and its rating.
    loads: Vec<Vec<(f64, f64, f64, f64)>>,
}

fn path_model(
    model: &Model,
    actuation: &ActuationConfig,
    q0: &[f64],
    dq: &[f64],
    limits: &TransportLimits,
    scale: f64,
    n_grid: usize,
) -> Result<PathModel, PlanError> {
    let n = model.dof();
    let base = match actuation {
        ActuationConfig::HeavyLift { base, .. } => {
            Some(BaseActuators::new(*base).map_err(PlanError::Param)?)
        }
        ActuationConfig::Direct => None,
    };
    let mut data = Data::new(model);
    let zero = vec![0.0; n];
    let mut q = vec![0.0; n];
    let g = model.gravity;
    let none = Vector3::zeros();
    let (mut ta, mut tb, mut tg) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let (mut la, mut lb, mut lg) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let ratings: Vec<f64> = (0..n)
        .map(|k| match actuation {
            ActuationConfig::HeavyLift { .. } if k < 3 => limits.linear_actuator_force_n,
            _ => model.joints[k].effort_limit,
        })
        .collect();
    let mut stages = Vec::with_capacity(n_grid + 1);
    let mut loads = Vec::with_capacity(n_grid + 1);
    // Speed bound.
    let mut x_vel = f64::INFINITY;
    for j in 0..n {
        if dq[j].abs() > 1e-12 {
            let v = limits.velocity_fraction * scale * model.joints[j].velocity_limit;
            x_vel = x_vel.min((v / dq[j].abs()).powi(2));
        }
    }
    for i in 0..=n_grid {
        let s = i as f64 / n_grid as f64;
        for j in 0..n {
            q[j] = q0[j] + s * dq[j];
        }
        let dim = |e: heavylift_model::DimensionError| {
            PlanError::Param(ParamError::new("start", e.to_string()))
        };
        rnea(model, &mut data, &q, &zero, dq, &none).map_err(dim)?;
        ta.copy_from_slice(data.tau.as_slice());
        rnea(model, &mut data, &q, dq, &zero, &none).map_err(dim)?;
        tb.copy_from_slice(data.tau.as_slice());
        rnea(model, &mut data, &q, &zero, &zero, &g).map_err(dim)?;
        tg.copy_from_slice(data.tau.as_slice());
        let sing = |_| PlanError::ActuatorSingular(s);
        actuator_loads(actuation, base.as_ref(), &q, &ta, &mut la).map_err(sing)?;
        actuator_loads(actuation, base.as_ref(), &q, &tb, &mut lb).map_err(sing)?;
        actuator_loads(actuation, base.as_ref(), &q, &tg, &mut lg).map_err(sing)?;
        let mut rows = Vec::with_capacity(2 * n);
        let mut point = Vec::with_capacity(n);
        for k in 0..n {
            let lim = limits.effort_fraction * ratings[k];
            if lg[k].abs() > lim {
                return Err(PlanError::CannotHold { s, actuator: k + 1 });
            }
            rows.push(Row {
                alpha: la[k],
                beta: lb[k],
                gamma: lg[k],
                lo: -lim,
                hi: lim,
            });
            point.push((la[k], lb[k], lg[k], ratings[k]));
        }
        // Joint accelerations q̈ = Δq·u (straight path: q'' = 0).
        for j in 0..n {
            if dq[j].abs() > 1e-12 {
                let a = limits.acceleration[j] * scale * scale;
                rows.push(Row {
                    alpha: dq[j],
                    beta: 0.0,
                    gamma: 0.0,
                    lo: -a,
                    hi: a,
                });
            }
        }
        stages.push(Stage { rows, x_max: x_vel });
        loads.push(point);
    }
    Ok(PathModel { stages, loads })
}

/// The time-optimal profile of a path model: (ṡ at grid points, u per interval).
fn reachability(pm: &PathModel, ds: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let n = pm.stages.len() - 1;
    // Backward: controllable upper bounds K.
    let mut k = vec![0.0; n + 1];
    for i in (0..n).rev() {
        let st = &pm.stages[i];
        let next = k[i + 1];
        k[i] = st.largest(st.x_max, |x| match st.u_range(x) {
            Some((lo, hi)) => {
                x + 2.0 * ds * lo <= next * (1.0 + 1e-12) + 1e-15 && x + 2.0 * ds * hi >= 0.0
            }
            None => false,
        })?;
    }
    // Forward: accelerate as hard as allowed, staying controllable.
    let mut x = vec![0.0; n + 1];
    let mut u = vec![0.0; n];
    for i in 0..n {
        let (lo, hi) = pm.stages[i].u_range(x[i]).unwrap_or((0.0, 0.0));
        let target = (x[i] + 2.0 * ds * hi).min(k[i + 1]);
        let floor = (x[i] + 2.0 * ds * lo).max(0.0);
        x[i + 1] = target.max(floor).max(0.0);
        u[i] = (x[i + 1] - x[i]) / (2.0 * ds);
    }
    x[n] = 0.0;
    u[n - 1] = (x[n] - x[n - 1]) / (2.0 * ds);
    Some((x.iter().map(|v| v.max(0.0).sqrt()).collect(), u))
}

fn build(
    model: &Model,
    actuation: &ActuationConfig,
    q0: &[f64],
    dq: &[f64],
    params: &PlanParams,
    scale: f64,
) -> Result<Trajectory, PlanError> {
    let n = model.dof();
    let ng = params.grid_intervals;
    let ds = 1.0 / ng as f64;
    let pm = path_model(model, actuation, q0, dq, &params.limits, scale, ng)?;
    let (sd, u) = reachability(&pm, ds).ok_or(PlanError::CannotHold {
        s: 0.0,
        actuator: 0,
    })?;
    let s: Vec<f64> = (0..=ng).map(|i| i as f64 * ds).collect();
    let mut t = vec![0.0; ng + 1];
    for i in 0..ng {
        let v = sd[i] + sd[i + 1];
        let dt = if v > 1e-12 {
            2.0 * ds / v
        } else if u[i].abs() > 1e-15 {
            (2.0 * ds / u[i].abs()).sqrt()
        } else {
            0.0
        };
        t[i + 1] = t[i] + dt;
    }
    // Peaks and losses.
    let mut peaks = PlanPeaks::default();
    for i in 0..=ng {
        let x = sd[i] * sd[i];
        let ui = u[i.min(ng - 1)];
        for j in 0..n {
            let v = model.joints[j].velocity_limit;
            peaks.speed[j] = peaks.speed[j].max(sd[i] * dq[j].abs() / v);
            peaks.acceleration[j] =
                peaks.acceleration[j].max(ui.abs() * dq[j].abs() / params.limits.acceleration[j]);
        }
        for (k, (a, b, g, r)) in pm.loads[i].iter().enumerate() {
            // Both sides of a grid point's acceleration switch.
            let u_prev = if i > 0 { u[i - 1] } else { ui };
            let l = (a * ui + b * x + g)
                .abs()
                .max((a * u_prev + b * x + g).abs());
            peaks.effort[k] = peaks.effort[k].max(l / r);
        }
    }
    for i in 0..ng {
        let dt = t[i + 1] - t[i];
        let x = 0.5 * (sd[i] * sd[i] + sd[i + 1] * sd[i + 1]);
        let mut p = 0.0;
        for ((a, b, g, r), (a2, b2, g2, _)) in pm.loads[i].iter().zip(&pm.loads[i + 1]) {
            let l = 0.5 * ((a + a2) * u[i] + (b + b2) * x + (g + g2));
            p += (l / r).powi(2);
        }
        peaks.losses_s += p * dt;
    }
    let mut stop = f64::INFINITY;
    for j in 0..n {
        if dq[j].abs() > 1e-12 {
            stop = stop.min(params.limits.acceleration[j] / dq[j].abs());
        }
    }
    let mut q0a = [0.0; MAX_JOINTS];
    let mut dqa = [0.0; MAX_JOINTS];
    q0a[..n].copy_from_slice(q0);
    dqa[..n].copy_from_slice(dq);
    Ok(Trajectory {
        q0: q0a,
        dq: dqa,
        n,
        s,
        sd,
        u,
        t,
        stop_decel: if stop.is_finite() { stop } else { 1.0 },
        scale,
        peaks,
    })
}

/// Plans a move from `start` to `goal` (joint configurations of `model`, the controller's
/// own model with its payload) for the actuation `actuation` (module doc). Not real-time.
pub fn plan_transport(
    model: &Model,
    actuation: &ActuationConfig,
    start: &[f64],
    goal: &[f64],
    params: &PlanParams,
) -> Result<Trajectory, PlanError> {
    params.validate()?;
    let n = model.dof();
    if n > MAX_JOINTS || start.len() != n || goal.len() != n {
        return Err(PlanError::Param(ParamError::new(
            "start/goal",
            format!("need {n} joints (at most {MAX_JOINTS})"),
        )));
    }
    let m = params.limits.position_margin;
    for (which, q) in [("start", start), ("goal", goal)] {
        for (j, (v, jt)) in q.iter().zip(&model.joints).enumerate() {
            if !(v.is_finite() && *v >= jt.lower + m && *v <= jt.upper - m) {
                return Err(PlanError::OutsideLimits {
                    which,
                    joint: j + 1,
                });
            }
        }
    }
    let dq: Vec<f64> = goal.iter().zip(start).map(|(g, s)| g - s).collect();
    if dq.iter().all(|d| d.abs() < 1e-12) {
        return build(model, actuation, start, &dq, params, 1.0);
    }
    match params.objective {
        Objective::Time => build(model, actuation, start, &dq, params, 1.0),
        Objective::Power => {
            // Golden-section search of the losses over the limit scale.
            let phi = 0.5 * (5f64.sqrt() - 1.0);
            let (mut a, mut b) = (params.power_scale_min, 1.0);
            let cost = |l: f64| -> Result<(f64, Trajectory), PlanError> {
                let t = build(model, actuation, start, &dq, params, l)?;
                Ok((t.peaks.losses_s, t))
            };
            let mut c = b - phi * (b - a);
            let mut d = a + phi * (b - a);
            let (mut fc, mut tc) = cost(c)?;
            let (mut fd, mut td) = cost(d)?;
            for _ in 0..30 {
                if fc < fd {
                    b = d;
                    d = c;
                    fd = fc;
                    td = tc;
                    c = b - phi * (b - a);
                    (fc, tc) = cost(c)?;
                } else {
                    a = c;
                    c = d;
                    fc = fd;
                    tc = td;
                    d = a + phi * (b - a);
                    (fd, td) = cost(d)?;
                }
                if b - a < 1e-3 {
                    break;
                }
            }
            // The fast end itself (golden section only samples the interior).
            let (f1, t1) = cost(1.0)?;
            let (fb, tb) = if fc < fd { (fc, tc) } else { (fd, td) };
            Ok(if f1 <= fb { t1 } else { tb })
        }
    }
}

/// Why a move stopped before its end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    /// The operator pushed the force handle above the threshold.
    HandlePush,
    /// The dead-man input was released.
    DeadManReleased,
    /// An emergency stop was pressed.
    EmergencyStop,
    /// The measured joints left the plan by more than the allowed deviation.
    Deviation,
    /// The controller reported a fault.
    ControllerFault,
    /// The handle reading or the joint positions were not finite.
    SensorInvalid,
}

/// The executor's state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "state")]
pub enum TransportState {
    /// Not started.
    #[default]
    Idle,
    /// Moving along the plan.
    Moving,
    /// Decelerating on the path after an intervention.
    Stopping {
        /// Why.
        reason: StopReason,
    },
    /// Stopped after an intervention; control is back with the operator.
    Stopped {
        /// Why.
        reason: StopReason,
    },
    /// The move reached its goal; control is back with the operator.
    Done,
}

/// Settings of the [`TransportExecutor`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WatchdogParams {
    /// Handle force (magnitude, against the reading at the start) that stops the move, N.
    /// > 0. Default 50 N (a deliberate push; the handle carries no load in position mode).
    pub push_threshold_n: f64,
    /// The push must last this long, s. ≥ 0. Default 0.02 (debounces a sensor spike).
    pub push_debounce_s: f64,
    /// Largest |q − q_plan| of any joint before the move stops, rad (m prismatic): a
    /// collision or a stall. > 0. Default 0.25: above the lag of a joint whose friction
    /// observer is still learning (joint 6's Table 24 friction against Table 11's K_P = 1470
    /// N·m/rad lags the plan by up to ~0.15 rad at the start of a move).
    pub max_deviation: f64,
    /// Stop deceleration as a fraction of the largest the acceleration limits allow. Range
    /// (0, 1]. Default 1.
    pub stop_deceleration_fraction: f64,
    /// Gain of the correction `k·(q_plan − q_des)` added to the planned rates, 1/s. ≥ 0.
    /// Default 5.
    pub correction_gain_per_s: f64,
}

impl Default for WatchdogParams {
    fn default() -> Self {
        Self {
            push_threshold_n: 50.0,
            push_debounce_s: 0.02,
            max_deviation: 0.25,
            stop_deceleration_fraction: 1.0,
            correction_gain_per_s: 5.0,
        }
    }
}

impl WatchdogParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        positive("push_threshold_n", self.push_threshold_n)?;
        positive("max_deviation", self.max_deviation)?;
        fraction(
            "stop_deceleration_fraction",
            self.stop_deceleration_fraction,
        )?;
        for (n, v) in [
            ("push_debounce_s", self.push_debounce_s),
            ("correction_gain_per_s", self.correction_gain_per_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ParamError::new(n, "must be finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// The operator's watchdog inputs for one sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WatchInput {
    /// The dead-man (enabling) input is held. Releasing it stops the move.
    pub deadman: bool,
    /// The emergency stop is pressed.
    pub emergency_stop: bool,
}

impl Default for WatchInput {
    fn default() -> Self {
        Self {
            deadman: true,
            emergency_stop: false,
        }
    }
}

/// Plays a [`Trajectory`] under the operator's watch (module doc). `update` allocates nothing
/// and never panics.
#[derive(Clone, Debug)]
pub struct TransportExecutor {
    plan: Trajectory,
    params: WatchdogParams,
    state: TransportState,
    t0: f64,
    /// Path state (own integration once stopping).
    s: f64,
    sd: f64,
    handle_ref: Vector3<f64>,
    push_time: f64,
    stop_started_s: f64,
    stop_s: f64,
    q_plan: [f64; MAX_JOINTS],
}

impl TransportExecutor {
    /// An idle executor of `plan`.
    pub fn new(plan: Trajectory, params: WatchdogParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            plan,
            params,
            state: TransportState::Idle,
            t0: 0.0,
            s: 0.0,
            sd: 0.0,
            handle_ref: Vector3::zeros(),
            push_time: 0.0,
            stop_started_s: f64::NAN,
            stop_s: f64::NAN,
            q_plan: [0.0; MAX_JOINTS],
        })
    }

    /// The plan.
    pub fn plan(&self) -> &Trajectory {
        &self.plan
    }

    /// The state.
    pub fn state(&self) -> TransportState {
        self.state
    }

    /// Whether the executor drives the joystick (moving or stopping); false: the operator's
    /// joystick has control.
    pub fn has_control(&self) -> bool {
        matches!(
            self.state,
            TransportState::Moving | TransportState::Stopping { .. }
        )
    }

    /// Path parameter now (0 start, 1 goal).
    pub fn path_position(&self) -> f64 {
        self.s
    }

    /// Time (the `update` clock) at which the last stop began (NaN: none).
    pub fn stop_started_s(&self) -> f64 {
        self.stop_started_s
    }

    /// Path parameter at which the last stop began (NaN: none).
    pub fn stop_started_at(&self) -> f64 {
        self.stop_s
    }

    /// The planned joint positions of the current path state.
    pub fn q_plan(&self) -> &[f64] {
        &self.q_plan[..self.plan.n]
    }

    /// Starts the move at time `t` (s); the handle's current reading is the push reference.
    /// Only from `Idle`; returns whether it started.
    pub fn start(&mut self, t: f64, m: &Measurements) -> bool {
        if self.state != TransportState::Idle || !t.is_finite() {
            return false;
        }
        self.t0 = t;
        self.s = 0.0;
        self.sd = 0.0;
        self.push_time = 0.0;
        self.handle_ref = if m.handle_wrench.force.iter().all(|v| v.is_finite()) {
            m.handle_wrench.force
        } else {
            Vector3::zeros()
        };
        self.state = TransportState::Moving;
        true
    }

    fn begin_stop(&mut self, t: f64, reason: StopReason) {
        self.stop_started_s = t;
        self.stop_s = self.s;
        self.state = if self.sd > 0.0 {
            TransportState::Stopping { reason }
        } else {
            TransportState::Stopped { reason }
        };
    }

    /// One sample at time `t` (s), period `dt` (s): the measurements (handle force and
    /// joints), the watchdog inputs, the controller's `q_des` and whether it reports a
    /// fault. Returns the joystick to command (`Joystick::None` once control is back with
    /// the operator).
    pub fn update(
        &mut self,
        t: f64,
        dt: f64,
        m: &Measurements,
        watch: &WatchInput,
        q_des: &[f64],
        controller_fault: bool,
    ) -> Joystick {
        let n = self.plan.n;
        if !self.has_control() {
            return Joystick::None;
        }
        let dt_ok = dt.is_finite() && dt > 0.0;
        // Watchdog.
        if matches!(self.state, TransportState::Moving) {
            let f = m.handle_wrench.force - self.handle_ref;
            let finite = f.iter().all(|v| v.is_finite());
            let pushed = finite && f.norm() > self.params.push_threshold_n;
            self.push_time = if pushed && dt_ok {
                self.push_time + dt
            } else {
                0.0
            };
            let mut dev: f64 = 0.0;
            let mut q_ok = m.q.len() >= n;
            for j in 0..n.min(m.q.len()) {
                let d = m.q[j] - self.q_plan[j];
                q_ok &= d.is_finite();
                dev = dev.max(d.abs());
            }
            let reason = if controller_fault {
                Some(StopReason::ControllerFault)
            } else if !(finite && q_ok) {
                Some(StopReason::SensorInvalid)
            } else if watch.emergency_stop {
                Some(StopReason::EmergencyStop)
            } else if !watch.deadman {
                Some(StopReason::DeadManReleased)
            } else if pushed && self.push_time >= self.params.push_debounce_s {
                Some(StopReason::HandlePush)
            } else if dev > self.params.max_deviation && self.s > 0.0 {
                Some(StopReason::Deviation)
            } else {
                None
            };
            if let Some(r) = reason {
                self.begin_stop(t, r);
            }
        }
        // Path state.
        match self.state {
            TransportState::Moving => {
                let p = self.plan.sample(t - self.t0);
                self.s = p.s;
                self.sd = p.sd;
                if t - self.t0 >= self.plan.duration_s() {
                    self.s = 1.0;
                    self.sd = 0.0;
                    self.state = TransportState::Done;
                }
            }
            TransportState::Stopping { reason } => {
                let d = self.plan.stop_decel * self.params.stop_deceleration_fraction;
                if dt_ok {
                    let sd_new = (self.sd - d * dt).max(0.0);
                    self.s = (self.s + 0.5 * (self.sd + sd_new) * dt).min(1.0);
                    self.sd = sd_new;
                }
                if self.sd <= 0.0 {
                    self.state = TransportState::Stopped { reason };
                }
            }
            _ => {}
        }
        self.plan.q_at(self.s, &mut self.q_plan);
        if !self.has_control() {
            return Joystick::None;
        }
        let mut rates = [0.0; MAX_JOINTS];
        let k = self.params.correction_gain_per_s;
        for j in 0..n {
            let corr = q_des
                .get(j)
                .map(|qd| k * (self.q_plan[j] - qd))
                .unwrap_or(0.0);
            let r = self.sd * self.plan.dq[j] + if corr.is_finite() { corr } else { 0.0 };
            rates[j] = r;
        }
        Joystick::Joint(rates)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heavylift_model::builtin;

    fn light() -> Model {
        builtin("heavy-lift-light").unwrap()
    }

    const START: [f64; 6] = [0.0, -1.047, 1.05, 1.047, std::f64::consts::FRAC_PI_6, 0.0];
    const GOAL: [f64; 6] = [0.3, -0.9, 1.1, 1.2, 0.35, 3.1];

    #[test]
    fn a_pure_speed_and_acceleration_limited_move_is_a_trapezoid() {
        // Direct actuation and generous efforts: only joint 6's speed and acceleration bind;
        // the time-optimal profile is a trapezoid of known duration.
        let model = light();
        let goal = [START[0], START[1], START[2], START[3], START[4], 3.0];
        let params = PlanParams {
            limits: TransportLimits {
                effort_fraction: 1.0,
                ..TransportLimits::default()
            },
            grid_intervals: 2000,
            ..PlanParams::default()
        };
        let plan =
            plan_transport(&model, &ActuationConfig::Direct, &START, &goal, &params).unwrap();
        let (d, v, a) = (3.0, 0.8 * 0.5, params.limits.acceleration[5]);
        let expect = d / v + v / a;
        assert!(
            (plan.duration_s() - expect).abs() < 0.01 * expect,
            "{} vs {expect}",
            plan.duration_s()
        );
        let pk = plan.peaks();
        assert!((pk.speed[5] - 0.8).abs() < 1e-3, "{:?}", pk.speed);
        assert!(pk.acceleration[5] <= 1.0 + 1e-6);
        // Sampling: starts and ends at rest, s monotone.
        let mut last = -1.0;
        for k in 0..=200 {
            let p = plan.sample(plan.duration_s() * k as f64 / 200.0);
            assert!(p.s >= last - 1e-12);
            last = p.s;
        }
        assert_eq!(plan.sample(0.0).sd, 0.0);
        assert_eq!(plan.sample(plan.duration_s()).s, 1.0);
    }

    #[test]
    fn every_limit_holds_along_the_plan() {
        let model = light();
        let act = ActuationConfig::heavy_lift();
        let params = PlanParams::default();
        let plan = plan_transport(&model, &act, &START, &GOAL, &params).unwrap();
        let pk = plan.peaks();
        let l = &params.limits;
        for j in 0..6 {
            assert!(
                pk.speed[j] <= l.velocity_fraction + 1e-6,
                "{j}: {}",
                pk.speed[j]
            );
            assert!(
                pk.acceleration[j] <= 1.0 + 1e-6,
                "{j}: {}",
                pk.acceleration[j]
            );
            assert!(
                pk.effort[j] <= l.effort_fraction + 1e-6,
                "{j}: {}",
                pk.effort[j]
            );
        }
        // Some limit binds: the plan is not needlessly slow.
        let binding = (0..6)
            .any(|j| pk.speed[j] > l.velocity_fraction - 1e-3 || pk.acceleration[j] > 1.0 - 1e-3);
        assert!(binding, "{pk:?}");
        // Tighter accelerations never make it faster.
        let slow = PlanParams {
            limits: TransportLimits {
                acceleration: [0.05; 6],
                ..*l
            },
            ..params
        };
        let p2 = plan_transport(&model, &act, &START, &GOAL, &slow).unwrap();
        assert!(p2.duration_s() > plan.duration_s());
    }

    #[test]
    fn an_effort_limit_that_binds_slows_the_move() {
        // Without gravity and with joint 6's rating cut to 20 N·m, accelerating the payload's
        // roll (joint 6 inertia about 60 kg·m²) is torque-limited: the effort constraint
        // binds and the move takes the trapezoid of a = 20 N·m / I66.
        let mut model = light();
        model.gravity = Vector3::zeros();
        let goal = [START[0], START[1], START[2], START[3], START[4], 2.0];
        let free = PlanParams {
            limits: TransportLimits {
                acceleration: [10.0; 6],
                effort_fraction: 1.0,
                ..TransportLimits::default()
            },
            grid_intervals: 1000,
            ..PlanParams::default()
        };
        let fast = plan_transport(&model, &ActuationConfig::Direct, &START, &goal, &free).unwrap();
        let mut data = Data::new(&model);
        let dq = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        rnea(&model, &mut data, &START, &[0.0; 6], &dq, &Vector3::zeros()).unwrap();
        let i66 = data.tau[5];
        model.joints[5].effort_limit = 20.0;
        let tight = plan_transport(&model, &ActuationConfig::Direct, &START, &goal, &free).unwrap();
        let (v, a) = (0.8 * 0.5, 20.0 / i66);
        let expect = 2.0 / v + v / a;
        assert!(
            (tight.duration_s() - expect).abs() < 0.02 * expect
                && tight.duration_s() > 1.1 * fast.duration_s(),
            "{} vs {expect} (kinematic {})",
            tight.duration_s(),
            fast.duration_s()
        );
        assert!(tight.peaks().effort[5] <= 1.0 + 1e-6);
        assert!(
            tight.peaks().effort[5] > 0.99,
            "{}",
            tight.peaks().effort[5]
        );
        // With gravity, a rating below the holding torque cannot hold the payload: an error,
        // not a plan.
        model.gravity = Vector3::new(0.0, 0.0, -9.81);
        let mut hold: f64 = 0.0;
        for k in 0..=100 {
            let mut q = START;
            q[5] = START[5] + (goal[5] - START[5]) * k as f64 / 100.0;
            rnea(&model, &mut data, &q, &[0.0; 6], &[0.0; 6], &model.gravity).unwrap();
            hold = hold.max(data.tau[5].abs());
        }
        assert!(hold > 40.0, "{hold}");
        model.joints[5].effort_limit = 0.5 * hold;
        assert!(matches!(
            plan_transport(&model, &ActuationConfig::Direct, &START, &goal, &free),
            Err(PlanError::CannotHold { actuator: 6, .. })
        ));
    }

    #[test]
    fn power_objective_trades_time_for_losses() {
        let model = light();
        let act = ActuationConfig::heavy_lift();
        let time = plan_transport(&model, &act, &START, &GOAL, &PlanParams::default()).unwrap();
        let power = plan_transport(
            &model,
            &act,
            &START,
            &GOAL,
            &PlanParams {
                objective: Objective::Power,
                ..PlanParams::default()
            },
        )
        .unwrap();
        assert!(power.peaks().losses_s <= time.peaks().losses_s + 1e-12);
        assert!(power.limit_scale() <= 1.0);
        // The optimum is interior or at the fast end: compare with neighbours of its scale.
        for l in [
            power.limit_scale() * 0.8,
            (power.limit_scale() * 1.2).min(1.0),
        ] {
            let p = build(
                &model,
                &act,
                &START,
                &GOAL
                    .iter()
                    .zip(&START)
                    .map(|(g, s)| g - s)
                    .collect::<Vec<_>>(),
                &PlanParams::default(),
                l,
            )
            .unwrap();
            assert!(power.peaks().losses_s <= p.peaks().losses_s * (1.0 + 1e-3));
        }
    }

    #[test]
    fn bad_inputs_are_errors() {
        let model = light();
        let act = ActuationConfig::heavy_lift();
        let mut bad = GOAL;
        bad[4] = 3.0;
        assert!(matches!(
            plan_transport(&model, &act, &START, &bad, &PlanParams::default()),
            Err(PlanError::OutsideLimits {
                which: "goal",
                joint: 5
            })
        ));
        let mut p = PlanParams::default();
        p.limits.velocity_fraction = 0.0;
        assert!(plan_transport(&model, &act, &START, &GOAL, &p).is_err());
        assert!(plan_transport(&model, &act, &START[..5], &GOAL, &PlanParams::default()).is_err());
        let mut nan = START;
        nan[0] = f64::NAN;
        assert!(plan_transport(&model, &act, &nan, &GOAL, &PlanParams::default()).is_err());
    }

    fn executor() -> (TransportExecutor, Measurements) {
        let model = light();
        let plan = plan_transport(
            &model,
            &ActuationConfig::heavy_lift(),
            &START,
            &GOAL,
            &PlanParams::default(),
        )
        .unwrap();
        (
            TransportExecutor::new(plan, WatchdogParams::default()).unwrap(),
            Measurements::new(&model, 3),
        )
    }

    /// Runs the executor with a perfect follower (q = q_des = integrated joystick); `event`
    /// alters the inputs at each time. Returns the final q and the executor.
    fn play(
        ex: &mut TransportExecutor,
        m: &mut Measurements,
        t_end: f64,
        event: impl Fn(f64, &mut Measurements, &mut WatchInput),
    ) -> [f64; 6] {
        let dt = 1e-3;
        let mut q = START;
        for j in 0..6 {
            m.q[j] = q[j];
        }
        assert!(ex.start(0.0, m));
        let mut t = 0.0;
        while t < t_end {
            let mut w = WatchInput::default();
            event(t, m, &mut w);
            match ex.update(t, dt, m, &w, &q, false) {
                Joystick::Joint(r) => {
                    for j in 0..6 {
                        q[j] += r[j] * dt;
                    }
                }
                Joystick::None => {}
                Joystick::Cartesian(_) => panic!("joint rates expected"),
            }
            for j in 0..6 {
                m.q[j] = q[j];
            }
            t += dt;
        }
        q
    }

    #[test]
    fn a_watched_move_reaches_its_goal() {
        let (mut ex, mut m) = executor();
        let d = ex.plan().duration_s();
        let q = play(&mut ex, &mut m, d + 0.5, |_, _, _| {});
        assert_eq!(ex.state(), TransportState::Done);
        assert!(!ex.has_control());
        for j in 0..6 {
            assert!(
                (q[j] - GOAL[j]).abs() < 1e-3,
                "{j}: {} vs {}",
                q[j],
                GOAL[j]
            );
        }
    }

    #[test]
    fn each_intervention_stops_smoothly_on_the_path_and_hands_back() {
        for (reason, ev) in [
            (StopReason::HandlePush, 0usize),
            (StopReason::DeadManReleased, 1),
            (StopReason::EmergencyStop, 2),
        ] {
            let (mut ex, mut m) = executor();
            let d = ex.plan().duration_s();
            let at = 0.5 * d;
            let q = play(&mut ex, &mut m, d + 2.0, |t, m, w| {
                if t >= at {
                    match ev {
                        0 => m.handle_wrench.force = Vector3::new(0.0, 80.0, 0.0),
                        1 => w.deadman = false,
                        _ => w.emergency_stop = true,
                    }
                }
            });
            assert_eq!(ex.state(), TransportState::Stopped { reason });
            assert!(!ex.has_control());
            // Stopped on the path, short of the goal, after the intervention point.
            let s_stop = ex.path_position();
            let s_int = ex.stop_started_at();
            assert!(s_stop < 1.0 && s_stop >= s_int, "{s_stop} {s_int}");
            let mut on_path = [0.0; 6];
            ex.plan().q_at(s_stop, &mut on_path);
            for j in 0..6 {
                assert!((q[j] - on_path[j]).abs() < 1e-3);
            }
            // The stop distance is the constant-deceleration one: ṡ²/(2d).
            let p = ex.plan().sample(ex.stop_started_s());
            let expect = p.sd * p.sd / (2.0 * ex.plan().stop_deceleration());
            let push_delay = if ev == 0 { 0.02 * p.sd } else { 0.0 };
            assert!(
                ((s_stop - s_int) - expect).abs() < 0.01 * expect + push_delay + 1e-3,
                "{} vs {expect}",
                s_stop - s_int
            );
        }
    }

    #[test]
    fn a_short_spike_on_the_handle_does_not_stop_the_move() {
        let (mut ex, mut m) = executor();
        let d = ex.plan().duration_s();
        play(&mut ex, &mut m, d + 0.5, |t, m, _| {
            m.handle_wrench.force = if (2.0..2.01).contains(&t) {
                Vector3::new(500.0, 0.0, 0.0)
            } else {
                Vector3::zeros()
            };
        });
        assert_eq!(ex.state(), TransportState::Done);
    }

    #[test]
    fn a_deviation_or_a_fault_stops_the_move() {
        let (mut ex, mut m) = executor();
        let d = ex.plan().duration_s();
        play(&mut ex, &mut m, d, |t, m, _| {
            if t > 1.0 {
                m.q[1] += 0.3; // the arm is held back (a collision)
            }
        });
        assert_eq!(
            ex.state(),
            TransportState::Stopped {
                reason: StopReason::Deviation
            }
        );
        let (mut ex, mut m) = executor();
        m.q.copy_from_slice(&START);
        ex.start(0.0, &m);
        ex.update(0.0, 1e-3, &m, &WatchInput::default(), &START, false);
        ex.update(0.001, 1e-3, &m, &WatchInput::default(), &START, true);
        assert!(matches!(
            ex.state(),
            TransportState::Stopping {
                reason: StopReason::ControllerFault
            } | TransportState::Stopped {
                reason: StopReason::ControllerFault
            }
        ));
        // NaN inputs never give a non-finite command.
        let (mut ex, mut m) = executor();
        m.q.copy_from_slice(&START);
        ex.start(0.0, &m);
        m.handle_wrench.force.x = f64::NAN;
        let mut qd = START;
        qd[2] = f64::NAN;
        for k in 0..100 {
            if let Joystick::Joint(r) = ex.update(
                k as f64 * 1e-3,
                f64::NAN,
                &m,
                &WatchInput::default(),
                &qd,
                false,
            ) {
                assert!(r.iter().all(|v| v.is_finite()));
            }
        }
        assert!(!matches!(ex.state(), TransportState::Moving));
    }
}
