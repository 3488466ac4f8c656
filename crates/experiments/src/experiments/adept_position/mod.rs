//! The AdeptOne position-mode experiments of thesis chapter 4 (sections 4.3-4.4, Appendix C):
//!
//! | experiment | module | thesis |
//! |---|---|---|
//! | `adept-joint-sinusoids` | [`joint_sinusoids`] | 4.3.1, Figures 49-52 |
//! | `adept-cartesian-square` | [`cartesian_square`] | 4.3.2, Figures 53-55, Table 6 |
//! | `adept-friction-extraction` | [`friction_extraction`] | 4.4, Appendix C, Figures 57-59, 85-88, Tables 8-9 |
//!
//! # The closed loop (shared by all three)
//! The plant ([`heavylift_sim::Plant`], `adept-one` with payload 2, direct drive) carries the
//! chapter-4 joint friction of [`PlantParams::adept_one_friction`] (Table 8 on joint 1,
//! 3.34 N·m Coulomb on joint 2, Table 9 with its gravity-error asymmetry removed on joint 3,
//! 0.1 N·m on joint 4) with the breakaway factors of each experiment's `[plant]` section, and
//! true sticking. It is driven through its hardware interface by the full
//! [`heavylift_control::Controller`] in position mode at 200 Hz (4.1) with
//! [`ControllerConfig::adept_one`]: PD + natural damping of Table 17, constant gravity
//! compensation on joints 3 and 4, Table 7 observer gains, the joint-2 software block. Each
//! run sets the friction-compensation variant ([`Variant`]: none, the standard law 4.1, the
//! composite law 4.4) per joint.
//!
//! # The joint-3 gravity-compensation error
//! 4.3.4.3 attributes the asymmetry of Table 9 (6.01 N vs 14.58 N) to "uncompensated
//! gravitational effects": a constant error `δ` in the gravity compensation makes the
//! observer estimate `F_c − δ` moving one way and `F_c + δ` the other. The controller is
//! therefore given a payload mass that is wrong by exactly the amount that shifts its
//! constant joint-3 compensation by `controller.gravity_error_j3_n` (default 4.285 N, half the
//! Table 9 difference; the sign makes the positive-velocity estimate the low one, as in
//! Table 9). This is how such an error arises on the real robot (a mis-estimated mass) and
//! it leaves the controller's kinematics untouched; it also shifts joint 4's constant screw
//! compensation by `δ·p` (p = 1.59 mm/rad: 0.007 N·m) and the inertias the observers use by
//! 11 % on joint 3 only (a bias of `ΔJ·q̈` in the estimate: ≤ 0.05 N here). Set it to 0 for
//! a perfectly compensated robot.
//!
//! # Timing
//! The controller runs every `timing.control_period_s` (5 ms, 200 Hz); the plant integrates
//! with `timing.physics_dt_s` (5e-4 s, [`PlantParams::for_model`]'s step, which keeps the
//! AdeptOne's contact modes of the insertion experiments accurate). In free motion the
//! AdeptOne has no fast mode: the closed joint loops are at ~1 Hz, the stiffest explicit
//! term is joint 3's viscous friction (289 N·s/m on 3.85 kg: `c·dt/m = 0.04` at 5e-4 s), and
//! friction and sticking are solved implicitly, so the step is stable far beyond 5e-4 s;
//! `crates/experiments/tests/adept_position.rs` checks that halving it changes the metrics by
//! well under their differences between the compensation variants.

pub mod cartesian_square;
pub mod friction_extraction;
pub mod joint_sinusoids;

use heavylift_control::friction_observer::{CompensationLaw, FrictionObserverParams};
use heavylift_control::{Controller, ControllerConfig, OperatorInput};
use heavylift_model::io::{Commands, Hardware, Measurements};
use heavylift_model::{gravity_torques, Data, Model};
use heavylift_sim::{Plant, PlantParams};
use nalgebra::Isometry3;
use serde::{Deserialize, Serialize};

use crate::registry::RunError;
use crate::ConfigError;

pub use cartesian_square::ENTRY as CARTESIAN_SQUARE;
pub use friction_extraction::ENTRY as FRICTION_EXTRACTION;
pub use joint_sinusoids::ENTRY as JOINT_SINUSOIDS;

/// Number of AdeptOne joints.
pub const N: usize = 4;

pub(crate) fn invalid(key: &str, problem: impl std::fmt::Display) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        problem: problem.to_string(),
    }
}

pub(crate) fn failed(what: &str, e: impl std::fmt::Display) -> RunError {
    RunError::Failed(format!("{what}: {e}"))
}

pub(crate) fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(key, format!("{v} is outside [{lo}, {hi}]")))
    }
}

pub(crate) fn four(key: &str, v: &[f64], lo: f64, hi: f64) -> Result<(), ConfigError> {
    if v.len() != N {
        return Err(invalid(
            key,
            format!("needs {N} values (one per joint), got {}", v.len()),
        ));
    }
    for (j, x) in v.iter().enumerate() {
        in_range(&format!("{key}[{j}]"), *x, lo, hi)?;
    }
    Ok(())
}

/// Friction compensation of one joint in one run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// No friction compensation (observer off).
    None,
    /// The standard Friedland-Park law (4.1): `τ_fc = â·sgn(q̇)`.
    Standard,
    /// The composite-variable law (4.4): `τ_fc = â·sat(s/Φ)`, `s = q̇ + λ(q_des − q)`.
    Composite,
}

impl Variant {
    /// The three variants of 4.3, in the thesis's order.
    pub const ALL: [Variant; 3] = [Variant::None, Variant::Standard, Variant::Composite];

    /// Metric suffix: `none`, `standard`, `composite`.
    pub const fn name(self) -> &'static str {
        match self {
            Variant::None => "none",
            Variant::Standard => "standard",
            Variant::Composite => "composite",
        }
    }
}

/// Timing of the closed loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timing {
    /// Plant integration step, s. Range (0, 0.01]; `control_period_s` must be a whole
    /// multiple. Default 5e-4 (see the module doc).
    pub physics_dt_s: f64,
    /// Controller period, s. Range [physics_dt_s, 0.05]. Default 5e-3 (200 Hz, 4.1).
    pub control_period_s: f64,
}

impl Default for Timing {
    fn default() -> Self {
        Self {
            physics_dt_s: 5e-4,
            control_period_s: 5e-3,
        }
    }
}

impl Timing {
    /// Checks the ranges; returns the number of physics steps per control period.
    pub fn validate(&self) -> Result<usize, ConfigError> {
        in_range("timing.physics_dt_s", self.physics_dt_s, 1e-6, 0.01)?;
        in_range(
            "timing.control_period_s",
            self.control_period_s,
            self.physics_dt_s,
            0.05,
        )?;
        let r = self.control_period_s / self.physics_dt_s;
        if (r - r.round()).abs() > 1e-6 {
            return Err(invalid(
                "timing.control_period_s",
                "must be a whole multiple of timing.physics_dt_s",
            ));
        }
        Ok(r.round() as usize)
    }
}

/// The plant's friction settings (the laws are [`PlantParams::adept_one_friction`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSettings {
    /// Joint friction on (false: the frictionless robot). Default true.
    pub friction_enabled: bool,
    /// Multiplier of each joint's friction law, ≥ 0, one per joint. Default 1.
    pub friction_scale: Vec<f64>,
    /// Breakaway (static) level of each joint as a multiple of its law at rest, ≥ 1, one
    /// per joint ([`heavylift_sim::PlantFrictionParams::static_factor`]). Default
    /// (1, 1.08, 1.4, 1): joint 2's 3.6 N·m "at zero velocity" of Figure 58 over its 3.34 N·m
    /// Coulomb level; joint 3 the smallest round factor for which 6 cm of PD error (9.6 N)
    /// plus the 4.285 N gravity-compensation error cannot break it free in either direction
    /// (4.3.1: "a joint error of 6 cm is insufficient to break the joint free": 14.4 N >
    /// 13.9 N); joints 1 and 4: thesis silent.
    pub static_factor: Vec<f64>,
}

impl Default for PlantSettings {
    fn default() -> Self {
        Self {
            friction_enabled: true,
            friction_scale: vec![1.0; N],
            static_factor: vec![1.0, 1.08, 1.4, 1.0],
        }
    }
}

impl PlantSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        four("plant.friction_scale", &self.friction_scale, 0.0, 100.0)?;
        four("plant.static_factor", &self.static_factor, 1.0, 10.0)
    }
}

/// Controller settings shared by the experiments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSettings {
    /// Error of the constant joint-3 gravity compensation, N (controller's minus the true
    /// holding force; positive pushes the quill in +q3, down). Range [−20, 20]. Default
    /// 4.285 (half the Coulomb difference of Table 9; see the module doc).
    pub gravity_error_j3_n: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            gravity_error_j3_n: 4.285,
        }
    }
}

impl ControllerSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        in_range(
            "controller.gravity_error_j3_n",
            self.gravity_error_j3_n,
            -20.0,
            20.0,
        )
    }
}

/// Observer gains, one entry per joint (Table 7 and the composite-law constants).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObserverSettings {
    /// Adaptive gain k, one per joint. Range (0, 1e4]. Default (1, 1, 50, 10) (Table 7).
    pub k: Vec<f64>,
    /// Exponent μ, one per joint. Range (0, 10]. Default (1.5, 1.5, 1.1, 1.5) (Table 7).
    pub mu: Vec<f64>,
    /// Composite law λ, 1/s, one per joint. Range (0, 1e3]. Default 1 (thesis: "sufficiently
    /// small"; [`CompensationLaw::COMPOSITE_DEFAULT`]).
    pub lambda_per_s: Vec<f64>,
    /// Composite law Φ, rad/s (m/s joint 3), one per joint: the full compensation acts at
    /// rest from an error of Φ/λ. Range (0, 10]. Default 0.005 (5 mrad, 5 mm;
    /// [`CompensationLaw::COMPOSITE_DEFAULT`]).
    pub phi: Vec<f64>,
}

impl Default for ObserverSettings {
    fn default() -> Self {
        Self {
            k: vec![1.0, 1.0, 50.0, 10.0],
            mu: vec![1.5, 1.5, 1.1, 1.5],
            lambda_per_s: vec![1.0; N],
            phi: vec![0.005; N],
        }
    }
}

impl ObserverSettings {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        four("observer.k", &self.k, 1e-12, 1e4)?;
        four("observer.mu", &self.mu, 1e-6, 10.0)?;
        four("observer.lambda_per_s", &self.lambda_per_s, 1e-9, 1e3)?;
        four("observer.phi", &self.phi, 1e-9, 10.0)
    }

    /// The observer of joint `j` for `variant` (`None` for [`Variant::None`]), two-sided
    /// (4.4.2) or not.
    pub fn observer(
        &self,
        j: usize,
        variant: Variant,
        two_sided: bool,
    ) -> Option<FrictionObserverParams> {
        let law = match variant {
            Variant::None => return None,
            Variant::Standard => CompensationLaw::Standard,
            Variant::Composite => CompensationLaw::Composite {
                lambda_per_s: self.lambda_per_s[j],
                phi_rad_s: self.phi[j],
            },
        };
        Some(FrictionObserverParams {
            k: self.k[j],
            mu: self.mu[j],
            law,
            two_sided,
            ..FrictionObserverParams::ADEPT[j]
        })
    }
}

/// Everything that sets up the closed loop.
#[derive(Clone, Debug, PartialEq)]
pub struct Setup {
    /// The true robot.
    pub model: Model,
    /// Timing.
    pub timing: Timing,
    /// Plant friction settings.
    pub plant: PlantSettings,
    /// Controller settings.
    pub controller: ControllerSettings,
}

impl Setup {
    /// Loads the robot (built-in name or path) and checks it is a 4-joint AdeptOne-like
    /// robot with a prismatic third joint.
    pub fn new(
        robot: &str,
        timing: Timing,
        plant: PlantSettings,
        controller: ControllerSettings,
    ) -> Result<Self, ConfigError> {
        let model = heavylift_model::load(robot).map_err(|e| invalid("robot", e))?;
        if model.dof() != N {
            return Err(invalid(
                "robot",
                format!(
                    "the AdeptOne experiments need a 4-joint robot, `{robot}` has {}",
                    model.dof()
                ),
            ));
        }
        timing.validate()?;
        plant.validate()?;
        controller.validate()?;
        Ok(Self {
            model,
            timing,
            plant,
            controller,
        })
    }

    /// The plant parameters: [`PlantParams::for_model`] (chapter-4 laws) with the settings.
    pub fn plant_params(&self) -> PlantParams {
        let mut p = PlantParams::for_model(&self.model);
        p.physics_dt_s = self.timing.physics_dt_s;
        p.friction = PlantParams::adept_one_friction();
        p.friction.enabled = self.plant.friction_enabled;
        p.friction.scale = self.plant.friction_scale.clone();
        p.friction.static_factor = self.plant.static_factor.clone();
        p
    }

    /// The controller's model: the true one with the payload mass changed so that the
    /// constant joint-3 gravity compensation is off by `gravity_error_j3_n` (see the module
    /// doc). Also returns the compensation error actually obtained, N (checked against the
    /// request by the caller's metrics).
    pub fn controller_model(&self, q0: &[f64]) -> Result<(Model, f64), RunError> {
        let delta = self.controller.gravity_error_j3_n;
        let hold3 = |m: &Model| -> Result<f64, RunError> {
            let mut d = Data::new(m);
            gravity_torques(m, &mut d, q0, &m.gravity).map_err(|e| failed("gravity", e))?;
            Ok(d.gravity_torque[2])
        };
        let true_hold = hold3(&self.model)?;
        if delta == 0.0 {
            return Ok((self.model.clone(), 0.0));
        }
        // The holding force is linear in the payload mass: one unit-mass probe gives the slope.
        let mut probe = self.model.payload;
        probe.mass += 1.0;
        let slope = hold3(&self.model.with_payload(probe))? - true_hold;
        if !(slope.is_finite() && slope.abs() > 1e-9) {
            return Err(RunError::Failed(
                "joint-3 gravity does not depend on the payload mass: cannot set controller.gravity_error_j3_n"
                    .into(),
            ));
        }
        let mut payload = self.model.payload;
        payload.mass += delta / slope;
        if payload.mass <= 0.0 {
            return Err(invalid(
                "controller.gravity_error_j3_n",
                format!("{delta} N would need a payload mass of {} kg", payload.mass),
            )
            .into());
        }
        let m = self.model.with_payload(payload);
        let got = hold3(&m)? - true_hold;
        Ok((m, got))
    }

    /// The built-in AdeptOne controller configuration with `variants[j]` on joint `j`
    /// (`two_sided[j]`: the discontinuous form of 4.4.2).
    pub fn controller_config(
        &self,
        observers: &ObserverSettings,
        variants: [Variant; N],
        two_sided: [bool; N],
    ) -> ControllerConfig {
        let mut c = ControllerConfig::adept_one();
        c.rate_hz = 1.0 / self.timing.control_period_s;
        for (j, jc) in c.joints.iter_mut().enumerate() {
            jc.observer = observers.observer(j, variants[j], two_sided[j]);
        }
        c.compensation.observers = variants.iter().any(|v| *v != Variant::None);
        c
    }
}

/// The plant and the controller in closed loop, stepped one control period at a time.
pub struct Rig {
    /// The plant (true state for the metrics).
    pub plant: Plant,
    /// The controller.
    pub controller: Controller,
    m: Measurements,
    cmd: Commands,
    period_s: f64,
    /// Gravity-compensation error obtained on joint 3, N.
    pub gravity_error_j3_n: f64,
}

impl std::fmt::Debug for Rig {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Rig")
            .field("t", &self.plant.time_s())
            .finish()
    }
}

impl Rig {
    /// Plant at rest at `q0` under its gravity hold, controller configured with `config` on
    /// the model of [`Setup::controller_model`] and activated.
    pub fn new(setup: &Setup, q0: &[f64], config: ControllerConfig) -> Result<Self, RunError> {
        if q0.len() != N || !setup.model.within_limits(q0) {
            return Err(invalid("q0", "needs 4 values within the robot's joint limits").into());
        }
        let mut plant = Plant::new(
            setup.model.clone(),
            setup.plant_params(),
            None,
            Isometry3::identity(),
        )
        .map_err(|e| failed("plant", e))?;
        plant
            .set_state(q0, &[0.0; N])
            .map_err(|e| failed("plant state", e))?;
        let hold = plant.hold_torques();
        plant.preset_motor_torques(hold.as_slice());
        let (cmodel, got) = setup.controller_model(q0)?;
        let cells = config.actuation.load_cells();
        let mut m = Measurements::new(&cmodel, cells);
        let cmd = Commands::new(&cmodel);
        let mut controller =
            Controller::configure(cmodel, config).map_err(|e| failed("controller", e))?;
        plant.read(&mut m);
        controller.activate(&m).map_err(|e| failed("activate", e))?;
        Ok(Self {
            plant,
            controller,
            m,
            cmd,
            period_s: setup.timing.control_period_s,
            gravity_error_j3_n: got,
        })
    }

    /// One control period: read, update with `input`, write, integrate.
    pub fn step(&mut self, input: &OperatorInput) -> Result<(), RunError> {
        self.plant.read(&mut self.m);
        let t = self.m.time_s;
        let s = self
            .controller
            .update(t, self.period_s, &self.m, input, &mut self.cmd);
        if let Some(f) = s.fault {
            return Err(RunError::Failed(format!(
                "controller fault at t = {t:.3} s: {f:?}"
            )));
        }
        self.plant.write(&self.cmd);
        self.plant
            .advance(self.period_s)
            .map_err(|e| failed("plant step", e))
    }

    /// The controller time of the next sample, s (the plant's clock).
    pub fn time_s(&self) -> f64 {
        self.plant.time_s()
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }
}

/// The controller's recorded observer samples of joint `j` as fitter samples.
pub fn recorded_samples(c: &Controller, j: usize) -> Vec<heavylift_identify::Sample> {
    c.recorder(j)
        .map(|r| {
            r.iter()
                .map(|s| heavylift_identify::Sample {
                    t: s.t_s,
                    estimate: s.estimate_nm,
                    qd: s.qd,
                    tau_motor: s.tau_motor_nm,
                    q2: s.q_aux,
                })
                .collect()
        })
        .unwrap_or_default()
}

/// Joint velocity command that moves `q_des` from `q_des_now` to `target` in one period
/// (the joint joystick of position mode integrates `q_des += q̇·dt`).
pub fn rate_to(target: f64, q_des_now: f64, period_s: f64) -> f64 {
    (target - q_des_now) / period_s
}
