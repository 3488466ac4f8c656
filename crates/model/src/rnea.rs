//! Recursive Newton-Euler inverse dynamics with an arbitrary apparent gravity vector.
//!
//! All quantities are propagated in the base frame (the DH frames' origins and `z` axes
//! come from forward kinematics); moments are taken about each joint's axis origin.
//! The apparent gravity `g_app` (base frame, m/s²) is gravity minus the base's linear
//! acceleration (2.2.2): it enters as a fictitious base acceleration `−g_app`, so the same
//! function compensates gravity and translational ship motion.
//!
//! [`rnea_moving_base`] adds the base's rotation (a ship's roll and pitch rates and
//! accelerations, [`MovingBase`]): the propagation starts from the base's angular velocity
//! and acceleration instead of zero, which brings in every centrifugal, Coriolis and Euler
//! term of the rotating deck. [`rnea`] is the same recursion with a base at rest.

use nalgebra::Vector3;

use crate::{forward_kinematics, Data, DimensionError, JointKind, Model};

/// Inverse dynamics `τ = M(q)q̈ + C(q,q̇)q̇ + g(q)`, written to `data.tau`.
///
/// `gravity_base` is the apparent gravity vector in the base frame (e.g. `(0, 0, −9.81)`);
/// `g(q)` is the torque that holds the arm still against it. Allocation-free.
///
/// ```
/// use heavylift_model::{builtin, rnea, Data};
/// use nalgebra::Vector3;
/// let model = builtin("heavy-lift-light").unwrap();
/// let mut data = Data::new(&model);
/// let q = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3];
/// rnea(&model, &mut data, &q, &[0.0; 6], &[0.0; 6], &Vector3::new(0.0, 0.0, -9.81)).unwrap();
/// assert!(data.tau[1].abs() > 100.0); // joint 2 carries the arm
/// ```
pub fn rnea(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    gravity_base: &Vector3<f64>,
) -> Result<(), DimensionError> {
    let n = model.dof();
    DimensionError::check("qd", qd.len(), n)?;
    DimensionError::check("qdd", qdd.len(), n)?;
    forward_kinematics(model, data, q)?;
    rnea_after_fk(model, data, qd, qdd, gravity_base);
    Ok(())
}

/// The motion of a robot's base (a ship deck) at one instant, everything in the base frame.
///
/// `q̇`, `q̈` and the torques stay relative to the base; this carries what the base adds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MovingBase {
    /// Apparent gravity at the base-frame origin, `g − a_origin` \[m/s²\], base frame:
    /// gravity minus the origin's absolute linear acceleration (2.2.2). Default `(0, 0, −9.81)`.
    pub apparent_gravity_base: Vector3<f64>,
    /// Absolute angular velocity of the base \[rad/s\], base frame. Default zero.
    pub angular_velocity_base: Vector3<f64>,
    /// Absolute angular acceleration of the base \[rad/s²\], base frame. Default zero.
    pub angular_acceleration_base: Vector3<f64>,
}

impl MovingBase {
    /// A base that does not rotate, under the apparent gravity `gravity_base` (base frame).
    pub fn fixed(gravity_base: Vector3<f64>) -> Self {
        Self {
            apparent_gravity_base: gravity_base,
            angular_velocity_base: Vector3::zeros(),
            angular_acceleration_base: Vector3::zeros(),
        }
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.apparent_gravity_base.iter().all(|x| x.is_finite())
            && self.angular_velocity_base.iter().all(|x| x.is_finite())
            && self.angular_acceleration_base.iter().all(|x| x.is_finite())
    }
}

impl Default for MovingBase {
    fn default() -> Self {
        Self::fixed(Vector3::new(0.0, 0.0, -9.81))
    }
}

/// Inverse dynamics on a moving (rotating and accelerating) base, written to `data.tau`:
/// the joint torques that give the relative accelerations `qdd` at `qd` while the base moves
/// as `base` says. With [`MovingBase::fixed`] it equals [`rnea`]. Allocation-free.
///
/// ```
/// use heavylift_model::{builtin, rnea, rnea_moving_base, Data, MovingBase};
/// use nalgebra::Vector3;
/// let model = builtin("heavy-lift-light").unwrap();
/// let mut data = Data::new(&model);
/// let q = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3];
/// let g = Vector3::new(0.0, 0.0, -9.81);
/// let rolling = MovingBase { angular_velocity_base: Vector3::new(0.1, 0.0, 0.0), ..MovingBase::fixed(g) };
/// rnea_moving_base(&model, &mut data, &q, &[0.0; 6], &[0.0; 6], &rolling).unwrap();
/// let tau_rolling = data.tau.clone();
/// rnea(&model, &mut data, &q, &[0.0; 6], &[0.0; 6], &g).unwrap();
/// assert!((tau_rolling - &data.tau).norm() > 1e-3); // the roll rate loads the joints
/// ```
pub fn rnea_moving_base(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    base: &MovingBase,
) -> Result<(), DimensionError> {
    let n = model.dof();
    DimensionError::check("qd", qd.len(), n)?;
    DimensionError::check("qdd", qdd.len(), n)?;
    forward_kinematics(model, data, q)?;
    rnea_after_fk_moving_base(model, data, qd, qdd, base);
    Ok(())
}

/// RNEA assuming `data.frames` already holds the kinematics at the same `q`.
pub(crate) fn rnea_after_fk(
    model: &Model,
    data: &mut Data,
    qd: &[f64],
    qdd: &[f64],
    gravity_base: &Vector3<f64>,
) {
    rnea_after_fk_moving_base(model, data, qd, qdd, &MovingBase::fixed(*gravity_base));
}

/// RNEA on a moving base, assuming `data.frames` already holds the kinematics at `q`.
pub(crate) fn rnea_after_fk_moving_base(
    model: &Model,
    data: &mut Data,
    qd: &[f64],
    qdd: &[f64],
    base: &MovingBase,
) {
    let n = model.dof();
    let (w0, dw0) = (base.angular_velocity_base, base.angular_acceleration_base);
    // DH frame 0's origin is carried by the rotating base: its absolute acceleration adds
    // the Euler and centrifugal terms of its offset from the base origin (zero when the
    // base does not rotate, so `rnea` is unchanged bit for bit).
    let r0 = data.frames[0].translation.vector;
    data.omega[0] = w0;
    data.domega[0] = dw0;
    data.acc[0] = -base.apparent_gravity_base + dw0.cross(&r0) + w0.cross(&w0.cross(&r0));
    // Forward pass: velocities and accelerations of each body, base frame.
    for i in 0..n {
        let joint = &model.joints[i];
        let parent = &data.frames[i];
        let z: Vector3<f64> = parent.rotation.matrix().column(2).into_owned();
        let p = data.frames[i + 1].translation.vector - parent.translation.vector;
        let (w_prev, dw_prev, a_prev) = (data.omega[i], data.domega[i], data.acc[i]);
        let (ang_rate, lin_rate) = match joint.kind {
            JointKind::Revolute => (1.0, 0.0),
            JointKind::Prismatic => (0.0, 1.0),
            JointKind::Screw { pitch } => (1.0, pitch),
        };
        let w = w_prev + z * (ang_rate * qd[i]);
        let dw = dw_prev + z * (ang_rate * qdd[i]) + w_prev.cross(&z) * (ang_rate * qd[i]);
        // Acceleration of the parent-axis origin point carried by body i is a_prev
        // (it is fixed in the parent); the sliding part adds along z.
        let mut a = a_prev + dw.cross(&p) + w.cross(&w.cross(&p));
        if lin_rate != 0.0 {
            a += z * (lin_rate * qdd[i]) + w.cross(&z) * (2.0 * lin_rate * qd[i]);
        }
        data.omega[i + 1] = w;
        data.domega[i + 1] = dw;
        data.acc[i + 1] = a;
    }
    // Backward pass: forces (base frame) and moments about each joint's axis origin.
    let mut f_next = Vector3::zeros();
    let mut n_next = Vector3::zeros();
    for i in (0..n).rev() {
        let body = &model.bodies[i];
        let frame = &data.frames[i + 1];
        let origin = frame.translation.vector;
        let rot = frame.rotation.matrix();
        let r = rot * body.com; // COM relative to this frame's origin, base frame
        let w = data.omega[i + 1];
        let dw = data.domega[i + 1];
        let a_c = data.acc[i + 1] + dw.cross(&r) + w.cross(&w.cross(&r));
        let inertia = rot * body.inertia_com * rot.transpose();
        let force = a_c * body.mass;
        let torque = inertia * dw + w.cross(&(inertia * w));
        let axis_origin = data.frames[i].translation.vector;
        let c = origin + r - axis_origin;
        let d = origin - axis_origin;
        let f = force + f_next;
        let m = torque + n_next + c.cross(&force) + d.cross(&f_next);
        let z: Vector3<f64> = data.frames[i].rotation.matrix().column(2).into_owned();
        data.tau[i] = match model.joints[i].kind {
            JointKind::Revolute => m.dot(&z),
            JointKind::Prismatic => f.dot(&z),
            JointKind::Screw { pitch } => m.dot(&z) + pitch * f.dot(&z),
        };
        data.force[i] = f;
        data.moment[i] = m;
        // Moment about the parent's axis origin is obtained next iteration by shifting.
        f_next = f;
        n_next = m;
    }
}

/// Gravity torques `g(q)` for the apparent gravity `gravity_base` (base frame), written to
/// `data.gravity_torque`: the joint torques that hold the arm still (2.2.2, App. D).
/// Allocation-free.
///
/// A gravity-only recursion: with `q̇ = q̈ = 0` on a fixed base every body's acceleration is
/// `−g` and no inertia tensor enters, so only the backward pass of [`rnea`] remains (forces
/// `m·(−g)` summed tip to base, their moments about each joint axis origin). The sums are the
/// ones [`rnea`] forms at zero velocity and acceleration, in the same order, so the torques
/// equal `rnea(q, 0, 0, g)` (tested); `data.tau` is left untouched.
pub fn gravity_torques(
    model: &Model,
    data: &mut Data,
    q: &[f64],
    gravity_base: &Vector3<f64>,
) -> Result<(), DimensionError> {
    forward_kinematics(model, data, q)?;
    gravity_after_fk(model, data, gravity_base);
    Ok(())
}

/// [`gravity_torques`] with the kinematics already in `data` ([`forward_kinematics`] at
/// the same `q`): the backward pass alone, bit for bit the same torques. Allocation-free.
/// Errors only when `data` was built for another model.
pub fn gravity_torques_after_fk(
    model: &Model,
    data: &mut Data,
    gravity_base: &Vector3<f64>,
) -> Result<(), DimensionError> {
    DimensionError::check(
        "data (built for another model)",
        data.frames.len(),
        model.dof() + 1,
    )?;
    gravity_after_fk(model, data, gravity_base);
    Ok(())
}

/// The backward pass of RNEA at rest, kinematics already in `data.frames`.
pub(crate) fn gravity_after_fk(model: &Model, data: &mut Data, gravity_base: &Vector3<f64>) {
    let n = model.dof();
    let a = -gravity_base;
    let mut f_next = Vector3::zeros();
    let mut n_next = Vector3::zeros();
    for i in (0..n).rev() {
        let body = &model.bodies[i];
        let frame = &data.frames[i + 1];
        let origin = frame.translation.vector;
        let r = frame.rotation.matrix() * body.com;
        let force = a * body.mass;
        let axis_origin = data.frames[i].translation.vector;
        let c = origin + r - axis_origin;
        let d = origin - axis_origin;
        let f = force + f_next;
        let m = n_next + c.cross(&force) + d.cross(&f_next);
        let z: Vector3<f64> = data.frames[i].rotation.matrix().column(2).into_owned();
        data.gravity_torque[i] = match model.joints[i].kind {
            JointKind::Revolute => m.dot(&z),
            JointKind::Prismatic => f.dot(&z),
            JointKind::Screw { pitch } => m.dot(&z) + pitch * f.dot(&z),
        };
        f_next = f;
        n_next = m;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::builtin;

    /// The gravity-only recursion equals full RNEA at zero velocity and acceleration, exactly,
    /// on every built-in robot (screw and prismatic joints included) and a tilted gravity.
    #[test]
    fn gravity_torques_equal_rnea_at_rest() {
        for (name, _) in crate::BUILTIN_ROBOTS {
            let model = builtin(name).unwrap();
            let n = model.dof();
            let mut data = Data::new(&model);
            let zeros = vec![0.0; n];
            for k in 0..50 {
                let s = k as f64 / 49.0;
                let q: Vec<f64> = model
                    .joints
                    .iter()
                    .enumerate()
                    .map(|(i, j)| j.lower + (j.upper - j.lower) * ((s + 0.37 * i as f64) % 1.0))
                    .collect();
                let g = Vector3::new(0.4 * s - 0.2, 0.3 - s * 0.1, -9.81);
                rnea(&model, &mut data, &q, &zeros, &zeros, &g).unwrap();
                let tau = data.tau.clone();
                gravity_torques(&model, &mut data, &q, &g).unwrap();
                assert_eq!(data.gravity_torque, tau, "{name} at {q:?}");
            }
        }
    }
}
