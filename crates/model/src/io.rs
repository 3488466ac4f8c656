//! The hardware interface shared by the controller and the plant (as ros2_control's hardware
//! `read`/`write`): a simulator and a real robot both implement [`Hardware`], so a controller
//! cannot tell them apart.
//!
//! Buffers are sized once from the [`Model`] ([`Measurements::new`], [`Commands::new`]) and
//! reused every sample: nothing here allocates after construction.
//!
//! Actuator indexing: one actuator per joint, in joint order. For the heavy-lift
//! manipulator, actuators 0 and 1 are the right and left base linear actuators (which
//! together drive joints 1 and 2, eq. 2.5), actuator 2 the joint-3 linear actuator, and 3-5
//! the direct-drive motors of joints 4-6. For the AdeptOne every actuator drives its joint.

use nalgebra::{DVector, Isometry3, Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::Model;

/// A force and a torque about a reference point, both in one frame (named where it is used).
///
/// Changing the reference point `from → to` keeps the force and adds the moment of the force:
/// `τ_to = τ_from + (from − to) × f`; changing the frame only rotates both vectors.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3<f64>,
    /// Torque about the frame origin, N·m.
    pub torque: Vector3<f64>,
}

impl Wrench {
    /// The zero wrench.
    pub fn zero() -> Self {
        Self::default()
    }

    /// `true` when every component is finite.
    pub fn is_finite(&self) -> bool {
        self.force
            .iter()
            .chain(self.torque.iter())
            .all(|v| v.is_finite())
    }

    /// The same wrench about another reference point (both points in the wrench's frame).
    pub fn shifted(&self, from: &Point3<f64>, to: &Point3<f64>) -> Self {
        Self {
            force: self.force,
            torque: self.torque + (from - to).cross(&self.force),
        }
    }

    /// Re-express a world-frame wrench taken about `reference_world` in the coordinates of
    /// `frame_world` (world ← frame), about that frame's origin (e.g. at a force sensor).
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

/// Everything the controller reads each sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurements {
    /// Time stamp of the sample, s.
    pub time_s: f64,
    /// Sample sequence number (increments every read; a repeat means a stale sensor).
    pub seq: u64,
    /// Joint positions from the encoders, rad or m, n.
    pub q: DVector<f64>,
    /// Joint velocities, rad/s or m/s, n.
    pub qd: DVector<f64>,
    /// Load-cell force of each actuator that has one, N (heavy-lift: right base, left base,
    /// joint 3; positive = actuator pushing / extending). Empty for robots without load cells.
    pub load_cell_force: DVector<f64>,
    /// User force handle reading, handle frame (force N, torque N·m about the handle origin).
    pub handle_wrench: Wrench,
    /// Payload contact sensor reading, endpoint (sensor) frame: contact + payload weight +
    /// payload inertial forces (2.1.2), as the force the payload exerts on the sensor.
    pub contact_wrench: Wrench,
    /// Base accelerometer: specific force `a − g` of the base, base frame, m/s²
    /// (reads (0, 0, +9.81) at rest on a level deck). Apparent gravity = −this.
    pub base_specific_force: Vector3<f64>,
    /// Base orientation from the tilt sensors (base frame in the world frame).
    pub base_orientation: UnitQuaternion<f64>,
    /// Base rate gyro: absolute angular velocity of the base, base frame, rad/s. Zero when
    /// the robot has no gyro (then only the thesis's apparent-gravity compensation applies).
    pub base_angular_velocity: Vector3<f64>,
}

impl Measurements {
    /// Buffers for `model`, `load_cells` load cells, at rest on a level deck.
    pub fn new(model: &Model, load_cells: usize) -> Self {
        let n = model.dof();
        Self {
            time_s: 0.0,
            seq: 0,
            q: DVector::zeros(n),
            qd: DVector::zeros(n),
            load_cell_force: DVector::zeros(load_cells),
            handle_wrench: Wrench::zero(),
            contact_wrench: Wrench::zero(),
            base_specific_force: -model.gravity,
            base_orientation: UnitQuaternion::identity(),
            base_angular_velocity: Vector3::zeros(),
        }
    }

    /// The apparent gravity vector in the base frame (2.2.2): gravity minus base acceleration.
    pub fn apparent_gravity_base(&self) -> Vector3<f64> {
        -self.base_specific_force
    }
}

/// Everything the controller writes each sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Commands {
    /// Motor torque of each actuator, N·m at the motor shaft (see the module doc for the
    /// actuator order). Held by the hardware until the next write.
    pub motor_torque: DVector<f64>,
    /// Engage the brakes (a fault's safe state); the hardware holds the joints.
    pub brake: bool,
}

impl Commands {
    /// Zero commands for `model`.
    pub fn new(model: &Model) -> Self {
        Self {
            motor_torque: DVector::zeros(model.dof()),
            brake: false,
        }
    }
}

/// A robot or a simulator: measurements out, commands in.
pub trait Hardware {
    /// Fill `m` with the latest measurements (allocation-free).
    fn read(&mut self, m: &mut Measurements);
    /// Send commands; they are held (zero-order hold) until the next `write` — or until the
    /// command deadline passes (see [`Hardware::set_command_deadline`]).
    fn write(&mut self, c: &Commands);
    /// Arms the hardware-side command watchdog: when no `write` arrives within
    /// `deadline_s` (s; typically a few control periods) of the previous one, the hardware
    /// engages the brakes and zeroes the motor torques on its own, until the next `write`
    /// (a drive's safe torque off on a lost command stream: the controller may have
    /// crashed or stalled). `None` disarms it. Returns whether this hardware has such a
    /// watchdog; the default implementation has none and returns `false`, so a caller that
    /// needs one can refuse to run. [`crate::io`]'s simulator (`heavylift_sim::Plant`)
    /// implements it; a real implementation must, in its drive or safety controller.
    fn set_command_deadline(&mut self, deadline_s: Option<f64>) -> bool {
        let _ = deadline_s;
        false
    }
}
