//! A minimal free rigid body used only by the tests of this crate (the real plant integrates
//! the multibody model). Semi-implicit (symplectic) Euler: velocities first from the forces
//! at the current state, then positions from the new velocities; the orientation is advanced
//! by the exponential map of ω·dt.

#![allow(dead_code)]

use heavylift_sim::contact::{ContactModel, ContactOutput, PayloadState};
use nalgebra::{Isometry3, Matrix3, Point3, UnitQuaternion, Vector3};

/// Standard gravity used by the tests [m/s²].
pub const G: f64 = 9.81;

/// A free rigid body whose frame origin is its centre of mass.
#[derive(Clone, Copy, Debug)]
pub struct RigidBody {
    /// Mass [kg].
    pub mass: f64,
    /// Inertia about the centre of mass, body frame [kg·m²].
    pub inertia_body: Matrix3<f64>,
    /// Pose world ← body.
    pub pose: Isometry3<f64>,
    /// Linear velocity of the centre of mass, world [m/s].
    pub velocity: Vector3<f64>,
    /// Angular velocity, world [rad/s].
    pub omega: Vector3<f64>,
}

impl RigidBody {
    /// A body at rest at `pose`.
    pub fn new(mass: f64, inertia_body: Matrix3<f64>, pose: Isometry3<f64>) -> Self {
        Self {
            mass,
            inertia_body,
            pose,
            velocity: Vector3::zeros(),
            omega: Vector3::zeros(),
        }
    }

    /// State as seen by the contact model.
    pub fn state(&self) -> PayloadState {
        PayloadState {
            pose_world: self.pose,
            linear_velocity_world: self.velocity,
            angular_velocity_world: self.omega,
        }
    }

    /// Centre of mass (world).
    pub fn com(&self) -> Point3<f64> {
        Point3::from(self.pose.translation.vector)
    }

    /// Kinetic energy [J].
    pub fn kinetic_energy(&self) -> f64 {
        let r = self.pose.rotation.to_rotation_matrix();
        let wb = r.transpose() * self.omega;
        0.5 * self.mass * self.velocity.norm_squared() + 0.5 * wb.dot(&(self.inertia_body * wb))
    }

    /// Kinetic + gravitational potential (z up, zero at z = 0) [J].
    pub fn mechanical_energy(&self) -> f64 {
        self.kinetic_energy() + self.mass * G * self.pose.translation.vector.z
    }

    /// One step with a total force and torque about the centre of mass (world).
    pub fn step(&mut self, force: &Vector3<f64>, torque: &Vector3<f64>, dt: f64) {
        self.velocity += force / self.mass * dt;
        let r = self.pose.rotation.to_rotation_matrix();
        let wb = r.transpose() * self.omega;
        let tb = r.transpose() * torque;
        let iw = self.inertia_body * wb;
        let inv = self
            .inertia_body
            .try_inverse()
            .unwrap_or_else(Matrix3::zeros);
        let wb = wb + inv * (tb - wb.cross(&iw)) * dt;
        self.omega = r * wb;
        self.pose.translation.vector += self.velocity * dt;
        self.pose.rotation = UnitQuaternion::from_scaled_axis(self.omega * dt) * self.pose.rotation;
    }

    /// One coupled step: contact wrench about the centre of mass + gravity + `applied`
    /// (force at the centre of mass, world). Returns the contact output.
    pub fn step_with_contact(
        &mut self,
        contact: &mut ContactModel,
        applied: &Vector3<f64>,
        dt: f64,
    ) -> ContactOutput {
        let out = contact
            .step(&self.state(), &self.com(), dt)
            .expect("finite state");
        let f = out.wrench_world.force + applied + Vector3::new(0.0, 0.0, -self.mass * G);
        self.step(&f, &out.wrench_world.torque, dt);
        out
    }
}

/// Inertia of a solid cube of side `s` (isotropic).
pub fn cube_inertia(mass: f64, side: f64) -> Matrix3<f64> {
    Matrix3::identity() * (mass * side * side / 6.0)
}

/// Inertia of a solid sphere.
pub fn sphere_inertia(mass: f64, radius: f64) -> Matrix3<f64> {
    Matrix3::identity() * (0.4 * mass * radius * radius)
}
