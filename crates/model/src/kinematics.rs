//! Forward kinematics: the pose of every DH frame, the endpoint, the handle and the payload
//! frame, in the base frame.
//!
//! Each DH frame is composed from its parent with the DH transform
//! `Rz(θ)·Tz(d)·Tx(a)·Rx(α)` written out by hand (`compose_dh`): the constant twist's
//! `(sin α, cos α)` is cached in the [`Model`] at build, so a joint costs one `sin_cos`, and the
//! structural zero of the DH rotation (row 3, column 1) is skipped. The products are summed in
//! the order nalgebra's `Isometry * Isometry` uses, so the poses equal
//! `frames[i] * joint.transform(q[i])` exactly (tested).

use nalgebra::{Matrix3, Translation3, Vector3};

use crate::{Data, DimensionError, JointKind, Model, Pose};

/// Compute `data.frames`, `data.endpoint`, `data.handle` and `data.payload_frame` at `q`.
///
/// Allocation-free. Errors only when `q` has the wrong length.
///
/// ```
/// use heavylift_model::{builtin, forward_kinematics, Data};
/// let model = builtin("heavy-lift-light").unwrap();
/// let mut data = Data::new(&model);
/// forward_kinematics(&model, &mut data, &[0.0, -1.2, 1.1, 0.8, 0.5, 0.3]).unwrap();
/// let p = data.endpoint.translation.vector; // endpoint position, base frame, m
/// assert!(p.norm() > 1.0);
/// ```
pub fn forward_kinematics(model: &Model, data: &mut Data, q: &[f64]) -> Result<(), DimensionError> {
    let n = model.dof();
    DimensionError::check("q", q.len(), n)?;
    if data.frames.len() != n + 1 {
        return Err(DimensionError {
            what: "data (built for another model)",
            got: data.frames.len(),
            expected: n + 1,
        });
    }
    data.frames[0] = model.base;
    for (i, (joint, &(sa, ca))) in model.joints.iter().zip(&model.alpha_sin_cos).enumerate() {
        let (theta, d) = match joint.kind {
            JointKind::Revolute => (joint.dh.theta + q[i], joint.dh.d),
            JointKind::Prismatic => (joint.dh.theta, joint.dh.d + q[i]),
            JointKind::Screw { pitch } => (joint.dh.theta + q[i], joint.dh.d + pitch * q[i]),
        };
        let (st, ct) = theta.sin_cos();
        data.frames[i + 1] = compose_dh(&data.frames[i], st, ct, sa, ca, joint.dh.a, d);
    }
    let last = data.frames[n];
    data.endpoint = last * model.endpoint.pose_in_last_link;
    data.handle = last * model.handle.pose_in_last_link;
    data.payload_frame = last * model.payload_frame.pose_in_last_link;
    Ok(())
}

/// `parent · Rz(θ)·Tz(d)·Tx(a)·Rx(α)` from `(sin θ, cos θ)`, `(sin α, cos α)`, `a` and `d`.
///
/// Column `c` of the rotation is `P₀·R₀c + P₁·R₁c + P₂·R₂c` summed left to right (nalgebra's
/// order), the zero `R₂₀` left out; the translation is `p + P·(a cos θ, a sin θ, d)`.
#[inline(always)]
fn compose_dh(parent: &Pose, st: f64, ct: f64, sa: f64, ca: f64, a: f64, d: f64) -> Pose {
    let p = parent.rotation.matrix();
    let (p0, p1, p2) = (p.column(0), p.column(1), p.column(2));
    // The DH rotation's columns: (ct, st, 0), (−st·ca, ct·ca, sa), (st·sa, −ct·sa, ca).
    let (r01, r11, r21) = (-st * ca, ct * ca, sa);
    let (r02, r12, r22) = (st * sa, -ct * sa, ca);
    let c0: Vector3<f64> = p0 * ct + p1 * st;
    let c1: Vector3<f64> = p0 * r01 + p1 * r11 + p2 * r21;
    let c2: Vector3<f64> = p0 * r02 + p1 * r12 + p2 * r22;
    let (tx, ty) = (a * ct, a * st);
    let t: Vector3<f64> = parent.translation.vector + (p0 * tx + p1 * ty + p2 * d);
    Pose::from_parts(
        Translation3::from(t),
        nalgebra::Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[c0, c1, c2])),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin;

    /// The hand-composed frames equal nalgebra's `frames[i] * joint.transform(q[i])` (the
    /// implementation before the cached twist) at many configurations of every built-in robot.
    #[test]
    fn frames_equal_composed_dh_transforms() {
        for (name, _) in crate::BUILTIN_ROBOTS {
            let model = builtin(name).unwrap();
            let n = model.dof();
            let mut data = Data::new(&model);
            let mut state = 0x2545_f491_4f6c_dd1du64;
            for _ in 0..500 {
                let q: Vec<f64> = model
                    .joints
                    .iter()
                    .map(|j| {
                        state ^= state << 13;
                        state ^= state >> 7;
                        state ^= state << 17;
                        let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                        j.lower - 0.5 + (j.upper - j.lower + 1.0) * u
                    })
                    .collect();
                forward_kinematics(&model, &mut data, &q).unwrap();
                let mut frame = model.base;
                for i in 0..n {
                    frame *= model.joints[i].transform(q[i]);
                    assert_eq!(data.frames[i + 1], frame, "{name} frame {}", i + 1);
                }
                assert_eq!(data.endpoint, frame * model.endpoint.pose_in_last_link);
            }
        }
    }
}
