//! Sampled-data analysis of the Appendix A loops: what the thesis's continuous model leaves
//! out and a real controller has — the sampling at the control period with a zero-order
//! hold, the computation delay, the actuators' lag and torque loops, the sensor filters —
//! and so the admittance (and joint gain) at which the loop actually goes unstable.
//!
//! ## The sampled admittance loop
//! The continuous plant (a [`ContactPlant`]: the Figure 77 chain, or the one-axis model of the
//! simulated arm) is driven by one force per [`ActuatorGroup`]; a group's force is its held
//! command through a first-order lag (exact ZOH discretisation of both). At each sample `k`
//! the controller reads `X_R`, `V_R` (encoders: the robot side), the contact force `F_C` and
//! each group's load cell, and computes, exactly as the real-time controller does (the
//! admittance law of `heavylift-control`, its joint PID and Table 13 force loops):
//!
//! ```text
//! F_m   = filter(F_C)                                  (sensor filter biquads, if any)
//! v     = K_A·(r − F_m)                                (2.15: viscous admittance)
//! x_d  += T·v                                          (q_des += q̇_des·dt, before the PID)
//! τ_g   = K_P,g (x_d − X_R) + K_D,g v − K_ND,g V_R     (K_D on the reference, A.1; or on
//!                                                       the error: K_D,g (v − V_R))
//! u_g   = g_ff τ_g + K_P,t e_g + I_g,  I_g += K_I,t T e_g,  e_g = τ_g − F_meas,g   (Table 13)
//! ```
//!
//! and the command acts `delay_samples` samples later (0: measured and commanded in the same
//! instant, as the simulator runs the controller; 1 for a controller whose command leaves one
//! period after its measurement). Broken at the admittance gain, the loop is
//! `L(z) = K_A·P(z)`, `P` = the transfer from `v` to `F_m`; its margins
//! ([`crate::lti::margins`]) and critical gain give the admittance at which the sampled loop
//! goes unstable: `K_A,crit = K_A × critical gain`.
//!
//! Everything else of the robot is left out as in Appendix A: joint friction (it damps and
//! sticks, so a prediction from the linear loop is conservative where friction holds the
//! joints), the integral of the joint PID (off in insertion mode, 2.2.1), the coupling of
//! the axes.
//!
//! ## The sampled joint loop
//! (A.1) with the same blocks: `I q̈ = τ`, the PID `τ = K_P e + I + K_D q̇_des − K_ND q̇` sampled
//! with the ZOH, a lag and optional torque loop, the delay. Broken at the PID's output, the
//! loop's critical gain is the factor on all four gains at which the joint goes unstable.
//!
//! Written here on the crate's LTI core (no crate offers sampled-data loop analysis with
//! these blocks).

use nalgebra::{DMatrix, DVector, RowDVector};
use serde::{Deserialize, Serialize};

use crate::admittance::MechanicalParams;
use crate::error::{check_non_negative, check_positive, check_range, TuneError};
use crate::joints::PidGains;
use crate::lti::{margins, zoh, DiscreteSystem, MarginOptions, Margins};

/// One second-order section `y = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²) x` of a sensor
/// filter, as the controller runs it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Biquad {
    /// Numerator `b0, b1, b2`.
    pub b: [f64; 3],
    /// Denominator `a1, a2` (`a0 = 1`).
    pub a: [f64; 2],
}

impl Biquad {
    /// Checks the coefficients are finite and the section is stable (both poles inside the
    /// unit circle: `|a2| < 1`, `|a1| < 1 + a2`).
    pub fn validate(&self) -> Result<(), TuneError> {
        if self.b.iter().chain(&self.a).any(|v| !v.is_finite()) {
            return Err(TuneError::InvalidSystem(
                "sensor filter: non-finite coefficient".into(),
            ));
        }
        let [a1, a2] = self.a;
        if !(a2.abs() < 1.0 && a1.abs() < 1.0 + a2) {
            return Err(TuneError::InvalidSystem(format!(
                "sensor filter: unstable section (a1 = {a1}, a2 = {a2})"
            )));
        }
        Ok(())
    }

    /// DC gain `(b0 + b1 + b2)/(1 + a1 + a2)`.
    pub fn dc_gain(&self) -> f64 {
        (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1])
    }
}

/// The PI force loop of a linear actuator (Table 13; `heavylift-control` `torque_loop.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TorqueLoopGains {
    /// Proportional gain, N/N. Range [0, 1e3]. Table 13: 2.
    pub kp: f64,
    /// Integral gain, 1/s. Range [0, 1e6]. Table 13: 100.
    pub ki: f64,
    /// Feed-forward gain on the desired force. Range [0, 1]. Default 0 (pure PI, 2.2.3.1).
    pub feedforward: f64,
}

impl TorqueLoopGains {
    /// Table 13 (K_P = 2, K_I = 100 1/s, no feed-forward).
    pub fn table13() -> Self {
        Self {
            kp: 2.0,
            ki: 100.0,
            feedforward: 0.0,
        }
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_range("torque_loop.kp", self.kp, 0.0, 1e3)?;
        check_range("torque_loop.ki", self.ki, 0.0, 1e6)?;
        check_range("torque_loop.feedforward", self.feedforward, 0.0, 1.0)
    }
}

/// Actuators that share their dynamics, with the part of the loop gains they produce.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ActuatorGroup {
    /// The endpoint gains this group's actuators produce along the analysed axis. `ki` is
    /// ignored by the admittance loop (insertion mode).
    pub gains: PidGains,
    /// First-order lag of the actuator force, s. Range [0, 1]. 0: ideal.
    pub lag_s: f64,
    /// The load-cell force loop, if the group has one.
    pub torque_loop: Option<TorqueLoopGains>,
}

impl ActuatorGroup {
    /// One ideal actuator with these gains.
    pub fn ideal(gains: PidGains) -> Self {
        Self {
            gains,
            lag_s: 0.0,
            torque_loop: None,
        }
    }

    /// Checks ranges (the gains may be all zero: a group can carry only some of them).
    pub fn validate(&self) -> Result<(), TuneError> {
        check_non_negative("group.gains.kp", self.gains.kp)?;
        check_non_negative("group.gains.ki", self.gains.ki)?;
        check_non_negative("group.gains.kd", self.gains.kd)?;
        check_non_negative("group.gains.knd", self.gains.knd)?;
        check_range("group.lag_s", self.lag_s, 0.0, 1.0)?;
        if let Some(t) = &self.torque_loop {
            t.validate()?;
        }
        Ok(())
    }
}

/// What the derivative gain acts on (as `heavylift-control`'s `DerivativeMode`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DerivativeOn {
    /// `K_D·v` (the desired velocity): (A.1) and the controller's default.
    #[default]
    Reference,
    /// `K_D·(v − V_R)`: the textbook PID, and the printed (A.6) of the admittance model.
    Error,
}

/// The sampled controller's timing and filters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampledLoopParams {
    /// Control period, s. Range (0, 1]. Default 1e-3 (3.1: 1 kHz).
    pub period_s: f64,
    /// Computation delay, whole samples. Range 0..=100. Default 0 (the simulator's: read,
    /// compute and write in the same instant).
    pub delay_samples: usize,
    /// Sections of the filter on the contact force, applied in order (empty: none).
    pub sensor_filter: Vec<Biquad>,
    /// What K_D acts on. Default on the reference.
    pub derivative: DerivativeOn,
    /// Margin and critical-gain search options.
    pub margins: MarginOptions,
}

impl Default for SampledLoopParams {
    fn default() -> Self {
        Self {
            period_s: 1e-3,
            delay_samples: 0,
            sensor_filter: Vec::new(),
            derivative: DerivativeOn::Reference,
            margins: MarginOptions::default(),
        }
    }
}

impl SampledLoopParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_range("period_s", self.period_s, 1e-9, 1.0)?;
        check_range("delay_samples", self.delay_samples as f64, 0.0, 100.0)?;
        for s in &self.sensor_filter {
            s.validate()?;
        }
        self.margins.validate()
    }
}

/// The continuous contact plant: force on the robot in, robot position and velocity and the
/// sensed contact force out (`F_C = c_force·x + d_force·F`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactPlant {
    /// State matrix.
    pub a: DMatrix<f64>,
    /// Input vector of the force on the robot.
    pub b: DVector<f64>,
    /// Output row of the robot position `X_R` (what the encoders measure).
    pub c_position: RowDVector<f64>,
    /// Output row of the robot velocity `V_R`.
    pub c_velocity: RowDVector<f64>,
    /// Output row of the contact force `F_C`.
    pub c_force: RowDVector<f64>,
    /// Feedthrough of the applied force into `F_C` (a sensor reading an acceleration).
    pub d_force: f64,
}

impl ContactPlant {
    /// The Figure 77 chain (A.4)-(A.5) as given (its `robot_damping` is physical damping of
    /// the robot: for the sampled loop the controller's `K_ND` is in the controller, so use
    /// 0 unless the robot has damping of its own).
    pub fn from_mechanics(m: &MechanicalParams) -> Result<Self, TuneError> {
        m.validate()?;
        let (a, b) = m.state_matrices();
        Ok(Self {
            a,
            b,
            c_position: MechanicalParams::output_robot_position(),
            c_velocity: RowDVector::from_vec(vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0]),
            c_force: m.output_contact_force(),
            d_force: 0.0,
        })
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }
}

/// A linear expression of the loop's discrete state and its input.
#[derive(Clone, Debug)]
pub(crate) struct Expr {
    pub(crate) x: RowDVector<f64>,
    pub(crate) v: f64,
}

impl Expr {
    pub(crate) fn zero(n: usize) -> Self {
        Self {
            x: RowDVector::zeros(n),
            v: 0.0,
        }
    }
    pub(crate) fn state(n: usize, i: usize) -> Self {
        let mut e = Self::zero(n);
        e.x[i] = 1.0;
        e
    }
    pub(crate) fn input(n: usize) -> Self {
        Self {
            x: RowDVector::zeros(n),
            v: 1.0,
        }
    }
    pub(crate) fn rows(n: usize, offset: usize, row: &RowDVector<f64>) -> Self {
        let mut e = Self::zero(n);
        e.x.columns_mut(offset, row.len()).copy_from(row);
        e
    }
    pub(crate) fn add(&self, o: &Expr, k: f64) -> Expr {
        Expr {
            x: &self.x + &o.x * k,
            v: self.v + o.v * k,
        }
    }
    pub(crate) fn scale(&self, k: f64) -> Expr {
        Expr {
            x: &self.x * k,
            v: self.v * k,
        }
    }
}

/// State layout of a sampled loop.
struct Layout {
    n: usize,
    plant: usize,
    filter: usize,
    xd: usize,
    integ: Vec<Option<usize>>,
    delay: usize,
    prev: usize,
}

/// What drives the loop: the admittance's velocity `v` (admittance loop) or the PID's torque
/// (joint loop).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Break {
    Admittance,
    Joint,
}

/// Builds the sampled loop `P` (see the module documentation) for `plant` and `groups`.
fn build_loop(
    plant: &ContactPlant,
    groups: &[ActuatorGroup],
    p: &SampledLoopParams,
    brk: Break,
) -> Result<DiscreteSystem, TuneError> {
    p.validate()?;
    if groups.is_empty() {
        return Err(TuneError::InvalidSystem("no actuator group".into()));
    }
    for g in groups {
        g.validate()?;
    }
    let nm = plant.order();
    let ng = groups.len();
    let lag_idx: Vec<Option<usize>> = {
        let mut k = nm;
        groups
            .iter()
            .map(|g| {
                (g.lag_s > 0.0).then(|| {
                    k += 1;
                    k - 1
                })
            })
            .collect()
    };
    let nc = nm + lag_idx.iter().flatten().count();
    // continuous plant with the lags; inputs = group commands
    let mut ac = DMatrix::zeros(nc, nc);
    ac.view_mut((0, 0), (nm, nm)).copy_from(&plant.a);
    let mut bc = DMatrix::zeros(nc, ng);
    for (g, grp) in groups.iter().enumerate() {
        match lag_idx[g] {
            Some(i) => {
                ac.view_mut((0, i), (nm, 1)).copy_from(&plant.b);
                ac[(i, i)] = -1.0 / grp.lag_s;
                bc[(i, g)] = 1.0 / grp.lag_s;
            }
            None => bc.view_mut((0, g), (nm, 1)).copy_from(&plant.b),
        }
    }
    let (phi, gamma) = zoh(&ac, &bc, p.period_s)?;
    let nf = 2 * p.sensor_filter.len();
    let d = p.delay_samples;
    let mut l = Layout {
        n: 0,
        plant: 0,
        filter: nc,
        xd: nc + nf,
        integ: vec![None; ng],
        delay: 0,
        prev: 0,
    };
    let mut k = l.xd + 1;
    for (g, grp) in groups.iter().enumerate() {
        if grp.torque_loop.is_some() {
            l.integ[g] = Some(k);
            k += 1;
        }
    }
    l.delay = k;
    k += d * ng;
    l.prev = k;
    k += ng;
    l.n = k;
    let n = l.n;
    let t = p.period_s;
    let v = Expr::input(n);
    // measurements at sample k
    let x_r = Expr::rows(n, l.plant, &plant.c_position);
    let v_r = Expr::rows(n, l.plant, &plant.c_velocity);
    // the force applied just before the sample: lag states, or the held commands
    let mut applied = Expr::zero(n);
    let mut load_cell = Vec::with_capacity(ng);
    for g in 0..ng {
        let e = match lag_idx[g] {
            Some(i) => Expr::state(n, i),
            None => Expr::state(n, l.prev + g),
        };
        applied = applied.add(&e, 1.0);
        load_cell.push(e);
    }
    let f_c = Expr::rows(n, l.plant, &plant.c_force).add(&applied, plant.d_force);
    // the next state, one expression per state
    let mut next: Vec<Expr> = vec![Expr::zero(n); n];
    // sensor filter (direct form II transposed: y = b0 x + s1, s1' = (b1 − a1 b0) x − a1 s1
    // + s2, s2' = (b2 − a2 b0) x − a2 s1)
    let mut sig = f_c.clone();
    for (i, s) in p.sensor_filter.iter().enumerate() {
        let (s1, s2) = (l.filter + 2 * i, l.filter + 2 * i + 1);
        let [b0, b1, b2] = s.b;
        let [a1, a2] = s.a;
        let y = sig.scale(b0).add(&Expr::state(n, s1), 1.0);
        next[s1] = sig
            .scale(b1 - a1 * b0)
            .add(&Expr::state(n, s1), -a1)
            .add(&Expr::state(n, s2), 1.0);
        next[s2] = sig.scale(b2 - a2 * b0).add(&Expr::state(n, s1), -a2);
        sig = y;
    }
    let f_m = sig;
    // the controller's torque per group
    let (output, taus): (Expr, Vec<Expr>) = match brk {
        Break::Admittance => {
            let xd_now = Expr::state(n, l.xd).add(&v, t);
            next[l.xd] = xd_now.clone();
            let taus = groups
                .iter()
                .map(|grp| {
                    let gn = &grp.gains;
                    let mut tau = xd_now
                        .scale(gn.kp)
                        .add(&x_r, -gn.kp)
                        .add(&v_r, -gn.knd)
                        .add(&v, gn.kd);
                    if p.derivative == DerivativeOn::Error {
                        tau = tau.add(&v_r, -gn.kd);
                    }
                    tau
                })
                .collect();
            (f_m, taus)
        }
        Break::Joint => {
            // the PID's torque is the input; the output is the negated PID torque at unit
            // gains from the measurements: K_P q + K_ND q̇ − I, I' = I − K_I T q
            // (without K_I the integral state is left out: it would be a pole at z = 1)
            let gn = &groups[0].gains;
            let mut out = x_r.scale(gn.kp).add(&v_r, gn.knd);
            if gn.ki > 0.0 {
                let i_next = Expr::state(n, l.xd).add(&x_r, -gn.ki * t);
                next[l.xd] = i_next.clone();
                out = out.add(&i_next, -1.0);
            }
            (out, vec![v.clone(); ng])
        }
    };
    // torque loops, then the delay line
    let mut cmds = Vec::with_capacity(ng);
    for (g, grp) in groups.iter().enumerate() {
        let cmd = match (grp.torque_loop, l.integ[g]) {
            (Some(tl), Some(ii)) => {
                let err = taus[g].add(&load_cell[g], -1.0);
                let i_new = Expr::state(n, ii).add(&err, tl.ki * t);
                next[ii] = i_new.clone();
                taus[g]
                    .scale(tl.feedforward)
                    .add(&err, tl.kp)
                    .add(&i_new, 1.0)
            }
            _ => taus[g].clone(),
        };
        cmds.push(cmd);
    }
    let mut applied_now = Vec::with_capacity(ng);
    for (g, cmd) in cmds.iter().enumerate() {
        if d == 0 {
            applied_now.push(cmd.clone());
        } else {
            let tap = |j: usize| l.delay + j * ng + g;
            applied_now.push(Expr::state(n, tap(d - 1)));
            for j in (1..d).rev() {
                next[tap(j)] = Expr::state(n, tap(j - 1));
            }
            next[tap(0)] = cmd.clone();
        }
    }
    for g in 0..ng {
        next[l.prev + g] = applied_now[g].clone();
    }
    // plant: x' = Φ x + Γ u
    for r in 0..nc {
        let mut e = Expr::zero(n);
        for c in 0..nc {
            e.x[l.plant + c] = phi[(r, c)];
        }
        for (g, u) in applied_now.iter().enumerate() {
            e = e.add(u, gamma[(r, g)]);
        }
        next[r] = e;
    }
    if output.v != 0.0 {
        return Err(TuneError::InvalidSystem(
            "sampled loop with an algebraic loop (output depends on the input)".into(),
        ));
    }
    let mut a = DMatrix::zeros(n, n);
    let mut b = DVector::zeros(n);
    for (r, e) in next.iter().enumerate() {
        a.row_mut(r).copy_from(&e.x);
        b[r] = e.v;
    }
    DiscreteSystem::new(a, b, output.x, 0.0, t)
}

/// The sampled admittance loop per unit admittance: `P(z)` from the admittance velocity `v`
/// (m/s) to the (filtered) contact force `F_m` (N); `L = K_A·P`.
pub fn admittance_open_loop(
    plant: &ContactPlant,
    groups: &[ActuatorGroup],
    p: &SampledLoopParams,
) -> Result<DiscreteSystem, TuneError> {
    build_loop(plant, groups, p, Break::Admittance)
}

/// The sampled joint loop at unit gain factor: from the PID torque to the negated PID torque
/// (the controller's gains in `group.gains`, `inertia` kg·m² or kg).
pub fn joint_open_loop(
    inertia: f64,
    group: &ActuatorGroup,
    p: &SampledLoopParams,
) -> Result<DiscreteSystem, TuneError> {
    check_positive("inertia", inertia)?;
    let plant = ContactPlant {
        a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]),
        b: DVector::from_vec(vec![0.0, 1.0 / inertia]),
        c_position: RowDVector::from_vec(vec![1.0, 0.0]),
        c_velocity: RowDVector::from_vec(vec![0.0, 1.0]),
        c_force: RowDVector::from_vec(vec![0.0, 0.0]),
        d_force: 0.0,
    };
    let p = SampledLoopParams {
        sensor_filter: Vec::new(),
        ..p.clone()
    };
    build_loop(&plant, std::slice::from_ref(group), &p, Break::Joint)
}

/// Result of [`analyze_sampled_admittance`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampledAdmittance {
    /// The `K_A` analysed, m/s/N or rad/s/(N·m).
    pub admittance_gain: f64,
    /// Margins of `L = K_A·P` (gain margin as a factor on K_A).
    pub margins: Margins,
    /// The admittance at which the sampled loop goes unstable, `K_A × critical gain` (None:
    /// stable up to the search's `gain_max`).
    pub critical_admittance: Option<f64>,
    /// Frequency of the mode that goes unstable at the critical admittance, Hz (the angle
    /// of the closed loop's largest pole there, [`crate::lti::dominant_mode_hz`]; None when
    /// stable up to the search's `gain_max`): where the loop will oscillate.
    pub unstable_mode_hz: Option<f64>,
    /// Discrete states of the loop.
    pub order: usize,
}

/// Margins and the critical admittance of the sampled loop at `admittance_gain`.
pub fn analyze_sampled_admittance(
    plant: &ContactPlant,
    groups: &[ActuatorGroup],
    p: &SampledLoopParams,
    admittance_gain: f64,
) -> Result<SampledAdmittance, TuneError> {
    check_positive("admittance_gain", admittance_gain)?;
    let mut l = admittance_open_loop(plant, groups, p)?;
    let order = l.order();
    l.b *= admittance_gain;
    let m = margins(&l, &p.margins)?;
    let unstable_mode_hz = match m.critical_gain {
        Some(k) => crate::lti::dominant_mode_hz(&l, k)?,
        None => None,
    };
    Ok(SampledAdmittance {
        admittance_gain,
        critical_admittance: m.critical_gain.map(|k| k * admittance_gain),
        unstable_mode_hz,
        margins: m,
        order,
    })
}

/// Result of [`analyze_sampled_joint`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampledJoint {
    /// Margins of the loop at the given gains (gain margin as a factor on all four gains).
    pub margins: Margins,
    /// `K_P` at which the joint goes unstable with the other gains scaled alike (None:
    /// stable up to the search's `gain_max`).
    pub critical_kp: Option<f64>,
}

/// Margins and the critical gain of one sampled joint loop.
pub fn analyze_sampled_joint(
    inertia: f64,
    group: &ActuatorGroup,
    p: &SampledLoopParams,
) -> Result<SampledJoint, TuneError> {
    let l = joint_open_loop(inertia, group, p)?;
    let m = margins(&l, &p.margins)?;
    Ok(SampledJoint {
        critical_kp: m.critical_gain.map(|k| k * group.gains.kp),
        margins: m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::OpenLoop;
    use nalgebra::Complex;

    fn pd(kp: f64, knd: f64) -> PidGains {
        PidGains {
            kp,
            ki: 0.0,
            kd: 0.0,
            knd,
        }
    }

    #[test]
    fn sampled_pd_joint_matches_its_characteristic_polynomial() {
        // I q̈ = τ held over T, τ = −K_P q − K_ND q̇ sampled: the discrete closed loop is
        // x' = (Φ − Γ K) x with K = [K_P, K_ND]; the loop model must have these poles (plus
        // the integrator state at z = 1, unobservable with K_I = 0, dropped by scaling).
        let (inertia, t) = (2.0, 1e-3);
        let g = ActuatorGroup::ideal(pd(400.0, 40.0));
        let p = SampledLoopParams::default();
        let l = joint_open_loop(inertia, &g, &p).unwrap();
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0 / inertia]);
        let (phi, gamma) = zoh(&a, &b, t).unwrap();
        let k = RowDVector::from_vec(vec![400.0, 40.0]);
        let acl = &phi - &gamma * &k;
        let want = crate::lti::eigenvalues(&acl).unwrap();
        let got = crate::lti::eigenvalues(&l.closed_loop_matrix(1.0)).unwrap();
        for w in &want {
            let dmin = got
                .iter()
                .map(|z| (z - w).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(dmin < 1e-9, "{w} not in {got:?}");
        }
        // and its critical gain is where Φ − f·Γ K leaves the unit circle
        let m = analyze_sampled_joint(inertia, &g, &p).unwrap();
        let kc = m.margins.critical_gain.unwrap();
        let unstable = |f: f64| {
            crate::lti::eigenvalues(&(&phi - &gamma * &k * f))
                .unwrap()
                .iter()
                .any(|z| z.norm() >= 1.0)
        };
        assert!(!unstable(kc * 0.999) && unstable(kc * 1.001), "{kc}");
    }

    #[test]
    fn a_pid_joint_reports_its_high_gain_limit_not_its_low_gain_one() {
        // I s³ + K_ND s² + K_P s + K_I (K_D on the reference): Routh needs K_ND K_P > I K_I,
        // so scaled by f the loop is unstable below f = I K_I / (K_ND K_P) as well as at high
        // gain; the critical gain is the one above the nominal gains.
        let inertia = 2.0;
        let g = ActuatorGroup::ideal(PidGains {
            kp: 400.0,
            ki: 200.0,
            kd: 0.0,
            knd: 40.0,
        });
        let p = SampledLoopParams::default();
        let l = joint_open_loop(inertia, &g, &p).unwrap();
        let low = inertia * 200.0 / (40.0 * 400.0); // 0.025
        assert!(!l.closed_loop_stable(low * 0.5).unwrap());
        assert!(l.closed_loop_stable(low * 2.0).unwrap());
        let m = analyze_sampled_joint(inertia, &g, &p).unwrap();
        assert!(m.margins.stable);
        let kc = m.margins.critical_gain.unwrap();
        assert!(kc > 1.0, "{kc}");
        assert!(
            l.closed_loop_stable(kc * 0.999).unwrap() && !l.closed_loop_stable(kc * 1.001).unwrap()
        );
    }

    #[test]
    fn sampled_loop_response_tends_to_the_continuous_one_at_low_frequency() {
        // Admittance loop on the Adept chain with an ideal actuator: at ω ≪ π/T the sampled
        // loop equals the continuous K_A/s·PC·TF_FC with K_D on the error and B_R = K_ND.
        let m = MechanicalParams {
            robot_damping: 0.0,
            ..MechanicalParams::adept_payload1()
        };
        let g = PidGains {
            kp: 160.0,
            ki: 0.0,
            kd: 10.0,
            knd: 36.0,
        };
        let plant = ContactPlant::from_mechanics(&m).unwrap();
        let p = SampledLoopParams {
            period_s: 1e-4,
            derivative: DerivativeOn::Error,
            ..SampledLoopParams::default()
        };
        let l = admittance_open_loop(&plant, &[ActuatorGroup::ideal(g)], &p).unwrap();
        let mc = MechanicalParams {
            robot_damping: g.knd,
            ..m
        };
        for w in [0.5, 2.0, 8.0] {
            let s = Complex::new(0.0, w);
            let xr = mc.tf_xr().unwrap().eval(s);
            let fc = mc.tf_fc().unwrap().eval(s);
            let c = (s * s * g.kd + s * g.kp) / s;
            let cont = 1.0 / s * (c / (1.0 + xr * c)) * fc;
            let samp = l.response(w);
            assert!(
                (samp - cont).norm() < 2e-3 * cont.norm(),
                "{w}: {samp} vs {cont}"
            );
        }
    }

    #[test]
    fn delay_and_lag_lower_the_critical_admittance() {
        // Table 15 translation with the thesis-implied inner loop; B_R in the controller
        let m = MechanicalParams {
            robot_damping: 0.0,
            ..MechanicalParams::full_scale_translation()
        };
        let plant = ContactPlant::from_mechanics(&m).unwrap();
        let g = crate::admittance::thesis_inner_loop_full_scale(36800.0);
        let crit = |lag: f64, delay: usize| {
            let grp = ActuatorGroup {
                lag_s: lag,
                ..ActuatorGroup::ideal(g)
            };
            let p = SampledLoopParams {
                delay_samples: delay,
                ..SampledLoopParams::default()
            };
            analyze_sampled_admittance(&plant, &[grp], &p, 7.2e-5)
                .unwrap()
                .critical_admittance
                .unwrap()
        };
        let base = crit(0.0, 0);
        assert!(crit(0.0, 3) < base, "{} vs {base}", crit(0.0, 3));
        assert!(crit(0.01, 0) < base);
        // the margin is a factor on K_A: L at the critical K_A sits on the stability boundary
        let l = admittance_open_loop(
            &plant,
            &[ActuatorGroup::ideal(g)],
            &SampledLoopParams::default(),
        )
        .unwrap();
        assert!(l.closed_loop_stable(base * 0.999).unwrap());
        assert!(!l.closed_loop_stable(base * 1.001).unwrap());
    }
}
