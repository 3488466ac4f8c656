//! The plant: the manipulator's rigid-body dynamics with actuators, joint friction with true
//! sticking, ship motion, payload contact and sensors, behind the [`Hardware`] interface.
//!
//! # The step pipeline (after MuJoCo)
//!
//! [`Plant::step`] advances the state by one physics step `dt` in these stages:
//!
//! 1. **position** — forward kinematics and the endpoint Jacobian at `q`;
//! 2. **environment** — ship motion at `t` (apparent gravity in the base frame); payload pose
//!    and twist; penalty contact wrench on the payload ([`ContactModel::step`]), mapped to
//!    joint forces `qfrc_contact = Jᵀ·W` at the endpoint;
//! 3. **actuation** — each actuator's transmission row `G_k` (how its motor-shaft speed
//!    depends on `q̇`); motor torques map to joint forces `qfrc_actuator = Gᵀ·τ_motor`
//!    (heavy-lift joints 1-2 through the base actuator geometry of eq. 2.5 and the roller
//!    screw of eq. 2.7; joint 3 through its screw; direct drive elsewhere);
//! 4. **acceleration** — `M(q)`, the bias `h(q, q̇)` and the friction-free acceleration
//!    (forward dynamics, [`heavylift_model::forward_dynamics`]). On a moving deck the bias is
//!    [`heavylift_model::dynamics_terms_after_fk_moving_base`]'s: RNEA started from the base's
//!    absolute angular velocity and acceleration and the apparent gravity of its origin, so
//!    every centrifugal, Coriolis and Euler term of the deck's rotation acts on the arm (with
//!    the rigid gripper, on the payload merged into link 6 too; see "Ship motion" below);
//! 5. **friction** — every actuator is a friction element with velocity `v_k = G_k q̇` and
//!    a friction law (Table 23 / 24, the AdeptOne's). Friction is solved *implicitly* at the
//!    velocity level with projected Gauss-Seidel: an element whose end-of-step velocity
//!    would be zero sticks as long as the force holding it stays within its breakaway level
//!    (`|f| ≤ F(0)`), otherwise it slides with the kinetic level. This gives true sticking
//!    (a stuck joint does not creep), no chatter around zero velocity, and never creates
//!    energy;
//! 6. **integrate** — semi-implicit Euler (`q̇ += dt·q̈`, `q += dt·q̇`).
//!
//! **Gripper** ([`PlantParams::gripper`]). Rigid (the default): the payload is merged into
//! link 6, contact acts at the endpoint (stage 2), and the payload sensor is synthesised from
//! contact, weight and the finite-differenced inertial force. Compliant: the dynamics are the
//! payload-free arm's, the payload is a separate body on Table 15's spring-damper, contact acts
//! on it, and stage 4 solves the arm, the gripper and the payload's contact together linearly
//! implicitly (the arm sees `M + dt·Jᵀ C J`; see [`crate::gripper`]); the payload sensor reads
//! the gripper wrench.
//!
//! **Ship motion** ([`PlantParams::ship`], [`crate::ship`]). `q`, `q̇` and every pose are
//! relative to the deck (the base frame), as a robot's encoders are; the deck's motion enters
//! as loads. The translation and tilt through the apparent gravity `g_app = Rᵀ(g − a_origin)`
//! at the base origin; the rotation (roll, pitch and yaw rates and accelerations `ω`, `ω̇`,
//! base frame) through the moving-base RNEA of stage 4 for the arm, and for the compliant
//! gripper's payload body (integrated in base-frame coordinates) through the exact
//! fictitious force `−m(ω̇×r + ω×(ω×r) + 2ω×v)` and torque `−I(ω̇ + ω×ω_rel) − Ω×IΩ` of the
//! rotating frame ([`crate::gripper`], "Ship motion"). The environment (wing, contact
//! geometry) is fixed to the deck. [`PlantParams::base_rotation_terms`] = false drops the
//! rotation's terms (apparent gravity only), for comparison. The payload sensor reports
//! the absolute inertial force either way: the compliant gripper's wrench is it; the rigid
//! gripper's synthesis adds the rotation's terms to the relative acceleration. The base
//! accelerometer reads the deck's specific force at [`PlantParams::accelerometer_offset_base_m`]
//! ([`BaseMotion::specific_force_base`]). Without ship rotation every expression is the one
//! used before the rotation was modelled, so such runs are the same bit for bit.
//!
//! Sensors are sampled when [`Hardware::read`] is called. Everything is preallocated in
//! [`Plant::new`]; a step allocates nothing, never panics, and is deterministic.
//!
//! Written by hand because no crate offers multibody forward dynamics with joint-level
//! Coulomb sticking on top of our own model; the linear algebra is on preallocated nalgebra
//! buffers.

use heavylift_model::actuation::base_actuators::{BaseActuatorParams, BaseActuators};
use heavylift_model::actuation::RollerScrewParams;
use heavylift_model::friction::{FrictionInput, FrictionLaw};
use heavylift_model::io::{Commands, Hardware, Measurements, Wrench};
use heavylift_model::linalg::{cholesky_into, cholesky_solve_in_place};
use heavylift_model::{dynamics_terms_after_fk_moving_base, jacobians, Data, Model, MovingBase};
use nalgebra::{DMatrix, DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::contact::{ContactModel, ContactOutput, PayloadState};
use crate::error::{ConfigError, StepError as ContactStepError};
use crate::flexible_mode::{FlexibleMode, FlexibleModeParams};
use crate::gripper::{Gripper, PayloadBody, PayloadLoads};
use crate::ship::{BaseMotion, ShipMotion, ShipMotionParams};

/// Force rating of the heavy-lift linear actuators when the robot file gives none
/// (`actuator_rating` of joints 1-3), N. The thesis is silent; 150 kN holds the heavy
/// payload (1360.78 kg) with margin at the base actuators' smallest lever arm.
pub const LINEAR_ACTUATOR_FORCE_LIMIT_N: f64 = 150_000.0;

/// How the actuators drive the joints.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum ActuationParams {
    /// One motor per joint, motor torque = joint torque (AdeptOne; heavy-lift joints 4-6).
    Direct,
    /// The heavy-lift arrangement: actuators 0 and 1 are the right and left base linear
    /// actuators driving joints 1 and 2 (eq. 2.5), actuator 2 the joint-3 linear actuator,
    /// actuators 3-5 direct-drive motors on joints 4-6. Linear actuators are roller screws
    /// driven by gear motors (eq. 2.7).
    HeavyLift {
        /// Roller screw and gear of the linear actuators (eq. 2.7; shared with the
        /// controller's torque loops so the two cannot disagree).
        screw: RollerScrewParams,
        /// Base actuator geometry (shared with the controller).
        base: BaseActuatorParams,
    },
}

impl ActuationParams {
    /// The heavy-lift default (lead 0.01 m, ratio 5, default base geometry).
    pub fn heavy_lift() -> Self {
        ActuationParams::HeavyLift {
            screw: RollerScrewParams::default(),
            base: BaseActuatorParams::default(),
        }
    }

    /// Motor-shaft speed per unit actuator speed, rad/m (`2π·R_g/L`), for linear actuators.
    pub fn shaft_rad_per_m(&self) -> f64 {
        match self {
            ActuationParams::Direct => 1.0,
            ActuationParams::HeavyLift { screw, .. } => {
                2.0 * std::f64::consts::PI * screw.gear_ratio / screw.lead_m
            }
        }
    }
}

/// Joint friction of the plant: one law per actuator, with a scale and a slow drift.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantFrictionParams {
    /// Turn all joint friction off (the "frictionless" runs).
    pub enabled: bool,
    /// One law per actuator (heavy-lift: Table 23 for actuators 0-2 in motor-shaft
    /// coordinates, Table 24 for joints 4-6; AdeptOne: chapter 4 laws).
    pub laws: Vec<FrictionLaw>,
    /// Multiplier of each law, dimensionless, ≥ 0. Default 1.
    pub scale: Vec<f64>,
    /// Linear drift of each multiplier, 1/s: the multiplier at time `t` is
    /// `scale·(1 + drift_per_s·t)` (wear, temperature; e.g. 0.3/60 for +30 % per minute).
    /// Default 0.
    pub drift_per_s: Vec<f64>,
    /// Breakaway (static) friction of each element as a multiple of its law's value at rest
    /// (the law at ±0 velocity in the direction of the impending motion, times `scale`),
    /// dimensionless, ≥ 1. It applies only to an element at rest at the start of a step: a
    /// resting element sticks while the force holding it stays within `static_factor ×` that
    /// level and starts sliding at it; a moving element uses the kinetic level of its law.
    /// Empty (the serde default) means 1 for every element; otherwise one entry per
    /// actuator. Default 1 (a law's value at rest is its breakaway, as the laws of Tables 8,
    /// 9, 23 and 24 are fitted to sliding data only and the thesis gives no static level).
    #[serde(default)]
    pub static_factor: Vec<f64>,
}

impl PlantFrictionParams {
    /// No friction on `n` actuators.
    pub fn none(n: usize) -> Self {
        Self {
            enabled: false,
            laws: vec![FrictionLaw::None; n],
            scale: vec![1.0; n],
            drift_per_s: vec![0.0; n],
            static_factor: vec![1.0; n],
        }
    }
}

/// Sensor imperfections (all off by default, as the thesis's assumption 2 of 3.1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlantSensorParams {
    /// Seed of the sensor noise generator.
    pub seed: u64,
    /// Encoder resolution, rad (or m) per count; 0 = ideal. Range ≥ 0. Default 0.
    pub encoder_resolution: f64,
    /// Standard deviation of force-sensor noise (both F/T sensors), N. Default 0.
    pub force_noise_n: f64,
    /// Standard deviation of torque noise (both F/T sensors), N·m. Default 0.
    pub torque_noise_nm: f64,
    /// Standard deviation of load-cell noise, N. Default 0.
    pub load_cell_noise_n: f64,
    /// Standard deviation of accelerometer noise, m/s². Default 0.
    pub accelerometer_noise: f64,
}

impl Default for PlantSensorParams {
    fn default() -> Self {
        Self {
            seed: 0,
            encoder_resolution: 0.0,
            force_noise_n: 0.0,
            torque_noise_nm: 0.0,
            load_cell_noise_n: 0.0,
            accelerometer_noise: 0.0,
        }
    }
}

/// Every parameter of the plant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantParams {
    /// Physics step, s. Range (0, 0.01]. Default 5e-4 (two steps per 1 kHz control period).
    pub physics_dt_s: f64,
    /// Actuation.
    pub actuation: ActuationParams,
    /// Joint friction.
    pub friction: PlantFrictionParams,
    /// Ship motion (None: a fixed base with gravity (0, 0, −9.81)).
    pub ship: Option<ShipMotionParams>,
    /// Sensors.
    pub sensors: PlantSensorParams,
    /// Velocity below which a friction element counts as at rest when reporting
    /// `stuck`, for its breakaway at the static level (`friction.static_factor`) and, for a
    /// direct drive the friction holds, below which its end-of-step velocity is rounding and
    /// set to exactly 0; rad/s or m/s (motor shaft for linear actuators). Default 1e-9.
    pub rest_velocity: f64,
    /// Apply the user's handle wrench physically to the robot as well as to the handle
    /// sensor. Default false (the full-scale simulations of 3.1 neglect it).
    pub apply_handle_wrench: bool,
    /// First-order lag of each actuator's torque response to its command, s (0 = ideal).
    /// Heavy-lift default: 10 ms for the three gear-motor linear actuators (motor current
    /// loop and screw compliance; the thesis is silent — a 1 kHz force loop with Table 13's
    /// K_P = 2 needs a lag above ~1 ms to be stable), 0 for the direct drives. Range ≥ 0.
    pub actuator_lag_s: Vec<f64>,
    /// How link 6 holds the payload: [`Gripper::Rigid`] (merged into link 6; the default) or
    /// [`Gripper::Compliant`] (a separate body on Table 15's spring-damper; see
    /// [`crate::gripper`]). Serde default: rigid.
    #[serde(default)]
    pub gripper: Gripper,
    /// Mounting point of the base accelerometer, base frame, m: where
    /// [`Measurements::base_specific_force`] is the specific force of the deck
    /// ([`BaseMotion::specific_force_base`]: the origin's plus `ω̇×r + ω×(ω×r)` of the base
    /// rotation). Each component finite, |·| ≤ 100 m. Default (0, 0, 0): the base origin
    /// (serde default too).
    #[serde(default)]
    pub accelerometer_offset_base_m: [f64; 3],
    /// Include the base's rotation in the dynamics: the centrifugal, Coriolis and Euler terms
    /// of the deck's angular velocity and acceleration on the arm
    /// ([`heavylift_model::rnea_moving_base`]) and on the compliant gripper's payload body
    /// (see [`crate::gripper`]). `false` keeps only the apparent gravity at the base origin
    /// (the ship's translation and tilt), for comparison. No effect without ship rotation.
    /// Default true (serde default too).
    #[serde(default = "default_true")]
    pub base_rotation_terms: bool,
    /// The first structural mode ([`crate::flexible_mode`]): off by default (the rigid arm
    /// of 3.1), only with the rigid gripper. Serde default: off.
    #[serde(default)]
    pub flexible_mode: FlexibleModeParams,
}

fn default_true() -> bool {
    true
}

impl PlantParams {
    /// Defaults for a robot: heavy-lift actuation and friction (Tables 23-24) for the
    /// heavy-lift models; direct drive with the chapter-4 friction for the AdeptOne
    /// (`adept-one`, 4 joints; see [`Self::adept_one_friction`]); direct drive and no
    /// friction otherwise.
    pub fn for_model(model: &Model) -> Self {
        let n = model.dof();
        let heavy = model.name.starts_with("heavy-lift") && n == 6;
        let adept = model.name.starts_with("adept-one") && n == 4;
        let (actuation, friction) = if adept {
            (ActuationParams::Direct, Self::adept_one_friction())
        } else if heavy {
            use heavylift_model::friction::{LoadDependentFriction, MotorTorqueFriction};
            (
                ActuationParams::heavy_lift(),
                PlantFrictionParams {
                    enabled: true,
                    laws: vec![
                        FrictionLaw::LoadDependent(LoadDependentFriction::right_base()),
                        FrictionLaw::LoadDependent(LoadDependentFriction::left_base()),
                        FrictionLaw::LoadDependent(LoadDependentFriction::joint3()),
                        FrictionLaw::MotorTorque(MotorTorqueFriction::joint4()),
                        FrictionLaw::MotorTorque(MotorTorqueFriction::joint5()),
                        FrictionLaw::MotorTorque(MotorTorqueFriction::joint6()),
                    ],
                    scale: vec![1.0; n],
                    drift_per_s: vec![0.0; n],
                    static_factor: vec![1.0; n],
                },
            )
        } else {
            (ActuationParams::Direct, PlantFrictionParams::none(n))
        };
        Self {
            physics_dt_s: 5e-4,
            actuation,
            friction,
            ship: None,
            sensors: PlantSensorParams::default(),
            rest_velocity: 1e-9,
            apply_handle_wrench: false,
            gripper: Gripper::Rigid,
            accelerometer_offset_base_m: [0.0; 3],
            base_rotation_terms: true,
            flexible_mode: FlexibleModeParams::default(),
            actuator_lag_s: if heavy {
                vec![0.01, 0.01, 0.01, 0.0, 0.0, 0.0]
            } else {
                vec![0.0; n]
            },
        }
    }

    /// The AdeptOne's joint friction (thesis chapter 4; the plant's "true" friction, which
    /// the observers of 4.3 compensate and the fits of 4.4 extract):
    ///
    /// | joint | law | values | source |
    /// |---|---|---|---|
    /// | 1 | (4.6)/(C.1) | Table 8 as restored in [`heavylift_model::friction::AdeptJoint1Friction`] | 4.3.4.1, App. C |
    /// | 2 | Coulomb (4.7) | 3.34 N·m | 4.3.4.2 |
    /// | 3 | Coulomb + viscous (4.8) | 10.295 N both ways; 289 N·s/m (q̇ > 0), 240 N·s/m (q̇ < 0) | Table 9 |
    /// | 4 | Coulomb | 0.1 N·m | 4.3.4.4 ("on the order of 0.1 Nm") |
    ///
    /// Joint 3: the thesis attributes Table 9's Coulomb asymmetry (6.01 N for positive,
    /// downward velocity; 14.58 N for negative) to "uncompensated gravitational effects"
    /// (4.3.4.3): a
    /// constant gravity-compensation error `δ` shifts the observer's two estimates to
    /// `F_c ∓ δ`. The true Coulomb level is therefore their mean, 10.295 N (δ = 4.285 N; the
    /// chapter-4 experiments give the controller that gravity error so the extraction finds
    /// Table 9 again). A gravity error does not depend on speed, so the viscous asymmetry
    /// (289 vs 240 N·s/m) is the friction's own and is kept as printed.
    ///
    /// Breakaway factors are left at 1 here ([`PlantFrictionParams::static_factor`]); the
    /// chapter-4 experiments set the static levels the thesis's observations need in their
    /// own files (e.g. joint 3 sticking against 6 cm of PD error, 4.3.1).
    pub fn adept_one_friction() -> PlantFrictionParams {
        use heavylift_model::friction::{
            AdeptJoint1Friction, AsymmetricCoulombViscous, CoulombFriction, CoulombViscous,
        };
        PlantFrictionParams {
            enabled: true,
            laws: vec![
                FrictionLaw::AdeptJoint1(AdeptJoint1Friction::table8()),
                FrictionLaw::Coulomb(CoulombFriction { a1: 3.34 }),
                FrictionLaw::AsymmetricCoulombViscous(AsymmetricCoulombViscous {
                    positive: CoulombViscous {
                        coulomb: 10.295,
                        viscous: 289.0,
                    },
                    negative: CoulombViscous {
                        coulomb: 10.295,
                        viscous: 240.0,
                    },
                }),
                FrictionLaw::Coulomb(CoulombFriction { a1: 0.1 }),
            ],
            scale: vec![1.0; 4],
            drift_per_s: vec![0.0; 4],
            static_factor: vec![1.0; 4],
        }
    }

    /// Check every field against `model`.
    pub fn validate(&self, model: &Model) -> Result<(), ConfigError> {
        let n = model.dof();
        let bad =
            |name: &'static str, reason: String| ConfigError::InvalidParameter { name, reason };
        if !(self.physics_dt_s.is_finite() && self.physics_dt_s > 0.0 && self.physics_dt_s <= 0.01)
        {
            return Err(bad(
                "physics_dt_s",
                format!("must be in (0, 0.01] s, got {}", self.physics_dt_s),
            ));
        }
        let f = &self.friction;
        if f.laws.len() != n || f.scale.len() != n || f.drift_per_s.len() != n {
            return Err(bad(
                "friction",
                format!("laws, scale and drift_per_s need {n} entries (one per actuator)"),
            ));
        }
        for l in &f.laws {
            l.validate()
                .map_err(|e| bad("friction.laws", e.to_string()))?;
        }
        if f.scale.iter().chain(&f.drift_per_s).any(|v| !v.is_finite())
            || f.scale.iter().any(|v| *v < 0.0)
        {
            return Err(bad(
                "friction.scale",
                "scales must be finite and ≥ 0, drifts finite".into(),
            ));
        }
        if !(f.static_factor.is_empty() || f.static_factor.len() == n)
            || f.static_factor
                .iter()
                .any(|v| !(v.is_finite() && *v >= 1.0))
        {
            return Err(bad(
                "friction.static_factor",
                format!("needs no entry (all 1) or {n} entries, each finite and ≥ 1"),
            ));
        }
        if let ActuationParams::HeavyLift { screw, base } = &self.actuation {
            if n != 6 {
                return Err(bad(
                    "actuation",
                    "heavy-lift actuation needs a 6-joint robot".into(),
                ));
            }
            screw
                .validate()
                .map_err(|e| bad("actuation.screw", e.to_string()))?;
            base.validate()
                .map_err(|e| bad("actuation.base", e.to_string()))?;
        }
        if let Some(s) = &self.ship {
            s.validate()?;
        }
        let s = &self.sensors;
        if [
            s.encoder_resolution,
            s.force_noise_n,
            s.torque_noise_nm,
            s.load_cell_noise_n,
            s.accelerometer_noise,
        ]
        .iter()
        .any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(bad(
                "sensors",
                "resolutions and noise levels must be finite and ≥ 0".into(),
            ));
        }
        if self.actuator_lag_s.len() != n
            || self
                .actuator_lag_s
                .iter()
                .any(|v| !(v.is_finite() && *v >= 0.0))
        {
            return Err(bad(
                "actuator_lag_s",
                format!("needs {n} finite values ≥ 0 s"),
            ));
        }
        if !(self.rest_velocity.is_finite() && self.rest_velocity >= 0.0) {
            return Err(bad("rest_velocity", "must be finite and ≥ 0".into()));
        }
        if self
            .accelerometer_offset_base_m
            .iter()
            .any(|v| !(v.is_finite() && v.abs() <= 100.0))
        {
            return Err(bad(
                "accelerometer_offset_base_m",
                "each component must be finite and within ±100 m".into(),
            ));
        }
        self.gripper.validate()?;
        self.flexible_mode.validate()?;
        if self.flexible_mode.enabled && !matches!(self.gripper, Gripper::Rigid) {
            return Err(bad(
                "flexible_mode",
                "the structural mode needs the rigid gripper (the compliant gripper already \
                 puts the payload on its own spring)"
                    .into(),
            ));
        }
        Ok(())
    }
}

/// Why a plant step failed. The state is left as it was before the failing stage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The joint state, a command or the dynamics became non-finite.
    #[error("non-finite plant state (q, q̇ or dynamics)")]
    NonFinite,
    /// The mass matrix is not positive definite.
    #[error("mass matrix not positive definite")]
    SingularMassMatrix,
    /// The contact model refused the payload state.
    #[error("contact: {0}")]
    Contact(#[from] ContactStepError),
}

/// Plant state and every preallocated buffer. `Clone` copies the whole state (a snapshot to
/// restart from; it allocates, so not in the real-time path).
#[derive(Clone)]
pub struct Plant {
    /// The true robot (payload included), as given.
    model: Model,
    /// The model the dynamics integrate: `model` itself with the rigid gripper, `model` without
    /// its payload with the compliant gripper (the payload is then `body`).
    arm: Model,
    data: Data,
    /// The payload body on the compliant gripper (None: rigid).
    body: Option<PayloadBody>,
    /// The structural mode ([`PlantParams::flexible_mode`]; None: rigid arm).
    flex: Option<FlexibleMode>,
    params: PlantParams,
    base: Option<BaseActuators>,
    ship: Option<ShipMotion>,
    contact: Option<ContactModel>,
    /// Payload contact body pose relative to the endpoint frame.
    payload_in_endpoint: Isometry3<f64>,
    q: DVector<f64>,
    qd: DVector<f64>,
    time_s: f64,
    seq: u64,
    /// Motor torque applied (after the actuator lag), N·m.
    motor_torque: DVector<f64>,
    /// Motor torque commanded (held from the last write), N·m.
    motor_command: DVector<f64>,
    /// Saturation of each actuator's motor torque, N·m: direct drives at their joint's
    /// `actuator_rating` (default `effort_limit`); the linear actuators at their
    /// `actuator_rating` (default [`LINEAR_ACTUATOR_FORCE_LIMIT_N`]) through the roller screw.
    motor_torque_limit: DVector<f64>,
    brake: bool,
    /// The hardware-side command watchdog (`Hardware::set_command_deadline`): its deadline,
    /// the time of the last `write`, and whether it has braked since.
    command_deadline_s: Option<f64>,
    last_write_s: f64,
    deadline_tripped: bool,
    handle_wrench: Wrench,
    /// Per-step response of each actuator's lag, `1 − exp(−dt/lag)` (1 without lag).
    lag_alpha: DVector<f64>,
    // scratch
    g_rows: DMatrix<f64>,
    /// `X = L⁻¹ Gᵀ` (column k: actuator k), with `L` the Cholesky factor of the step's mass
    /// matrix, so that the Delassus matrix is `W = G M⁻¹ Gᵀ = XᵀX`.
    lg_cols: DMatrix<f64>,
    delassus: DMatrix<f64>,
    /// Mass matrix of the step: `M` (rigid) or `M + dt·Jᵀ C J` (compliant gripper), n × n.
    m_eff: DMatrix<f64>,
    /// Cholesky factor of `m_eff`, n × n (lower).
    chol: DMatrix<f64>,
    /// Cholesky factor scratch of the sticking-set polish, n × n.
    chol_polish: DMatrix<f64>,
    col: DVector<f64>,
    qfrc: DVector<f64>,
    qdd: DVector<f64>,
    friction_force: DVector<f64>,
    kinetic: DVector<f64>,
    /// Breakaway level for motion in the positive direction.
    breakaway: DVector<f64>,
    /// Breakaway level for motion in the negative direction.
    breakaway_neg: DVector<f64>,
    elem_vel: DVector<f64>,
    elem_acc_free: DVector<f64>,
    load_force: DVector<f64>,
    stuck: Vec<bool>,
    /// Which elements the friction solve holds (sticking branch), this step.
    sticking: Vec<bool>,
    /// Matrix of the exact sticking-set solve, n × n.
    polish: DMatrix<f64>,
    // outputs of the last step
    base_motion: BaseMotion,
    last_contact: Option<ContactOutput>,
    contact_wrench_world: Wrench,
    payload_lin_vel_prev: Vector3<f64>,
    payload_ang_vel_prev: Vector3<f64>,
    payload_lin_acc: Vector3<f64>,
    payload_ang_acc: Vector3<f64>,
    rng: ChaCha8Rng,
    energy_dissipated_j: f64,
}

impl std::fmt::Debug for Plant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Plant")
            .field("model", &self.model.name)
            .field("time_s", &self.time_s)
            .finish()
    }
}

/// A snapshot of the plant's true state (for metrics and plots; not available to a
/// controller, which only gets [`Measurements`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrueState<'a> {
    /// Time, s.
    pub time_s: f64,
    /// Joint positions.
    pub q: &'a [f64],
    /// Joint velocities.
    pub qd: &'a [f64],
    /// Friction force of each element (motor-shaft N·m or joint N·m / N).
    pub friction: &'a [f64],
    /// Which elements are stuck.
    pub stuck: &'a [bool],
}

impl Plant {
    /// Build a plant for `model` (the true robot, payload included), optionally with a
    /// contact model, placed with the payload contact body at `payload_in_endpoint`.
    pub fn new(
        model: Model,
        params: PlantParams,
        contact: Option<ContactModel>,
        payload_in_endpoint: Isometry3<f64>,
    ) -> Result<Self, ConfigError> {
        params.validate(&model)?;
        let n = model.dof();
        let base = match &params.actuation {
            ActuationParams::HeavyLift { base, .. } => Some(BaseActuators::new(*base).map_err(
                |e| ConfigError::InvalidParameter {
                    name: "actuation.base",
                    reason: e.to_string(),
                },
            )?),
            ActuationParams::Direct => None,
        };
        let ship = params.ship.as_ref().map(ShipMotion::new).transpose()?;
        let gravity = params
            .ship
            .as_ref()
            .map(|s| Vector3::from(s.gravity_world))
            .unwrap_or(model.gravity);
        let q0: DVector<f64> =
            DVector::from_iterator(n, model.joints.iter().map(|j| 0.5 * (j.lower + j.upper)));
        let data = Data::new(&model);
        let rng = ChaCha8Rng::seed_from_u64(params.sensors.seed);
        let (arm, body) = match &params.gripper {
            Gripper::Rigid => (model.clone(), None),
            Gripper::Compliant(g) => (
                model.with_payload(heavylift_model::Inertia::zero()),
                Some(PayloadBody::new(&model, g, &payload_in_endpoint)?),
            ),
        };
        // The compliant payload integrates its contact implicitly: it needs the linearization.
        let mut contact = contact;
        if let (Some(c), Some(_)) = (&mut contact, &body) {
            c.set_linearization(true);
        }
        let mut plant = Self {
            arm,
            data,
            body,
            flex: None,
            base,
            ship,
            contact,
            payload_in_endpoint,
            q: q0,
            qd: DVector::zeros(n),
            time_s: 0.0,
            seq: 0,
            motor_torque: DVector::zeros(n),
            motor_command: DVector::zeros(n),
            motor_torque_limit: DVector::from_fn(n, |k, _| {
                let joint = &model.joints[k];
                match &params.actuation {
                    ActuationParams::HeavyLift { .. } if k < 3 => {
                        joint
                            .actuator_rating
                            .unwrap_or(LINEAR_ACTUATOR_FORCE_LIMIT_N)
                            / params.actuation.shaft_rad_per_m()
                    }
                    _ => joint.actuator_rating.unwrap_or(joint.effort_limit),
                }
            }),
            brake: false,
            command_deadline_s: None,
            last_write_s: 0.0,
            deadline_tripped: false,
            handle_wrench: Wrench::zero(),
            lag_alpha: DVector::from_fn(n, |k, _| {
                let lag = params.actuator_lag_s[k];
                if lag > 0.0 {
                    1.0 - (-params.physics_dt_s / lag).exp()
                } else {
                    1.0
                }
            }),
            g_rows: DMatrix::zeros(n, n),
            lg_cols: DMatrix::zeros(n, n),
            delassus: DMatrix::zeros(n, n),
            m_eff: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            chol_polish: DMatrix::zeros(n, n),
            col: DVector::zeros(n),
            qfrc: DVector::zeros(n),
            qdd: DVector::zeros(n),
            friction_force: DVector::zeros(n),
            kinetic: DVector::zeros(n),
            breakaway: DVector::zeros(n),
            breakaway_neg: DVector::zeros(n),
            elem_vel: DVector::zeros(n),
            elem_acc_free: DVector::zeros(n),
            load_force: DVector::zeros(n),
            stuck: vec![false; n],
            sticking: vec![false; n],
            polish: DMatrix::zeros(n, n),
            base_motion: BaseMotion::at_rest(0.0, gravity),
            last_contact: None,
            contact_wrench_world: Wrench::zero(),
            payload_lin_vel_prev: Vector3::zeros(),
            payload_ang_vel_prev: Vector3::zeros(),
            payload_lin_acc: Vector3::zeros(),
            payload_ang_acc: Vector3::zeros(),
            rng,
            energy_dissipated_j: 0.0,
            model,
            params,
        };
        plant.update_base_motion();
        if plant.params.flexible_mode.enabled {
            let g0 = plant.base_motion.apparent_gravity_base;
            plant.flex = Some(FlexibleMode::new(
                &plant.model,
                &plant.params.flexible_mode,
                &g0,
            )?);
        }
        let (q, qd) = (plant.q.clone(), plant.qd.clone());
        plant.set_state(q.as_slice(), qd.as_slice()).map_err(|e| {
            ConfigError::InvalidParameter {
                name: "initial state",
                reason: e.to_string(),
            }
        })?;
        Ok(plant)
    }

    /// The true robot model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The parameters.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Set the joint state (positions within limits are the caller's responsibility) and
    /// reset contact state. With the compliant gripper the payload is placed in static
    /// equilibrium on the gripper (sagging under the current apparent gravity) and moving
    /// rigidly with link 6. Not real-time.
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<(), StepError> {
        let n = self.model.dof();
        if q.len() != n || qd.len() != n || q.iter().chain(qd).any(|v| !v.is_finite()) {
            return Err(StepError::NonFinite);
        }
        self.q.copy_from_slice(q);
        self.qd.copy_from_slice(qd);
        if let Some(c) = &mut self.contact {
            c.reset();
        }
        if let Some(f) = &mut self.flex {
            f.set_state(0.0, 0.0);
        }
        let _ = jacobians(&self.arm, &mut self.data, q);
        let (v, w) = self.payload_twist();
        self.payload_lin_vel_prev = v;
        self.payload_ang_vel_prev = w;
        let g = self.base_motion.apparent_gravity_base;
        if let Some(body) = &mut self.body {
            body.place_in_equilibrium(&self.data, qd, &g);
        }
        Ok(())
    }

    /// Compliant gripper: place the payload at `deflection` from link 6's grip frame
    /// (translation along the grip frame's x, y, z in m, then a rotation vector in rad, grip
    /// axes), moving rigidly with link 6 at the current joint state. Useful to start a
    /// free oscillation of the payload on the gripper. Returns `false` (and does nothing) with
    /// the rigid gripper or a non-finite deflection. Not real-time.
    pub fn set_gripper_deflection(&mut self, deflection: [f64; 6]) -> bool {
        if deflection.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let Some(body) = &mut self.body else {
            return false;
        };
        let _ = jacobians(&self.arm, &mut self.data, self.q.as_slice());
        body.place(
            &self.data,
            self.qd.as_slice(),
            &nalgebra::Vector6::from_column_slice(&deflection),
        );
        true
    }

    /// Compliant gripper: the payload's current deflection from link 6's grip frame
    /// (translation in m, rotation vector in rad, grip axes; see [`crate::gripper`]). None
    /// with the rigid gripper.
    pub fn gripper_deflection(&mut self) -> Option<[f64; 6]> {
        let body = self.body.as_ref()?;
        let _ = heavylift_model::forward_kinematics(&self.arm, &mut self.data, self.q.as_slice());
        let e = body.deflection(&self.data);
        Some([e[0], e[1], e[2], e[3], e[4], e[5]])
    }

    /// Compliant gripper: the gripper wrench on link 6 applied over the last step (force and
    /// torque about the grip frame's origin, grip axes) — the wrench the payload sensor
    /// measures, before the move to the sensor frame. None with the rigid gripper.
    pub fn gripper_wrench(&self) -> Option<Wrench> {
        self.body.as_ref().map(|b| b.wrench_grip())
    }

    /// Compliant gripper: the payload's centre of mass, base frame, m (rigid: None).
    pub fn payload_com(&self) -> Option<Point3<f64>> {
        self.body.as_ref().map(|b| b.com())
    }

    /// Hold gravity at the initial state: set the motor torques that hold the arm still
    /// (useful to start a run at rest without a transient). With the compliant gripper the
    /// payload's weight and its moment reach link 6 through the gripper (as in static
    /// equilibrium). Not real-time.
    pub fn hold_torques(&mut self) -> DVector<f64> {
        let g = self.base_motion.apparent_gravity_base;
        let q: Vec<f64> = self.q.iter().copied().collect();
        let _ = heavylift_model::gravity_torques(&self.arm, &mut self.data, &q, &g);
        let mut tau = self.data.gravity_torque.clone();
        if let Some(body) = &mut self.body {
            let _ = jacobians(&self.arm, &mut self.data, &q);
            // The gripper pulls link 6 with the payload's static wrench w: hold −Jᵀ w.
            let held = body.hold_generalized_force(&self.data, &g);
            for (t, h) in tau.iter_mut().zip(held) {
                *t -= h;
            }
        }
        let mut motor = DVector::zeros(self.model.dof());
        self.fill_transmission();
        // Solve Gᵀ τ_m = τ for the motor torques.
        let gt = self.g_rows.transpose();
        if let Some(sol) = gt.lu().solve(&tau) {
            motor.copy_from(&sol);
        }
        motor
    }

    /// The transmission rows `G` at the current `q` (row `k`: how actuator `k`'s motor-shaft
    /// speed depends on `q̇`, so that `v_motor = G·q̇` and `τ_joint = Gᵀ·τ_motor`). Not real-time.
    pub fn transmission_rows(&mut self) -> &DMatrix<f64> {
        self.fill_transmission();
        &self.g_rows
    }

    /// Set the applied actuator torques directly (skipping the lag), e.g. to start a run
    /// in equilibrium with [`Plant::hold_torques`]. The load cells of the linear actuators
    /// (0-2) read the transmitted force at once (`s·τ_m` before the first step, when the
    /// friction is still zero), so a controller's first torque-loop sample sees the preset
    /// load. Not real-time.
    pub fn preset_motor_torques(&mut self, motor: &[f64]) {
        for (k, v) in motor.iter().enumerate().take(self.motor_torque.len()) {
            if v.is_finite() {
                self.motor_torque[k] = *v;
                self.motor_command[k] = *v;
            }
        }
        self.update_load_forces();
    }

    /// Whether the command watchdog ([`Hardware::set_command_deadline`]) has braked since
    /// it was armed.
    pub fn command_deadline_tripped(&self) -> bool {
        self.deadline_tripped
    }

    /// Each actuator's motor torque saturation, N·m (commands beyond it are clipped).
    pub fn motor_torque_limits(&self) -> &[f64] {
        self.motor_torque_limit.as_slice()
    }

    /// The user's wrench on the handle, handle frame (read by the handle sensor).
    pub fn set_handle_wrench(&mut self, w: Wrench) {
        self.handle_wrench = if w.is_finite() { w } else { Wrench::zero() };
    }

    /// Time, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Joint positions.
    pub fn q(&self) -> &[f64] {
        self.q.as_slice()
    }

    /// Joint velocities.
    pub fn qd(&self) -> &[f64] {
        self.qd.as_slice()
    }

    /// The true state (for metrics).
    pub fn true_state(&self) -> TrueState<'_> {
        TrueState {
            time_s: self.time_s,
            q: self.q.as_slice(),
            qd: self.qd.as_slice(),
            friction: self.friction_force.as_slice(),
            stuck: &self.stuck,
        }
    }

    /// The contact output of the last step (None without a contact model).
    pub fn last_contact(&self) -> Option<&ContactOutput> {
        self.last_contact.as_ref()
    }

    /// The contact model.
    pub fn contact_model(&self) -> Option<&ContactModel> {
        self.contact.as_ref()
    }

    /// Endpoint pose in the base frame at the current state.
    pub fn endpoint_pose(&mut self) -> heavylift_model::Pose {
        let _ = heavylift_model::forward_kinematics(&self.model, &mut self.data, self.q.as_slice());
        self.data.endpoint
    }

    /// Pose of the payload contact body in the base frame at the current state: carried by
    /// the endpoint (rigid gripper), or the payload body's own pose (compliant gripper, where
    /// it sags and swings on the gripper).
    pub fn payload_pose(&mut self) -> Isometry3<f64> {
        if let Some(b) = &self.body {
            return b.contact_state().pose_world;
        }
        let e = self.endpoint_pose();
        self.flex_shift() * to_isometry(&e) * self.payload_in_endpoint
    }

    /// The structural mode's state (None when [`PlantParams::flexible_mode`] is off).
    pub fn flexible_mode(&self) -> Option<&FlexibleMode> {
        self.flex.as_ref()
    }

    /// Sets the structural mode's displacement `u` (m) and velocity (m/s), e.g. to start a
    /// free vibration. `false` (nothing done) without the mode or with non-finite values.
    /// Not real-time.
    pub fn set_flexible_mode_state(&mut self, u: f64, ud: f64) -> bool {
        self.flex.as_mut().is_some_and(|f| f.set_state(u, ud))
    }

    /// The payload's translation by the structural mode (identity without it), base frame.
    fn flex_shift(&self) -> Translation3<f64> {
        Translation3::from(
            self.flex
                .as_ref()
                .map_or_else(Vector3::zeros, |f| f.displacement_base()),
        )
    }

    /// Energy dissipated by joint friction so far, J.
    pub fn friction_dissipation_j(&self) -> f64 {
        self.energy_dissipated_j
    }

    /// Total mechanical energy of the arm (kinetic + potential in the current apparent
    /// gravity), J; with the compliant gripper also the payload body's kinetic and potential
    /// energy and the gripper spring's. Not real-time (uses the model's algorithms;
    /// allocation-free).
    pub fn mechanical_energy_j(&mut self) -> f64 {
        let q = self.q.as_slice();
        if heavylift_model::crba(&self.arm, &mut self.data, q).is_err() {
            return f64::NAN;
        }
        let m = &self.data.mass_matrix;
        let mut ke = 0.0;
        for i in 0..self.qd.len() {
            for j in 0..self.qd.len() {
                ke += 0.5 * self.qd[i] * m[(i, j)] * self.qd[j];
            }
        }
        let g = self.base_motion.apparent_gravity_base;
        let mut pe = 0.0;
        for (i, b) in self.arm.bodies().iter().enumerate() {
            let c = self.data.frames[i + 1] * Point3::from(b.com);
            pe -= b.mass * g.dot(&c.coords);
        }
        let payload = self
            .body
            .as_ref()
            .map(|b| b.energy(&self.data, &g))
            .unwrap_or(0.0);
        let flex = self.flex.as_ref().map_or(0.0, |f| f.energy(&self.qd, &g));
        ke + pe + payload + flex
    }

    /// The base's motion as the dynamics see it: the apparent gravity at the base origin and,
    /// with [`PlantParams::base_rotation_terms`], the deck's angular velocity and acceleration
    /// (base frame; zero without ship motion).
    fn moving_base(&self) -> MovingBase {
        if self.params.base_rotation_terms {
            self.base_motion.moving_base()
        } else {
            MovingBase::fixed(self.base_motion.apparent_gravity_base)
        }
    }

    fn update_base_motion(&mut self) {
        if let Some(s) = &self.ship {
            self.base_motion = s.eval(self.time_s);
        } else {
            self.base_motion.time_s = self.time_s;
        }
    }

    /// Transmission rows `G` (one row per actuator) at the current `q` into `g_rows`.
    fn fill_transmission(&mut self) {
        let n = self.model.dof();
        self.g_rows.fill(0.0);
        match (&self.params.actuation, &self.base) {
            (ActuationParams::HeavyLift { .. }, Some(base)) => {
                let s = self.params.actuation.shaft_rad_per_m();
                let j = base.length_jacobian(self.q[0], self.q[1]);
                for r in 0..2 {
                    for c in 0..2 {
                        self.g_rows[(r, c)] = s * j[(r, c)];
                    }
                }
                self.g_rows[(2, 2)] = s;
                for k in 3..n {
                    self.g_rows[(k, k)] = 1.0;
                }
            }
            _ => {
                for k in 0..n {
                    self.g_rows[(k, k)] = 1.0;
                }
            }
        }
    }

    fn payload_twist(&self) -> (Vector3<f64>, Vector3<f64>) {
        let j = &self.data.jacobian_base;
        let mut v = Vector3::zeros();
        let mut w = Vector3::zeros();
        for c in 0..self.qd.len() {
            for k in 0..3 {
                v[k] += j[(k, c)] * self.qd[c];
                w[k] += j[(k + 3, c)] * self.qd[c];
            }
        }
        let r_world = self.data.endpoint.rotation * self.payload_in_endpoint.translation.vector;
        let v_flex = self
            .flex
            .as_ref()
            .map_or_else(Vector3::zeros, |f| f.velocity_base());
        (v + w.cross(&r_world) + v_flex, w)
    }

    /// Advance by one physics step of `params.physics_dt_s`.
    ///
    /// ```
    /// use heavylift_model::{builtin, Commands, Hardware};
    /// use heavylift_sim::{Plant, PlantParams};
    ///
    /// let model = builtin("heavy-lift-light")?;
    /// // Heavy-lift actuation and the joint friction of Tables 23-24; 0.5 ms steps.
    /// let mut plant = Plant::new(model.clone(), PlantParams::for_model(&model), None, Default::default())?;
    /// plant.set_state(&[0.0, -1.0, 1.05, 1.0, 0.5, 0.0], &[0.0; 6])?;
    /// let hold = plant.hold_torques(); // the motor torques that hold the weight
    /// plant.preset_motor_torques(hold.as_slice());
    /// let mut cmd = Commands::new(&model);
    /// cmd.motor_torque.copy_from(&hold);
    /// // 100 N·m more on joint 6 is within its friction: the joint sticks, the friction
    /// // holding exactly the extra torque.
    /// cmd.motor_torque[5] += 100.0;
    /// plant.write(&cmd);
    /// let q6 = plant.q()[5];
    /// for _ in 0..200 {
    ///     plant.step()?; // 0.1 s
    /// }
    /// assert!(plant.true_state().stuck[5] && (plant.q()[5] - q6).abs() < 1e-12);
    /// assert!((plant.true_state().friction[5] + 100.0).abs() < 1e-6);
    /// // 1000 N·m more breaks it away; the friction opposes the motion.
    /// cmd.motor_torque[5] += 1000.0;
    /// plant.write(&cmd);
    /// plant.advance(0.1)?; // the same as 200 steps
    /// assert!(plant.qd()[5] > 0.0 && plant.true_state().friction[5] < 0.0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn step(&mut self) -> Result<(), StepError> {
        let dt = self.params.physics_dt_s;
        let n = self.model.dof();
        if let Some(d) = self.command_deadline_s {
            // No fresh command within the deadline: brake, no motor torque (until a write).
            if self.time_s - self.last_write_s > d && !self.brake {
                self.brake = true;
                self.motor_command.fill(0.0);
                self.deadline_tripped = true;
            }
        }
        if self.q.iter().chain(self.qd.iter()).any(|v| !v.is_finite()) {
            return Err(StepError::NonFinite);
        }
        // 1. position: kinematics and the endpoint Jacobian, once per step.
        jacobians(&self.arm, &mut self.data, self.q.as_slice())
            .map_err(|_| StepError::NonFinite)?;
        // 2. environment (`base_motion` is kept at `time_s`: set in `new` and after each step)
        let g = self.base_motion.apparent_gravity_base;
        self.qfrc.fill(0.0);
        // With the structural mode the payload, and the point its contact wrench is taken
        // about, are displaced by u·n (rigid gripper only).
        let shift = self.flex_shift();
        let endpoint_point = shift * Point3::from(self.data.endpoint.translation.vector);
        let mut ext = Wrench::zero(); // on link 6, base frame, about the endpoint
        if let Some(body) = &self.body {
            // Compliant: contact acts on the payload body (wrench about its centre of mass,
            // with its linearization for the implicit payload step).
            let state = body.contact_state();
            let com = body.com();
            self.contact_wrench_world = match &mut self.contact {
                Some(contact) => {
                    let out = contact.step(&state, &com, dt)?;
                    self.last_contact = Some(out);
                    out.wrench_world
                }
                None => Wrench::zero(),
            };
        } else {
            let endpoint = to_isometry(&self.data.endpoint);
            let (v_p, w_p) = self.payload_twist();
            self.payload_lin_acc = (v_p - self.payload_lin_vel_prev) / dt;
            self.payload_ang_acc = (w_p - self.payload_ang_vel_prev) / dt;
            self.payload_lin_vel_prev = v_p;
            self.payload_ang_vel_prev = w_p;
            if let Some(contact) = &mut self.contact {
                let state = PayloadState {
                    pose_world: shift * endpoint * self.payload_in_endpoint,
                    linear_velocity_world: v_p,
                    angular_velocity_world: w_p,
                };
                let out = contact.step(&state, &endpoint_point, dt)?;
                self.contact_wrench_world = out.wrench_world;
                self.last_contact = Some(out);
            } else {
                self.contact_wrench_world = Wrench::zero();
            }
            ext = self.contact_wrench_world;
        }
        if self.params.apply_handle_wrench {
            let h = &self.data.handle;
            let f = h.rotation * self.handle_wrench.force;
            let t = h.rotation * self.handle_wrench.torque;
            let r = h.translation.vector - self.data.endpoint.translation.vector;
            ext.force += f;
            ext.torque += t + r.cross(&f);
        }
        let jb = &self.data.jacobian_base;
        for c in 0..n {
            let mut s = 0.0;
            for k in 0..3 {
                s += jb[(k, c)] * ext.force[k] + jb[(k + 3, c)] * ext.torque[k];
            }
            self.qfrc[c] += s;
        }
        // 3. actuation: first-order lag of each actuator (exact discretisation)
        for k in 0..n {
            let a = self.lag_alpha[k];
            self.motor_torque[k] += a * (self.motor_command[k] - self.motor_torque[k]);
        }
        self.fill_transmission();
        if !self.brake {
            for c in 0..n {
                let mut s = 0.0;
                for k in 0..n {
                    s += self.g_rows[(k, c)] * self.motor_torque[k];
                }
                self.qfrc[c] += s;
            }
        }
        // 4. acceleration (friction-free): M and h at the kinematics of stage 1; with the
        // compliant gripper the implicit gripper coupling augments M and the force; one
        // Cholesky factor serves this solve and the friction stage.
        let base = self.moving_base();
        dynamics_terms_after_fk_moving_base(&self.arm, &mut self.data, self.qd.as_slice(), &base)
            .map_err(|_| StepError::NonFinite)?;
        for c in 0..n {
            self.qfrc[c] -= self.data.nle[c];
        }
        let mass = if let Some(body) = &mut self.body {
            self.m_eff.copy_from(&self.data.mass_matrix);
            let (contact_stiffness, contact_damping) = match &self.last_contact {
                Some(c) if self.contact.is_some() => (c.stiffness_matrix, c.damping_matrix),
                _ => (nalgebra::Matrix6::zeros(), nalgebra::Matrix6::zeros()),
            };
            let loads = PayloadLoads {
                gravity_base: g,
                contact_com: self.contact_wrench_world,
                contact_stiffness,
                contact_damping,
                base_angular_velocity: base.angular_velocity_base,
                base_angular_acceleration: base.angular_acceleration_base,
            };
            body.couple(
                &self.data,
                self.qd.as_slice(),
                dt,
                &loads,
                &mut self.m_eff,
                &mut self.qfrc,
            );
            &self.m_eff
        } else if let Some(flex) = &mut self.flex {
            // The structural mode: Schur complement of the payload's modal coordinate.
            self.m_eff.copy_from(&self.data.mass_matrix);
            flex.couple(
                &self.model,
                &self.data,
                &self.contact_wrench_world.force,
                &g,
                &mut self.m_eff,
                &mut self.qfrc,
            );
            &self.m_eff
        } else {
            &self.data.mass_matrix
        };
        if !cholesky_into(mass, &mut self.chol) {
            return Err(StepError::SingularMassMatrix);
        }
        self.qdd.copy_from(&self.qfrc);
        cholesky_solve_in_place(&self.chol, &mut self.qdd);
        // 5. friction (implicit, projected Gauss-Seidel on the element velocities)
        self.solve_friction(dt)?;
        self.update_load_forces();
        // 6. integrate
        let direct = matches!(self.params.actuation, ActuationParams::Direct);
        let rest = self.params.rest_velocity.max(1e-12);
        for i in 0..n {
            self.qd[i] += dt * self.qdd[i];
            // A direct-drive element the friction solve holds ends the step at rest up to
            // rounding (~1e-18): make that exact, so a stuck joint reads zero velocity (like an
            // encoder that does not move: a residue would flip sgn(q̇) of a velocity-sign law or
            // observer) and the next step sees it at rest (breakaway at the static level).
            if direct && self.sticking[i] && self.qd[i].abs() <= rest {
                self.qd[i] = 0.0;
            }
            self.q[i] += dt * self.qd[i];
        }
        if let Some(flex) = &mut self.flex {
            flex.integrate(&self.qdd, dt);
        }
        if let Some(body) = &mut self.body {
            // The contact wrench the payload received: the explicit evaluation plus the
            // implicit part (reported by `last_contact()`, so contact + weight + inertial force
            // is exactly the gripper wrench the payload sensor reads).
            let implicit = body.finish(self.qd.as_slice(), dt);
            self.contact_wrench_world.force += implicit.force;
            self.contact_wrench_world.torque += implicit.torque;
            if let Some(c) = &mut self.last_contact {
                c.wrench_world = self.contact_wrench_world;
            }
        }
        // Friction work. The discrete kinetic-energy change of the friction impulse is
        // exactly f·dt·(v_start + v_end)/2 (ΔKE = Δv·(v_start + v_end)/2 per element), so the
        // dissipation is accounted with the mean element velocity over the step (≥ 0: f
        // opposes v_end, and v_start has the same sign unless other forces reverse the motion
        // within the step).
        for k in 0..n {
            let mut v = 0.0;
            for c in 0..n {
                v += self.g_rows[(k, c)] * self.qd[c];
            }
            self.energy_dissipated_j -= self.friction_force[k] * 0.5 * (self.elem_vel[k] + v) * dt;
            self.stuck[k] = v.abs() <= self.params.rest_velocity.max(1e-12);
        }
        self.time_s += dt;
        // The base motion (and so the accelerometer read after this step) at the new time.
        self.update_base_motion();
        if self.q.iter().chain(self.qd.iter()).any(|v| !v.is_finite())
            || self.body.as_ref().is_some_and(|b| !b.is_finite())
            || self.flex.as_ref().is_some_and(|f| !f.is_finite())
        {
            return Err(StepError::NonFinite);
        }
        Ok(())
    }

    /// Implicit joint friction on the step's mass matrix, whose Cholesky factor `L` is in
    /// `chol` and whose friction-free accelerations are in `qdd`; adds the friction's
    /// acceleration to `qdd`.
    fn solve_friction(&mut self, dt: f64) -> Result<(), StepError> {
        let n = self.model.dof();
        let f = &self.params.friction;
        let brake = self.brake;
        if !f.enabled && !brake {
            self.friction_force.fill(0.0);
            return Ok(());
        }
        // Warm start from the previous step's forces (kept in `friction_force`): at rest
        // they are already the solution, so the sweeps below exit at once.
        if self.friction_force.iter().any(|v| !v.is_finite()) {
            self.friction_force.fill(0.0);
        }
        // Element velocities, free accelerations, friction levels.
        for k in 0..n {
            let (mut v, mut a) = (0.0, 0.0);
            for c in 0..n {
                v += self.g_rows[(k, c)] * self.qd[c];
                a += self.g_rows[(k, c)] * self.qdd[c];
            }
            self.elem_vel[k] = v;
            self.elem_acc_free[k] = a;
            let scale = f.scale[k] * (1.0 + f.drift_per_s[k] * self.time_s).max(0.0);
            let input = FrictionInput {
                velocity: v,
                motor_torque: self.motor_torque[k],
                load_force: self.load_force[k],
                q2: self.q.get(1).copied().unwrap_or(0.0),
            };
            let law = &f.laws[k];
            // Breakaway levels per direction of the impending motion: asymmetric laws (Table 9,
            // Table 8, per-sign fits) break away at their own branch's level (the law's value at
            // ±0 velocity; a law's `magnitude` at exactly 0 is its positive branch). While
            // moving, the sticking region also covers the kinetic level, so a sliding force
            // never reverses the velocity.
            let (kin, stat_pos, stat_neg) = if f.enabled {
                let at =
                    |velocity: f64| law.magnitude(&FrictionInput { velocity, ..input }) * scale;
                let kin = at(v);
                let (floor, pos) = if v == 0.0 {
                    (0.0, kin)
                } else {
                    (kin, at(f64::MIN_POSITIVE))
                };
                let asymmetric = matches!(
                    law,
                    FrictionLaw::MotorTorquePerSign(_)
                        | FrictionLaw::AdeptJoint1(_)
                        | FrictionLaw::AsymmetricCoulombViscous(_)
                );
                let neg = if asymmetric {
                    at(-f64::MIN_POSITIVE)
                } else {
                    pos
                };
                // At rest the breakaway is the static level (`static_factor` × the law at ±0).
                let rest = self.params.rest_velocity.max(1e-12);
                let stat = if v.abs() <= rest {
                    f.static_factor.get(k).copied().unwrap_or(1.0)
                } else {
                    1.0
                };
                (kin, (stat * pos).max(floor), (stat * neg).max(floor))
            } else {
                (0.0, 0.0, 0.0)
            };
            // Brakes: a very large breakaway level holds every element.
            let big = if brake { 1e12 } else { 0.0 };
            self.kinetic[k] = kin + big;
            self.breakaway[k] = stat_pos + big;
            self.breakaway_neg[k] = stat_neg + big;
        }
        // X = L⁻¹ Gᵀ (one forward substitution per actuator) and W = G M⁻¹ Gᵀ = XᵀX. (Column
        // slices instead of (row, column) indexing: the same sums in the same order, without a
        // bounds check per element.)
        for k in 0..n {
            for c in 0..n {
                self.col[c] = self.g_rows[(k, c)];
            }
            forward_substitute(&self.chol, &mut self.col);
            self.lg_cols.column_mut(k).copy_from(&self.col);
        }
        let x = self.lg_cols.as_slice();
        for r in 0..n {
            let xr = &x[r * n..(r + 1) * n];
            for k in 0..=r {
                let xk = &x[k * n..(k + 1) * n];
                let mut s = 0.0;
                for (a, b) in xr.iter().zip(xk) {
                    s += a * b;
                }
                self.delassus[(r, k)] = s;
                self.delassus[(k, r)] = s;
            }
        }
        // Projected Gauss-Seidel on the end-of-step element velocities.
        for _sweep in 0..30 {
            let mut change = 0.0f64;
            for k in 0..n {
                let wkk = self.delassus[(k, k)];
                if wkk.is_nan() || wkk <= 0.0 || self.breakaway[k].max(self.breakaway_neg[k]) <= 0.0
                {
                    self.sticking[k] = false;
                    self.friction_force[k] = 0.0;
                    continue;
                }
                // Row k of the symmetric W is its column k (contiguous).
                let mut others = -wkk * self.friction_force[k];
                let w_col = &self.delassus.as_slice()[k * n..(k + 1) * n];
                for (w, f) in w_col.iter().zip(self.friction_force.as_slice()) {
                    others += w * f;
                }
                let v_star = self.elem_vel[k] + dt * (self.elem_acc_free[k] + others);
                let f_stick = -v_star / (dt * wkk);
                let limit = if v_star < 0.0 {
                    self.breakaway_neg[k]
                } else {
                    self.breakaway[k]
                };
                self.sticking[k] = f_stick.abs() <= limit;
                let new = if self.sticking[k] {
                    f_stick
                } else {
                    // From rest an element starts sliding at its static level in the direction
                    // it moves (the law at ±0 velocity); otherwise at the kinetic level.
                    let kin = if self.elem_vel[k] == 0.0 {
                        limit
                    } else {
                        self.kinetic[k]
                    };
                    -kin.max(0.0) * v_star.signum()
                };
                change = change.max((new - self.friction_force[k]).abs());
                self.friction_force[k] = new;
            }
            if change <= 1e-12 * (1.0 + self.breakaway.amax().max(self.breakaway_neg.amax())) {
                break;
            }
        }
        self.polish_sticking(dt);
        // q̈ += M⁻¹ Gᵀ f = L⁻ᵀ (X f)
        for c in 0..n {
            let mut s = 0.0;
            for k in 0..n {
                s += self.lg_cols[(c, k)] * self.friction_force[k];
            }
            self.col[c] = s;
        }
        back_substitute(&self.chol, &mut self.col);
        for c in 0..n {
            self.qdd[c] += self.col[c];
        }
        Ok(())
    }

    /// Exact solve of the sticking set found by the sweeps. Gauss-Seidel converges only
    /// linearly (spectral radius ≈ 0.73 for the heavy-lift arm's coupled actuators), so after
    /// 30 sweeps a stuck element keeps a residual velocity and creeps. With the sliding forces
    /// fixed, the sticking forces solve `W_SS f_S = −(v_S/dt + a_S + W_SK f_K)` (end-of-step
    /// velocity exactly zero). The solution is accepted when every sticking force stays within
    /// its breakaway level; otherwise the sweep result is kept. Uses `polish`, `chol_polish`
    /// and `col` scratch (free by now).
    fn polish_sticking(&mut self, dt: f64) {
        let n = self.model.dof();
        // Nothing to do when the sweeps already hold every sticking element (at rest the
        // warm start is the solution): end-of-step residual velocity ≤ 1e-12.
        let mut residual = 0.0f64;
        for r in 0..n {
            if self.sticking[r] {
                let mut s = self.elem_vel[r] + dt * self.elem_acc_free[r];
                for j in 0..n {
                    s += dt * self.delassus[(r, j)] * self.friction_force[j];
                }
                residual = residual.max(s.abs());
            }
        }
        if residual <= 1e-12 || residual.is_nan() {
            return;
        }
        let mut any = false;
        for r in 0..n {
            let sr = self.sticking[r];
            for c in 0..n {
                self.polish[(r, c)] = if sr && self.sticking[c] {
                    self.delassus[(r, c)]
                } else if r == c {
                    1.0
                } else {
                    0.0
                };
            }
            if sr {
                any = true;
                let mut s = self.elem_vel[r] / dt + self.elem_acc_free[r];
                for j in 0..n {
                    if !self.sticking[j] {
                        s += self.delassus[(r, j)] * self.friction_force[j];
                    }
                }
                self.col[r] = -s;
            } else {
                self.col[r] = self.friction_force[r];
            }
        }
        if !any || !cholesky_into(&self.polish, &mut self.chol_polish) {
            return;
        }
        cholesky_solve_in_place(&self.chol_polish, &mut self.col);
        // A positive holding force resists a motion in the negative direction.
        let limit = |k: usize, f: f64| {
            if f > 0.0 {
                self.breakaway_neg[k]
            } else {
                self.breakaway[k]
            }
        };
        let within = (0..n).all(|k| {
            !self.sticking[k]
                || (self.col[k].is_finite() && self.col[k].abs() <= limit(k, self.col[k]))
        });
        if within {
            for k in 0..n {
                if self.sticking[k] {
                    self.friction_force[k] = self.col[k];
                }
            }
        }
    }

    /// Force transmitted by each linear actuator (the load cells), N.
    fn update_load_forces(&mut self) {
        if let ActuationParams::HeavyLift { .. } = self.params.actuation {
            let s = self.params.actuation.shaft_rad_per_m();
            let on = if self.brake { 0.0 } else { 1.0 };
            for k in 0..3 {
                self.load_force[k] = s * (on * self.motor_torque[k] + self.friction_force[k]);
            }
        }
    }

    /// The rigid gripper's payload sensor: contact + weight + the finite-differenced inertial
    /// force of the payload merged into link 6 (2.1.2), endpoint frame, into `m`.
    fn synthesized_payload_sensor(&mut self, m: &mut Measurements) {
        let n = self.model.dof();
        let _ = heavylift_model::forward_kinematics(&self.model, &mut self.data, self.q.as_slice());

        let e = self.data.endpoint;
        let p = &self.model.payload;
        // payload COM in the endpoint frame
        let last = self.data.frames[n];
        let com_base = last * Point3::from(p.com);
        let r_com = com_base.coords - e.translation.vector;
        let g = self.base_motion.apparent_gravity_base;
        let f_grav = g * p.mass;
        let a_com = self.payload_lin_acc
            + self
                .payload_ang_acc
                .cross(&(r_com - e.rotation * self.payload_in_endpoint.translation.vector));
        let rot_last = last.rotation.matrix();
        let i_world = rot_last * p.inertia_com * rot_last.transpose();
        let w = self.payload_ang_vel_prev;
        let base = self.moving_base();
        let (w0, dw0) = (base.angular_velocity_base, base.angular_acceleration_base);
        let (a_com, alpha, w_abs) = if w0 == Vector3::zeros() && dw0 == Vector3::zeros() {
            (a_com, self.payload_ang_acc, w)
        } else {
            // On a rotating deck the inertial force is the absolute one: the relative
            // acceleration plus the Euler, centrifugal and Coriolis terms at the centre of
            // mass (base frame, about the base origin), and the absolute angular acceleration
            // ω̇ + α_rel + ω × ω_rel (see `crate::gripper`, "Ship motion").
            let c = com_base.coords;
            let v_com = self.payload_lin_vel_prev
                + w.cross(&(r_com - e.rotation * self.payload_in_endpoint.translation.vector));
            let a_abs = a_com + dw0.cross(&c) + w0.cross(&w0.cross(&c)) + w0.cross(&v_com) * 2.0;
            (a_abs, dw0 + self.payload_ang_acc + w0.cross(&w), w0 + w)
        };
        let f_inertial = -a_com * p.mass;
        let c = &self.contact_wrench_world;
        let f_total = f_grav + f_inertial + c.force;
        // Inertial torque about the centre of mass: −(I α + ω × I ω) (the gyroscopic part is
        // of the order of I·ω² for the slender light payload, Ixx = 130 vs Izz = 0.7 kg·m²).
        let t_inertial = -(i_world * alpha + w_abs.cross(&(i_world * w_abs)));
        let t_total = r_com.cross(&(f_grav + f_inertial)) + t_inertial + c.torque;
        let rt = e.rotation.inverse();
        let fn_ = self.params.sensors.force_noise_n;
        let tn = self.params.sensors.torque_noise_nm;
        let nf = Vector3::new(self.gauss(fn_), self.gauss(fn_), self.gauss(fn_));
        let nt = Vector3::new(self.gauss(tn), self.gauss(tn), self.gauss(tn));
        m.contact_wrench = Wrench {
            force: rt * f_total + nf,
            torque: rt * t_total + nt,
        };
    }

    /// Run physics steps for `duration_s` (rounded to whole steps; at least one).
    pub fn advance(&mut self, duration_s: f64) -> Result<(), StepError> {
        let dt = self.params.physics_dt_s;
        let steps = ((duration_s / dt).round() as usize).max(1);
        for _ in 0..steps {
            self.step()?;
        }
        Ok(())
    }

    fn gauss(&mut self, sigma: f64) -> f64 {
        if sigma <= 0.0 {
            return 0.0;
        }
        use rand_distr::{Distribution, Normal};
        Normal::new(0.0, sigma)
            .map(|d| d.sample(&mut self.rng))
            .unwrap_or(0.0)
    }
}

/// Solve `L y = b` in place (`L` lower triangular, column-major access along columns).
fn forward_substitute(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = b.len().min(l.nrows());
    for k in 0..n {
        let y = b[k] / l[(k, k)];
        b[k] = y;
        if let (Some(col), Some(rest)) = (
            l.column(k).as_slice().get(k + 1..n),
            b.as_mut_slice().get_mut(k + 1..n),
        ) {
            for (r, lv) in rest.iter_mut().zip(col) {
                *r -= lv * y;
            }
        }
    }
}

/// Solve `Lᵀ x = y` in place (`L` lower triangular).
fn back_substitute(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = b.len().min(l.nrows());
    for i in (0..n).rev() {
        let mut s = b[i];
        if let (Some(col), Some(rest)) = (
            l.column(i).as_slice().get(i + 1..n),
            b.as_slice().get(i + 1..n),
        ) {
            for (lv, x) in col.iter().zip(rest) {
                s -= lv * x;
            }
        }
        b[i] = s / l[(i, i)];
    }
}

fn to_isometry(p: &heavylift_model::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.translation.vector),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    )
}

impl Hardware for Plant {
    fn read(&mut self, m: &mut Measurements) {
        let n = self.model.dof();
        self.seq = self.seq.wrapping_add(1);
        m.time_s = self.time_s;
        m.seq = self.seq;
        let res = self.params.sensors.encoder_resolution;
        for i in 0..n.min(m.q.len()) {
            m.q[i] = if res > 0.0 {
                (self.q[i] / res).round() * res
            } else {
                self.q[i]
            };
            m.qd[i] = self.qd[i];
        }
        // load cells: force transmitted by each linear actuator, N
        let lc_noise = self.params.sensors.load_cell_noise_n;
        for k in 0..m.load_cell_force.len().min(n) {
            let noise = self.gauss(lc_noise);
            m.load_cell_force[k] = self.load_force[k] + noise;
        }
        // accelerometer
        let acc_noise = self.params.sensors.accelerometer_noise;
        let noise = Vector3::new(
            self.gauss(acc_noise),
            self.gauss(acc_noise),
            self.gauss(acc_noise),
        );
        let mount = Vector3::from(self.params.accelerometer_offset_base_m);
        m.base_specific_force = self.base_motion.specific_force_base(&mount) + noise;
        m.base_orientation =
            UnitQuaternion::from_rotation_matrix(&self.base_motion.rotation_world_base);
        // rate gyro (ideal): the deck's absolute angular velocity, base frame
        m.base_angular_velocity = self.base_motion.angular_velocity_base;
        let fn_ = self.params.sensors.force_noise_n;
        let tn = self.params.sensors.torque_noise_nm;
        // payload contact sensor, endpoint frame: contact + weight + inertial (2.1.2) — with
        // the compliant gripper the gripper wrench itself, which is that sum.
        if let Some(body) = &self.body {
            let w = body.wrench_at_sensor();
            let nf = Vector3::new(self.gauss(fn_), self.gauss(fn_), self.gauss(fn_));
            let nt = Vector3::new(self.gauss(tn), self.gauss(tn), self.gauss(tn));
            m.contact_wrench = Wrench {
                force: w.force + nf,
                torque: w.torque + nt,
            };
        } else {
            self.synthesized_payload_sensor(m);
        }
        let nf = Vector3::new(self.gauss(fn_), self.gauss(fn_), self.gauss(fn_));
        let nt = Vector3::new(self.gauss(tn), self.gauss(tn), self.gauss(tn));
        m.handle_wrench = Wrench {
            force: self.handle_wrench.force + nf,
            torque: self.handle_wrench.torque + nt,
        };
    }

    /// The plant brakes (and zeroes the motor commands) when the next `write` is later than
    /// `deadline_s` after the last one, checked every physics step (off by default, so every
    /// experiment's figures are those without it). A non-finite or non-positive deadline
    /// disarms it.
    fn set_command_deadline(&mut self, deadline_s: Option<f64>) -> bool {
        self.command_deadline_s = deadline_s.filter(|d| d.is_finite() && *d > 0.0);
        self.last_write_s = self.time_s;
        self.deadline_tripped = false;
        true
    }

    fn write(&mut self, c: &Commands) {
        let n = self.model.dof();
        self.last_write_s = self.time_s;
        self.brake = c.brake;
        for k in 0..n.min(c.motor_torque.len()) {
            let v = c.motor_torque[k];
            // A non-finite command is treated as zero torque (and the brake engages).
            if v.is_finite() {
                let limit = self.motor_torque_limit[k];
                self.motor_command[k] = v.clamp(-limit, limit);
            } else {
                self.motor_command[k] = 0.0;
                self.brake = true;
            }
        }
    }
}
