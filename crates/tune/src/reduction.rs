//! One-axis reduction of a robot under decentralised joint servos (for the Appendix A loops
//! of [`crate::admittance`] and [`crate::sampled`]).
//!
//! Appendix A models the robot along one axis as a mass `M_R` ('cinertia') driven by one PID.
//! The real controller runs one PID per joint. For a payload pressed on an environment that
//! holds it (the contact and its friction fix it in every direction but the one studied),
//! the arm's motion is a translation of the endpoint along the base-frame direction `n` with
//! its orientation fixed: `q̇ = t·ẋ` with `t = J⁻¹ [n; 0]` (the base Jacobian's task rows).
//! Along that motion
//!
//! ```text
//! M_R = tᵀ M_arm t          (arm without its payload: the payload is M_P)
//! K_•  = Σ_j t_j² K_•,j      for K_P, K_I, K_D, K_ND of every joint j
//! ```
//!
//! (the generalized force of joint torques `τ_j = K_j t_j δx` on `x` is `Σ t_j τ_j`), split
//! by actuator group (heavy-lift: the three linear actuators behind their load-cell loops and
//! the three direct drives). When the other directions follow (an environment that holds the
//! payload only partly, see [`reduce_translation`]) the arm moves along `t ≠ t0 = J⁻¹[n; 0]`,
//! the rates the controller commands: the gains on the reference are then `Σ t_j t0_j K_j`. This is the "clamped" projection; 'cinertia' (the endpoint free
//! in the other directions) would give `(nᵀ J M⁻¹ Jᵀ n)⁻¹` instead, the inertia a free
//! payload feels.

use heavylift_model::{crba, jacobians, Data, Inertia, Model};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::TuneError;
use crate::joints::PidGains;

/// The reduced axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisReduction {
    /// The direction, base frame (unit).
    pub direction_base: [f64; 3],
    /// The endpoint twist per unit speed along it, `φ` (`[v; ω]`, base frame): `[n; 0]`
    /// clamped, plus the statically condensed other directions.
    pub twist: [f64; 6],
    /// Joint rates per unit speed, `t = J⁻¹ φ` (rad/m or m/m).
    pub joint_rates: Vec<f64>,
    /// `tᵀ M_arm t`: the arm's mass along the motion, without its payload, kg.
    pub robot_mass: f64,
    /// `tᵀ M t` with the payload (its rotational inertia too), kg.
    pub total_mass: f64,
    /// The robot file's payload mass, kg.
    pub payload_mass: f64,
    /// Endpoint gains of each actuator group on the measured motion, `Σ t_j² K_j` (N/m,
    /// N·s/m, ...).
    pub group_gains: Vec<PidGains>,
    /// Gains of each group on the reference, `Σ t_j t0_j K_j` with `t0 = J⁻¹ [n; 0]` the
    /// joint rates the controller commands for a velocity along `n` (equal to `group_gains`
    /// without an environment, where `t = t0`).
    pub reference_gains: Vec<PidGains>,
    /// The environment's stiffness along `φ`, N/m (with an environment).
    pub environment_stiffness: Option<f64>,
    /// The environment's damping along `φ`, N·s/m (with an environment).
    pub environment_damping: Option<f64>,
}

impl AxisReduction {
    /// The sum of every group's gains.
    pub fn total_gains(&self) -> PidGains {
        self.group_gains
            .iter()
            .fold(PidGains::default(), |a, g| PidGains {
                kp: a.kp + g.kp,
                ki: a.ki + g.ki,
                kd: a.kd + g.kd,
                knd: a.knd + g.knd,
            })
    }
}

/// The environment holding the payload, as a stiffness and a damping matrix at the endpoint
/// (base frame, twist order `[v; ω]`, `v` the velocity of the endpoint origin): the wrench
/// the environment exerts is `−K·δ − B·δ̇` for a small endpoint displacement `δ`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EndpointEnvironment {
    /// Stiffness, 6×6 (N/m, N/rad, N·m/m, N·m/rad blocks).
    pub stiffness: nalgebra::Matrix6<f64>,
    /// Damping, 6×6.
    pub damping: nalgebra::Matrix6<f64>,
}

/// One contact point's springs and dampers (weights applied).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactSpring {
    /// The point relative to the endpoint, base frame, m.
    pub position_base: nalgebra::Vector3<f64>,
    /// Unit normal, base frame.
    pub normal_base: nalgebra::Vector3<f64>,
    /// Normal stiffness N/m and damping N·s/m.
    pub normal: (f64, f64),
    /// Tangential stiffness and damping (0 for a sliding contact).
    pub tangential: (f64, f64),
}

impl EndpointEnvironment {
    /// The sum of point springs: each acts on the point's velocity `v + ω × r = G [v; ω]`,
    /// `G = [I, −[r]×]`, with `k_n n nᵀ + k_t (I − n nᵀ)` (and the dampers alike).
    pub fn from_points(points: &[ContactSpring]) -> Self {
        let mut k = nalgebra::Matrix6::zeros();
        let mut b = nalgebra::Matrix6::zeros();
        for p in points {
            let n = p.normal_base.normalize();
            let nn = n * n.transpose();
            let pt = nalgebra::Matrix3::identity() - nn;
            let mut g = nalgebra::Matrix3x6::zeros();
            g.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&nalgebra::Matrix3::identity());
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

/// Reduces `model` at `q` to a translation along `direction_base` (see the module doc).
/// `joint_gains[j]` are joint j's PID gains, `group_of_joint[j]` its group (`< groups`).
///
/// Without `environment` the endpoint is clamped in every other direction (`φ = [n; 0]`).
/// With it, every other direction of the task space follows statically (Guyan
/// condensation): the twist `φ = [n; 0] + S α` minimises the stiffness energy of the
/// servos' Cartesian stiffness `J⁻ᵀ K_P J⁻¹` plus the environment's, `α = −(Sᵀ K S)⁻¹ Sᵀ K e_n`
/// — the payload turns and slides where that is cheap (e.g. rolls about a narrow lug line).
/// Mass and gains are then taken along `t = J⁻¹ φ`, and the environment's stiffness and
/// damping along `φ` are returned.
pub fn reduce_translation(
    model: &Model,
    q: &[f64],
    direction_base: [f64; 3],
    joint_gains: &[PidGains],
    group_of_joint: &[usize],
    groups: usize,
    environment: Option<&EndpointEnvironment>,
) -> Result<AxisReduction, TuneError> {
    let n = model.dof();
    if q.len() != n || joint_gains.len() != n || group_of_joint.len() != n {
        return Err(TuneError::InvalidSystem(format!(
            "reduction: {n} joints, got {} positions, {} gain sets, {} group indices",
            q.len(),
            joint_gains.len(),
            group_of_joint.len()
        )));
    }
    if group_of_joint.iter().any(|g| *g >= groups) {
        return Err(TuneError::InvalidSystem(format!(
            "reduction: a group index is not below {groups}"
        )));
    }
    let d = nalgebra::Vector3::from(direction_base);
    if !(d.iter().all(|x| x.is_finite()) && d.norm() > 1e-12) {
        return Err(TuneError::InvalidSystem(
            "reduction: the direction must be finite and non-zero".into(),
        ));
    }
    let d = d.normalize();
    let mut data = Data::new(model);
    jacobians(model, &mut data, q).map_err(|e| TuneError::Model(e.to_string()))?;
    let rows = model.task_rows();
    if rows.len() != n {
        return Err(TuneError::Model(format!(
            "reduction: {} task rows for {n} joints",
            rows.len()
        )));
    }
    let master = [d.x, d.y, d.z, 0.0, 0.0, 0.0];
    let off: f64 = (0..6)
        .filter(|r| !rows.contains(r))
        .map(|r| master[r].abs())
        .sum();
    if off > 1e-9 {
        return Err(TuneError::Model(
            "reduction: the direction has a component outside the robot's task axes".into(),
        ));
    }
    // task-space coordinates: twist components of the task rows
    let j = DMatrix::from_fn(n, n, |r, c| data.jacobian_base[(rows[r], c)]);
    let jinv = j.clone().try_inverse().ok_or_else(|| {
        TuneError::Model(format!(
            "reduction: the Jacobian is singular at q = {q:?}; choose another configuration"
        ))
    })?;
    let e_n = DVector::from_fn(n, |r, _| master[rows[r]]);
    let mut phi = e_n.clone();
    let (mut k_env, mut b_env) = (None, None);
    if let Some(env) = environment {
        if env.stiffness.iter().chain(env.damping.iter()).any(|v| !v.is_finite()) {
            return Err(TuneError::InvalidSystem(
                "reduction: non-finite environment matrix".into(),
            ));
        }
        let kc = DMatrix::from_fn(n, n, |r, c| env.stiffness[(rows[r], rows[c])]);
        let bc = DMatrix::from_fn(n, n, |r, c| env.damping[(rows[r], rows[c])]);
        let kp = DMatrix::from_diagonal(&DVector::from_iterator(
            n,
            joint_gains.iter().map(|g| g.kp),
        ));
        let ks = jinv.transpose() * kp * &jinv;
        let kt = &ks + &kc;
        // slaves: an orthonormal basis of the complement of e_n
        let mut basis: Vec<DVector<f64>> = Vec::new();
        for i in 0..n {
            let mut v = DVector::zeros(n);
            v[i] = 1.0;
            v -= &e_n * e_n.dot(&v);
            for b in &basis {
                let c = b.dot(&v);
                v -= b * c;
            }
            if v.norm() > 1e-6 {
                basis.push(v.normalize());
            }
        }
        if !basis.is_empty() {
            let s = DMatrix::from_columns(&basis);
            let lhs = s.transpose() * &kt * &s;
            let rhs = -(s.transpose() * &kt * &e_n);
            let alpha = lhs.lu().solve(&rhs).ok_or_else(|| {
                TuneError::Model("reduction: the other directions are held by nothing".into())
            })?;
            phi += &s * alpha;
        }
        k_env = Some((phi.transpose() * &kc * &phi)[(0, 0)]);
        b_env = Some((phi.transpose() * &bc * &phi)[(0, 0)]);
    }
    let t = &jinv * &phi;
    if t.iter().any(|v| !v.is_finite()) {
        return Err(TuneError::Model("reduction: non-finite joint rates".into()));
    }
    let bare = model.with_payload(Inertia::zero());
    let mut bd = Data::new(&bare);
    crba(&bare, &mut bd, q).map_err(|e| TuneError::Model(e.to_string()))?;
    let mut full = Data::new(model);
    crba(model, &mut full, q).map_err(|e| TuneError::Model(e.to_string()))?;
    let arm_mass = (t.transpose() * &bd.mass_matrix * &t)[(0, 0)];
    let total_mass = (t.transpose() * &full.mass_matrix * &t)[(0, 0)];
    let t0 = &jinv * &e_n;
    let project = |a: &DVector<f64>| {
        let mut out = vec![PidGains::default(); groups];
        for (k, g) in joint_gains.iter().enumerate() {
            let w = t[k] * a[k];
            let e = &mut out[group_of_joint[k]];
            e.kp += w * g.kp;
            e.ki += w * g.ki;
            e.kd += w * g.kd;
            e.knd += w * g.knd;
        }
        out
    };
    let group_gains = project(&t);
    let reference_gains = project(&t0);
    let mut twist = [0.0; 6];
    for (r, row) in rows.iter().enumerate() {
        twist[*row] = phi[r];
    }
    Ok(AxisReduction {
        direction_base: [d.x, d.y, d.z],
        twist,
        joint_rates: t.iter().copied().collect(),
        robot_mass: arm_mass,
        total_mass,
        payload_mass: model.payload.mass,
        group_gains,
        reference_gains,
        environment_stiffness: k_env,
        environment_damping: b_env,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduction_is_the_energy_of_the_constrained_motion() {
        // Kinetic energy of the arm moving at 1 m/s along n with fixed orientation equals
        // ½ M_R; the servo's restoring force for a displacement δx equals K_P δx.
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let q = [0.0, -1.0471975511965979, 1.124, 1.0471975511965979, 0.5235987755982989, 3.14159];
        let gains: Vec<PidGains> = crate::joints::table11_light_payload().to_vec();
        let r = reduce_translation(&model, &q, [0.0, 0.0, 2.0], &gains, &[0, 0, 0, 1, 1, 1], 2, None)
            .unwrap();
        assert_eq!(r.direction_base, [0.0, 0.0, 1.0]);
        // t moves the endpoint along z only
        let mut data = Data::new(&model);
        jacobians(&model, &mut data, &q).unwrap();
        let t = DVector::from_vec(r.joint_rates.clone());
        let tw = &data.jacobian_base * &t;
        for (i, want) in [0.0, 0.0, 1.0, 0.0, 0.0, 0.0].iter().enumerate() {
            assert!((tw[i] - want).abs() < 1e-9, "{tw}");
        }
        // the payload adds exactly its mass along a pure translation
        let mut full = Data::new(&model);
        crba(&model, &mut full, &q).unwrap();
        let m_full = (t.transpose() * &full.mass_matrix * &t)[(0, 0)];
        assert!((m_full - r.robot_mass - model.payload.mass).abs() < 1e-6 * m_full);
        // gains: Σ t² K, split by group
        let tot = r.total_gains();
        let want: f64 = (0..6).map(|j| r.joint_rates[j].powi(2) * gains[j].kp).sum();
        assert!((tot.kp - want).abs() < 1e-9 * want);
        assert!(r.group_gains[0].kp > 0.0 && r.group_gains[1].kp > 0.0);
        // a bad direction is refused
        assert!(reduce_translation(&model, &q, [0.0; 3], &gains, &[0; 6], 1, None).is_err());
        assert!(reduce_translation(&model, &q, [0.0, 0.0, 1.0], &gains, &[0, 0, 0, 1, 1, 2], 2, None)
            .is_err());
    }
}
