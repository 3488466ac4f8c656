//! The sampled admittance loop of the whole arm, linearised at a contact pose: every joint
//! with its own servo, actuator lag and force loop, the payload pressed on an environment
//! held by springs and dampers at its contact points, the optional structural mode, and the
//! six-axis admittance law — the multi-joint counterpart of the one-axis loop of
//! [`crate::sampled`], for predicting what the closed-loop simulation does.
//!
//! ## Model
//! Generalized coordinates `x = q` (joints) or `(q, u)` with the structural mode
//! (`heavylift_sim::flexible_mode`: the payload translated by `u·d`, `d` base frame):
//!
//! ```text
//! M_a ẍ = [τ; 0] − K_g x − B_g ẋ,   K_g = Gᵀ K_c G (+ k on u),  B_g = Gᵀ B_c G (+ c on u)
//! M_a = [[M, m_p b], [m_p bᵀ, m_p]],  b = J_cᵀ d,   G = [J, [d; 0]]   (payload twist)
//! W_s = −K_c G x − B_c G ẋ − M_ps G ẍ                (the payload sensor, about E)
//! ```
//!
//! `M` the joint-space mass matrix with the payload, `J` the base Jacobian of the endpoint
//! E, `K_c, B_c` the environment at E ([`EndpointEnvironment`]: springs at the contact
//! points, [`ContactSpring`]), `M_ps`
//! the payload's spatial inertia about E: the sensor reads contact plus inertial force, as the
//! simulator's rigid-gripper sensor does. Gravity and its compensation cancel (the controller
//! compensates with the plant's model); velocity products vanish at rest; joint friction is
//! left out (it sticks and damps: the linear loop is the conservative side).
//!
//! The controller, sampled as [`crate::sampled`] describes for one axis, per joint: the
//! admittance twist `K ∘ W_m` of the (filtered) sensor wrench in the endpoint frame,
//! `q̇_des = J⁻¹ twist`, `q_des += T q̇_des`, the PID (`K_P`, `K_D` on `q̇_des`, `K_ND`; no
//! integral in insertion mode), the force loop and lag of the joints that have them, the
//! computation delay. The loop is broken at one admittance channel (`loop_axis`): `P` maps
//! its velocity to (minus) its filtered wrench component, the five others closed at their
//! gains; the critical admittance of that channel is `K_A × critical gain` of `K_A·P`.

use heavylift_model::{crba, jacobians, Data, Model};
use nalgebra::{DMatrix, DVector, Matrix3, Matrix3x6, Matrix6, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{check_non_negative, check_positive, TuneError};
use crate::joints::PidGains;
use crate::lti::{margins, zoh, DiscreteSystem};
use crate::sampled::{DerivativeOn, Expr, SampledAdmittance, SampledLoopParams, TorqueLoopGains};

/// The environment holding the payload, as a stiffness and a damping matrix at the endpoint
/// (base frame, twist order `[v; ω]`, `v` the velocity of the endpoint origin): the wrench
/// the environment exerts is `−K·δ − B·δ̇` for a small endpoint displacement `δ`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EndpointEnvironment {
    /// Stiffness, 6×6 (N/m, N/rad, N·m/m, N·m/rad blocks).
    pub stiffness: Matrix6<f64>,
    /// Damping, 6×6.
    pub damping: Matrix6<f64>,
}

/// One contact point's springs and dampers (weights applied).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactSpring {
    /// The point relative to the endpoint, base frame, m.
    pub position_base: Vector3<f64>,
    /// Unit normal, base frame.
    pub normal_base: Vector3<f64>,
    /// Normal stiffness N/m and damping N·s/m.
    pub normal: (f64, f64),
    /// Tangential stiffness and damping (0 for a sliding contact).
    pub tangential: (f64, f64),
}

impl EndpointEnvironment {
    /// The sum of point springs: each acts on the point's velocity `v + ω × r = G [v; ω]`,
    /// `G = [I, −[r]×]`, with `k_n n nᵀ + k_t (I − n nᵀ)` (and the dampers alike).
    pub fn from_points(points: &[ContactSpring]) -> Self {
        let mut k = Matrix6::zeros();
        let mut b = Matrix6::zeros();
        for p in points {
            let n = p.normal_base.normalize();
            let nn = n * n.transpose();
            let pt = Matrix3::identity() - nn;
            let mut g = Matrix3x6::zeros();
            g.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&Matrix3::identity());
            g.fixed_view_mut::<3, 3>(0, 3)
                .copy_from(&(-p.position_base.cross_matrix()));
            let kp = nn * p.normal.0 + pt * p.tangential.0;
            let bp = nn * p.normal.1 + pt * p.tangential.1;
            k += g.transpose() * kp * g;
            b += g.transpose() * bp * g;
        }
        Self {
            stiffness: k,
            damping: b,
        }
    }
}

/// One joint's servo and drive.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmJoint {
    /// PID gains (`ki` unused: insertion mode).
    pub gains: PidGains,
    /// First-order lag of the joint torque, s. Range [0, 1].
    pub lag_s: f64,
    /// The load-cell force loop of the joint's actuator, if any (needs a lag > 0).
    pub torque_loop: Option<TorqueLoopGains>,
}

/// The structural mode: the payload on a spring along a base-frame direction.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureMode {
    /// Direction, base frame (normalised).
    pub direction_base: [f64; 3],
    /// Modal stiffness, N/m. > 0.
    pub stiffness: f64,
    /// Modal damping, N·s/m. ≥ 0.
    pub damping: f64,
}

/// Everything the linearised arm loop needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ArmLoopParams {
    /// Joint-space mass matrix with the payload, n×n.
    pub mass_matrix: DMatrix<f64>,
    /// Base Jacobian of the endpoint, 6×n (rows vx, vy, vz, wx, wy, wz).
    pub jacobian_base: DMatrix<f64>,
    /// Rows of the Jacobian the robot controls (its task axes), n of them.
    pub task_rows: Vec<usize>,
    /// Base ← endpoint rotation.
    pub endpoint_rotation: Matrix3<f64>,
    /// Payload mass, kg.
    pub payload_mass: f64,
    /// Payload centre of mass relative to the endpoint, base frame, m.
    pub payload_com_base: Vector3<f64>,
    /// Payload inertia about its centre of mass, base axes, kg·m².
    pub payload_inertia_base: Matrix3<f64>,
    /// The environment holding the payload, at the endpoint.
    pub environment: EndpointEnvironment,
    /// The structural mode (None: rigid).
    pub structure: Option<StructureMode>,
    /// Servo and drive of each joint.
    pub joints: Vec<ArmJoint>,
    /// Admittance of each endpoint-frame axis (vx, vy, vz: m/(s·N); wx, wy, wz:
    /// rad/(s·N·m)); the `loop_axis` entry is the analysed one and ignored here.
    pub admittance_endpoint: [f64; 6],
    /// The broken channel, 0..6.
    pub loop_axis: usize,
    /// Period, delay, filter (applied to each of the six wrench components), derivative mode.
    pub sampled: SampledLoopParams,
}

impl ArmLoopParams {
    /// The kinematic and inertial part at `q` from `model` (payload included), with the
    /// rest as given.
    #[allow(clippy::too_many_arguments)]
    pub fn at(
        model: &Model,
        q: &[f64],
        environment: EndpointEnvironment,
        structure: Option<StructureMode>,
        joints: Vec<ArmJoint>,
        admittance_endpoint: [f64; 6],
        loop_axis: usize,
        sampled: SampledLoopParams,
    ) -> Result<Self, TuneError> {
        let n = model.dof();
        let mut data = Data::new(model);
        jacobians(model, &mut data, q).map_err(|e| TuneError::Model(e.to_string()))?;
        let jacobian_base = data.jacobian_base.clone();
        let endpoint = data.endpoint;
        let last = data.frames[n];
        crba(model, &mut data, q).map_err(|e| TuneError::Model(e.to_string()))?;
        let p = &model.payload;
        let rot = *last.rotation.matrix();
        let com = last.rotation * p.com + last.translation.vector;
        Ok(Self {
            mass_matrix: data.mass_matrix.clone(),
            jacobian_base,
            task_rows: model.task_rows().to_vec(),
            endpoint_rotation: *endpoint.rotation.matrix(),
            payload_mass: p.mass,
            payload_com_base: com - endpoint.translation.vector,
            payload_inertia_base: rot * p.inertia_com * rot.transpose(),
            environment,
            structure,
            joints,
            admittance_endpoint,
            loop_axis,
            sampled,
        })
    }

    /// Checks sizes and ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        let n = self.joints.len();
        if self.mass_matrix.shape() != (n, n)
            || self.jacobian_base.shape() != (6, n)
            || self.task_rows.len() != n
            || self.task_rows.iter().any(|r| *r >= 6)
        {
            return Err(TuneError::InvalidSystem(format!(
                "arm loop: {n} joints but M {:?}, J {:?}, {} task rows",
                self.mass_matrix.shape(),
                self.jacobian_base.shape(),
                self.task_rows.len()
            )));
        }
        if self.loop_axis >= 6 || !self.task_rows.contains(&self.loop_axis) {
            return Err(TuneError::InvalidSystem(format!(
                "arm loop: loop_axis {} is not a task axis",
                self.loop_axis
            )));
        }
        check_non_negative("payload_mass", self.payload_mass)?;
        for (i, k) in self.admittance_endpoint.iter().enumerate() {
            check_non_negative(&format!("admittance_endpoint[{i}]"), *k)?;
        }
        for j in &self.joints {
            crate::sampled::ActuatorGroup {
                gains: j.gains,
                lag_s: j.lag_s,
                torque_loop: j.torque_loop,
            }
            .validate()?;
            if j.torque_loop.is_some() && j.lag_s <= 0.0 {
                return Err(TuneError::InvalidSystem(
                    "arm loop: a force loop needs an actuator lag > 0 (its load cell reads the lag's output)".into(),
                ));
            }
        }
        if let Some(s) = &self.structure {
            check_positive("structure.stiffness", s.stiffness)?;
            check_non_negative("structure.damping", s.damping)?;
            check_positive(
                "payload_mass (the structural mode's modal mass)",
                self.payload_mass,
            )?;
            let d = Vector3::from(s.direction_base);
            if !(d.iter().all(|v| v.is_finite()) && d.norm() > 1e-12) {
                return Err(TuneError::InvalidSystem(
                    "arm loop: structure.direction_base must be finite and non-zero".into(),
                ));
            }
        }
        self.sampled.validate()
    }
}

fn spatial_inertia(m: f64, r: &Vector3<f64>, ic: &Matrix3<f64>) -> Matrix6<f64> {
    let rx = r.cross_matrix();
    let mut s = Matrix6::zeros();
    s.fixed_view_mut::<3, 3>(0, 0)
        .copy_from(&(Matrix3::identity() * m));
    s.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-rx * m));
    s.fixed_view_mut::<3, 3>(3, 0).copy_from(&(rx * m));
    s.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&(ic - rx * rx * m));
    s
}

/// The open loop `P` of the broken channel (velocity in, minus the filtered wrench component
/// out), per unit admittance of that channel.
pub fn arm_open_loop(p: &ArmLoopParams) -> Result<DiscreteSystem, TuneError> {
    p.validate()?;
    let n = p.joints.len();
    let m = n + usize::from(p.structure.is_some());
    // G = [J, [d; 0]]; M_a; K_g, B_g
    let mut g = DMatrix::zeros(6, m);
    g.view_mut((0, 0), (6, n)).copy_from(&p.jacobian_base);
    let mut ma = DMatrix::zeros(m, m);
    ma.view_mut((0, 0), (n, n)).copy_from(&p.mass_matrix);
    let kc = DMatrix::from_fn(6, 6, |r, c| p.environment.stiffness[(r, c)]);
    let bc = DMatrix::from_fn(6, 6, |r, c| p.environment.damping[(r, c)]);
    let mut kg_extra = DMatrix::zeros(m, m);
    let mut bg_extra = DMatrix::zeros(m, m);
    if let Some(s) = &p.structure {
        let d = Vector3::from(s.direction_base).normalize();
        for k in 0..3 {
            g[(k, n)] = d[k];
        }
        let rd = p.payload_com_base.cross(&d);
        for c in 0..n {
            let mut b = 0.0;
            for k in 0..3 {
                b += d[k] * p.jacobian_base[(k, c)] + rd[k] * p.jacobian_base[(k + 3, c)];
            }
            ma[(c, n)] = p.payload_mass * b;
            ma[(n, c)] = p.payload_mass * b;
        }
        ma[(n, n)] = p.payload_mass;
        kg_extra[(n, n)] = s.stiffness;
        bg_extra[(n, n)] = s.damping;
    }
    let kg = g.transpose() * &kc * &g + kg_extra;
    let bg = g.transpose() * &bc * &g + bg_extra;
    let minv = ma
        .clone()
        .try_inverse()
        .ok_or_else(|| TuneError::InvalidSystem("arm loop: singular mass matrix".into()))?;
    let lag_idx: Vec<Option<usize>> = {
        let mut k = 2 * m;
        p.joints
            .iter()
            .map(|j| {
                (j.lag_s > 0.0).then(|| {
                    k += 1;
                    k - 1
                })
            })
            .collect()
    };
    let nc = 2 * m + lag_idx.iter().flatten().count();
    let mut ac = DMatrix::zeros(nc, nc);
    ac.view_mut((0, m), (m, m))
        .copy_from(&DMatrix::identity(m, m));
    ac.view_mut((m, 0), (m, m)).copy_from(&(-&minv * &kg));
    ac.view_mut((m, m), (m, m)).copy_from(&(-&minv * &bg));
    let mut bcm = DMatrix::zeros(nc, n);
    for (j, joint) in p.joints.iter().enumerate() {
        match lag_idx[j] {
            Some(i) => {
                for r in 0..m {
                    ac[(m + r, i)] = minv[(r, j)];
                }
                ac[(i, i)] = -1.0 / joint.lag_s;
                bcm[(i, j)] = 1.0 / joint.lag_s;
            }
            None => {
                for r in 0..m {
                    bcm[(m + r, j)] = minv[(r, j)];
                }
            }
        }
    }
    let sp = &p.sampled;
    let (phi, gamma) = zoh(&ac, &bcm, sp.period_s)?;
    // sensor wrench (base frame, about E) = C_w X + D_w τ_applied
    let mps = spatial_inertia(p.payload_mass, &p.payload_com_base, &p.payload_inertia_base);
    let mps = DMatrix::from_fn(6, 6, |r, c| mps[(r, c)]);
    let mg = &mps * &g * &minv;
    let mut cw = DMatrix::zeros(6, nc);
    cw.view_mut((0, 0), (6, m))
        .copy_from(&(-(&kc * &g) + &mg * &kg));
    cw.view_mut((0, m), (6, m))
        .copy_from(&(-(&bc * &g) + &mg * &bg));
    let dw = -mg.columns(0, n).into_owned(); // 6×n on τ_applied
                                             // to the endpoint frame
    let r0 = p.endpoint_rotation;
    let mut rt = DMatrix::zeros(6, 6);
    rt.view_mut((0, 0), (3, 3)).copy_from(&r0.transpose());
    rt.view_mut((3, 3), (3, 3)).copy_from(&r0.transpose());
    let cw = &rt * cw;
    let dw = &rt * dw;
    // layout of the discrete state
    let sections = sp.sensor_filter.len();
    let filter = nc;
    let qdes = filter + 6 * 2 * sections;
    let mut k = qdes + n;
    let integ: Vec<Option<usize>> = p
        .joints
        .iter()
        .map(|j| {
            j.torque_loop.is_some().then(|| {
                k += 1;
                k - 1
            })
        })
        .collect();
    let delay = k;
    let d = sp.delay_samples;
    k += d * n;
    let prev = k;
    k += n;
    let ns = k;
    let t = sp.period_s;
    let v = Expr::input(ns);
    let mut next: Vec<Expr> = vec![Expr::zero(ns); ns];
    // applied torques just before the sample
    let applied: Vec<Expr> = (0..n)
        .map(|j| match lag_idx[j] {
            Some(i) => Expr::state(ns, i),
            None => Expr::state(ns, prev + j),
        })
        .collect();
    let q_meas: Vec<Expr> = (0..n).map(|j| Expr::state(ns, j)).collect();
    let qd_meas: Vec<Expr> = (0..n).map(|j| Expr::state(ns, m + j)).collect();
    // the six sensor components and their filters
    let mut w_m = Vec::with_capacity(6);
    for ch in 0..6 {
        let mut e = Expr::zero(ns);
        for c in 0..nc {
            e.x[c] = cw[(ch, c)];
        }
        for (j, a) in applied.iter().enumerate() {
            e = e.add(a, dw[(ch, j)]);
        }
        for (i, s) in sp.sensor_filter.iter().enumerate() {
            let s1 = filter + (ch * sections + i) * 2;
            let s2 = s1 + 1;
            let [b0, b1, b2] = s.b;
            let [a1, a2] = s.a;
            let y = e.scale(b0).add(&Expr::state(ns, s1), 1.0);
            next[s1] = e
                .scale(b1 - a1 * b0)
                .add(&Expr::state(ns, s1), -a1)
                .add(&Expr::state(ns, s2), 1.0);
            next[s2] = e.scale(b2 - a2 * b0).add(&Expr::state(ns, s1), -a2);
            e = y;
        }
        w_m.push(e);
    }
    // admittance twist (endpoint frame), the broken channel driven by v
    let twist_e: Vec<Expr> = (0..6)
        .map(|ch| {
            if ch == p.loop_axis {
                v.clone()
            } else {
                w_m[ch].scale(p.admittance_endpoint[ch])
            }
        })
        .collect();
    // base frame twist, task rows, joint rates
    let mut twist_b: Vec<Expr> = vec![Expr::zero(ns); 6];
    for blk in 0..2 {
        for r in 0..3 {
            let mut e = Expr::zero(ns);
            for c in 0..3 {
                e = e.add(&twist_e[3 * blk + c], r0[(r, c)]);
            }
            twist_b[3 * blk + r] = e;
        }
    }
    let jt = DMatrix::from_fn(n, n, |r, c| p.jacobian_base[(p.task_rows[r], c)]);
    let jinv = jt.try_inverse().ok_or_else(|| {
        TuneError::Model("arm loop: the Jacobian is singular at this configuration".into())
    })?;
    let qd_des: Vec<Expr> = (0..n)
        .map(|j| {
            let mut e = Expr::zero(ns);
            for (r, row) in p.task_rows.iter().enumerate() {
                e = e.add(&twist_b[*row], jinv[(j, r)]);
            }
            e
        })
        .collect();
    let mut cmds = Vec::with_capacity(n);
    for (j, joint) in p.joints.iter().enumerate() {
        let qd_now = Expr::state(ns, qdes + j).add(&qd_des[j], t);
        next[qdes + j] = qd_now.clone();
        let gn = &joint.gains;
        let mut tau = qd_now
            .add(&q_meas[j], -1.0)
            .scale(gn.kp)
            .add(&qd_des[j], gn.kd)
            .add(&qd_meas[j], -gn.knd);
        if sp.derivative == DerivativeOn::Error {
            tau = tau.add(&qd_meas[j], -gn.kd);
        }
        let cmd = match (joint.torque_loop, integ[j]) {
            (Some(tl), Some(ii)) => {
                let err = tau.add(&applied[j], -1.0);
                let i_new = Expr::state(ns, ii).add(&err, tl.ki * t);
                next[ii] = i_new.clone();
                tau.scale(tl.feedforward).add(&err, tl.kp).add(&i_new, 1.0)
            }
            _ => tau,
        };
        cmds.push(cmd);
    }
    let mut now = Vec::with_capacity(n);
    for (j, cmd) in cmds.iter().enumerate() {
        if d == 0 {
            now.push(cmd.clone());
        } else {
            let tap = |i: usize| delay + i * n + j;
            now.push(Expr::state(ns, tap(d - 1)));
            for i in (1..d).rev() {
                next[tap(i)] = Expr::state(ns, tap(i - 1));
            }
            next[tap(0)] = cmd.clone();
        }
    }
    next[prev..prev + n].clone_from_slice(&now[..n]);
    for r in 0..nc {
        let mut e = Expr::zero(ns);
        for c in 0..nc {
            e.x[c] = phi[(r, c)];
        }
        for (j, u) in now.iter().enumerate() {
            e = e.add(u, gamma[(r, j)]);
        }
        next[r] = e;
    }
    let out = w_m[p.loop_axis].scale(-1.0);
    if out.v != 0.0 {
        return Err(TuneError::InvalidSystem(
            "arm loop: the output depends on the input in the same sample".into(),
        ));
    }
    let mut a = DMatrix::zeros(ns, ns);
    let mut b = DVector::zeros(ns);
    for (r, e) in next.iter().enumerate() {
        a.row_mut(r).copy_from(&e.x);
        b[r] = e.v;
    }
    DiscreteSystem::new(a, b, out.x, 0.0, t)
}

/// Margins and the critical admittance of the broken channel at `admittance_gain`.
pub fn analyze_arm_admittance(
    p: &ArmLoopParams,
    admittance_gain: f64,
) -> Result<SampledAdmittance, TuneError> {
    check_positive("admittance_gain", admittance_gain)?;
    let mut l = arm_open_loop(p)?;
    let order = l.order();
    l.b *= admittance_gain;
    let m = margins(&l, &p.sampled.margins)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampled::{admittance_open_loop, ActuatorGroup, ContactPlant};

    /// A one-joint "arm": a prismatic joint along base z carrying a point payload, pressed on
    /// a spring-damper. The whole-arm loop must be the one-axis loop of `crate::sampled`.
    fn one_axis(lag: f64, delay: usize) -> (ArmLoopParams, ContactPlant, ActuatorGroup) {
        let (m_arm, m_p, k_e, b_e) = (600.0, 150.0, 5e6, 8e3);
        let mut j = DMatrix::zeros(6, 1);
        j[(2, 0)] = 1.0;
        let env = EndpointEnvironment::from_points(&[ContactSpring {
            position_base: Vector3::zeros(),
            normal_base: Vector3::z(),
            normal: (k_e, b_e),
            tangential: (0.0, 0.0),
        }]);
        let joint = ArmJoint {
            gains: PidGains {
                kp: 5000.0,
                ki: 0.0,
                kd: 700.0,
                knd: 1500.0,
            },
            lag_s: lag,
            torque_loop: (lag > 0.0).then(TorqueLoopGains::table13),
        };
        let sampled = SampledLoopParams {
            delay_samples: delay,
            ..SampledLoopParams::default()
        };
        let p = ArmLoopParams {
            mass_matrix: DMatrix::from_element(1, 1, m_arm + m_p),
            jacobian_base: j,
            task_rows: vec![2],
            endpoint_rotation: Matrix3::identity(),
            payload_mass: m_p,
            payload_com_base: Vector3::zeros(),
            payload_inertia_base: Matrix3::zeros(),
            environment: env,
            structure: None,
            joints: vec![joint],
            admittance_endpoint: [0.0; 6],
            loop_axis: 2,
            sampled,
        };
        // one body M on the spring; the sensor reads K x + B v + m_p a (pressing positive)
        let m = m_arm + m_p;
        let s = m_arm / m;
        let plant = ContactPlant {
            a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -k_e / m, -b_e / m]),
            b: DVector::from_vec(vec![0.0, 1.0 / m]),
            c_position: nalgebra::RowDVector::from_vec(vec![1.0, 0.0]),
            c_velocity: nalgebra::RowDVector::from_vec(vec![0.0, 1.0]),
            c_force: nalgebra::RowDVector::from_vec(vec![s * k_e, s * b_e]),
            d_force: m_p / m,
        };
        let group = ActuatorGroup {
            gains: joint.gains,
            lag_s: joint.lag_s,
            torque_loop: joint.torque_loop,
        };
        (p, plant, group)
    }

    #[test]
    fn a_one_joint_arm_is_the_one_axis_loop() {
        for (lag, delay) in [(0.0, 0), (0.01, 0), (0.0, 2)] {
            let (arm, plant, group) = one_axis(lag, delay);
            let la = arm_open_loop(&arm).unwrap();
            let l1 = admittance_open_loop(&plant, &[group], &arm.sampled).unwrap();
            for w in [0.5, 5.0, 50.0, 500.0, 3000.0] {
                let (a, b) = (la.response(w), l1.response(w));
                assert!(
                    (a - b).norm() < 1e-9 * b.norm().max(1e-9),
                    "{lag} {delay} {w}: {a} vs {b}"
                );
            }
            let ka = analyze_arm_admittance(&arm, 1e-4).unwrap();
            let m1 = margins(
                &{
                    let mut l = l1.clone();
                    l.b *= 1e-4;
                    l
                },
                &arm.sampled.margins,
            )
            .unwrap();
            let (c1, c2) = (
                ka.critical_admittance.unwrap(),
                m1.critical_gain.unwrap() * 1e-4,
            );
            assert!((c1 / c2 - 1.0).abs() < 1e-6, "{c1} vs {c2}");
        }
    }

    #[test]
    fn the_structural_mode_couples_through_the_payload_mass() {
        // Free payload (no environment), no servo: the coupled mode of an arm mass M_a on the
        // payload spring is √(k (1/m_p + 1/M_a)) — the closed-loop poles at zero gain.
        let (mut arm, _, _) = one_axis(0.0, 0);
        arm.environment = EndpointEnvironment {
            stiffness: Matrix6::zeros(),
            damping: Matrix6::zeros(),
        };
        arm.joints[0].gains = PidGains::default();
        let (m_p, k) = (150.0, 3.0e5);
        arm.structure = Some(StructureMode {
            direction_base: [0.0, 0.0, 1.0],
            stiffness: k,
            damping: 0.0,
        });
        let l = arm_open_loop(&arm).unwrap();
        let ev = crate::lti::eigenvalues(&l.a).unwrap();
        let w_max = ev
            .iter()
            .map(|z| (z.ln() / arm.sampled.period_s).im.abs())
            .fold(0.0, f64::max);
        // the arm body is M − m_p = 600 kg moving with the payload's 150 kg on the spring
        let want = (k * (1.0 / m_p + 1.0 / 600.0)).sqrt();
        assert!((w_max / want - 1.0).abs() < 1e-9, "{w_max} vs {want}");
        assert!(arm_open_loop(&ArmLoopParams {
            loop_axis: 0,
            ..arm.clone()
        })
        .is_err());
    }
}
