//! Pose helpers of the rig: `Pose` to `Isometry3`, the yaw of a SCARA endpoint, and the
//! inverse kinematics that places a start pose (not real-time).

use heavylift_model::{jacobians, Data, Model, Pose};
use nalgebra::{DMatrix, DVector, Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

/// The isometry of a model pose.
pub fn to_isometry(p: &Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.translation.vector),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    )
}

/// Yaw (about the base z axis) of a rotation, rad: the heading of its x axis in the base
/// x-y plane. For a SCARA endpoint `Rz(ψ)·Rx(π)` this is ψ.
pub fn yaw_of(r: &Rotation3<f64>) -> f64 {
    let m = r.matrix();
    m[(1, 0)].atan2(m[(0, 0)])
}

/// `a` wrapped to [−π, π).
pub fn wrap_angle(a: f64) -> f64 {
    (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
}

/// Joint positions that put the endpoint at `target` (base frame) in the model's task axes
/// (`Model::task_rows`: all six for a 6-joint arm; vx, vy, vz, ωz for the SCARA, whose
/// target rotation must then be a turn about base z of its endpoint's `Rx(π)`), by Newton
/// iterations on those rows of the base Jacobian from `q_start`. The rotation error is the
/// scaled axis of `target·current⁻¹`. Errors: a singular Jacobian, no convergence to
/// 1e-9 (position m + rotation rad), or a solution outside the joint limits. Not real-time.
pub fn solve_ik(
    model: &Model,
    q_start: &[f64],
    target: &Isometry3<f64>,
) -> Result<Vec<f64>, String> {
    let n = model.dof();
    let rows = model.task_rows().to_vec();
    if rows.len() != n {
        return Err(format!(
            "{} task axes for {n} joints: inverse kinematics needs a square task Jacobian",
            rows.len()
        ));
    }
    let mut q = q_start.to_vec();
    let mut data = Data::new(model);
    let error = |data: &Data| {
        let cur = to_isometry(&data.endpoint);
        let dp = target.translation.vector - cur.translation.vector;
        let dr = (target.rotation * cur.rotation.inverse()).scaled_axis();
        let full = [dp.x, dp.y, dp.z, dr.x, dr.y, dr.z];
        DVector::from_iterator(rows.len(), rows.iter().map(|&r| full[r]))
    };
    for _ in 0..100 {
        jacobians(model, &mut data, &q).map_err(|e| e.to_string())?;
        let e = error(&data);
        if e.amax() < 1e-13 {
            break;
        }
        let j = DMatrix::from_fn(n, n, |r, c| data.jacobian_base[(rows[r], c)]);
        let dq = j
            .lu()
            .solve(&e)
            .ok_or_else(|| "singular Jacobian".to_string())?;
        for i in 0..n {
            q[i] += dq[i];
        }
    }
    jacobians(model, &mut data, &q).map_err(|e| e.to_string())?;
    let e = error(&data);
    let err = Vector3::new(e[0], e[1], e[2]).norm() + e.rows(3, n - 3).norm();
    // Rows the task does not control (the SCARA's roll and pitch) must already agree.
    let cur = to_isometry(&data.endpoint);
    let rot_err = (target.rotation * cur.rotation.inverse()).angle();
    if err.is_nan() || err >= 1e-9 || rot_err >= 1e-9 {
        return Err(format!(
            "did not converge (residual {:.3e})",
            err.max(rot_err)
        ));
    }
    if !model.within_limits(&q) {
        return Err(format!("solution {q:?} is outside the joint limits"));
    }
    Ok(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ik_reaches_six_and_four_axis_targets() {
        for (robot, q0) in [
            (
                "heavy-lift-light",
                crate::experiments::insertion::default_q_ref(),
            ),
            ("adept-one", vec![0.0, 1.5, 0.01, 0.0]),
        ] {
            let model = heavylift_model::builtin(robot).unwrap();
            let mut data = Data::new(&model);
            let mut q = q0.clone();
            q[0] += 0.05;
            q[1] += 0.03;
            heavylift_model::forward_kinematics(&model, &mut data, &q).unwrap();
            let target = to_isometry(&data.endpoint);
            let sol = solve_ik(&model, &q0, &target).unwrap();
            heavylift_model::forward_kinematics(&model, &mut data, &sol).unwrap();
            let got = to_isometry(&data.endpoint);
            assert!((got.translation.vector - target.translation.vector).norm() < 1e-9);
            assert!((got.rotation.inverse() * target.rotation).angle() < 1e-9);
        }
        // A SCARA cannot reach a tilted endpoint: refused, not silently wrong.
        let model = heavylift_model::builtin("adept-one").unwrap();
        let mut data = Data::new(&model);
        let q0 = [0.0, 1.5, 0.01, 0.0];
        heavylift_model::forward_kinematics(&model, &mut data, &q0).unwrap();
        let tilted =
            to_isometry(&data.endpoint) * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.1);
        assert!(solve_ik(&model, &q0, &tilted).is_err());
    }

    #[test]
    fn yaw_and_wrap() {
        let r = Rotation3::from_axis_angle(&Vector3::z_axis(), 0.3)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI);
        assert!((yaw_of(&r) - 0.3).abs() < 1e-12);
        assert!((wrap_angle(3.0 * std::f64::consts::PI) + std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-15);
    }
}
