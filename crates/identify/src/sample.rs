//! One recorded observer sample.

use heavylift_model::friction::FrictionInput;
use serde::{Deserialize, Serialize};

/// One recorded sample of a joint's friction observer, as written by the controller's
/// recorder in position-control mode (thesis 2.3.2: "the adaptive friction estimate, motor
/// torque, and joint velocity are recorded").
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Sample {
    /// Time, s (non-decreasing along a recording). Default 0.
    pub t: f64,
    /// The observer's friction **magnitude** estimate `â`, N·m (N for a prismatic joint):
    /// the compensation torque is `τ_fc = â·sgn(q̇)` (eq. 2.10), so `â` is the value the
    /// magnitude of a friction law is fitted to. Default 0.
    pub estimate: f64,
    /// Joint velocity, rad/s (m/s prismatic). Default 0.
    pub qd: f64,
    /// Motor torque applied at that sample, N·m (the load input of eq. 2.19). Default 0.
    pub tau_motor: f64,
    /// Joint 2 angle, rad — only used by the AdeptOne joint-1 law (C.1); 0 otherwise.
    pub q2: f64,
}

impl Sample {
    /// The friction-law input of this sample (load force 0: not recorded).
    #[inline]
    pub fn input(&self) -> FrictionInput {
        FrictionInput {
            velocity: self.qd,
            motor_torque: self.tau_motor,
            load_force: 0.0,
            q2: self.q2,
        }
    }

    /// `true` when the fitted quantities (`estimate`, `qd`, `tau_motor`, `q2`) are all finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.estimate.is_finite()
            && self.qd.is_finite()
            && self.tau_motor.is_finite()
            && self.q2.is_finite()
    }
}
