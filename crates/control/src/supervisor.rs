//! The safety supervisor's parameters, inputs, states and blocks (issue 14). The stage that
//! runs them every sample is `controller/supervise.rs`; this module holds what it is made of,
//! each piece `Copy`, allocation-free and panic-free.
//!
//! # What the supervisor does
//! Modelled on what ISO 10218-1 and IEC 60204-1 ask of an industrial manipulator and on what
//! force-limiting collaborative robots promise; **it is single-channel software on one
//! computer, not a certified safety function** (README, "Safety").
//!
//! * **Force limit in every mode** on two independent estimates of the external force on
//!   the payload ([`ForceChannel`]): the payload contact sensor (weight removed, tare) and
//!   the joint side — a momentum observer ([`MomentumObserver`], De Luca & Mattone 2003) on
//!   the joint torques the arm actually received (heavy-lift joints 1-3 from the load cells
//!   through the actuator geometry, the direct drives from their motor torque) against the
//!   controller's model, `r ≈ τ_ext`, solved for the endpoint force through `J_taskᵀ` at the
//!   measured `q`. The joint side cannot see the friction of its direct drives (Table 24's
//!   wrist friction is 18.7 % of the motor torque, hundreds of N·m under load), so its force
//!   comes with a bound `B_F = Σ_j ‖(J_taskᵀ)⁻¹ force rows, column j‖·friction_j + margin`
//!   ([`SafetyStatus::joint_force_bound_n`], typically 2-3 kN while the heavy-lift wrist
//!   moves): the limit acts on the larger of the contact sensor's force and what the joint
//!   side *proves*, `|F_joint| − B_F`. So the joint side alone enforces the limit only
//!   against forces above `limit + B_F` (a dead contact sensor is caught sooner by its
//!   plausibility rules, below). Over the limit for `force.persistence_s`, the supervisor
//!   latches [`SafetyEvent::OverForce`] and **relieves**: it drops the servo push
//!   (`q_des := q`, no transfer torque, integrators reset) and backs the payload off along
//!   the estimated contact force at `relief_speed_m_s` until the force is below half of
//!   `relief_fraction × limit` (default 20 %), then holds with power
//!   ([`SafeState::Holding`]), backing off again if the force rises over the relief level.
//! * **Cross-check**: on every joint the joint-side external torque `r_j` and the one the
//!   force sensors explain, `(J_baseᵀ·W_sensors)_j`, must agree within
//!   `b_j = friction bound_j + ‖J_v,j‖·force_margin_n + ‖J_ω,j‖·torque_margin_nm`
//!   ([`FrictionBound`]: the friction the joint side cannot see, e.g. Table 24's
//!   `(56.5 N·m + 0.187·|τ_m|)·(1 + 10·|q̇|)` on joint 4, with margin; the margins cover the
//!   model's payload and link errors and the neglected `Cᵀq̇` term). Disagreement for
//!   `joint_channel.persistence_s` latches [`crate::faults::Fault::ChannelDisagreement`] (hold).
//!   The bound is per joint in joint space, so a wrist joint's large friction uncertainty
//!   widens only that joint's bound and never hides a disagreement on joints 1-3.
//! * **Plausibility** of each channel ([`PlausibilityParams`], faults
//!   [`crate::faults::Implausibility`]): frozen bit-for-bit while the arm moves, (almost)
//!   zero while the other channel carries load, a handle force beyond what a person applies
//!   for long, an accelerometer that disagrees with gravity seen through the tilt sensors
//!   by more than the ship's own acceleration.
//! * **Timing** ([`TimingParams`]): a period outside `[min, max] × nominal` or a clock that
//!   stands still, runs backwards or jumps latches a fault (hold); the law then integrates
//!   with the nominal period, so a long period cannot make a long position step.
//! * **Stops** ([`EStop`], `OperatorInput::protective_stop`): category 0 brakes now;
//!   category 1 ramps the desired motion down within `stops.ramp_s` inside the joint limits,
//!   then brakes; category 2 (protective) ramps down and holds with power. A ramp starts
//!   from where the arm is (`q_des := q`): the joint servos trail `q_des` by about
//!   `K_nd/K_p × q̇` (0.2 s of travel on the heavy-lift arm), which the arm would otherwise
//!   travel after `q_des` stopped, so a stop from speed `v` travels about `v·ramp_s/2`
//!   (fault-campaign: 0.071 m from 0.257 m/s, 1.10 × the ramp's own; 0.11 m without).
//! * **Acknowledge** ([`AckRefusal`]): every latched fault, watchdog event and supervisor
//!   event clears only on an acknowledge (rising edge) with valid measurements, the stop
//!   inputs released and the force below the relief level; after an encoder jump the
//!   reading must be confirmed: either it came back to within one `encoder_jump.max_step`
//!   of the last reading before the jump (a glitch), or the operator confirms it
//!   explicitly with `OperatorInput::confirm_encoders` on the acknowledge (the position was
//!   checked by other means, e.g. re-homing). A mode switch clears nothing.

use serde::{Deserialize, Serialize};

use crate::mode::MAX_JOINTS;
use crate::util::{check_nonneg, check_pos, check_range};
use crate::ParamError;

// ---------------------------------------------------------------------------------- inputs

/// Emergency-stop category of the e-stop input (IEC 60204-1, 9.2.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EStop {
    /// Category 0: brakes now, motor torque zero (uncontrolled stop).
    Category0,
    /// Category 1: controlled deceleration (the desired motion ramped to zero within
    /// `stops.ramp_s`, inside the joint limits), then brakes.
    Category1,
}

/// Stop category of a stop in progress or reached.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopCategory {
    /// Category 0 (brake now).
    Zero,
    /// Category 1 (ramp, then brake).
    One,
    /// Category 2, the protective stop (ramp, then hold with power).
    Two,
}

// ---------------------------------------------------------------------------------- states

/// The supervisor's state (in [`crate::Status::safety`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafeState {
    /// No stop: the control law commands the motion.
    #[default]
    Normal,
    /// A category 1 or 2 stop is ramping the desired motion down (power on).
    Stopping {
        /// The category.
        category: StopCategory,
    },
    /// Brakes engaged, zero motor torque (category 0, or category 1 after its ramp).
    Braked,
    /// Standstill with power: `q_des` held by the joint servos (category 2 after its ramp,
    /// and after a relief).
    Holding,
    /// Backing the payload off an over-force.
    Relieving,
}

/// Which estimate of the external force.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceChannel {
    /// The payload contact sensor (weight removed, tare).
    #[default]
    ContactSensor,
    /// The joint side: momentum observer on load cells and motor torques.
    JointSide,
}

/// What the supervisor latched (cleared only by an acknowledge).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "event")]
pub enum SafetyEvent {
    /// The e-stop input.
    EmergencyStop {
        /// Its category.
        category: StopCategory,
    },
    /// The protective-stop input (category 2).
    ProtectiveStop,
    /// The force limit was exceeded.
    OverForce {
        /// The channel that saw the larger force.
        channel: ForceChannel,
        /// That force, N.
        force_n: f64,
    },
}

/// Why an acknowledge was refused (in [`SafetyStatus::ack_refused`] until the next one).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum AckRefusal {
    /// The e-stop or protective-stop input is still asserted.
    StopInputActive,
    /// This sample's measurements are not valid (a fault was found).
    MeasurementsInvalid,
    /// The external force is still above the relief level.
    ForceAboveRelief {
        /// The force, N.
        force_n: f64,
    },
    /// An encoder jumped and its reading has not been confirmed (see the module doc).
    EncoderUnconfirmed {
        /// The joint (0-based).
        joint: u8,
    },
}

/// The supervisor's part of the status (plain `Copy` data).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SafetyStatus {
    /// The state.
    pub state: SafeState,
    /// The latched event, if any.
    pub event: Option<SafetyEvent>,
    /// |external force| from the contact sensor, N (0 when the sensor is invalid).
    pub contact_force_n: f64,
    /// |external force| from the joint side (momentum observer), N (0 when unavailable).
    pub joint_force_n: f64,
    /// How much of `joint_force_n` the friction the joint side cannot see and the model's
    /// margin can explain, N: the joint side proves `joint_force_n − joint_force_bound_n`
    /// (the force limit acts on that). Large while the wrist moves under load.
    pub joint_force_bound_n: f64,
    /// The joint-side estimate was available this sample (configured, not braked, the
    /// task Jacobian solvable).
    pub joint_channel_valid: bool,
    /// The force limit in effect, N.
    pub force_limit_n: f64,
    /// Largest `|residual_j| / bound_j` of the cross-check this sample (> 1: disagreeing).
    pub cross_check_ratio: f64,
    /// Why the last acknowledge was refused (cleared by an accepted one).
    pub ack_refused: Option<AckRefusal>,
}

// ---------------------------------------------------------------------------------- params

/// The force limit and the relief.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ForceLimitParams {
    /// Largest |external force| on the payload, N, in every mode. Range > 0. Default 2500
    /// (the jam watchdog's limit, ≈ 3× the largest steady contact of 3.3).
    pub limit_n: f64,
    /// The force must stay over the limit this long before the event latches, s. Range
    /// [0, 0.05]. Default 0.004: four 1 kHz samples, so one noisy sample does not stop the
    /// arm while an over-force is answered within 5 ms.
    pub persistence_s: f64,
    /// The relief backs off until the force is below this fraction of the limit. Range
    /// (0, 1). Default 0.2 (issue 14).
    pub relief_fraction: f64,
    /// Speed of the relief motion along the contact force, m/s. Range (0, 0.5]. Default
    /// 0.05 (above the 0.035 m/s of a 100 N push at 3.3's admittance).
    pub relief_speed_m_s: f64,
    /// The relief gives up (and holds) after this long, s. Range > 0. Default 5.
    pub relief_timeout_s: f64,
    /// … or after moving the endpoint this far, m. Range > 0. Default 0.3.
    pub relief_max_distance_m: f64,
}

impl Default for ForceLimitParams {
    fn default() -> Self {
        Self {
            limit_n: 2500.0,
            persistence_s: 0.004,
            relief_fraction: 0.2,
            relief_speed_m_s: 0.05,
            relief_timeout_s: 5.0,
            relief_max_distance_m: 0.3,
        }
    }
}

impl ForceLimitParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_pos("limit_n", self.limit_n)?;
        check_range("persistence_s", self.persistence_s, 0.0, 0.05)?;
        check_range("relief_fraction", self.relief_fraction, 1e-6, 1.0 - 1e-6)?;
        check_range("relief_speed_m_s", self.relief_speed_m_s, 1e-6, 0.5)?;
        check_pos("relief_timeout_s", self.relief_timeout_s)?;
        check_pos("relief_max_distance_m", self.relief_max_distance_m)
    }
}

/// Bound of the friction one joint's torque sensing cannot see, N·m (N prismatic):
/// `(coulomb + load_fraction·|τ|)·(1 + velocity_factor·|q̇|) + viscous·|q̇|`, with `τ` the
/// joint's actuator torque. The form covers Table 24's motor-torque law (2.19) and the
/// chapter-4 Coulomb/viscous laws.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrictionBound {
    /// Level at rest and zero load, N·m (N). Range ≥ 0. Default 0.
    pub coulomb: f64,
    /// Load-dependent part per unit |actuator torque|, dimensionless. Range ≥ 0. Default 0.
    pub load_fraction: f64,
    /// Velocity factor, s/rad (s/m). Range ≥ 0. Default 0.
    pub velocity_factor: f64,
    /// Viscous part, N·m·s/rad (N·s/m). Range ≥ 0. Default 0.
    pub viscous: f64,
}

impl FrictionBound {
    /// The bound at actuator torque `tau` and velocity `qd`.
    #[inline]
    pub fn at(&self, tau: f64, qd: f64) -> f64 {
        let (t, v) = (tau.abs(), qd.abs());
        (self.coulomb + self.load_fraction * t) * (1.0 + self.velocity_factor * v)
            + self.viscous * v
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_nonneg("coulomb", self.coulomb)?;
        check_nonneg("load_fraction", self.load_fraction)?;
        check_nonneg("velocity_factor", self.velocity_factor)?;
        check_nonneg("viscous", self.viscous)
    }

    /// `self` with every term multiplied by `k` (a margin).
    pub fn scaled(self, k: f64) -> Self {
        Self {
            coulomb: self.coulomb * k,
            load_fraction: self.load_fraction * k,
            velocity_factor: self.velocity_factor,
            viscous: self.viscous * k,
        }
    }

    /// The heavy-lift defaults, one per joint: joints 1-3 are measured by their load cells,
    /// after the roller screws whose friction (Table 23) the plant puts motor-side, so only
    /// an assumed pivot friction of 500 N·m (N) remains (thesis silent); joints 4-6 carry
    /// Table 24's law (2.19) — `α2/C` = 56.5, 16.9, 39.5 N·m, `α3` = 0.187, `α1` = 10
    /// s/rad — times 1.5, room for the friction to drift +50 % before the cross-check
    /// calls it a disagreement.
    pub fn heavy_lift() -> [Self; 6] {
        let pivot = Self {
            coulomb: 500.0,
            ..Self::default()
        };
        let c = heavylift_model::friction::C_IN_LBF_PER_N_M;
        let table24 = |alpha2: f64| {
            Self {
                coulomb: alpha2 / c,
                load_fraction: 0.187,
                velocity_factor: 10.0,
                viscous: 0.0,
            }
            .scaled(1.5)
        };
        [
            pivot,
            pivot,
            pivot,
            table24(500.0),
            table24(150.0),
            table24(350.0),
        ]
    }

    /// The AdeptOne defaults (all four joints direct drive, their friction unseen): the
    /// chapter-4 laws' largest values times 1.5 — joint 1 Table 8's larger branch
    /// (4.12 N·m + 0.77 N·m·s/rad at the 1 rad/s speed limit, as Coulomb 4.9 N·m), joint 2
    /// 3.34 N·m, joint 3 Table 9's 14.58 N Coulomb (the observed, gravity-shifted level) and
    /// 289 N·s/m, joint 4 0.1 N·m.
    pub fn adept_one() -> [Self; 4] {
        let coulomb = |c: f64| Self {
            coulomb: c,
            ..Self::default()
        };
        [
            coulomb(4.9).scaled(1.5),
            coulomb(3.34).scaled(1.5),
            Self {
                coulomb: 14.58,
                viscous: 289.0,
                ..Self::default()
            }
            .scaled(1.5),
            coulomb(0.1).scaled(1.5),
        ]
    }
}

/// The joint-side channel and the cross-check.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct JointChannelParams {
    /// Run the joint-side channel (momentum observer, its force estimate and the
    /// cross-check). Default true.
    pub enabled: bool,
    /// Observer gain `K_O`, 1/s: the estimate follows the external torque as a first-order
    /// lag of time constant `1/K_O`. Range (0, 1/nominal period]. Default 50 (20 ms).
    pub observer_gain_per_s: f64,
    /// The friction each joint's sensing cannot see, one entry per joint (empty: none).
    /// Default [`FrictionBound::heavy_lift`] (`ControllerConfig::adept_one`:
    /// [`FrictionBound::adept_one`]).
    pub friction: Vec<FrictionBound>,
    /// Force part of the cross-check margin, N at the endpoint (mapped onto each joint by
    /// its Jacobian column): the model's payload and link errors, the sensors' errors and
    /// the neglected `Cᵀ(q, q̇)·q̇` of the slow arm. Range ≥ 0. Default 300 (≈ 20 % of the
    /// light payload's weight; thesis silent).
    pub force_margin_n: f64,
    /// Torque part of that margin, N·m at the endpoint. Range ≥ 0. Default 300.
    pub torque_margin_nm: f64,
    /// A disagreement must last this long before it latches, s (the observer lags the
    /// sensor by `1/K_O` through an impact). Range [0, 5]. Default 0.25.
    pub persistence_s: f64,
    /// The user handle is on the arm's structure, so the joint side feels the handle force
    /// too and the cross-check adds the handle sensor's wrench to the contact sensor's.
    /// A real robot: true. Default false, as the simulated plant by default
    /// (`PlantParams::apply_handle_wrench`, the full-scale simulations of 3.1 neglect it).
    pub handle_on_arm: bool,
}

impl Default for JointChannelParams {
    fn default() -> Self {
        Self {
            enabled: true,
            observer_gain_per_s: 50.0,
            friction: FrictionBound::heavy_lift().to_vec(),
            force_margin_n: 300.0,
            torque_margin_nm: 300.0,
            persistence_s: 0.25,
            handle_on_arm: false,
        }
    }
}

impl JointChannelParams {
    /// Checks every field for an `n`-joint robot at nominal period `dt`.
    pub fn validate(&self, n: usize, dt: f64) -> Result<(), ParamError> {
        check_pos("observer_gain_per_s", self.observer_gain_per_s)?;
        if self.observer_gain_per_s * dt > 1.0 {
            return Err(ParamError::new(
                "observer_gain_per_s",
                format!("must be ≤ 1/period = {}", 1.0 / dt),
            ));
        }
        if !(self.friction.is_empty() || self.friction.len() == n) {
            return Err(ParamError::new(
                "friction",
                format!("needs one entry per joint ({n}) or none"),
            ));
        }
        for (j, f) in self.friction.iter().enumerate() {
            f.validate()
                .map_err(|e| e.within(&format!("friction[{j}]")))?;
        }
        check_nonneg("force_margin_n", self.force_margin_n)?;
        check_nonneg("torque_margin_nm", self.torque_margin_nm)?;
        check_range("persistence_s", self.persistence_s, 0.0, 5.0)
    }
}

/// Per-channel plausibility rules.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlausibilityParams {
    /// A force sensor whose reading stays bit-for-bit the same for this long while the arm
    /// moves is frozen, s. Range (0, 10]. Default 0.25.
    pub frozen_s: f64,
    /// "The arm moves": some |q̇_j| above this, rad/s (m/s). Range > 0. Default 0.005.
    pub moving_speed: f64,
    /// Apply the frozen rule to the contact sensor. Default true.
    pub frozen_contact: bool,
    /// Apply the frozen rule to the handle sensor. Default false: the simulated handle of
    /// the thesis's experiments is ideal (massless, noise-free), so a scripted constant push
    /// reads bit-for-bit constant while the arm moves — indistinguishable from a frozen
    /// sensor. A real handle sensor has noise and its own weight: turn it on. (A stuck
    /// handle is caught regardless by `person_force_n` when it reads a large force.)
    pub frozen_handle: bool,
    /// A raw contact-sensor reading with every force component within this of zero, N, …
    /// Range ≥ 0. Default 0.5.
    pub zero_band_n: f64,
    /// … while the joint side says the sensor carries more than this (payload load plus
    /// the joint-side contact force, at the sensor), N, … Range > 0. Default 100.
    pub zero_load_n: f64,
    /// … for this long, s, is a dead sensor. Range [0, 10]. Default 0.05.
    pub zero_s: f64,
    /// A handle force above this, N, … Range > 0. Default 800 (a braced person pushes
    /// 300-600 N for seconds and ~1 kN briefly; thesis silent).
    pub person_force_n: f64,
    /// … held this long is beyond a person, s. Range [0, 60]. Default 1.0.
    pub person_time_s: f64,
    /// Largest translational acceleration of the deck the ship model allows, m/s², plus
    /// the accelerometer's noise: a specific force further than this from gravity seen
    /// through the tilt sensors (`Measurements::base_orientation`) is implausible. Range
    /// > 0. Default 2.5 (the sea state 5 of `ship-motion` peaks near 1.5 m/s²).
    pub accel_bound_m_s2: f64,
    /// … for this long, s. Range [0, 10]. Default 0.1.
    pub accel_time_s: f64,
}

impl Default for PlausibilityParams {
    fn default() -> Self {
        Self {
            frozen_s: 0.25,
            moving_speed: 0.005,
            frozen_contact: true,
            frozen_handle: false,
            zero_band_n: 0.5,
            zero_load_n: 100.0,
            zero_s: 0.05,
            person_force_n: 800.0,
            person_time_s: 1.0,
            accel_bound_m_s2: 2.5,
            accel_time_s: 0.1,
        }
    }
}

impl PlausibilityParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("frozen_s", self.frozen_s, 1e-9, 10.0)?;
        check_pos("moving_speed", self.moving_speed)?;
        check_nonneg("zero_band_n", self.zero_band_n)?;
        check_pos("zero_load_n", self.zero_load_n)?;
        check_range("zero_s", self.zero_s, 0.0, 10.0)?;
        check_pos("person_force_n", self.person_force_n)?;
        check_range("person_time_s", self.person_time_s, 0.0, 60.0)?;
        check_pos("accel_bound_m_s2", self.accel_bound_m_s2)?;
        check_range("accel_time_s", self.accel_time_s, 0.0, 10.0)
    }
}

/// Timing supervision.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TimingParams {
    /// Smallest accepted period (the `period_s` passed, and the clock's advance), × the
    /// nominal `1/rate_hz`. Range (0, 1]. Default 0.5.
    pub min_period_factor: f64,
    /// Largest accepted period, × nominal. Range [1, 100]. Default 2.
    pub max_period_factor: f64,
    /// Check the clock (`time_s` of successive samples) too. Default true.
    pub check_clock: bool,
}

impl Default for TimingParams {
    fn default() -> Self {
        Self {
            min_period_factor: 0.5,
            max_period_factor: 2.0,
            check_clock: true,
        }
    }
}

impl TimingParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("min_period_factor", self.min_period_factor, 1e-6, 1.0)?;
        check_range("max_period_factor", self.max_period_factor, 1.0, 100.0)
    }

    /// Whether `dt` is within the accepted range around `nominal`.
    #[inline]
    pub fn accepts(&self, dt: f64, nominal: f64) -> bool {
        self.accepts_within(dt, nominal, 0.0)
    }

    /// Whether `dt` is within the accepted range around `nominal`, give or take `tol` (s,
    /// ≥ 0: the rounding of a clock difference, a few ulps of the clock's reading).
    #[inline]
    pub fn accepts_within(&self, dt: f64, nominal: f64, tol: f64) -> bool {
        dt.is_finite()
            && dt >= self.min_period_factor * nominal - tol
            && dt <= self.max_period_factor * nominal + tol
    }
}

/// Category 1 and 2 stops.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StopParams {
    /// The desired motion ramps linearly to zero over this time, s. Range (0, 10]. Default
    /// 0.5.
    pub ramp_s: f64,
    /// A category 1 stop brakes once every |q̇_j| is below this, rad/s (m/s), … Range > 0.
    /// Default 0.01.
    pub stopped_speed: f64,
    /// … or this long after it began, s. Range ≥ `ramp_s`. Default 2.
    pub max_stop_s: f64,
}

impl Default for StopParams {
    fn default() -> Self {
        Self {
            ramp_s: 0.5,
            stopped_speed: 0.01,
            max_stop_s: 2.0,
        }
    }
}

impl StopParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_range("ramp_s", self.ramp_s, 1e-6, 10.0)?;
        check_pos("stopped_speed", self.stopped_speed)?;
        if self.max_stop_s.is_nan() || self.max_stop_s < self.ramp_s {
            return Err(ParamError::new("max_stop_s", "must be ≥ ramp_s"));
        }
        Ok(())
    }
}

/// Every parameter of the supervisor (`ControllerConfig::supervisor`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SupervisorParams {
    /// Run the force limit, the channels' cross-check and plausibility rules. Default true.
    /// (Stops, timing, the acknowledge rules and the actuator ratings act regardless.)
    pub enabled: bool,
    /// Force limit and relief.
    pub force: ForceLimitParams,
    /// Joint-side channel and cross-check.
    pub joint_channel: JointChannelParams,
    /// Plausibility rules.
    pub plausibility: PlausibilityParams,
    /// Timing supervision.
    pub timing: TimingParams,
    /// Category 1 and 2 stops.
    pub stops: StopParams,
}

impl Default for SupervisorParams {
    fn default() -> Self {
        Self {
            enabled: true,
            force: ForceLimitParams::default(),
            joint_channel: JointChannelParams::default(),
            plausibility: PlausibilityParams::default(),
            timing: TimingParams::default(),
            stops: StopParams::default(),
        }
    }
}

impl SupervisorParams {
    /// Checks every field for an `n`-joint robot at nominal period `dt`.
    pub fn validate(&self, n: usize, dt: f64) -> Result<(), ParamError> {
        self.force.validate().map_err(|e| e.within("force"))?;
        self.joint_channel
            .validate(n, dt)
            .map_err(|e| e.within("joint_channel"))?;
        self.plausibility
            .validate()
            .map_err(|e| e.within("plausibility"))?;
        self.timing.validate().map_err(|e| e.within("timing"))?;
        self.stops.validate().map_err(|e| e.within("stops"))
    }
}

// ---------------------------------------------------------------------------------- blocks

/// Momentum observer (De Luca & Mattone 2003) on `n ≤ 6` joints:
/// `r = K_O·(p − p(0) − ∫(τ − g + r) dt)`, `p = M(q)·q̇`, so that `ṙ = K_O·(τ_ext − r)`: `r`
/// follows the external joint torque as a first-order lag without an acceleration
/// measurement. `Cᵀ(q, q̇)·q̇` is neglected (quadratic in the heavy-lift arm's ≤ 0.5 rad/s;
/// covered by the cross-check's margin). `τ` is the torque the joints received over the
/// last period, `g` the model's gravity (and base-motion) torque.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MomentumObserver {
    integral: [f64; MAX_JOINTS],
    r: [f64; MAX_JOINTS],
    started: bool,
}

impl MomentumObserver {
    /// Forgets everything: the next update starts from its momentum with `r = 0`.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// The estimate of the external joint torques, N·m (N), joint order.
    pub fn residual(&self) -> &[f64; MAX_JOINTS] {
        &self.r
    }

    /// One sample: gain `k` (1/s), period `dt` (s), momentum `p`, joint torques `tau` and
    /// gravity torques `g` (first `n` entries used). A non-finite input restarts the
    /// observer (returns false).
    pub fn update(
        &mut self,
        n: usize,
        k: f64,
        dt: f64,
        p: &[f64],
        tau: &[f64; MAX_JOINTS],
        g: &[f64],
    ) -> bool {
        let n = n.min(MAX_JOINTS).min(p.len()).min(g.len());
        let finite = p[..n]
            .iter()
            .chain(&tau[..n])
            .chain(&g[..n])
            .all(|v| v.is_finite())
            && dt.is_finite();
        if !finite {
            self.reset();
            return false;
        }
        if !self.started {
            self.integral[..n].copy_from_slice(&p[..n]);
            self.r = [0.0; MAX_JOINTS];
            self.started = true;
            return true;
        }
        for j in 0..n {
            self.integral[j] += dt * (tau[j] - g[j] + self.r[j]);
            self.r[j] = k * (p[j] - self.integral[j]);
        }
        true
    }
}

/// A condition that must hold without a break for a time before it counts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Persistence {
    held_s: f64,
}

impl Persistence {
    /// Adds `dt` while `cond` holds (resets otherwise); true once held for ≥ `need_s`.
    #[inline]
    pub fn update(&mut self, cond: bool, dt: f64, need_s: f64) -> bool {
        if cond {
            self.held_s += dt;
        } else {
            self.held_s = 0.0;
        }
        cond && self.held_s >= need_s
    }

    /// Starts over.
    pub fn reset(&mut self) {
        self.held_s = 0.0;
    }
}

/// Detects a reading that stays bit-for-bit the same while the arm moves.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrozenDetector {
    last: Option<[u64; 6]>,
    frozen_s: f64,
}

impl FrozenDetector {
    /// Forgets the history.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// One sample of `reading` (six components); counts the time while it is unchanged and
    /// `moving`, restarts when it changes. True once frozen for ≥ `need_s`.
    pub fn update(&mut self, reading: [f64; 6], moving: bool, dt: f64, need_s: f64) -> bool {
        let bits = reading.map(f64::to_bits);
        if self.last == Some(bits) {
            if moving {
                self.frozen_s += dt;
            }
        } else {
            self.frozen_s = 0.0;
            self.last = Some(bits);
        }
        self.frozen_s >= need_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate() {
        SupervisorParams::default().validate(6, 1e-3).unwrap();
        let mut p = SupervisorParams::default();
        p.joint_channel.friction = FrictionBound::adept_one().to_vec();
        p.validate(4, 5e-3).unwrap();
        assert!(p.validate(6, 5e-3).is_err());
        p.joint_channel.observer_gain_per_s = 300.0;
        assert!(p.validate(4, 5e-3).is_err());
        let f = ForceLimitParams {
            relief_fraction: 1.0,
            ..ForceLimitParams::default()
        };
        assert!(f.validate().is_err());
        let s = StopParams {
            max_stop_s: 0.1,
            ..StopParams::default()
        };
        assert!(s.validate().is_err());
    }

    #[test]
    fn friction_bound_covers_table24() {
        use heavylift_model::friction::MotorTorqueFriction;
        let b = FrictionBound::heavy_lift();
        for (j, law) in [
            MotorTorqueFriction::joint4(),
            MotorTorqueFriction::joint5(),
            MotorTorqueFriction::joint6(),
        ]
        .into_iter()
        .enumerate()
        {
            for &(tau, qd) in &[(0.0, 0.0), (2000.0, 0.1), (-8000.0, -0.5), (500.0, 0.01)] {
                // The law's magnitude (its breakaway level at q̇ = 0), with the 1.5 margin.
                let f = law.magnitude(qd, tau);
                let bound = b[3 + j].at(tau, qd);
                assert!(bound >= 1.5 * f * 0.999, "joint {} τ {tau} q̇ {qd}", 4 + j);
            }
        }
    }

    #[test]
    fn momentum_observer_finds_a_constant_external_torque() {
        // One joint, inertia 10, gravity 0: τ_ext = 5 while the motor gives 1.
        let (k, dt, m) = (50.0, 1e-3, 10.0);
        let mut o = MomentumObserver::default();
        let (mut qd, tau_m, ext) = (0.0, 1.0, 5.0);
        let mut tau = [0.0; MAX_JOINTS];
        tau[0] = tau_m;
        for _ in 0..400 {
            assert!(o.update(1, k, dt, &[m * qd], &tau, &[0.0]));
            qd += dt * (tau_m + ext) / m;
        }
        assert!((o.residual()[0] - ext).abs() < 1e-3, "{}", o.residual()[0]);
        // A non-finite input restarts it.
        assert!(!o.update(1, k, dt, &[f64::NAN], &tau, &[0.0]));
        assert_eq!(o.residual()[0], 0.0);
    }

    #[test]
    fn frozen_needs_motion_and_identical_bits() {
        let mut d = FrozenDetector::default();
        let r = [1.0, 2.0, 3.0, 0.0, 0.0, 0.0];
        for _ in 0..100 {
            assert!(!d.update(r, false, 0.01, 0.25)); // standing still: never frozen
        }
        let mut hit = 0;
        for k in 0..30 {
            if d.update(r, true, 0.01, 0.25) {
                hit = k;
                break;
            }
        }
        assert_eq!(hit, 24); // 25 samples of 10 ms
        let mut r2 = r;
        r2[0] = f64::from_bits(r[0].to_bits() + 1); // one ulp: alive
        assert!(!d.update(r2, true, 0.01, 0.25));
    }

    #[test]
    fn persistence_needs_an_unbroken_run() {
        let mut p = Persistence::default();
        assert!(!p.update(true, 0.001, 0.004));
        assert!(!p.update(true, 0.001, 0.004));
        assert!(!p.update(false, 0.001, 0.004));
        for _ in 0..3 {
            assert!(!p.update(true, 0.001, 0.004));
        }
        assert!(p.update(true, 0.001, 0.004));
    }
}
