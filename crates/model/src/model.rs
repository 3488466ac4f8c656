//! The immutable robot [`Model`]: joints, Denavit-Hartenberg geometry, link inertias,
//! payload, and the frames of the user force handle and the payload contact sensor.
//!
//! A `Model` is built once (from a robot TOML file, see [`crate::robot`]) and never changes;
//! every algorithm takes it by shared reference together with a mutable [`crate::Data`]
//! workspace, as in Pinocchio.

use nalgebra::{Matrix3, Rotation3, Translation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::Pose;

/// The kind of a joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum JointKind {
    /// Rotation about the joint axis (the `z` axis of the previous DH frame); `q` in rad.
    Revolute,
    /// Translation along the joint axis; `q` in m.
    Prismatic,
    /// A screw joint: rotation `q` (rad) about the axis and simultaneous translation
    /// `pitch·q` (m) along it (the AdeptOne's joint 4).
    Screw {
        /// Lead of the screw per radian of rotation, m/rad (may be negative).
        pitch: f64,
    },
}

/// One row of a standard Denavit-Hartenberg table: `T = Rz(θ)·Tz(d)·Tx(a)·Rx(α)`.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct DhRow {
    /// Link length `a`, m.
    pub a: f64,
    /// Link twist `α`, rad.
    pub alpha: f64,
    /// Link offset `d`, m (for a prismatic joint: the constant part added to `q`).
    pub d: f64,
    /// Joint angle offset `θ`, rad (for a revolute joint: the constant part added to `q`).
    pub theta: f64,
}

/// Mass properties of a rigid body, expressed in the frame it is attached to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass, kg (≥ 0).
    pub mass: f64,
    /// Centre of mass in the body frame, m.
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, body-frame axes, kg·m².
    pub inertia_com: Matrix3<f64>,
}

impl Inertia {
    /// A body with no mass.
    pub fn zero() -> Self {
        Self {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia_com: Matrix3::zeros(),
        }
    }

    /// Combine `other`, whose frame is placed at `pose` in this body's frame, into this body.
    pub fn combined_with(&self, other: &Inertia, pose: &Pose) -> Inertia {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            return Inertia::zero();
        }
        let c_other = pose * nalgebra::Point3::from(other.com);
        let com = (self.com * self.mass + c_other.coords * other.mass) / m;
        let r = pose.rotation.matrix();
        let i_other = r * other.inertia_com * r.transpose();
        let shift = |mass: f64, d: Vector3<f64>| -> Matrix3<f64> {
            mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose())
        };
        let inertia_com = self.inertia_com
            + shift(self.mass, self.com - com)
            + i_other
            + shift(other.mass, c_other.coords - com);
        Inertia {
            mass: m,
            com,
            inertia_com,
        }
    }
}

/// One joint and the link it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Human-readable joint name (unique within the model).
    pub name: String,
    /// Revolute, prismatic or screw.
    pub kind: JointKind,
    /// The DH row of this joint (constant parts; `q` is added to `theta` or `d`).
    pub dh: DhRow,
    /// Lower position limit, rad or m.
    pub lower: f64,
    /// Upper position limit, rad or m.
    pub upper: f64,
    /// Velocity limit (absolute), rad/s or m/s.
    pub velocity_limit: f64,
    /// Effort limit (absolute), N·m or N.
    pub effort_limit: f64,
    /// Rating of the actuator with this joint's index (robot file `actuator_rating`): N
    /// for a linear actuator (heavy-lift actuators 0-2), N·m for a direct drive; `None`:
    /// a direct drive is rated at `effort_limit`.
    pub actuator_rating: Option<f64>,
    /// Mass properties of the link this joint moves, in its DH frame.
    pub link: Inertia,
}

impl Joint {
    /// The transform from the previous DH frame to this joint's DH frame at position `q`.
    #[inline]
    pub fn transform(&self, q: f64) -> Pose {
        let (theta, d) = match self.kind {
            JointKind::Revolute => (self.dh.theta + q, self.dh.d),
            JointKind::Prismatic => (self.dh.theta, self.dh.d + q),
            JointKind::Screw { pitch } => (self.dh.theta + q, self.dh.d + pitch * q),
        };
        dh_transform(theta, d, self.dh.a, self.dh.alpha)
    }

    /// `true` for a joint whose position is an angle (revolute or screw).
    pub fn is_angular(&self) -> bool {
        !matches!(self.kind, JointKind::Prismatic)
    }
}

/// `Rz(θ)·Tz(d)·Tx(a)·Rx(α)` as a pose.
#[inline]
pub fn dh_transform(theta: f64, d: f64, a: f64, alpha: f64) -> Pose {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    let r = Matrix3::new(ct, -st * ca, st * sa, st, ct * ca, -ct * sa, 0.0, sa, ca);
    Pose::from_parts(
        Translation3::new(a * ct, a * st, d),
        Rotation3::from_matrix_unchecked(r),
    )
}

/// A named frame rigidly attached to the last link (the contact sensor, the user handle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AttachedFrame {
    /// Pose of the frame in the last link's DH frame.
    pub pose_in_last_link: Pose,
}

/// The robot: an immutable description shared by the controller, the plant and the tools.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Robot name (file stem of its description).
    pub name: String,
    /// Free-text description and sources.
    pub description: String,
    /// The joints, base to tip.
    pub joints: Vec<Joint>,
    /// The payload, attached rigidly to the last link (mass properties in the last link frame).
    pub payload: Inertia,
    /// The endpoint: the payload contact sensor frame (the point the Jacobians refer to).
    pub endpoint: AttachedFrame,
    /// The user force handle frame.
    pub handle: AttachedFrame,
    /// The payload frame (thesis 2.1.1: at the payload centre of mass height; Z along the
    /// long axis), used for reporting payload motion.
    pub payload_frame: AttachedFrame,
    /// Pose of DH frame 0 in the world/base frame (identity for the thesis robots).
    pub base: Pose,
    /// Which Cartesian axes (vx, vy, vz, wx, wy, wz) the robot controls in resolved rate;
    /// their count equals the number of joints.
    pub task_axes: [bool; 6],
    /// Length that scales translational Jacobian rows in the singularity measure, m.
    pub characteristic_length: f64,
    /// Threshold of the singularity measure below which Cartesian commands are refused.
    pub singularity_threshold: f64,
    /// Default apparent gravity in the base frame, m/s².
    pub gravity: Vector3<f64>,
    /// The link inertia of the last link with the payload merged in (derived at build).
    pub(crate) bodies: Vec<Inertia>,
    /// Indices of the task rows (derived from `task_axes`).
    pub(crate) task_rows: Vec<usize>,
    /// `(sin α, cos α)` of each joint's constant DH twist (derived at build), so forward
    /// kinematics evaluates one `sin_cos` per joint instead of two.
    pub(crate) alpha_sin_cos: Vec<(f64, f64)>,
}

impl Model {
    /// Number of joints (degrees of freedom).
    #[inline]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Mass properties of the moving bodies, base to tip, each in its DH frame; the last
    /// includes the payload.
    pub fn bodies(&self) -> &[Inertia] {
        &self.bodies
    }

    /// Indices (0..6) of the task-space rows used for resolved rate and singularity checks.
    pub fn task_rows(&self) -> &[usize] {
        &self.task_rows
    }

    /// A copy of this model with another payload (mass properties in the last link frame).
    /// Use it for a controller whose payload knowledge differs from the plant's.
    pub fn with_payload(&self, payload: Inertia) -> Model {
        let mut m = self.clone();
        m.payload = payload;
        m.rebuild();
        m
    }

    /// Replaces the payload in place (the last body is recombined with it): allocation-free,
    /// so a controller may change its payload model between two samples. Equal to
    /// `*self = self.with_payload(payload)`.
    pub fn set_payload(&mut self, payload: Inertia) {
        self.payload = payload;
        if let (Some(last), Some(j)) = (self.bodies.last_mut(), self.joints.last()) {
            *last = j.link.combined_with(&self.payload, &Pose::identity());
        }
    }

    /// Recompute the derived fields after a change of a public field.
    pub fn rebuild(&mut self) {
        self.bodies = self.joints.iter().map(|j| j.link).collect();
        if let Some(last) = self.bodies.last_mut() {
            *last = last.combined_with(&self.payload, &Pose::identity());
        }
        self.task_rows = (0..6).filter(|&i| self.task_axes[i]).collect();
        self.alpha_sin_cos = self.joints.iter().map(|j| j.dh.alpha.sin_cos()).collect();
    }

    /// `true` when every joint position is inside its limits (inclusive).
    pub fn within_limits(&self, q: &[f64]) -> bool {
        q.len() == self.dof()
            && self
                .joints
                .iter()
                .zip(q)
                .all(|(j, &v)| v >= j.lower && v <= j.upper)
    }

    /// Index of a joint by name.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }
}
