//! Spatial force (wrench) with explicit reference point and frame changes.
//!
//! A [`Wrench`] is a force and a torque *about a stated reference point*, both expressed in one
//! frame. Changing the reference point `from → to` keeps the force and adds the moment of the
//! force: `τ_to = τ_from + (from − to) × f`. Changing the frame only rotates both vectors.

//! The type is the hardware interface's ([`heavylift_model::io::Wrench`]), re-exported so the
//! plant, the controller and the contact model share one definition.

pub use heavylift_model::io::Wrench;

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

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
