//! Spatial force (wrench) with explicit reference point and frame changes.
//!
//! A [`Wrench`] is a force and a torque *about a stated reference point*, both expressed in one
//! frame. Changing the reference point `from → to` keeps the force and adds the moment of the
//! force: `τ_to = τ_from + (from − to) × f`. Changing the frame only rotates both vectors.

use nalgebra::{Isometry3, Point3, Vector3};
use serde::{Deserialize, Serialize};

/// Force \[N\] and torque [N·m] about some reference point, in some frame (stated by the owner).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Wrench {
    /// Force \[N\].
    pub force: Vector3<f64>,
    /// Torque about the reference point [N·m].
    pub torque: Vector3<f64>,
}

impl Wrench {
    /// Zero wrench.
    pub fn zero() -> Self {
        Self::default()
    }

    /// Same wrench about another reference point (both points in the wrench's frame).
    pub fn shifted(&self, from: &Point3<f64>, to: &Point3<f64>) -> Self {
        Self {
            force: self.force,
            torque: self.torque + (from - to).cross(&self.force),
        }
    }

    /// Re-expresses a world-frame wrench taken about `reference_world` in the coordinates of
    /// `frame_world` (world ← frame), about the origin of that frame. This is how the contact
    /// wrench is reported "at the payload sensor": pass the sensor frame pose.
    pub fn in_frame(&self, reference_world: &Point3<f64>, frame_world: &Isometry3<f64>) -> Self {
        let origin = Point3::from(frame_world.translation.vector);
        let w = self.shifted(reference_world, &origin);
        let r_inv = frame_world.rotation.inverse();
        Self {
            force: r_inv * w.force,
            torque: r_inv * w.torque,
        }
    }

    /// Sum of two wrenches about the same point in the same frame.
    pub fn add(&self, other: &Self) -> Self {
        Self {
            force: self.force + other.force,
            torque: self.torque + other.torque,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn frame_change_preserves_point_force_moment() {
        // A single point force f at point p: the torque about any o is (p − o) × f.
        let p = Point3::new(0.3, -0.1, 0.7);
        let f = Vector3::new(2.0, -5.0, 1.5);
        let a = Point3::new(1.0, 2.0, 3.0);
        let w = Wrench {
            force: f,
            torque: (p - a).cross(&f),
        };
        let frame = Isometry3::from_parts(
            Translation3::new(-0.2, 0.4, 0.9),
            UnitQuaternion::from_euler_angles(0.3, -1.1, 2.0),
        );
        let local = w.in_frame(&a, &frame);
        let p_local = frame.inverse_transform_point(&p);
        let f_local = frame.inverse_transform_vector(&f);
        assert!((local.force - f_local).norm() < 1e-12);
        assert!((local.torque - p_local.coords.cross(&f_local)).norm() < 1e-12);
    }
}
