//! Forward dynamics `q̈ = M⁻¹(τ − h(q, q̇))` and the Cartesian endpoint inertia.

use nalgebra::{DMatrix, Vector3};

use crate::linalg::{cholesky_into, cholesky_solve_in_place};
use crate::{crba::crba_after_fk, forward_kinematics, jacobians, rnea::rnea_after_fk};
use crate::{Data, DimensionError, Model};

/// Error of forward dynamics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DynamicsError {
    /// An input had the wrong length.
    #[error(transparent)]
    Dimension(#[from] DimensionError),
    /// The mass matrix is not positive definite (a massless chain or non-finite state).
    #[error("mass matrix is not positive definite (non-finite state or massless chain)")]
    SingularMassMatrix,
}

/// Joint accelerations for applied joint torques `tau` (N·m or N), written to `data.qdd`.
/// Also leaves `data.mass_matrix` and `data.nle` (= `C q̇ + g`) at this state.
/// Allocation-free.
///
/// ```
/// use heavylift_model::{builtin, forward_dynamics, Data};
/// use nalgebra::Vector3;
/// let model = builtin("heavy-lift-light").unwrap();
/// let mut data = Data::new(&model);
/// let q = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3];
/// forward_dynamics(&model, &mut data, &q, &[0.0; 6], &[0.0; 6], &Vector3::new(0.0, 0.0, -9.81)).unwrap();
/// assert!(data.qdd.iter().all(|a| a.is_finite()));
/// ```
pub fn forward_dynamics(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    gravity_base: &Vector3<f64>,
) -> Result<(), DynamicsError> {
    let n = model.dof();
    DimensionError::check("qd", qd.len(), n)?;
    DimensionError::check("tau", tau.len(), n)?;
    forward_kinematics(model, data, q)?;
    let zeros = [0.0; 16];
    if n > zeros.len() {
        return Err(DimensionError {
            what: "dof (max 16)",
            got: n,
            expected: 16,
        }
        .into());
    }
    rnea_after_fk(model, data, qd, &zeros[..n], gravity_base);
    data.nle.copy_from(&data.tau);
    crba_after_fk(model, data);
    if !cholesky_into(&data.mass_matrix, &mut data.chol) {
        return Err(DynamicsError::SingularMassMatrix);
    }
    for ((a, t), h) in data.qdd.iter_mut().zip(tau).zip(data.nle.iter()) {
        *a = t - h;
    }
    cholesky_solve_in_place(&data.chol, &mut data.qdd);
    Ok(())
}

/// The Cartesian inertia at the endpoint restricted to the model's task axes,
/// `Λ = (J M⁻¹ Jᵀ)⁻¹` with `J` the task rows of the base-frame Jacobian (Appendix A's
/// 'cinertia'). Rows/columns follow `model.task_rows()`; units kg (translation) and kg·m²
/// (rotation). Not real-time (allocates). Returns `None` at a singular configuration.
pub fn cartesian_inertia(model: &Model, data: &mut Data, q: &[f64]) -> Option<DMatrix<f64>> {
    jacobians(model, data, q).ok()?;
    forward_kinematics(model, data, q).ok()?;
    crba_after_fk(model, data);
    let rows = model.task_rows();
    let n = model.dof();
    let mut j = DMatrix::zeros(rows.len(), n);
    for (r, &row) in rows.iter().enumerate() {
        for c in 0..n {
            j[(r, c)] = data.jacobian_base[(row, c)];
        }
    }
    let m_inv = data.mass_matrix.clone().try_inverse()?;
    let a = &j * m_inv * j.transpose();
    a.try_inverse()
}
