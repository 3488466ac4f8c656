//! Geometric Jacobians at the endpoint (eq. 2.3 in the base frame, eq. 2.13 in the endpoint
//! frame) and the singularity measure used to guard resolved-rate control.

use nalgebra::Vector3;

use crate::{forward_kinematics, Data, DimensionError, JointKind, Model};

/// Compute forward kinematics and both endpoint Jacobians at `q`.
///
/// `data.jacobian_base` (6 × n): rows (vx, vy, vz, wx, wy, wz) of the endpoint origin in the
/// base frame; `data.jacobian_endpoint`: the same twist expressed in the endpoint frame.
/// Allocation-free.
///
/// ```
/// use heavylift_model::{builtin, jacobians, Data};
/// let model = builtin("adept-one").unwrap();
/// let mut data = Data::new(&model);
/// jacobians(&model, &mut data, &[0.3, 1.0, 0.1, 0.0]).unwrap();
/// assert_eq!(data.jacobian_base.shape(), (6, 4));
/// ```
pub fn jacobians(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DimensionError> {
    forward_kinematics(model, data, q)?;
    jacobian_columns(model, data);
    Ok(())
}

/// [`jacobians`] with the kinematics already in `data` ([`forward_kinematics`] at the same
/// `q`): the same Jacobians bit for bit. Allocation-free. Errors only when `data` was built
/// for another model.
pub fn jacobians_after_fk(model: &Model, data: &mut Data) -> Result<(), DimensionError> {
    DimensionError::check(
        "data (built for another model)",
        data.frames.len(),
        model.dof() + 1,
    )?;
    jacobian_columns(model, data);
    Ok(())
}

fn jacobian_columns(model: &Model, data: &mut Data) {
    let p_e = data.endpoint.translation.vector;
    let r_e = *data.endpoint.rotation.matrix();
    for (i, joint) in model.joints.iter().enumerate() {
        let f = &data.frames[i];
        let z: Vector3<f64> = f.rotation.matrix().column(2).into_owned();
        let o = f.translation.vector;
        let (v, w) = match joint.kind {
            JointKind::Revolute => (z.cross(&(p_e - o)), z),
            JointKind::Prismatic => (z, Vector3::zeros()),
            JointKind::Screw { pitch } => (z.cross(&(p_e - o)) + z * pitch, z),
        };
        let ve = r_e.transpose() * v;
        let we = r_e.transpose() * w;
        for k in 0..3 {
            data.jacobian_base[(k, i)] = v[k];
            data.jacobian_base[(k + 3, i)] = w[k];
            data.jacobian_endpoint[(k, i)] = ve[k];
            data.jacobian_endpoint[(k + 3, i)] = we[k];
        }
    }
}

/// The singularity measure: `|det(J_task)|` of the base Jacobian restricted to the model's
/// task rows, with translational rows divided by `model.characteristic_length` so the
/// measure is dimensionless. Zero at a kinematic singularity (heavy-lift: joint 5 at 0 or
/// 180°; AdeptOne: joint 2 straight). Reads `data.jacobian_base` (call [`jacobians`] first).
/// Allocation-free.
pub fn singularity_measure(model: &Model, data: &mut Data) -> f64 {
    use crate::linalg::{determinant_small, SMALL};
    let n = model.dof();
    if n > SMALL {
        return 0.0;
    }
    let l = model.characteristic_length.max(f64::MIN_POSITIVE);
    let mut task = [[0.0; SMALL]; SMALL];
    for (r, &row) in model.task_rows().iter().enumerate().take(n) {
        let scale = if row < 3 { 1.0 / l } else { 1.0 };
        for c in 0..n {
            task[r][c] = data.jacobian_base[(row, c)] * scale;
        }
    }
    determinant_small(&mut task, n).abs()
}
