//! Composite Rigid Body Algorithm: the joint-space mass matrix `M(q)` and the effective joint
//! inertias (eq. 2.8).
//!
//! Composite inertias are accumulated tip to base in the base frame in compact form (mass,
//! first moment `h = Σ m·c`, rotational inertia about the base origin); each column of `M`
//! is the projection of the spatial momentum of a subtree moving with one joint's motion
//! subspace onto the motion subspaces of that joint and its ancestors.

use nalgebra::{Matrix3, Vector3};

use crate::{forward_kinematics, Data, DimensionError, JointKind, Model};

/// Compute `data.mass_matrix` (n × n, symmetric) and `data.effective_inertia` (its
/// diagonal) at `q`. Allocation-free.
///
/// ```
/// use heavylift_model::{builtin, crba, Data};
/// let model = builtin("adept-one").unwrap();
/// let mut data = Data::new(&model);
/// crba(&model, &mut data, &[0.0, 1.0, 0.1, 0.0]).unwrap();
/// assert!((data.effective_inertia[2] - 3.85).abs() < 1e-9); // Table 17: I_eff3 = 3.85 kg
/// ```
pub fn crba(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DimensionError> {
    forward_kinematics(model, data, q)?;
    crba_after_fk(model, data);
    Ok(())
}

/// Motion subspace (angular, linear-at-base-origin) of joint `i` in the base frame.
#[inline]
fn motion_subspace(model: &Model, data: &Data, i: usize) -> (Vector3<f64>, Vector3<f64>) {
    let f = &data.frames[i];
    let z: Vector3<f64> = f.rotation.matrix().column(2).into_owned();
    let o = f.translation.vector;
    match model.joints[i].kind {
        JointKind::Revolute => (z, o.cross(&z)),
        JointKind::Prismatic => (Vector3::zeros(), z),
        JointKind::Screw { pitch } => (z, o.cross(&z) + z * pitch),
    }
}

/// Composite inertias of the subtrees rooted at bodies `first..n`, tip to base, into
/// `data.comp_*` (base frame: mass, first moment about the base origin, rotational inertia
/// about the base origin).
#[inline(always)]
fn composite_inertias(model: &Model, data: &mut Data, first: usize) {
    let n = model.dof();
    let mut m_acc = 0.0;
    let mut h_acc = Vector3::zeros();
    let mut i_acc = Matrix3::zeros();
    for i in (first..n).rev() {
        let body = &model.bodies[i];
        let frame = &data.frames[i + 1];
        let rot = frame.rotation.matrix();
        let c = frame.translation.vector + rot * body.com;
        let i_c = rot * body.inertia_com * rot.transpose();
        m_acc += body.mass;
        h_acc += c * body.mass;
        i_acc += i_c + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * body.mass;
        data.comp_mass[i] = m_acc;
        data.comp_h[i] = h_acc;
        data.comp_i[i] = i_acc;
    }
}

/// Spatial momentum (linear `p`, angular `L` about the base origin) of subtree `i` moving
/// with the motion subspace `(w, v)`.
#[inline(always)]
fn subtree_momentum(
    data: &Data,
    i: usize,
    w: &Vector3<f64>,
    v: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let (m, h, io) = (data.comp_mass[i], data.comp_h[i], data.comp_i[i]);
    (v * m + w.cross(&h), io * w + h.cross(v))
}

pub(crate) fn crba_after_fk(model: &Model, data: &mut Data) {
    let n = model.dof();
    composite_inertias(model, data, 0);
    // Each joint's motion subspace once (the columns below reuse them).
    for i in 0..n {
        let (w, v) = motion_subspace(model, data, i);
        data.subspace_w[i] = w;
        data.subspace_v[i] = v;
    }
    for i in 0..n {
        let (w, v) = (data.subspace_w[i], data.subspace_v[i]);
        let (p, l) = subtree_momentum(data, i, &w, &v);
        for j in 0..=i {
            let (wj, vj) = (&data.subspace_w[j], &data.subspace_v[j]);
            let mij = wj.dot(&l) + vj.dot(&p);
            data.mass_matrix[(j, i)] = mij;
            data.mass_matrix[(i, j)] = mij;
        }
        data.effective_inertia[i] = data.mass_matrix[(i, i)];
    }
}

/// The effective joint inertias (eq. 2.8) of joints `first..n` alone, written to
/// `data.effective_inertia[first..n]` (the other entries and the mass matrix are left as
/// they are): the diagonal of [`crba()`]'s mass matrix, bit for bit, without its
/// off-diagonal terms or the composite inertias of bodies before `first`. Kinematics must
/// already be in `data` ([`crate::forward_kinematics`] at the same `q`). For a controller's
/// friction observers, which need `M_jj` of their joints only. Allocation-free; `first ≥ n`
/// writes nothing. Errors only when `data` was built for another model.
///
/// ```
/// use heavylift_model::{builtin, crba, effective_inertias_after_fk, forward_kinematics, Data};
/// let model = builtin("heavy-lift-light").unwrap();
/// let q = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3];
/// let mut data = Data::new(&model);
/// forward_kinematics(&model, &mut data, &q).unwrap();
/// effective_inertias_after_fk(&model, &mut data, 3).unwrap();
/// let mut full = Data::new(&model);
/// crba(&model, &mut full, &q).unwrap();
/// assert_eq!(data.effective_inertia.as_slice()[3..], full.effective_inertia.as_slice()[3..]);
/// ```
pub fn effective_inertias_after_fk(
    model: &Model,
    data: &mut Data,
    first: usize,
) -> Result<(), DimensionError> {
    let n = model.dof();
    DimensionError::check("data (built for another model)", data.frames.len(), n + 1)?;
    composite_inertias(model, data, first);
    for i in first..n {
        let (w, v) = motion_subspace(model, data, i);
        let (p, l) = subtree_momentum(data, i, &w, &v);
        data.effective_inertia[i] = w.dot(&l) + v.dot(&p);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin;

    /// The diagonal-only inertias equal the full mass matrix's diagonal exactly, from every
    /// first joint, on every built-in robot at many configurations.
    #[test]
    fn effective_inertias_equal_the_mass_matrix_diagonal() {
        for (name, _) in crate::BUILTIN_ROBOTS {
            let model = builtin(name).unwrap();
            let n = model.dof();
            let (mut full, mut diag) = (Data::new(&model), Data::new(&model));
            for k in 0..40 {
                let s = k as f64 / 39.0;
                let q: Vec<f64> = model
                    .joints
                    .iter()
                    .enumerate()
                    .map(|(i, j)| j.lower + (j.upper - j.lower) * ((s + 0.29 * i as f64) % 1.0))
                    .collect();
                crba(&model, &mut full, &q).unwrap();
                for first in 0..=n {
                    diag.effective_inertia.fill(-1.0);
                    forward_kinematics(&model, &mut diag, &q).unwrap();
                    effective_inertias_after_fk(&model, &mut diag, first).unwrap();
                    for i in 0..n {
                        let want = if i < first {
                            -1.0
                        } else {
                            full.mass_matrix[(i, i)]
                        };
                        assert_eq!(
                            diag.effective_inertia[i], want,
                            "{name} first {first} joint {i}"
                        );
                    }
                }
            }
        }
    }
}
