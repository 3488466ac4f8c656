//! Parameter blocks shared by the four insertion experiments (every field is in each
//! experiment's TOML, documented there too).

use heavylift_model::Model;
use serde::{Deserialize, Serialize};

use crate::ConfigError;

pub(crate) fn invalid(key: &str, problem: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        problem: problem.into(),
    }
}

pub(crate) fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(key, format!("{v} is outside [{lo}, {hi}]")))
    }
}

fn all_in_range(key: &str, v: &[f64], lo: f64, hi: f64) -> Result<(), ConfigError> {
    for (i, x) in v.iter().enumerate() {
        in_range(&format!("{key}[{i}]"), *x, lo, hi)?;
    }
    Ok(())
}

/// Timing of a run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingParams {
    /// Physics step of the plant, s. Range (0, 0.01]; a whole fraction of
    /// `control_period_s`. Default 2.5e-4 (see the module documentation for the choice).
    pub physics_dt_s: f64,
    /// Control period, s (the thesis's 1 kHz). Range [physics_dt_s, 0.01]. Default 1e-3.
    pub control_period_s: f64,
    /// Period of the recorded series (CSV and plots), s; a whole multiple of
    /// `control_period_s`. Range [control_period_s, 1]. Default 0.01. Metrics use every
    /// control sample.
    pub record_period_s: f64,
    /// Length of the run, s. Range (0, 120].
    pub duration_s: f64,
}

impl Default for TimingParams {
    fn default() -> Self {
        Self {
            physics_dt_s: 2.5e-4,
            control_period_s: 1e-3,
            record_period_s: 0.01,
            duration_s: 10.0,
        }
    }
}

impl TimingParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.physics_dt_s.is_finite() && self.physics_dt_s > 0.0 && self.physics_dt_s <= 0.01)
        {
            return Err(invalid(
                "timing.physics_dt_s",
                format!("{} is outside (0, 0.01]", self.physics_dt_s),
            ));
        }
        in_range(
            "timing.control_period_s",
            self.control_period_s,
            self.physics_dt_s,
            0.01,
        )?;
        if !whole_multiple(self.control_period_s, self.physics_dt_s) {
            return Err(invalid(
                "timing.control_period_s",
                "must be a whole multiple of timing.physics_dt_s",
            ));
        }
        in_range(
            "timing.record_period_s",
            self.record_period_s,
            self.control_period_s,
            1.0,
        )?;
        if !whole_multiple(self.record_period_s, self.control_period_s) {
            return Err(invalid(
                "timing.record_period_s",
                "must be a whole multiple of timing.control_period_s",
            ));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 120.0) {
            return Err(invalid(
                "timing.duration_s",
                format!("{} is outside (0, 120]", self.duration_s),
            ));
        }
        Ok(())
    }

    /// Physics steps per control period.
    pub fn substeps(&self) -> usize {
        (self.control_period_s / self.physics_dt_s).round() as usize
    }

    /// Control samples per recorded row.
    pub fn record_every(&self) -> usize {
        (self.record_period_s / self.control_period_s).round() as usize
    }

    /// Number of control samples of the run.
    pub fn samples(&self) -> usize {
        (self.duration_s / self.control_period_s).round() as usize
    }
}

fn whole_multiple(a: f64, b: f64) -> bool {
    let r = a / b;
    (r - r.round()).abs() < 1e-6 && r.round() >= 1.0
}

/// Where the payload starts and where the wing is.
///
/// `q_ref` is the *reference insertion pose*: the payload level (payload +Y, the lug
/// direction, straight up) with its lug tops exactly at the wing's underside and, for the
/// slotted wing, centred under the slot and aligned with it (fully inserted is `q_ref`
/// raised by the slot depth). The wing is placed from `q_ref`; the start pose is the
/// reference payload pose moved by `offset_m` and turned by `misalignment_deg`, solved for
/// the joints by inverse kinematics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseParams {
    /// Reference insertion configuration, one value per joint, rad (m for joint 3), within
    /// the joint limits and with the payload level. Default (0, −60°, 1.124 m, 60°, 30°,
    /// 180°): mid-range base pitch and extension, end pitch = −base pitch (the payload is
    /// then exactly level), end yaw 30° (as at point A of 3.2.1, far from the wrist
    /// singularity at 0°: singularity measure 0.73 against the 0.02 threshold), roll 180°
    /// (lugs up).
    pub q_ref: Vec<f64>,
    /// Start offset of the payload from the reference pose, in the payload axes of the
    /// reference pose (X across the slot, Y up, Z along the slot), m. Each component in
    /// [−0.3, 0.3].
    pub offset_m: [f64; 3],
    /// Start misalignment of the payload, applied about the payload origin after the
    /// offset, as rotations about the reference payload axes X (pitch), Y (yaw), Z (roll),
    /// deg (R = Rx·Ry·Rz). Each in [−10, 10].
    pub misalignment_deg: [f64; 3],
}

impl PoseParams {
    /// Checks every field against the robot.
    pub fn validate_for(&self, model: &Model) -> Result<(), ConfigError> {
        if self.q_ref.len() != model.dof() {
            return Err(invalid(
                "pose.q_ref",
                format!(
                    "{} values for the {} joints of {}",
                    self.q_ref.len(),
                    model.dof(),
                    model.name
                ),
            ));
        }
        if !model.within_limits(&self.q_ref) {
            return Err(invalid("pose.q_ref", "outside the robot's joint limits"));
        }
        all_in_range("pose.offset_m", &self.offset_m, -0.3, 0.3)?;
        all_in_range("pose.misalignment_deg", &self.misalignment_deg, -10.0, 10.0)
    }
}

/// How the 20 % of joint 4-6 friction "left uncompensated" is made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrictionMethod {
    /// As the thesis did ("the friction in joints 4-6 is reduced by 80 %", 3.3): the
    /// plant's joint 4-6 friction laws are scaled by the uncompensated fraction and the
    /// controller's feed-forward is off.
    PlantScaled,
    /// The plant keeps the full Table 24 friction; the controller's feed-forward uses the
    /// plant's own laws with gain `1 − fraction` (exact model, gain below one, 2.3.2).
    Feedforward,
}

/// Joint friction of the plant and its compensation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionParams {
    /// Any joint friction in the plant. `false` is the "frictionless manipulator". Default
    /// true.
    pub enabled: bool,
    /// How the joint 4-6 compensation is represented. Default `plant-scaled`.
    pub method: FrictionMethod,
    /// Fraction of the joint 4-6 friction left uncompensated. Range [0, 1]. Default 0.2.
    pub uncompensated_fraction: f64,
}

impl Default for FrictionParams {
    fn default() -> Self {
        Self {
            enabled: true,
            method: FrictionMethod::PlantScaled,
            uncompensated_fraction: 0.2,
        }
    }
}

impl FrictionParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range(
            "friction.uncompensated_fraction",
            self.uncompensated_fraction,
            0.0,
            1.0,
        )
    }
}

/// The insertion-mode settings of the controller that these experiments set (everything
/// else is `heavylift_control::ControllerConfig::for_robot`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// Translational admittance K_At per endpoint axis, m/(s·N). Range [0, 1e-3]. Default
    /// 7.0e-5 (3.3).
    pub translational_admittance: [f64; 3],
    /// Rotational admittance K_Ar per endpoint axis, rad/(s·N·m). Range [0, 1e-3]. Default
    /// 7.0e-5 (3.3).
    pub rotational_admittance: [f64; 3],
    /// User gain k_U. Range [0, 100]. Default 5 (3.3).
    pub user_gain: f64,
    /// Gain on the handle torque, k_U,r ([`heavylift_control::admittance::AdmittanceParams`]).
    /// Range [0, 100]. Default 5: the thesis's single k_U.
    #[serde(default = "default_user_gain")]
    pub user_torque_gain: f64,
    /// Dead band width on |handle force| and |contact force|, N. Range [0, 50]. Default 0:
    /// the simulations of 3.3 have noise-free sensors (3.1 assumption 2) and no dead band;
    /// the thesis adds one only on the laboratory robot against sensor noise (4.4.1). A
    /// magnitude band of width w shifts every reading by w along itself, so it also shrinks
    /// a small component of a large reading: with the controller's 3 N default the 25 N
    /// upward push of 3.3.2 removes 3·F/|F| of the in-plane spiral push (12 % at its start),
    /// and the steady contact of 3.3.1 becomes k_U·(F − w) + w = 488 N instead of 500 N.
    /// Set it with the sensor noise (`sensors.force_noise_n`).
    pub force_deadband_n: f64,
    /// Dead band width on |handle torque| and |contact torque|, N·m. Range [0, 50]. Default
    /// 0 (as `force_deadband_n`).
    pub torque_deadband_nm: f64,
    /// Tare both force sensors at the start (payload free, handle untouched), before the
    /// first push. Default true.
    pub tare_at_start: bool,
    /// Contact-load feed-forward on the wrist joints
    /// ([`heavylift_control::contact_feedforward`]). Default: the controller's (off); see
    /// the module documentation of [`super`] for what it does to these experiments.
    #[serde(default)]
    pub contact_feedforward: heavylift_control::contact_feedforward::ContactFeedForwardParams,
}

fn default_user_gain() -> f64 {
    5.0
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            translational_admittance: [7.0e-5; 3],
            rotational_admittance: [7.0e-5; 3],
            user_gain: 5.0,
            user_torque_gain: 5.0,
            force_deadband_n: 0.0,
            torque_deadband_nm: 0.0,
            tare_at_start: true,
            contact_feedforward: Default::default(),
        }
    }
}

impl ControllerParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        all_in_range(
            "controller.translational_admittance",
            &self.translational_admittance,
            0.0,
            1e-3,
        )?;
        all_in_range(
            "controller.rotational_admittance",
            &self.rotational_admittance,
            0.0,
            1e-3,
        )?;
        in_range("controller.user_gain", self.user_gain, 0.0, 100.0)?;
        in_range(
            "controller.user_torque_gain",
            self.user_torque_gain,
            0.0,
            100.0,
        )?;
        in_range(
            "controller.force_deadband_n",
            self.force_deadband_n,
            0.0,
            50.0,
        )?;
        in_range(
            "controller.torque_deadband_nm",
            self.torque_deadband_nm,
            0.0,
            50.0,
        )?;
        self.contact_feedforward.validate().map_err(|e| {
            invalid(
                &format!("controller.contact_feedforward.{}", e.param),
                e.reason,
            )
        })
    }
}

/// Sensor imperfections of the plant (all zero: assumption 2 of 3.1, noise-free sensors).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorParams {
    /// Standard deviation of the force noise of both F/T sensors, N. Range [0, 100].
    /// Default 0.
    pub force_noise_n: f64,
    /// Standard deviation of their torque noise, N·m. Range [0, 100]. Default 0.
    pub torque_noise_nm: f64,
    /// Encoder resolution, rad (m) per count; 0 = ideal. Range [0, 1e-3]. Default 0.
    pub encoder_resolution: f64,
}

impl SensorParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range("sensors.force_noise_n", self.force_noise_n, 0.0, 100.0)?;
        in_range("sensors.torque_noise_nm", self.torque_noise_nm, 0.0, 100.0)?;
        in_range(
            "sensors.encoder_resolution",
            self.encoder_resolution,
            0.0,
            1e-3,
        )
    }
}

/// The geometric success criterion of an insertion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuccessParams {
    /// A lug is at full depth when its top corners are at least `slot_depth −
    /// depth_tolerance_m` into the slot, m. Range [0, 0.02]. Default 0.002 (the penalty
    /// contact's penetration is ~0.1 mm; 2 mm of the 38.1 mm depth).
    pub depth_tolerance_m: f64,
    /// A lug is between the walls when its top corners and its section at the wing
    /// surface are within `slot_width/2 + wall_tolerance_m + δ` of the slot centre line, δ
    /// being the deepest contact penetration at that sample (a penalty contact lets a
    /// pressed corner sink into the wall by δ), m. Range [0, 0.005]. Default 0.0005.
    pub wall_tolerance_m: f64,
    /// The payload counts as inserted once both lugs have stayed inserted for this long, s
    /// (a lug passing through the inserted state for an instant is not an insertion). Range
    /// [0, 10]. Default 0.5.
    pub hold_s: f64,
}

impl Default for SuccessParams {
    fn default() -> Self {
        Self {
            depth_tolerance_m: 0.002,
            wall_tolerance_m: 0.0005,
            hold_s: 0.5,
        }
    }
}

impl SuccessParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range(
            "success.depth_tolerance_m",
            self.depth_tolerance_m,
            0.0,
            0.02,
        )?;
        in_range(
            "success.wall_tolerance_m",
            self.wall_tolerance_m,
            0.0,
            0.005,
        )?;
        in_range("success.hold_s", self.hold_s, 0.0, 10.0)
    }
}

/// A user force that starts at `start_s`, ramping linearly from the previous force over
/// `ramp_s` (3.1 assumption 3: "all simulated command inputs are smooth").
pub fn ramp(t: f64, start_s: f64, ramp_s: f64) -> f64 {
    if t <= start_s {
        0.0
    } else if ramp_s <= 0.0 || t >= start_s + ramp_s {
        1.0
    } else {
        (t - start_s) / ramp_s
    }
}

/// How the thesis's single contact spring-damper is spread over the sampled lug faces.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactWeightParams {
    /// Stiffness and damping weight of each lug sample point, (0, 1]. Default 1/12: the
    /// thesis models the surface contact as *one* spring-damper of 2.7e6 N/m and 5e3 N·s/m
    /// (3.3); a lug's top face carries 12 samples at the default 25.4 mm sampling, so with
    /// weight 1/12 a lug pressed flat on the wing is exactly that spring-damper (weight 1
    /// would make it twelve in parallel: 12× stiffer and 12× the damper's impact spike).
    pub lug_point_weight: f64,
}

impl Default for ContactWeightParams {
    fn default() -> Self {
        Self {
            lug_point_weight: 1.0 / 12.0,
        }
    }
}

impl ContactWeightParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range(
            "contact_weights.lug_point_weight",
            self.lug_point_weight,
            1e-6,
            1.0,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_feedforward_errors_name_the_key() {
        let mut c = ControllerParams::default();
        assert!(c.validate().is_ok());
        c.contact_feedforward.filter_s = -1.0;
        let e = c.validate().unwrap_err();
        assert!(
            e.to_string()
                .contains("controller.contact_feedforward.filter_s"),
            "{e}"
        );
    }
}
