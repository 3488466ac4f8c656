//! Model-based feed-forward friction compensation for insertion mode (thesis 2.3.2, 4.4.1).
//!
//! `τ_ff = gain · |F̂(q̇, τ_motor, F_load, q2)| · sgn(q̇)`
//!
//! * It acts on the **sign of the joint velocity only**, not on a composite variable of
//!   velocity and position error: AdeptOne users found the composite form "hunting"
//!   (4.4.1).
//! * `gain < 1` keeps the compensation below the friction: over-compensation may destabilise,
//!   under-compensation only costs tracking (2.3.2). Thesis values: 0.94 for the full-scale
//!   joints 4-6 (3.2.2), 0.9 for AdeptOne joints 1-2 and 0.8 for joint 3 (4.4.1).
//! * `sgn(0) = 0`: nothing is applied at rest (an optional `velocity_deadband` widens that
//!   zone against sign chatter; 0 by default, as in the thesis).
//!
//! Allocation-free, panic-free and deterministic: this runs in the controller's `update`.
//! Non-finite inputs give 0 (the laws already return 0 for them; the product is re-checked).

use heavylift_model::friction::{sgn, FrictionInput, FrictionLaw};
use serde::{Deserialize, Serialize};

use crate::error::nonneg;
use crate::IdentifyError;

/// Compensation gain for the full-scale manipulator's joints 4-6 (3.2.2).
pub const GAIN_FULL_SCALE: f64 = 0.94;
/// Compensation gain for AdeptOne joints 1 and 2 (4.4.1).
pub const GAIN_ADEPT_J1_J2: f64 = 0.9;
/// Compensation gain for AdeptOne joint 3 (4.4.1).
pub const GAIN_ADEPT_J3: f64 = 0.8;

/// `gain·|F̂(input)|·sgn(velocity)` — see the module doc. A non-finite `gain` gives 0.
#[inline]
pub fn feedforward_torque(law: &FrictionLaw, gain: f64, input: &FrictionInput) -> f64 {
    let t = gain * law.magnitude(input) * sgn(input.velocity);
    if t.is_finite() {
        t
    } else {
        0.0
    }
}

/// A configured feed-forward compensator for one joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeedForward {
    /// The fitted friction law. Default [`FrictionLaw::None`] (no compensation).
    pub law: FrictionLaw,
    /// Compensation gain, dimensionless. Range [0, 1]. Default 0.94 ([`GAIN_FULL_SCALE`]).
    pub gain: f64,
    /// Speeds at or below this give no compensation, rad/s (m/s prismatic). Range ≥ 0.
    /// Default 0 (pure `sgn(q̇)`).
    pub velocity_deadband: f64,
}

impl Default for FeedForward {
    fn default() -> Self {
        Self {
            law: FrictionLaw::None,
            gain: GAIN_FULL_SCALE,
            velocity_deadband: 0.0,
        }
    }
}

impl FeedForward {
    /// A compensator with the given law and gain, no deadband.
    pub const fn new(law: FrictionLaw, gain: f64) -> Self {
        Self {
            law,
            gain,
            velocity_deadband: 0.0,
        }
    }

    /// Check the law and the documented ranges (call at configure time).
    pub fn validate(&self) -> Result<(), IdentifyError> {
        self.law.validate()?;
        nonneg("gain", self.gain)?;
        if self.gain > 1.0 {
            return Err(IdentifyError::InvalidConfig {
                name: "gain",
                value: self.gain,
                requirement: "must be <= 1 (over-compensation may destabilise, thesis 2.3.2)",
            });
        }
        nonneg("velocity_deadband", self.velocity_deadband)
    }

    /// Feed-forward torque, N·m (N prismatic), to add to the joint command. Allocation-free.
    #[inline]
    pub fn torque(&self, input: &FrictionInput) -> f64 {
        // NaN velocity fails the comparison and gives 0
        let moving = input.velocity.abs() > self.velocity_deadband;
        if !moving {
            return 0.0;
        }
        feedforward_torque(&self.law, self.gain, input)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heavylift_model::friction::{AsymmetricCoulombViscous, MotorTorqueFriction};

    fn at(velocity: f64, motor_torque: f64) -> FrictionInput {
        FrictionInput {
            velocity,
            motor_torque,
            ..FrictionInput::default()
        }
    }

    #[test]
    fn compensates_gain_times_friction_along_velocity() {
        let law = FrictionLaw::MotorTorque(MotorTorqueFriction::joint4());
        let ff = FeedForward::new(law, 0.94);
        ff.validate().unwrap();
        for &(v, tau) in &[(0.2, 300.0), (-0.05, -900.0), (1e-4, 0.0)] {
            let i = at(v, tau);
            let t = ff.torque(&i);
            // opposite to the friction torque, 94 % of it
            assert!((t + 0.94 * law.torque(&i)).abs() <= 1e-12 * t.abs());
            assert_eq!(t.signum(), v.signum());
        }
        assert_eq!(ff.torque(&at(0.0, 500.0)), 0.0);
    }

    #[test]
    fn asymmetric_law_and_deadband() {
        let law = FrictionLaw::AsymmetricCoulombViscous(AsymmetricCoulombViscous::table9());
        let mut ff = FeedForward::new(law, GAIN_ADEPT_J3);
        assert!((ff.torque(&at(0.01, 0.0)) - 0.8 * (6.01 + 2.89)).abs() < 1e-12);
        assert!((ff.torque(&at(-0.01, 0.0)) + 0.8 * (14.58 + 2.4)).abs() < 1e-12);
        ff.velocity_deadband = 0.02;
        assert_eq!(ff.torque(&at(0.015, 0.0)), 0.0);
        assert!(ff.torque(&at(0.025, 0.0)) > 0.0);
    }

    #[test]
    fn invalid_settings_and_inputs() {
        let law = FrictionLaw::MotorTorque(MotorTorqueFriction::joint5());
        assert!(FeedForward::new(law, 1.2).validate().is_err());
        assert!(FeedForward::new(law, f64::NAN).validate().is_err());
        let ff = FeedForward::new(law, 0.9);
        assert_eq!(ff.torque(&at(f64::NAN, 1.0)), 0.0);
        assert_eq!(ff.torque(&at(f64::INFINITY, 1.0)), 0.0);
        assert!(ff.torque(&at(0.1, f64::NAN)).is_finite());
        assert_eq!(feedforward_torque(&law, f64::INFINITY, &at(0.1, 1.0)), 0.0);
    }
}
