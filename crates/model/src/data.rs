//! The mutable [`Data`] workspace: every buffer the algorithms write, allocated once from a
//! [`Model`] so that the algorithms themselves never allocate.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::{Model, Pose};

/// Preallocated results and scratch space for one [`Model`].
///
/// Build it once with [`Data::new`] and pass it to the algorithms of this crate; each writes
/// its documented fields. Sizes: `n` = number of joints.
#[derive(Clone, Debug)]
pub struct Data {
    /// Pose of every DH frame in the base frame, `n + 1` entries (index 0 is DH frame 0).
    /// Written by [`crate::forward_kinematics`].
    pub frames: Vec<Pose>,
    /// Pose of the endpoint (payload contact sensor) frame in the base frame.
    pub endpoint: Pose,
    /// Pose of the user handle frame in the base frame.
    pub handle: Pose,
    /// Pose of the payload frame in the base frame.
    pub payload_frame: Pose,
    /// Geometric Jacobian at the endpoint, 6 × n, rows (vx, vy, vz, wx, wy, wz) of the
    /// endpoint origin, expressed in the base frame (eq. 2.3). Written by [`crate::jacobians`].
    pub jacobian_base: DMatrix<f64>,
    /// The same Jacobian expressed in the endpoint frame (eq. 2.13), 6 × n.
    pub jacobian_endpoint: DMatrix<f64>,
    /// Joint torques from [`crate::rnea()`], n (N·m or N).
    pub tau: DVector<f64>,
    /// Gravity torques from [`crate::gravity_torques`]: the torque that holds the arm still
    /// against the apparent gravity, n.
    pub gravity_torque: DVector<f64>,
    /// Nonlinear effects `h(q, q̇) = C(q, q̇)q̇ + g(q)` from [`crate::forward_dynamics`], n.
    pub nle: DVector<f64>,
    /// Joint-space mass matrix from [`crate::crba()`], n × n (symmetric, full).
    pub mass_matrix: DMatrix<f64>,
    /// Joint accelerations from [`crate::forward_dynamics`], n.
    pub qdd: DVector<f64>,
    /// Effective joint inertia (eq. 2.8): the inertia of the links beyond each joint about
    /// that joint, the diagonal of the mass matrix, n. Written by [`crate::crba()`].
    pub effective_inertia: DVector<f64>,
    // ---- scratch (documented for completeness; contents are unspecified between calls)
    /// Angular velocity of each body, base frame.
    pub(crate) omega: Vec<Vector3<f64>>,
    /// Angular acceleration of each body, base frame.
    pub(crate) domega: Vec<Vector3<f64>>,
    /// Linear acceleration of each frame origin, base frame.
    pub(crate) acc: Vec<Vector3<f64>>,
    /// Per-body force (base frame) in the RNEA backward pass.
    pub(crate) force: Vec<Vector3<f64>>,
    /// Per-body moment (base frame) in the RNEA backward pass.
    pub(crate) moment: Vec<Vector3<f64>>,
    /// Composite inertia per body: mass.
    pub(crate) comp_mass: Vec<f64>,
    /// Composite inertia per body: first moment `Σ m·c` about the base origin.
    pub(crate) comp_h: Vec<Vector3<f64>>,
    /// Composite inertia per body: rotational inertia about the base origin.
    pub(crate) comp_i: Vec<nalgebra::Matrix3<f64>>,
    /// Motion subspace of each joint, angular part, base frame (CRBA).
    pub(crate) subspace_w: Vec<Vector3<f64>>,
    /// Motion subspace of each joint, linear part at the base origin, base frame (CRBA).
    pub(crate) subspace_v: Vec<Vector3<f64>>,
    /// Cholesky factor scratch, n × n.
    pub(crate) chol: DMatrix<f64>,
}

impl Data {
    /// Allocate every buffer for `model`.
    pub fn new(model: &Model) -> Self {
        let n = model.dof();
        Self {
            frames: vec![Pose::identity(); n + 1],
            endpoint: Pose::identity(),
            handle: Pose::identity(),
            payload_frame: Pose::identity(),
            jacobian_base: DMatrix::zeros(6, n),
            jacobian_endpoint: DMatrix::zeros(6, n),
            tau: DVector::zeros(n),
            gravity_torque: DVector::zeros(n),
            nle: DVector::zeros(n),
            mass_matrix: DMatrix::zeros(n, n),
            qdd: DVector::zeros(n),
            effective_inertia: DVector::zeros(n),
            omega: vec![Vector3::zeros(); n + 1],
            domega: vec![Vector3::zeros(); n + 1],
            acc: vec![Vector3::zeros(); n + 1],
            force: vec![Vector3::zeros(); n + 1],
            moment: vec![Vector3::zeros(); n + 1],
            comp_mass: vec![0.0; n],
            comp_h: vec![Vector3::zeros(); n],
            comp_i: vec![nalgebra::Matrix3::zeros(); n],
            subspace_w: vec![Vector3::zeros(); n],
            subspace_v: vec![Vector3::zeros(); n],
            chol: DMatrix::zeros(n, n),
        }
    }
}
