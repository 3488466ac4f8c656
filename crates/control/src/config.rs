//! The controller's configuration: every gain, limit and switch of [`crate::Controller`],
//! serde-(de)serialisable, documented per field, validated against the controller's
//! [`Model`] once at configure time.
//!
//! Three constructors give the thesis's robots:
//!
//! | constructor | robot file | gains |
//! |---|---|---|
//! | [`ControllerConfig::heavy_lift_light`] (= `Default`) | `heavy-lift-light` | Tables 11-14 |
//! | [`ControllerConfig::heavy_lift_heavy`] | `heavy-lift-heavy` | [`PidParams::HEAVY_PAYLOAD`] (Appendix A method, derived here), Tables 12-14 |
//! | [`ControllerConfig::adept_one`] | `adept-one` | Tables 7, 17; chapter 4 |
//!
//! A configuration is plain data; [`ControllerConfig::validate`] checks it against the
//! model the controller will use (joint count, actuation, limits) and names the offending
//! field in its error.

use heavylift_identify::feedforward::{FeedForward, GAIN_ADEPT_J1_J2, GAIN_ADEPT_J3};
use heavylift_identify::{CropConfig, RefitConfig};
use heavylift_model::friction::{
    AdeptJoint1Friction, AsymmetricCoulombViscous, CoulombFriction, FrictionLaw,
    MotorTorqueFriction,
};
use heavylift_model::Model;
use serde::{Deserialize, Serialize};

use crate::admittance::AdmittanceParams;
use crate::base_actuators::BaseActuatorParams;
use crate::contact_estimate::ContactEstimatorParams;
use crate::contact_feedforward::ContactFeedForwardParams;
use crate::deadband::{DeadbandParams, WrenchDeadbandParams};
use crate::faults::{EncoderJumpParams, StaleParams};
use crate::friction_observer::FrictionObserverParams;
use crate::mode::MAX_JOINTS;
use crate::pid::PidParams;
use crate::recorder::RecorderParams;
use crate::refit::RefitParams;
use crate::structural_filter::StructuralFilterParams;
use crate::supervisor::{
    ForceLimitParams, FrictionBound, JointChannelParams, PlausibilityParams, SupervisorParams,
};
use crate::torque_loop::{RollerScrewParams, TorqueLoopParams};
use crate::util::{check_finite, check_nonneg, check_pos, check_range};
use crate::watchdog::JamWatchdogParams;
use crate::ParamError;

/// Where the gravity / base-motion compensation torques come from (2.2.2, 4.2.2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GravityMode {
    /// RNEA of the controller model at the measured `q` with the apparent gravity measured
    /// by the base accelerometer (`−base_specific_force`): gravity and translational base
    /// (ship) motion (2.2.2). Default. On an accelerometer fault the model's default
    /// gravity is used (and the fault holds the robot).
    #[default]
    Accelerometer,
    /// [`GravityMode::Accelerometer`] plus the deck's rotation from the base rate gyro
    /// (`Measurements::base_angular_velocity`): RNEA on a moving base
    /// ([`heavylift_model::rnea_moving_base`] at `q̇ = q̈ = 0`) with the measured angular
    /// velocity and its low-passed derivative, so the centrifugal and Euler loads of a
    /// rolling deck are compensated too. Beyond the thesis, whose apparent gravity leaves
    /// these "uncompensated rotational effects" (2.2.2). A non-finite gyro reading falls
    /// back to [`GravityMode::Accelerometer`] for that sample.
    AccelerometerAndGyro,
    /// RNEA at the measured `q` with the model's default gravity (accelerometer ignored).
    Model,
    /// Constant torques: RNEA with the model's gravity at the pose of activation, held
    /// (the AdeptOne's "constant gravity compensation torques", 4.2.2; exact for a SCARA,
    /// whose gravity torques do not depend on the pose).
    Constant,
    /// No gravity compensation.
    Off,
}

impl GravityMode {
    /// True when the compensation reads the base accelerometer (and so checks it).
    pub fn uses_accelerometer(self) -> bool {
        matches!(self, Self::Accelerometer | Self::AccelerometerAndGyro)
    }
}

/// Global compensation switches (the representative task's three runs toggle these).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompensationConfig {
    /// Gravity / base-motion compensation. Default [`GravityMode::Accelerometer`].
    pub gravity: GravityMode,
    /// Close the load-cell force loops of the linear actuators (2.2.3.1). When false the
    /// desired actuator force is converted to motor torque open loop. Default true.
    pub torque_loops: bool,
    /// Apply the Friedland-Park observers in position mode (2.2.3.2). Default true.
    pub observers: bool,
    /// Apply the feed-forward friction model in insertion mode (2.3.2). Default true.
    pub feedforward: bool,
    /// Time constant of the first-order low-pass on the derivative of the gyro rate (the
    /// deck's angular acceleration) used by [`GravityMode::AccelerometerAndGyro`], s.
    /// Range (0, 1]. Default 0.02 (a ship's roll periods are 5-15 s: 0.02 s costs under
    /// 1.5° of phase at 5 s, and cuts differentiated gyro noise above 8 Hz).
    pub gyro_rate_filter_s: f64,
}

impl Default for CompensationConfig {
    fn default() -> Self {
        Self {
            gravity: GravityMode::Accelerometer,
            torque_loops: true,
            observers: true,
            feedforward: true,
            gyro_rate_filter_s: 0.02,
        }
    }
}

impl CompensationConfig {
    /// No friction compensation at all (gravity compensation kept): the "uncompensated"
    /// runs of 3.2.1.
    pub fn without_friction_compensation() -> Self {
        Self {
            torque_loops: false,
            observers: false,
            feedforward: false,
            ..Self::default()
        }
    }
}

/// One joint's controller.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JointConfig {
    /// Position PID with natural damping (2.2.1, Appendix A). Default Table 11 joint 1.
    pub pid: PidParams,
    /// Largest desired joint speed, rad/s (m/s prismatic): joystick joint commands and the
    /// resolved-rate output are scaled (direction kept) to respect it; the model's
    /// `velocity_limit` also applies. Range > 0. Default 0.3.
    pub speed_limit: f64,
    /// `q_des` is kept this far inside the model's joint limits, rad (m). Range ≥ 0 and
    /// below half the joint range. Default 0.005 (thesis silent).
    pub limit_margin: f64,
    /// Apply gravity / base-motion compensation on this joint. Default true.
    pub gravity: bool,
    /// Adaptive friction observer of position mode (direct-drive joints only). Default
    /// `None` (no adaptive compensation).
    pub observer: Option<FrictionObserverParams>,
    /// Feed-forward friction model of insertion mode (direct-drive joints only); replace it
    /// with a fitted model through [`crate::Controller::set_feedforward`]. Default `None`.
    pub feedforward: Option<FeedForward>,
    /// How the feed-forward law is refitted from this joint's recorder (window, 3.2.2
    /// cropping, fit bounds; [`crate::refit`]). Used only with an observer and a
    /// feed-forward law. Default [`RefitConfig::default`] (the whole recorder, 20 Hz,
    /// 0.005 rad/s, 1 s transients); heavy-lift joint 4 uses [`CropConfig::joint4`]
    /// (0.03 rad/s, 3.2.2).
    pub refit: RefitConfig,
}

impl Default for JointConfig {
    fn default() -> Self {
        Self {
            pid: PidParams::default(),
            speed_limit: 0.3,
            limit_margin: 0.005,
            gravity: true,
            observer: None,
            feedforward: None,
            refit: RefitConfig::default(),
        }
    }
}

/// How the actuators drive the joints (must agree with the plant / hardware).
// The heavy-lift variant is ~1 kB of plain parameters, read at configure time only; boxing
// it would cost `Copy` for no benefit.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind", deny_unknown_fields)]
pub enum ActuationConfig {
    /// One motor per joint, motor torque = joint torque (AdeptOne).
    Direct,
    /// The heavy-lift arrangement (`heavylift_model::io` actuator order): actuators 0-1
    /// the right/left base linear actuators (joints 1-2 through eq. 2.5), actuator 2 the
    /// joint-3 linear actuator, each with a load cell and a PI force loop (Table 13), and
    /// direct drives on joints 4-6.
    HeavyLift {
        /// Roller screw and gear of the linear actuators (eq. 2.7). It replaces the `screw`
        /// of each force loop. Default: lead 0.01 m, ratio 5.
        screw: RollerScrewParams,
        /// Base actuator geometry (eq. 2.5). Default: [`BaseActuatorParams::default`].
        base: BaseActuatorParams,
        /// Force loops of actuators 0, 1, 2 (right base, left base, joint 3). Default
        /// Table 13 for all three.
        torque_loops: [TorqueLoopParams; 3],
    },
}

impl ActuationConfig {
    /// The heavy-lift default (Table 13 loops, default screw and geometry).
    pub fn heavy_lift() -> Self {
        ActuationConfig::HeavyLift {
            screw: RollerScrewParams::default(),
            base: BaseActuatorParams::default(),
            torque_loops: [TorqueLoopParams::default(); 3],
        }
    }

    /// Number of load cells the measurements must carry.
    pub fn load_cells(&self) -> usize {
        match self {
            ActuationConfig::Direct => 0,
            ActuationConfig::HeavyLift { .. } => 3,
        }
    }

    /// Whether joint `j` (0-based) is driven through a load-cell force loop.
    pub fn is_force_loop_joint(&self, j: usize) -> bool {
        matches!(self, ActuationConfig::HeavyLift { .. }) && j < 3
    }
}

/// A band of one joint that `q_des` may not enter during Cartesian (resolved-rate or
/// admittance) motion — the AdeptOne's "software block \[that\] does not allow joint 2 to
/// approach the extended position" (4.1). Joint commands are not blocked (they are the way
/// out). A Cartesian step that would enter the band is stopped at its edge; inside the band
/// only steps leaving it (away from its centre) are accepted.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointBand {
    /// The joint (0-based). Range < joint count.
    pub joint: usize,
    /// Lower edge, rad (m). Finite, < `upper`.
    pub lower: f64,
    /// Upper edge, rad (m). Finite.
    pub upper: f64,
}

/// Measurement validation (issue 4 item 8, issue 6 item 5).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FaultConfig {
    /// Encoder jump detection. Default 0.02 per sample.
    pub encoder_jump: EncoderJumpParams,
    /// Stale measurement detection (sequence counter and timestamp age). Default 5 repeats,
    /// 5 ms.
    pub stale: StaleParams,
    /// Also check the measurement's age (`time_s − m.time_s`); needs both on one clock.
    /// Default true.
    pub check_timestamp: bool,
    /// A measured position more than this outside the model's joint limits is a fault, rad
    /// (m). Range ≥ 0. Default 0.1 (thesis silent).
    pub joint_range_margin: f64,
    /// A measured |q̇| above this multiple of the model's velocity limit is a fault. Range
    /// > 0. Default 3.
    pub velocity_limit_factor: f64,
    /// Rated range of the load cells, N: a reading at or beyond it is saturated. Range > 0.
    /// Default 3.0e5 (above the force loops' 2.0e5 N limit; thesis silent).
    pub load_cell_range_n: f64,
    /// Largest plausible |specific force| of the base accelerometer, m/s². Range > 0.
    /// Default 30 (≈ 3 g; thesis silent).
    pub accelerometer_max_m_s2: f64,
    /// Rated range of each force component of the user handle sensor, N. Range > 0.
    /// Default 2000 (thesis silent). (The contact sensor's ranges are those of the
    /// watchdog, `watchdog.sensor_force_range_n` / `sensor_torque_range_nm`.)
    pub handle_force_range_n: f64,
    /// Rated range of each torque component of the user handle sensor, N·m. Range > 0.
    /// Default 1000.
    pub handle_torque_range_nm: f64,
}

impl Default for FaultConfig {
    fn default() -> Self {
        Self {
            encoder_jump: EncoderJumpParams::default(),
            stale: StaleParams::default(),
            check_timestamp: true,
            joint_range_margin: 0.1,
            velocity_limit_factor: 3.0,
            load_cell_range_n: 3.0e5,
            accelerometer_max_m_s2: 30.0,
            handle_force_range_n: 2000.0,
            handle_torque_range_nm: 1000.0,
        }
    }
}

impl FaultConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.encoder_jump
            .validate()
            .map_err(|e| e.within("encoder_jump"))?;
        self.stale.validate().map_err(|e| e.within("stale"))?;
        check_nonneg("joint_range_margin", self.joint_range_margin)?;
        check_pos("velocity_limit_factor", self.velocity_limit_factor)?;
        check_pos("load_cell_range_n", self.load_cell_range_n)?;
        check_pos("accelerometer_max_m_s2", self.accelerometer_max_m_s2)?;
        check_pos("handle_force_range_n", self.handle_force_range_n)?;
        check_pos("handle_torque_range_nm", self.handle_torque_range_nm)?;
        Ok(())
    }
}

/// Bumpless mode switching (issue 6 item 4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModeSwitchParams {
    /// On a switch `q_des` is re-seeded from the measured `q`; the proportional torque
    /// `K_P·(q_des − q)` it was producing is carried over as a transfer torque that decays
    /// with this time constant, s, so the command does not jump. Range > 0. Default 1.0
    /// (≈ one period of the 0.9 Hz joint loop; thesis silent).
    pub transfer_decay_s: f64,
    /// The friction compensation of the direct-drive joints cross-fades between the
    /// observer (position) and the feed-forward model (insertion) over this time, s
    /// (0 = switch at once). Range ≥ 0. Default 0.2 (thesis silent).
    pub friction_blend_s: f64,
}

impl Default for ModeSwitchParams {
    fn default() -> Self {
        Self {
            transfer_decay_s: 1.0,
            friction_blend_s: 0.2,
        }
    }
}

/// Every parameter of [`crate::Controller`]. `Default` is [`Self::heavy_lift_light`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerConfig {
    /// Nominal control rate, Hz: sizes the recorders and is the period used when the one
    /// passed to `update` is invalid. Range > 0. Default 1000 (3.1: "1 kHz").
    pub rate_hz: f64,
    /// One entry per joint, base to tip.
    pub joints: Vec<JointConfig>,
    /// Actuation. Default heavy-lift.
    pub actuation: ActuationConfig,
    /// Compensation switches.
    pub compensation: CompensationConfig,
    /// Per-axis speed limit of the Cartesian joystick command, `[vx, vy, vz, wx, wy, wz]`
    /// (m/s, rad/s, base frame); a command above it is scaled as a whole (direction kept).
    /// Range > 0. Default 0.25 each (thesis silent).
    pub cartesian_speed_limit: [f64; 6],
    /// Software-blocked joint bands during Cartesian motion. Default none.
    pub cartesian_bands: Vec<JointBand>,
    /// Singularity hysteresis: once the measure falls below the model's threshold the
    /// robot counts as singular until it rises above `threshold × hysteresis`. Range ≥ 1.
    /// Default 1.2.
    pub singularity_hysteresis: f64,
    /// Relative pivot tolerance of the resolved-rate solve. Range (0, 1e-3]. Default 1e-9.
    pub solve_tolerance: f64,
    /// Admittance law of insertion mode (2.15-2.18). Default 3.3's values.
    pub admittance: AdmittanceParams,
    /// Take both sensor mountings of the admittance law from the model (the contact sensor
    /// is the endpoint; the handle frame relative to it), replacing
    /// `admittance.user_sensor` and `admittance.contact_sensor`. Default true.
    pub sensor_mounts_from_model: bool,
    /// Contact force estimate (payload weight removal, tare).
    pub contact: ContactEstimatorParams,
    /// Take the payload mass and centre of mass of the contact estimate from the
    /// controller's model, replacing `contact.payload`. Default true.
    pub payload_from_model: bool,
    /// Dead band on the user handle wrench (4.4.1). Default 3 N / 0.2 N·m, smooth.
    pub handle_deadband: WrenchDeadbandParams,
    /// Dead band on the contact wrench estimate (4.4.1). Default 3 N / 0.2 N·m, smooth.
    pub contact_deadband: WrenchDeadbandParams,
    /// Jam and over-force watchdog of insertion mode.
    pub watchdog: JamWatchdogParams,
    /// Measurement validation.
    pub faults: FaultConfig,
    /// Recorders of the observer data (2.3.2).
    pub recorder: RecorderParams,
    /// Bumpless mode switching.
    pub mode_switch: ModeSwitchParams,
    /// When the feed-forward models are refitted from the recorders ([`crate::refit`]).
    /// Default: on entering insertion mode.
    pub refit: RefitParams,
    /// Contact-load feed-forward on the wrist joints in insertion mode
    /// ([`crate::contact_feedforward`]). Default off (not in the thesis; opt-in).
    pub contact_feedforward: ContactFeedForwardParams,
    /// Notch or low-pass on the contact wrench of the admittance law against the structural
    /// mode ([`crate::structural_filter`]). Default off (not in the thesis; opt-in).
    pub structural_filter: StructuralFilterParams,
    /// The safety supervisor: force limit on two channels, cross-check, plausibility,
    /// timing, stops ([`crate::supervisor`]). Default on, 2500 N (AdeptOne: 200 N).
    pub supervisor: SupervisorParams,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self::heavy_lift_light()
    }
}

/// Joint speed limits of the heavy-lift robot files (`velocity_limit`), rad/s (m/s).
const HEAVY_LIFT_SPEED: [f64; 6] = [0.3, 0.3, 0.2, 0.5, 0.5, 0.5];

fn heavy_lift(pids: [PidParams; 6]) -> ControllerConfig {
    let joints = (0..6)
        .map(|j| {
            let direct = j >= 3;
            JointConfig {
                pid: pids[j],
                speed_limit: HEAVY_LIFT_SPEED[j],
                limit_margin: 0.005,
                gravity: true,
                // Table 14 observers on joints 4-6 (standard law 2.10).
                observer: direct.then(|| FrictionObserverParams::HEAVY_LIFT[j - 3]),
                // The configured model before a fit exists: the Table 24 laws at the 3.2.2
                // gain of 0.94 (replace with a fitted law via `set_feedforward`).
                feedforward: direct.then(|| {
                    let law = match j {
                        3 => MotorTorqueFriction::joint4(),
                        4 => MotorTorqueFriction::joint5(),
                        _ => MotorTorqueFriction::joint6(),
                    };
                    FeedForward::new(
                        FrictionLaw::MotorTorque(law),
                        heavylift_identify::feedforward::GAIN_FULL_SCALE,
                    )
                }),
                // 3.2.2's crop thresholds: 0.03 rad/s on joint 4, 0.005 on joints 5-6.
                refit: if j == 3 {
                    RefitConfig::with_crop(CropConfig::joint4())
                } else {
                    RefitConfig::default()
                },
            }
        })
        .collect();
    ControllerConfig {
        rate_hz: 1000.0,
        joints,
        actuation: ActuationConfig::heavy_lift(),
        compensation: CompensationConfig::default(),
        cartesian_speed_limit: [0.25; 6],
        cartesian_bands: Vec::new(),
        singularity_hysteresis: 1.2,
        solve_tolerance: 1e-9,
        admittance: AdmittanceParams::default(),
        sensor_mounts_from_model: true,
        contact: ContactEstimatorParams::default(),
        payload_from_model: true,
        handle_deadband: WrenchDeadbandParams::default(),
        contact_deadband: WrenchDeadbandParams::default(),
        watchdog: JamWatchdogParams::default(),
        faults: FaultConfig::default(),
        recorder: RecorderParams::default(),
        mode_switch: ModeSwitchParams::default(),
        refit: RefitParams::default(),
        contact_feedforward: ContactFeedForwardParams::default(),
        structural_filter: StructuralFilterParams::default(),
        supervisor: SupervisorParams::default(),
    }
}

impl ControllerConfig {
    /// Makes every joint's observer start from `saved[j]` (`[â⁺, â⁻]`, N·m, e.g.
    /// [`crate::Controller::observer_state`] of the previous session) at configure and at
    /// every activation, instead of the thesis's zero. Joints without an observer, or beyond
    /// `saved`, are left alone; a negative or non-finite value starts from 0, and a value
    /// beyond the observer's `estimate_limit_nm` from that limit.
    pub fn set_observer_initial_estimates(&mut self, saved: &[[f64; 2]]) {
        for (joint, s) in self.joints.iter_mut().zip(saved) {
            if let Some(o) = &mut joint.observer {
                let limit = o.estimate_limit_nm.unwrap_or(f64::INFINITY);
                o.initial_estimate_nm = s.map(|a| {
                    if a.is_finite() {
                        a.clamp(0.0, limit)
                    } else {
                        0.0
                    }
                });
            }
        }
    }

    /// The full-scale manipulator with the light payload: Tables 11 and 12 (PID), 13 (force
    /// loops), 14 (observers, standard law), the Table 24 laws at gain 0.94 as the
    /// insertion feed-forward until a fit replaces them (3.2.2), and the 3.3 admittance.
    pub fn heavy_lift_light() -> Self {
        heavy_lift(PidParams::LIGHT_PAYLOAD)
    }

    /// The full-scale manipulator with the heavy payload: PID gains
    /// [`PidParams::HEAVY_PAYLOAD`] (derived by the Appendix A method, see there),
    /// everything else as [`Self::heavy_lift_light`] (the thesis gives Tables 12-14 once).
    /// The contact estimate's payload is taken from the model (`payload_from_model`).
    pub fn heavy_lift_heavy() -> Self {
        heavy_lift(PidParams::HEAVY_PAYLOAD)
    }

    /// Speed below which the AdeptOne's insertion feed-forward is not applied, rad/s (m/s
    /// joint 3): 1e-4.
    ///
    /// 4.4.3 explains the slow vertical convergence by "the friction compensation is not
    /// applied when the velocity is zero": the thesis's joint held against a contact read
    /// zero velocity. In simulation it does not: pressed by its PD loop against Table 18's
    /// contact stiffness (1.57e5-1.99e5 N/m) it creeps at (force rate)/(stiffness), and near
    /// the law's balance the force rate is a few N/s (joint 3: K_P·K_A·(F* − F) =
    /// 160 N/m · 0.002 m/(s·N) · 5 N = 1.6 N/s), a creep of about 1e-5 m/s. `sgn(q̇)` of that
    /// creep fires the whole feed-forward (0.8 × 6.01 N on joint 3), which stiction then
    /// holds: the contact force climbs in 5 N stairs and hunts (16-29 N around a 24.6 N
    /// balance in `adept-vertical-impact`). 1e-4 is ten times that creep and 50 times below
    /// the slowest deliberate motion of chapter 4 (a 0.5 N push: 5e-3 m/s), so a sliding
    /// joint gets the full compensation, as in the thesis (the same number in rad/s for
    /// joints 1-2, whose lever arms are 0.4-0.8 m).
    pub const ADEPT_FEEDFORWARD_DEADBAND: f64 = 1e-4;

    /// The AdeptOne of chapter 4 with payload 2:
    /// * PD + natural damping of Table 17 ([`PidParams::ADEPT_PAYLOAD2`], no integral,
    ///   4.2.2);
    /// * constant gravity compensation on joints 3 and 4 only (4.2.2);
    /// * Friedland-Park observers of Table 7 ([`FrictionObserverParams::ADEPT`]): composite
    ///   law on joints 1-3, standard on joint 4 (4.3.2);
    /// * no load cells, so no force loops (direct drive);
    /// * insertion feed-forward on joints 1-3 with the chapter 4 models (Table 8 joint 1,
    ///   4.7 joint 2, Table 9 joint 3) at gains 0.9 / 0.9 / 0.8, none on joint 4 (4.4.1),
    ///   on the sign of the velocity with a velocity dead band of
    ///   [`Self::ADEPT_FEEDFORWARD_DEADBAND`] (see there);
    /// * the software block keeping joint 2 away from full extension during Cartesian
    ///   motion (4.1): `|q2| < 10°` is blocked (band width thesis-silent, chosen);
    /// * 200 Hz nominal rate (4.1), Cartesian speed limits 0.1 m/s and 0.5 rad/s, joint
    ///   speed limits 1, 1, 0.2, 2 (thesis silent), admittance 0.01 m/(s·N) (Figure 82)
    ///   and 0.01 rad/(s·N·m) (rotational value not given; chosen), `k_U` = 1.
    pub fn adept_one() -> Self {
        const ADEPT_DEADBAND: WrenchDeadbandParams = WrenchDeadbandParams {
            force: DeadbandParams {
                width: 0.1,
                transition: 0.02,
            },
            torque: DeadbandParams {
                width: 0.01,
                transition: 0.002,
            },
        };
        let speed = [1.0, 1.0, 0.2, 2.0];
        let ff = [
            Some(FeedForward::new(
                FrictionLaw::AdeptJoint1(AdeptJoint1Friction::table8()),
                GAIN_ADEPT_J1_J2,
            )),
            Some(FeedForward::new(
                FrictionLaw::Coulomb(CoulombFriction::default()),
                GAIN_ADEPT_J1_J2,
            )),
            Some(FeedForward::new(
                FrictionLaw::AsymmetricCoulombViscous(AsymmetricCoulombViscous::table9()),
                GAIN_ADEPT_J3,
            )),
            None,
        ]
        .map(|f| {
            f.map(|f| FeedForward {
                velocity_deadband: Self::ADEPT_FEEDFORWARD_DEADBAND,
                ..f
            })
        });
        let joints = (0..4)
            .map(|j| JointConfig {
                pid: PidParams::ADEPT_PAYLOAD2[j],
                speed_limit: speed[j],
                limit_margin: 0.005,
                gravity: j >= 2,
                observer: Some(FrictionObserverParams::ADEPT[j]),
                feedforward: ff[j],
                refit: RefitConfig::default(),
            })
            .collect();
        let band = 10f64.to_radians();
        ControllerConfig {
            rate_hz: 200.0,
            joints,
            actuation: ActuationConfig::Direct,
            compensation: CompensationConfig {
                gravity: GravityMode::Constant,
                ..CompensationConfig::default()
            },
            cartesian_speed_limit: [0.1, 0.1, 0.1, 0.5, 0.5, 0.5],
            cartesian_bands: vec![JointBand {
                joint: 1,
                lower: -band,
                upper: band,
            }],
            admittance: AdmittanceParams {
                translational: [0.01; 3],
                rotational: [0.01; 3],
                user_gain: 1.0,
                ..AdmittanceParams::default()
            },
            // 4.4.1: "a small dead zone" on both JR3 sensors (50 lbf range). The full-scale
            // 3 N band would swallow a third of the Adept's 10 N pushes; 0.1 N / 0.01 N·m sits
            // above the sensors' noise and far below the forces of chapter 4.
            handle_deadband: ADEPT_DEADBAND,
            contact_deadband: ADEPT_DEADBAND,
            // The JR3 sensors of 4.1 are rated 50 lbf (222 N): the limit sits below that
            // range; the largest contact of chapter 4's runs is under 100 N.
            supervisor: SupervisorParams {
                force: ForceLimitParams {
                    limit_n: 200.0,
                    relief_speed_m_s: 0.01,
                    relief_max_distance_m: 0.05,
                    ..ForceLimitParams::default()
                },
                joint_channel: JointChannelParams {
                    friction: FrictionBound::adept_one().to_vec(),
                    force_margin_n: 20.0,
                    torque_margin_nm: 5.0,
                    ..JointChannelParams::default()
                },
                plausibility: PlausibilityParams {
                    zero_load_n: 20.0,
                    person_force_n: 200.0,
                    ..PlausibilityParams::default()
                },
                ..SupervisorParams::default()
            },
            ..heavy_lift(PidParams::LIGHT_PAYLOAD)
        }
    }

    /// The built-in configuration for a built-in robot name (`heavy-lift-light`,
    /// `heavy-lift-heavy`, `adept-one`).
    pub fn for_robot(name: &str) -> Option<Self> {
        match name {
            "heavy-lift-light" => Some(Self::heavy_lift_light()),
            "heavy-lift-heavy" => Some(Self::heavy_lift_heavy()),
            "adept-one" => Some(Self::adept_one()),
            _ => None,
        }
    }

    /// Checks every field against `model` (the controller's own model). The error names
    /// the field (`joints[4].observer.k`, ...).
    pub fn validate(&self, model: &Model) -> Result<(), ParamError> {
        let n = model.dof();
        check_pos("rate_hz", self.rate_hz)?;
        check_range(
            "compensation.gyro_rate_filter_s",
            self.compensation.gyro_rate_filter_s,
            1e-6,
            1.0,
        )?;
        if n == 0 || n > MAX_JOINTS {
            return Err(ParamError::new(
                "(model)",
                format!("the controller supports 1..={MAX_JOINTS} joints, the model has {n}"),
            ));
        }
        if model.task_rows().len() != n {
            return Err(ParamError::new(
                "(model)",
                format!(
                    "resolved rate needs one task axis per joint: {} axes for {n} joints",
                    model.task_rows().len()
                ),
            ));
        }
        if self.joints.len() != n {
            return Err(ParamError::new(
                "joints",
                format!("needs one entry per joint ({n}), got {}", self.joints.len()),
            ));
        }
        if let ActuationConfig::HeavyLift {
            screw,
            base,
            torque_loops,
        } = &self.actuation
        {
            if n != 6 {
                return Err(ParamError::new(
                    "actuation",
                    format!("heavy-lift actuation needs a 6-joint robot, the model has {n}"),
                ));
            }
            screw.validate().map_err(|e| e.within("actuation.screw"))?;
            base.validate().map_err(|e| e.within("actuation.base"))?;
            for (k, t) in torque_loops.iter().enumerate() {
                t.validate()
                    .map_err(|e| e.within(&format!("actuation.torque_loops[{k}]")))?;
            }
        }
        for (j, (jc, mj)) in self.joints.iter().zip(&model.joints).enumerate() {
            let at = |e: ParamError| e.within(&format!("joints[{j}]"));
            jc.pid.validate().map_err(|e| at(e.within("pid")))?;
            check_pos("speed_limit", jc.speed_limit).map_err(at)?;
            check_nonneg("limit_margin", jc.limit_margin).map_err(at)?;
            if 2.0 * jc.limit_margin >= mj.upper - mj.lower {
                return Err(at(ParamError::new(
                    "limit_margin",
                    format!(
                        "must be below half the joint range ({})",
                        0.5 * (mj.upper - mj.lower)
                    ),
                )));
            }
            let loop_joint = self.actuation.is_force_loop_joint(j);
            if let Some(o) = &jc.observer {
                if loop_joint {
                    return Err(at(ParamError::new(
                        "observer",
                        "joints driven by the load-cell force loops take no adaptive compensation (2.2.3)",
                    )));
                }
                o.validate().map_err(|e| at(e.within("observer")))?;
            }
            if let Some(f) = &jc.feedforward {
                if loop_joint {
                    return Err(at(ParamError::new(
                        "feedforward",
                        "joints driven by the load-cell force loops take no feed-forward (2.3.2)",
                    )));
                }
                f.validate()
                    .map_err(|e| at(ParamError::new("feedforward", e.to_string())))?;
            }
            jc.refit
                .validate()
                .map_err(|e| at(ParamError::new("refit", e.to_string())))?;
        }
        for (i, v) in self.cartesian_speed_limit.iter().enumerate() {
            check_pos(&format!("cartesian_speed_limit[{i}]"), *v)?;
        }
        for (k, b) in self.cartesian_bands.iter().enumerate() {
            let f = |s: &str| format!("cartesian_bands[{k}].{s}");
            if b.joint >= n {
                return Err(ParamError::new(
                    f("joint"),
                    format!("must be < {n}, got {}", b.joint),
                ));
            }
            check_finite(&f("lower"), b.lower)?;
            check_finite(&f("upper"), b.upper)?;
            if b.lower >= b.upper {
                return Err(ParamError::new(f("lower"), "must be < upper"));
            }
        }
        if !(self.singularity_hysteresis.is_finite() && self.singularity_hysteresis >= 1.0) {
            return Err(ParamError::new(
                "singularity_hysteresis",
                format!(
                    "must be finite and ≥ 1, got {}",
                    self.singularity_hysteresis
                ),
            ));
        }
        check_range("solve_tolerance", self.solve_tolerance, 1e-300, 1e-3)?;
        self.admittance
            .validate()
            .map_err(|e| e.within("admittance"))?;
        self.contact.validate().map_err(|e| e.within("contact"))?;
        self.handle_deadband
            .validate()
            .map_err(|e| e.within("handle_deadband"))?;
        self.contact_deadband
            .validate()
            .map_err(|e| e.within("contact_deadband"))?;
        self.watchdog.validate().map_err(|e| e.within("watchdog"))?;
        self.faults.validate().map_err(|e| e.within("faults"))?;
        self.recorder.validate().map_err(|e| e.within("recorder"))?;
        self.refit.validate().map_err(|e| e.within("refit"))?;
        self.contact_feedforward
            .validate()
            .map_err(|e| e.within("contact_feedforward"))?;
        self.structural_filter
            .validate(self.rate_hz)
            .map_err(|e| e.within("structural_filter"))?;
        self.supervisor
            .validate(n, 1.0 / self.rate_hz)
            .map_err(|e| e.within("supervisor"))?;
        check_pos(
            "mode_switch.transfer_decay_s",
            self.mode_switch.transfer_decay_s,
        )?;
        check_nonneg(
            "mode_switch.friction_blend_s",
            self.mode_switch.friction_blend_s,
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heavylift_model::builtin;

    #[test]
    fn builtin_configs_validate_against_their_robots() {
        for name in ["heavy-lift-light", "heavy-lift-heavy", "adept-one"] {
            let model = builtin(name).unwrap();
            let cfg = ControllerConfig::for_robot(name).unwrap();
            cfg.validate(&model)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        assert!(ControllerConfig::for_robot("nope").is_none());
    }

    #[test]
    fn mismatches_are_named() {
        let adept = builtin("adept-one").unwrap();
        let e = ControllerConfig::heavy_lift_light()
            .validate(&adept)
            .unwrap_err();
        assert_eq!(e.param, "joints");
        let light = builtin("heavy-lift-light").unwrap();
        let mut c = ControllerConfig::heavy_lift_light();
        c.joints[1].observer = Some(FrictionObserverParams::default());
        assert_eq!(c.validate(&light).unwrap_err().param, "joints[1].observer");
        let mut c = ControllerConfig::heavy_lift_light();
        c.joints[4].observer = Some(FrictionObserverParams {
            k: -1.0,
            ..Default::default()
        });
        assert_eq!(
            c.validate(&light).unwrap_err().param,
            "joints[4].observer.k"
        );
        let mut c = ControllerConfig::heavy_lift_light();
        c.joints[5].feedforward = Some(FeedForward::new(FrictionLaw::None, 1.5));
        assert_eq!(
            c.validate(&light).unwrap_err().param,
            "joints[5].feedforward"
        );
        let mut c = ControllerConfig::heavy_lift_light();
        c.cartesian_bands.push(JointBand {
            joint: 6,
            lower: 0.0,
            upper: 1.0,
        });
        assert_eq!(
            c.validate(&light).unwrap_err().param,
            "cartesian_bands[0].joint"
        );
        let mut c = ControllerConfig::heavy_lift_light();
        c.joints[2].limit_margin = 0.3;
        assert_eq!(
            c.validate(&light).unwrap_err().param,
            "joints[2].limit_margin"
        );
        let mut c = ControllerConfig::adept_one();
        c.actuation = ActuationConfig::heavy_lift();
        assert_eq!(c.validate(&adept).unwrap_err().param, "actuation");
    }

    fn json_close(a: &serde_json::Value, b: &serde_json::Value) -> bool {
        use serde_json::Value::*;
        match (a, b) {
            (Number(x), Number(y)) => {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                (x - y).abs() <= 1e-15 * x.abs().max(y.abs())
            }
            (Array(x), Array(y)) => {
                x.len() == y.len() && x.iter().zip(y).all(|(p, q)| json_close(p, q))
            }
            (Object(x), Object(y)) => {
                x.len() == y.len()
                    && x.iter()
                        .all(|(k, v)| y.get(k).is_some_and(|w| json_close(v, w)))
            }
            _ => a == b,
        }
    }

    #[test]
    fn config_roundtrips_through_json() {
        for c in [
            ControllerConfig::heavy_lift_light(),
            ControllerConfig::adept_one(),
        ] {
            let s = serde_json::to_string(&c).unwrap();
            let back: ControllerConfig = serde_json::from_str(&s).unwrap();
            // serde_json's default float parsing may differ in the last bit: compare the
            // re-serialised values with a relative tolerance of 1e-15.
            let a = serde_json::to_value(&c).unwrap();
            let b = serde_json::to_value(&back).unwrap();
            assert!(json_close(&a, &b), "{a}\n{b}");
        }
        // Partial input takes the defaults; unknown keys are rejected.
        let c: ControllerConfig = serde_json::from_str(r#"{"rate_hz": 500.0}"#).unwrap();
        assert_eq!(c.rate_hz, 500.0);
        assert_eq!(c.joints.len(), 6);
        assert!(serde_json::from_str::<ControllerConfig>(r#"{"rate": 500.0}"#).is_err());
    }
}
