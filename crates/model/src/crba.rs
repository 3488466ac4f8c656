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

pub(crate) fn crba_after_fk(model: &Model, data: &mut Data) {
    let n = model.dof();
    // Composite inertias, tip to base.
    let mut m_acc = 0.0;
    let mut h_acc = Vector3::zeros();
    let mut i_acc = Matrix3::zeros();
    for i in (0..n).rev() {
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
    // Each joint's motion subspace once (the columns below reuse them).
    for i in 0..n {
        let (w, v) = motion_subspace(model, data, i);
        data.subspace_w[i] = w;
        data.subspace_v[i] = v;
    }
    for i in 0..n {
        let (w, v) = (data.subspace_w[i], data.subspace_v[i]);
        let (m, h, io) = (data.comp_mass[i], data.comp_h[i], data.comp_i[i]);
        // Spatial momentum of the subtree moving with (w, v): linear p, angular L about O.
        let p = v * m + w.cross(&h);
        let l = io * w + h.cross(&v);
        for j in 0..=i {
            let (wj, vj) = (&data.subspace_w[j], &data.subspace_v[j]);
            let mij = wj.dot(&l) + vj.dot(&p);
            data.mass_matrix[(j, i)] = mij;
            data.mass_matrix[(i, j)] = mij;
        }
        data.effective_inertia[i] = data.mass_matrix[(i, i)];
    }
}
