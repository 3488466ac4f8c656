//! # heavylift-model
//!
//! The robot model of heavylift: an immutable [`Model`] (joints, standard Denavit-Hartenberg
//! geometry, link inertias, payload, the user-handle and payload-sensor frames) and a mutable
//! [`Data`] workspace built once from it, as in Pinocchio. Algorithms are free functions
//! `algorithm(&model, &mut data, inputs…)` that write documented fields of `data`; none of
//! them allocates, so the controller and the simulator call them in their real-time paths.
//!
//! | algorithm | file | writes |
//! |---|---|---|
//! | [`forward_kinematics`] | `kinematics.rs` | `frames`, `endpoint`, `handle`, `payload_frame` |
//! | [`jacobians`] | `jacobian.rs` | `jacobian_base` (eq. 2.3), `jacobian_endpoint` (eq. 2.13) |
//! | [`singularity_measure`] | `jacobian.rs` | returns a dimensionless measure |
//! | [`rnea()`], [`gravity_torques`] | `rnea.rs` | `tau`, `gravity_torque` |
//! | [`rnea_moving_base`] | `rnea.rs` | `tau` on a rotating, accelerating base ([`MovingBase`]) |
//! | [`crba()`] | `crba.rs` | `mass_matrix`, `effective_inertia` (eq. 2.8) |
//! | [`forward_dynamics`] | `dynamics.rs` | `qdd`, `nle`, `mass_matrix` |
//! | [`dynamics_terms_after_fk`] | `dynamics.rs` | `nle`, `mass_matrix` (kinematics already in `data`) |
//! | [`dynamics_terms_after_fk_moving_base`] | `dynamics.rs` | the same on a moving base |
//! | [`cartesian_inertia`] | `dynamics.rs` | returns Λ (Appendix A 'cinertia'; allocates) |
//! | [`urdf::to_urdf`] | `urdf.rs` | a URDF string of the same model |
//!
//! Frames: "base" is the robot base frame (manipulator coordinate system of thesis 2.1.1:
//! Z up, X forward); DH frame `i` is attached to link `i`; the endpoint is the payload
//! contact sensor frame on link 6 (3.3: "a simulated force sensor is placed at the end of
//! link 6"). Units are SI: m, rad, kg, N, N·m, s.
//!
//! Robot descriptions are TOML files ([`robot`]); the three built-ins (`heavy-lift-light`,
//! `heavy-lift-heavy`, `adept-one`) are embedded from the repository's `robots/` folder and
//! document the source of every number.
//!
//! Friction laws shared by the plant, the controller and the fitter are in [`friction`].

pub mod actuation;
pub mod crba;
pub mod data;
pub mod dynamics;
pub mod friction;
pub mod io;
pub mod jacobian;
pub mod kinematics;
pub mod linalg;
pub mod model;
pub mod param_error;
pub mod rnea;
pub mod robot;
pub mod urdf;

pub use crba::{crba, effective_inertias_after_fk};
pub use data::Data;
pub use dynamics::{
    cartesian_inertia, dynamics_terms_after_fk, dynamics_terms_after_fk_moving_base,
    forward_dynamics, DynamicsError,
};
pub use io::{Commands, Hardware, Measurements, Wrench};
pub use jacobian::{jacobians, jacobians_after_fk, singularity_measure};
pub use kinematics::forward_kinematics;
pub use model::{dh_transform, AttachedFrame, DhRow, Inertia, Joint, JointKind, Model};
pub use param_error::ParamError;
pub use rnea::{gravity_torques, gravity_torques_after_fk, rnea, rnea_moving_base, MovingBase};
pub use robot::{builtin, load, parse, RobotError, BUILTIN_ROBOTS};

/// A rigid transform (rotation matrix + translation). `a * b` composes; `pose * point` maps.
pub type Pose = nalgebra::IsometryMatrix3<f64>;

/// An input slice had the wrong length.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("{what}: expected length {expected}, got {got}")]
pub struct DimensionError {
    /// Which input.
    pub what: &'static str,
    /// Its length.
    pub got: usize,
    /// The length required.
    pub expected: usize,
}

impl DimensionError {
    /// `Ok` when `got == expected`.
    #[inline]
    pub fn check(what: &'static str, got: usize, expected: usize) -> Result<(), DimensionError> {
        if got == expected {
            Ok(())
        } else {
            Err(DimensionError {
                what,
                got,
                expected,
            })
        }
    }
}
