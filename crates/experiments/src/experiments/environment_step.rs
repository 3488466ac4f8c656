//! `environment-step`: the Appendix B environment identification ("Environmental
//! Parameters", Figures 79-81, equation B.1) run on the simulated full-scale manipulator.
//!
//! # Setup
//! The plant ([`heavylift_sim::Plant`]) carries a spherical pad on top of the payload (the
//! contact body, posed in the robot file's payload frame) under the flat wing of
//! [`heavylift_sim::scenes::FlatWingParams`], placed so that the pad touches the wing's
//! underside at the initial configuration. A single sphere on a plane is one Kelvin-Voigt
//! spring-damper with exactly the configured `K_P/E`, `B_P/E`; friction is off by default so
//! that the press axis is the only constrained direction and the force step excites a single
//! mode (what (B.1) assumes).
//!
//! The plant is the heavylift plant with ideal actuators (direct drive, no lag) and no joint
//! friction: joint Coulomb friction would add a *linear* decay to the exponential envelope the
//! Appendix B method reads (the thesis's Adept test had it; the identification here is about
//! the environment). These are fixed choices of this experiment, not parameters.
//!
//! # Controller (written here; the full controller is a separate crate)
//! A joint-space force controller, per control period:
//! `τ = g(q) + J_padᵀ·F_cmd − d·M(q)·q̇`, with `g` the gravity hold (the model's gravity
//! torques), `J_pad` the translational Jacobian of the pad centre (base frame), `F_cmd` the
//! commanded force along world +z (up, into the wing) and `d·M(q)` a mass-proportional joint
//! damping that adds exactly `d/2` to the decay rate of every motion. With a frictionless
//! point contact the arm has no stiffness in the five other directions; at equilibrium the
//! contact force equals `F_cmd` and nothing drifts, the damping removes what transients
//! leave. [`PressController::update`] allocates nothing.
//!
//! # Timeline
//! Ramp `F_cmd` from 0 to `force.press_n` over `timing.ramp_s` (Figure 79's quasi-static
//! press), hold for `timing.hold_s`, step to `force.step_n` and record `timing.after_step_s`
//! more (Figure 80). Recorded per control period: time, the environment's normal force on
//! the pad (the plant's true contact force, plus the seeded noise of
//! `recording.force_noise_n`), and the pad height, both at the same plant state.
//!
//! # Metrics and checks
//! The log goes through [`heavylift_tune::environment::identify_environment`] with
//! `M_S = 0` and `M_P` = the robot file's payload mass (the same computation as
//! `heavylift tune environment` on the written CSV). The expected values are the contact
//! model's configured stiffness and damping and the mass the pad point has in the model,
//! `m = 1/(nᵀ J_pad M⁻¹ J_padᵀ n)` (everything else free), from which (B.1)'s robot mass is
//! `m − M_P`. Checks (`identification.tolerance_pct`, 10 %): identified stiffness and
//! damping against the configured ones, the oscillating mass `k/ω_n²` against `m` (the
//! robot mass itself is a small difference, 63 of 219 kg with the defaults, so it is
//! reported, `robot_mass_error_pct`, but the total is checked), and that the pad never left
//! the wing after the ramp. The damping the log decrement measures also contains the
//! controller's `d·m` (+0.4 % with the defaults); it is not subtracted.
//!
//! The recorded-noise generator is SplitMix64 with Box-Muller, written here (a dozen lines)
//! rather than adding `rand` to this crate for one column.

use heavylift_model::{crba, gravity_torques, jacobians, Data, Model};
use heavylift_sim::scenes::FlatWingParams;
use heavylift_sim::{
    ContactModel, ContactParams, Environment, PayloadGeometry, Plant, PlantFrictionParams,
    PlantParams,
};
use heavylift_tune::environment::{identify_environment, EnvironmentIdParams, StepLog};
use nalgebra::{DMatrix, DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::experiments::common::plot;
use crate::plot::{Chart, PlotSeries};
use crate::registry::{ExperimentEntry, RunError};
use crate::{ConfigError, ExperimentConfig, Outcome, Plot, Series};

/// The embedded TOML (repository `experiments/environment-step.toml`).
pub const TOML: &str = include_str!("../../../../experiments/environment-step.toml");

/// Registry entry.
pub const ENTRY: ExperimentEntry = ExperimentEntry {
    name: "environment-step",
    section: "App. B",
    title: "Environment stiffness, damping and robot mass from a force step on the flat wing",
    toml: TOML,
    run,
};

/// Timing of the run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingParams {
    /// Physics step, s. Range (0, 0.01]. Default 5e-4.
    pub physics_dt_s: f64,
    /// Control and recording period, s, a whole multiple of `physics_dt_s`. Range
    /// [physics_dt_s, 0.01]. Default 1e-3.
    pub control_period_s: f64,
    /// Quasi-static ramp from 0 to the press force, s. Range [0.05, 60]. Default 1.0.
    pub ramp_s: f64,
    /// Hold at the press force before the step, s. Range [0, 60]. Default 0.5.
    pub hold_s: f64,
    /// Recording after the step, s. Range [0.2, 60]. Default 1.5.
    pub after_step_s: f64,
}

impl Default for TimingParams {
    fn default() -> Self {
        Self {
            physics_dt_s: 5e-4,
            control_period_s: 1e-3,
            ramp_s: 1.0,
            hold_s: 0.5,
            after_step_s: 1.5,
        }
    }
}

/// Commanded forces (world +z, up into the wing).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceParams {
    /// Press force of the hold, N. Range (0, 1e5]. Default 800.
    pub press_n: f64,
    /// Force after the step, N. Range (0, 1e5], ≠ `press_n`. Default 2000.
    pub step_n: f64,
}

impl Default for ForceParams {
    fn default() -> Self {
        Self {
            press_n: 800.0,
            step_n: 2000.0,
        }
    }
}

/// The experiment's joint-space force controller.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// Mass-proportional joint damping `d` (`τ_D = −d·M(q)·q̇`), 1/s. Range [0, 100].
    /// Default 0.1.
    pub joint_damping_per_s: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            joint_damping_per_s: 0.1,
        }
    }
}

/// The spherical contact pad on the payload.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PadParams {
    /// Radius, m. Range (0, 0.5]. Default 0.0254.
    pub radius_m: f64,
    /// Height of the pad's top above the payload frame origin (payload +Y), m. Range (0, 2].
    /// Default 0.2667 (the light payload's lug tops).
    pub top_y_m: f64,
    /// Position along the payload's long axis (payload Z), m. Range [−2, 2]. Default 0.
    pub z_m: f64,
}

impl Default for PadParams {
    fn default() -> Self {
        Self {
            radius_m: 0.0254,
            top_y_m: 0.2667,
            z_m: 0.0,
        }
    }
}

/// Where the wing is put.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WingPlacementParams {
    /// Gap between the pad top and the wing underside at t = 0, m. Range [0, 0.05].
    /// Default 0 (touching).
    pub initial_gap_m: f64,
}

/// Recording imperfections.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RecordingParams {
    /// Standard deviation of the noise added to the recorded contact force, N. Range
    /// [0, 1e3]. Default 0.5.
    pub force_noise_n: f64,
}

impl Default for RecordingParams {
    fn default() -> Self {
        Self { force_noise_n: 0.5 }
    }
}

/// Identification settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IdentificationParams {
    /// See [`EnvironmentIdParams::contact_fraction`]. Default 0.05.
    pub contact_fraction: f64,
    /// See [`EnvironmentIdParams::settle_fraction`]. Default 0.2.
    pub settle_fraction: f64,
    /// See [`EnvironmentIdParams::peak_fraction`]. Default 0.02.
    pub peak_fraction: f64,
    /// See [`EnvironmentIdParams::min_peaks`]. Default 3.
    pub min_peaks: usize,
    /// Largest accepted relative error of the identified stiffness and damping, %. Range
    /// (0, 100]. Default 10.
    pub tolerance_pct: f64,
}

impl Default for IdentificationParams {
    fn default() -> Self {
        let d = EnvironmentIdParams::default();
        Self {
            contact_fraction: d.contact_fraction,
            settle_fraction: d.settle_fraction,
            peak_fraction: d.peak_fraction,
            min_peaks: d.min_peaks,
            tolerance_pct: 10.0,
        }
    }
}

/// Every parameter of the experiment (the TOML without its descriptive keys).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvironmentStepParams {
    /// Seed of the recorded force noise. Default 1.
    pub seed: u64,
    /// Robot file: built-in name or path. Default `heavy-lift-light`.
    pub robot: String,
    /// Initial joint configuration (one value per joint, within the limits), rad or m.
    pub q0: Vec<f64>,
    /// Timing.
    pub timing: TimingParams,
    /// Commanded forces.
    pub force: ForceParams,
    /// Controller.
    pub controller: ControllerParams,
    /// Contact pad.
    pub pad: PadParams,
    /// Wing geometry.
    pub wing: FlatWingParams,
    /// Wing placement.
    pub wing_placement: WingPlacementParams,
    /// Contact model (its normal stiffness and damping are the values to recover).
    pub contact: ContactParams,
    /// Recording.
    pub recording: RecordingParams,
    /// Identification.
    pub identification: IdentificationParams,
}

impl Default for EnvironmentStepParams {
    fn default() -> Self {
        Self {
            seed: 1,
            robot: "heavy-lift-light".into(),
            q0: vec![
                0.0,
                -std::f64::consts::FRAC_PI_3,
                1.124,
                std::f64::consts::FRAC_PI_3,
                std::f64::consts::FRAC_PI_6,
                std::f64::consts::PI,
            ],
            timing: TimingParams::default(),
            force: ForceParams::default(),
            controller: ControllerParams::default(),
            pad: PadParams::default(),
            wing: FlatWingParams::default(),
            wing_placement: WingPlacementParams::default(),
            contact: ContactParams {
                static_friction: 0.0,
                dynamic_friction: 0.0,
                max_contacts: 8,
                ..ContactParams::default()
            },
            recording: RecordingParams::default(),
            identification: IdentificationParams::default(),
        }
    }
}

fn invalid(key: &str, problem: impl Into<String>) -> ConfigError {
    ConfigError::Invalid {
        key: key.into(),
        problem: problem.into(),
    }
}

fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(invalid(key, format!("{v} is outside [{lo}, {hi}]")))
    }
}

impl EnvironmentStepParams {
    /// Checks every field that does not need the robot model (see [`Self::validate_for`]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let t = &self.timing;
        if !(t.physics_dt_s.is_finite() && t.physics_dt_s > 0.0 && t.physics_dt_s <= 0.01) {
            return Err(invalid(
                "timing.physics_dt_s",
                format!("{} is outside (0, 0.01]", t.physics_dt_s),
            ));
        }
        in_range(
            "timing.control_period_s",
            t.control_period_s,
            t.physics_dt_s,
            0.01,
        )?;
        let ratio = t.control_period_s / t.physics_dt_s;
        if (ratio - ratio.round()).abs() > 1e-6 {
            return Err(invalid(
                "timing.control_period_s",
                "must be a whole multiple of timing.physics_dt_s",
            ));
        }
        in_range("timing.ramp_s", t.ramp_s, 0.05, 60.0)?;
        in_range("timing.hold_s", t.hold_s, 0.0, 60.0)?;
        in_range("timing.after_step_s", t.after_step_s, 0.2, 60.0)?;
        let f = &self.force;
        if !(f.press_n.is_finite() && f.press_n > 0.0 && f.press_n <= 1e5) {
            return Err(invalid(
                "force.press_n",
                format!("{} is outside (0, 1e5]", f.press_n),
            ));
        }
        if !(f.step_n.is_finite() && f.step_n > 0.0 && f.step_n <= 1e5) {
            return Err(invalid(
                "force.step_n",
                format!("{} is outside (0, 1e5]", f.step_n),
            ));
        }
        if (f.step_n - f.press_n).abs() < 1e-9 * f.press_n {
            return Err(invalid("force.step_n", "must differ from force.press_n"));
        }
        in_range(
            "controller.joint_damping_per_s",
            self.controller.joint_damping_per_s,
            0.0,
            100.0,
        )?;
        let p = &self.pad;
        if !(p.radius_m.is_finite() && p.radius_m > 0.0 && p.radius_m <= 0.5) {
            return Err(invalid(
                "pad.radius_m",
                format!("{} is outside (0, 0.5]", p.radius_m),
            ));
        }
        if !(p.top_y_m.is_finite() && p.top_y_m > 0.0 && p.top_y_m <= 2.0) {
            return Err(invalid(
                "pad.top_y_m",
                format!("{} is outside (0, 2]", p.top_y_m),
            ));
        }
        in_range("pad.z_m", p.z_m, -2.0, 2.0)?;
        self.wing
            .validate()
            .map_err(|e| invalid("wing", e.to_string()))?;
        in_range(
            "wing_placement.initial_gap_m",
            self.wing_placement.initial_gap_m,
            0.0,
            0.05,
        )?;
        self.contact
            .validate()
            .map_err(|e| invalid("contact", e.to_string()))?;
        in_range(
            "recording.force_noise_n",
            self.recording.force_noise_n,
            0.0,
            1e3,
        )?;
        let id = &self.identification;
        in_range(
            "identification.tolerance_pct",
            id.tolerance_pct,
            1e-9,
            100.0,
        )?;
        self.id_params(0.0)
            .validate()
            .map_err(|e| invalid("identification", e.to_string()))?;
        Ok(())
    }

    /// [`Self::validate`] plus the checks against the robot (joint count and limits of `q0`).
    pub fn validate_for(&self, model: &Model) -> Result<(), ConfigError> {
        self.validate()?;
        if self.q0.len() != model.dof() {
            return Err(invalid(
                "q0",
                format!(
                    "{} values for the {} joints of {}",
                    self.q0.len(),
                    model.dof(),
                    model.name
                ),
            ));
        }
        if !model.within_limits(&self.q0) {
            return Err(invalid("q0", "outside the robot's joint limits"));
        }
        Ok(())
    }

    /// The identification parameters with `payload_mass` as `M_P`.
    pub fn id_params(&self, payload_mass: f64) -> EnvironmentIdParams {
        let id = &self.identification;
        EnvironmentIdParams {
            sensor_mass: 0.0,
            payload_mass,
            contact_fraction: id.contact_fraction,
            settle_fraction: id.settle_fraction,
            peak_fraction: id.peak_fraction,
            min_peaks: id.min_peaks,
            ..EnvironmentIdParams::default()
        }
    }

    /// Commanded force at time `t` (s), N: ramp, hold, step.
    pub fn force_command(&self, t: f64) -> f64 {
        let ramp = self.timing.ramp_s;
        if t < ramp {
            self.force.press_n * (t / ramp).max(0.0)
        } else if t < self.step_time_s() {
            self.force.press_n
        } else {
            self.force.step_n
        }
    }

    /// Time of the force step, s.
    pub fn step_time_s(&self) -> f64 {
        self.timing.ramp_s + self.timing.hold_s
    }

    /// Duration of the run, s.
    pub fn duration_s(&self) -> f64 {
        self.step_time_s() + self.timing.after_step_s
    }
}

/// The experiment's joint-space force controller (see the module doc). Buffers are allocated
/// by [`PressController::new`]; [`PressController::update`] allocates nothing.
#[derive(Clone, Debug)]
pub struct PressController {
    model: Model,
    data: Data,
    /// Pad centre in the endpoint frame, m.
    pad_endpoint: Vector3<f64>,
    /// `d` of the joint damping, 1/s.
    damping_per_s: f64,
    /// Gravity in the base frame, m/s².
    gravity_base: Vector3<f64>,
}

/// A controller update failed (a non-finite measurement or a dimension mismatch).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ControllerFault;

impl PressController {
    /// A controller for `model` with the pad centre at `pad_endpoint` (endpoint frame, m).
    pub fn new(model: &Model, pad_endpoint: Vector3<f64>, damping_per_s: f64) -> Self {
        Self {
            model: model.clone(),
            data: Data::new(model),
            pad_endpoint,
            damping_per_s,
            gravity_base: model.gravity,
        }
    }

    /// Joint torques `τ = g(q) + J_padᵀ F − d M(q) q̇` into `tau` for the force `force_base`
    /// (N, base frame) at the pad. A non-finite input or a wrong length returns an error and
    /// leaves `tau` zero (the safe command). Allocation-free.
    pub fn update(
        &mut self,
        q: &[f64],
        qd: &[f64],
        force_base: &Vector3<f64>,
        tau: &mut DVector<f64>,
    ) -> Result<(), ControllerFault> {
        let n = self.model.dof();
        tau.fill(0.0);
        if q.len() != n
            || qd.len() != n
            || tau.len() != n
            || q.iter().chain(qd).any(|v| !v.is_finite())
            || force_base.iter().any(|v| !v.is_finite())
        {
            return Err(ControllerFault);
        }
        gravity_torques(&self.model, &mut self.data, q, &self.gravity_base)
            .map_err(|_| ControllerFault)?;
        tau.copy_from(&self.data.gravity_torque);
        jacobians(&self.model, &mut self.data, q).map_err(|_| ControllerFault)?;
        let r_base = self.data.endpoint.rotation * self.pad_endpoint;
        let j = &self.data.jacobian_base;
        for c in 0..n {
            let v = Vector3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
            let w = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
            // pad velocity v_e + ω × r: column c of J_pad is v_c + w_c × r
            tau[c] += force_base.dot(&(v + w.cross(&r_base)));
        }
        if self.damping_per_s > 0.0 {
            crba(&self.model, &mut self.data, q).map_err(|_| ControllerFault)?;
            let m = &self.data.mass_matrix;
            for r in 0..n {
                let mut s = 0.0;
                for c in 0..n {
                    s += m[(r, c)] * qd[c];
                }
                tau[r] -= self.damping_per_s * s;
            }
        }
        if tau.iter().any(|v| !v.is_finite()) {
            tau.fill(0.0);
            return Err(ControllerFault);
        }
        Ok(())
    }
}

/// Mass the pad centre has along `n_base` with every other direction free,
/// `1/(nᵀ J_pad M⁻¹ J_padᵀ n)`, kg (not real-time). `None` at a singular mass matrix.
pub fn pad_mass_along(
    model: &Model,
    q: &[f64],
    pad_endpoint: &Vector3<f64>,
    n_base: &Vector3<f64>,
) -> Option<f64> {
    let mut data = Data::new(model);
    crba(model, &mut data, q).ok()?;
    let m_inv = data.mass_matrix.clone().try_inverse()?;
    jacobians(model, &mut data, q).ok()?;
    let r = data.endpoint.rotation * pad_endpoint;
    let nd = model.dof();
    let j = &data.jacobian_base;
    let row = DMatrix::from_fn(1, nd, |_, c| {
        let v = Vector3::new(j[(0, c)], j[(1, c)], j[(2, c)]);
        let w = Vector3::new(j[(3, c)], j[(4, c)], j[(5, c)]);
        n_base.dot(&(v + w.cross(&r)))
    });
    let a = (&row * m_inv * row.transpose())[(0, 0)];
    (a > 0.0).then(|| 1.0 / a)
}

/// SplitMix64 with Box-Muller: seeded Gaussian noise (see the module doc).
#[derive(Clone, Debug)]
struct Noise {
    state: u64,
    spare: Option<f64>,
}

impl Noise {
    fn new(seed: u64) -> Self {
        Self {
            state: seed ^ 0x6a09_e667_f3bc_c909,
            spare: None,
        }
    }

    fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    fn gauss(&mut self, sigma: f64) -> f64 {
        if sigma <= 0.0 {
            return 0.0;
        }
        if let Some(s) = self.spare.take() {
            return sigma * s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let a = 2.0 * std::f64::consts::PI * u2;
        self.spare = Some(r * a.sin());
        sigma * r * a.cos()
    }
}

fn to_isometry(p: &heavylift_model::Pose) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::from(p.translation.vector),
        UnitQuaternion::from_rotation_matrix(&p.rotation),
    )
}

fn failed(what: &str, e: impl std::fmt::Display) -> RunError {
    RunError::Failed(format!("{what}: {e}"))
}

fn pct_error(identified: f64, configured: f64) -> f64 {
    100.0 * (identified - configured).abs() / configured.abs()
}

/// Runs the experiment.
pub fn run(config: &ExperimentConfig) -> Result<Outcome, RunError> {
    let p: EnvironmentStepParams = config.typed()?;
    let model = heavylift_model::load(&p.robot).map_err(|e| invalid("robot", e.to_string()))?;
    p.validate_for(&model)?;
    let n = model.dof();
    let press_dir = Vector3::z();

    // Contact body = the robot file's payload frame; the pad sits on its +Y side.
    let payload_in_endpoint = to_isometry(&model.endpoint.pose_in_last_link).inverse()
        * to_isometry(&model.payload_frame.pose_in_last_link);
    let pad_center_payload = Vector3::new(0.0, p.pad.top_y_m - p.pad.radius_m, p.pad.z_m);
    let pad_endpoint = payload_in_endpoint.transform_vector(&pad_center_payload)
        + payload_in_endpoint.translation.vector;

    // Where the pad is at q0: the wing's underside goes just above its top.
    let mut data = Data::new(&model);
    jacobians(&model, &mut data, &p.q0).map_err(|e| failed("kinematics at q0", e))?;
    let endpoint0 = to_isometry(&data.endpoint);
    let pad0 = endpoint0.transform_point(&nalgebra::Point3::from(pad_endpoint));
    let underside = pad0.coords + press_dir * (p.pad.radius_m + p.wing_placement.initial_gap_m);
    // mating frame: +y (into the material) = world +z; x = world x
    let mating = Isometry3::from_parts(
        Translation3::from(underside),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::FRAC_PI_2),
    );
    let wing = p
        .wing
        .build(mating)
        .map_err(|e| invalid("wing", e.to_string()))?;
    let mut geometry = PayloadGeometry::new();
    geometry
        .add_sphere(
            "pad",
            p.pad.radius_m,
            Isometry3::translation(
                pad_center_payload.x,
                pad_center_payload.y,
                pad_center_payload.z,
            ),
        )
        .map_err(|e| invalid("pad", e.to_string()))?;
    let contact = ContactModel::new(Environment::new().with(wing), geometry, p.contact)
        .map_err(|e| invalid("contact", e.to_string()))?;

    let mut params = PlantParams::for_model(&model);
    params.gripper = config.gripper()?;
    params.physics_dt_s = p.timing.physics_dt_s;
    params.actuation = heavylift_sim::ActuationParams::Direct;
    params.friction = PlantFrictionParams::none(n);
    params.actuator_lag_s = vec![0.0; n];
    params.sensors.seed = p.seed;
    let mut plant = Plant::new(model.clone(), params, Some(contact), payload_in_endpoint)
        .map_err(|e| failed("plant", e))?;
    plant
        .set_state(&p.q0, &vec![0.0; n])
        .map_err(|e| failed("initial state", e))?;
    let hold = plant.hold_torques();
    plant.preset_motor_torques(hold.as_slice());

    let mut controller =
        PressController::new(&model, pad_endpoint, p.controller.joint_damping_per_s);
    let mut meas = heavylift_model::Measurements::new(&model, 0);
    let mut cmd = heavylift_model::Commands::new(&model);
    let mut noise = Noise::new(p.seed);

    let substeps = (p.timing.control_period_s / p.timing.physics_dt_s).round() as usize;
    let samples = (p.duration_s() / p.timing.control_period_s).round() as usize;
    let mut series = Series::new(
        "environment_step",
        &[
            "time",
            "contact_force",
            "position",
            "force_command_n",
            "true_contact_force_n",
            "penetration_m",
        ],
    );
    series.rows.reserve(samples);
    let mut max_penetration = 0.0f64;
    let mut lost_contact_after_ramp = false;
    for k in 0..samples {
        use heavylift_model::Hardware;
        plant.read(&mut meas);
        let t = plant.time_s();
        let f_cmd = p.force_command(t);
        controller
            .update(
                meas.q.as_slice(),
                meas.qd.as_slice(),
                &(press_dir * f_cmd),
                &mut cmd.motor_torque,
            )
            .map_err(|_| RunError::Failed(format!("controller fault at t = {t:.4} s")))?;
        plant.write(&cmd);
        // pad height at the state the next step's contact evaluation uses
        let pad = plant.payload_pose() * nalgebra::Point3::from(pad_center_payload);
        let position = (pad.coords - pad0.coords).dot(&press_dir);
        plant
            .step()
            .map_err(|e| failed(&format!("plant step at t = {t:.4} s"), e))?;
        let (force, depth) = match plant.last_contact() {
            // `+ 0.0` turns the −0 of no contact into 0
            Some(c) => (
                0.0 - c.wrench_world.force.dot(&press_dir) + 0.0,
                c.max_depth_m,
            ),
            None => (0.0, 0.0),
        };
        for _ in 1..substeps {
            plant
                .step()
                .map_err(|e| failed(&format!("plant step at t = {t:.4} s"), e))?;
        }
        max_penetration = max_penetration.max(depth);
        if t > p.timing.ramp_s && force <= 0.0 {
            lost_contact_after_ramp = true;
        }
        let measured = force + noise.gauss(p.recording.force_noise_n);
        series.push(&[t, measured, position, f_cmd, force, depth]);
        if k % 200 == 0 {
            crate::progress::report(k as f64 / samples as f64);
        }
    }

    // Identification, as `heavylift tune environment` does it on the CSV.
    let col = |name: &str| series.column(name).unwrap_or_default();
    let (time, force, position) = (col("time"), col("contact_force"), col("position"));
    let payload_mass = model.payload.mass;
    let id = identify_environment(
        &StepLog {
            time: &time,
            force: &force,
            position: &position,
        },
        &p.id_params(payload_mass),
    )
    .map_err(|e| failed("identification", e))?;

    let k_cfg = p.contact.stiffness_n_per_m;
    let b_cfg = p.contact.damping_n_s_per_m;
    let m_pad = pad_mass_along(&model, &p.q0, &pad_endpoint, &press_dir).unwrap_or(f64::NAN);
    let expected_robot_mass = m_pad - payload_mass;
    let expected_fn = (k_cfg / m_pad).sqrt() / (2.0 * std::f64::consts::PI);
    let tol = p.identification.tolerance_pct;

    let mut out = Outcome::new("environment-step");
    out.metric("identified_stiffness_n_per_m", id.stiffness, "N/m");
    out.metric("configured_stiffness_n_per_m", k_cfg, "N/m");
    out.metric("stiffness_error_pct", pct_error(id.stiffness, k_cfg), "%");
    out.metric(
        "identified_damping_n_s_per_m",
        id.environment_damping,
        "N·s/m",
    );
    out.metric("configured_damping_n_s_per_m", b_cfg, "N·s/m");
    out.metric(
        "damping_error_pct",
        pct_error(id.environment_damping, b_cfg),
        "%",
    );
    out.metric("natural_frequency_hz", id.natural_frequency_hz, "Hz");
    out.metric("model_natural_frequency_hz", expected_fn, "Hz");
    out.metric("damped_frequency_hz", id.damped_frequency_hz, "Hz");
    out.metric("damping_ratio", id.damping_ratio, "1");
    out.metric("log_decrement", id.log_decrement, "1");
    out.metric("identified_robot_mass_kg", id.robot_mass, "kg");
    out.metric("model_robot_mass_kg", expected_robot_mass, "kg");
    out.metric(
        "robot_mass_error_pct",
        pct_error(id.robot_mass, expected_robot_mass),
        "%",
    );
    out.metric("oscillating_mass_kg", id.oscillating_mass, "kg");
    out.metric("model_pad_mass_kg", m_pad, "kg");
    out.metric(
        "oscillating_mass_error_pct",
        pct_error(id.oscillating_mass, m_pad),
        "%",
    );
    out.metric("payload_mass_kg", payload_mass, "kg");
    out.metric(
        "regression_damping_n_s_per_m",
        id.regression_damping,
        "N·s/m",
    );
    out.metric("stiffness_fit_r2", id.stiffness_fit_r2, "1");
    out.metric("steady_force_n", id.steady_force, "N");
    out.metric("peaks_used", id.peaks.len() as f64, "count");
    out.metric("max_penetration_m", max_penetration, "m");
    out.flag("contact_kept_after_ramp", !lost_contact_after_ramp);
    out.check("stiffness_error_pct", "<", tol);
    out.check("damping_error_pct", "<", tol);
    // (B.1)'s robot mass is a difference (pad mass − payload): checked through the total
    out.check("oscillating_mass_error_pct", "<", tol);
    out.check_flag("contact_kept_after_ramp", true);
    out.notes.push(format!(
        "contact force is the plant's true normal force on the pad plus {} N (1σ) noise; the \
         payload sensor would also read the payload's weight and inertia ({payload_mass:.1} kg)",
        p.recording.force_noise_n
    ));
    out.notes.push(format!(
        "the log-decrement damping includes the controller's joint damping d·m = {:.1} N·s/m \
         (d = {} 1/s), not subtracted",
        p.controller.joint_damping_per_s * m_pad,
        p.controller.joint_damping_per_s
    ));
    if !id.note.is_empty() {
        out.notes.push(format!("identification: {}", id.note));
    }
    out.plots = plots(&p, &series, &id);
    out.series.push(series);
    crate::progress::report(1.0);
    Ok(out)
}

fn plots(
    p: &EnvironmentStepParams,
    s: &Series,
    id: &heavylift_tune::environment::EnvironmentIdResult,
) -> Vec<Plot> {
    let t = s.column("time").unwrap_or_default();
    let f = s.column("contact_force").unwrap_or_default();
    let x = s.column("position").unwrap_or_default();
    let fc = s.column("force_command_n").unwrap_or_default();
    let zip = |a: &[f64], b: &[f64]| a.iter().copied().zip(b.iter().copied()).collect::<Vec<_>>();
    let step = p.step_time_s();
    let response = Chart {
        title: "Force step response on the wing (cf. Figure 80)".into(),
        x_label: "time (s)".into(),
        y_label: "force (N)".into(),
        series: vec![
            PlotSeries::line("contact force", zip(&t, &f)),
            PlotSeries::line("commanded force", zip(&t, &fc)),
        ],
        vlines: vec![("step".into(), step)],
        ..Default::default()
    };
    let fit_x: Vec<f64> = {
        let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        vec![lo, hi]
    };
    let press = Chart {
        title: "Quasi-static press: contact force against pad height (cf. Figure 79)".into(),
        x_label: "pad height from the first touch, world z (m)".into(),
        y_label: "contact force (N)".into(),
        series: vec![
            PlotSeries::points("recorded", zip(&x, &f)),
            PlotSeries::line(
                &format!("k = {:.4e} N/m", id.stiffness),
                fit_x
                    .iter()
                    .map(|&xi| (xi, id.stiffness * id.press_direction * xi))
                    .collect(),
            ),
        ],
        ..Default::default()
    };
    let t0 = id.peaks.first().map(|pk| pk.time).unwrap_or(0.0);
    let a0 = id.peaks.first().map(|pk| pk.amplitude.ln()).unwrap_or(0.0);
    let decay = Chart {
        title: "Decay envelope: ln of the oscillation peaks (cf. Figure 81)".into(),
        x_label: "time (s)".into(),
        y_label: "ln |F − F_ss| (ln N)".into(),
        series: vec![
            PlotSeries::points(
                "peaks",
                id.peaks
                    .iter()
                    .map(|pk| (pk.time, pk.amplitude.ln()))
                    .collect(),
            ),
            PlotSeries::line(
                &format!("slope −σ = {:.3} 1/s", -id.decay_rate),
                id.peaks
                    .iter()
                    .map(|pk| (pk.time, a0 - id.decay_rate * (pk.time - t0)))
                    .collect(),
            ),
        ],
        ..Default::default()
    };
    vec![
        plot(
            "step_response.svg",
            "Contact force after the force step (Figure 80)",
            &response,
        ),
        plot(
            "quasi_static_press.svg",
            "Force against position over the press (Figure 79)",
            &press,
        ),
        plot(
            "decay_envelope.svg",
            "Log of the oscillation peaks against time (Figure 81)",
            &decay,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::common::testing::{assert_err_names, assert_toml_is_default};

    #[test]
    fn embedded_toml_matches_the_parameter_type_and_defaults() {
        assert_toml_is_default::<EnvironmentStepParams>(
            "environment-step",
            TOML,
            EnvironmentStepParams::validate,
        );
    }

    #[test]
    fn validation_names_the_key() {
        let mut p = EnvironmentStepParams::default();
        p.force.step_n = p.force.press_n;
        assert_err_names(p.validate(), "force.step_n");
        let mut p = EnvironmentStepParams::default();
        p.timing.control_period_s = 7.5e-4;
        assert_err_names(p.validate(), "control_period_s");
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let mut p = EnvironmentStepParams::default();
        p.q0.pop();
        assert_err_names(p.validate_for(&model), "q0");
    }

    #[test]
    fn noise_is_seeded_and_unit_variance() {
        let mut a = Noise::new(3);
        let mut b = Noise::new(3);
        let xs: Vec<f64> = (0..20000).map(|_| a.gauss(1.0)).collect();
        let ys: Vec<f64> = (0..20000).map(|_| b.gauss(1.0)).collect();
        assert_eq!(xs, ys);
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64;
        // 20000 samples: standard error of the mean 0.007, of the variance 0.01
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.04, "{var}");
    }

    #[test]
    fn controller_force_term_is_the_pad_jacobian_transpose() {
        // Virtual work: τ_F · δq = F · δx_pad for a small joint displacement.
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let p = EnvironmentStepParams::default();
        let pad = Vector3::new(0.0, 0.3, 0.1);
        let mut c = PressController::new(&model, pad, 0.0);
        let n = model.dof();
        let zero = vec![0.0; n];
        let f = Vector3::new(120.0, -40.0, 900.0);
        let mut tau_f = DVector::zeros(n);
        let mut tau_0 = DVector::zeros(n);
        c.update(&p.q0, &zero, &f, &mut tau_f).unwrap();
        c.update(&p.q0, &zero, &Vector3::zeros(), &mut tau_0)
            .unwrap();
        let tau = tau_f - tau_0;
        let pad_at = |q: &[f64]| {
            let mut d = Data::new(&model);
            heavylift_model::forward_kinematics(&model, &mut d, q).unwrap();
            d.endpoint * nalgebra::Point3::from(pad)
        };
        let h = 1e-6;
        for j in 0..n {
            let mut qp = p.q0.clone();
            let mut qm = p.q0.clone();
            qp[j] += h;
            qm[j] -= h;
            let dx = (pad_at(&qp) - pad_at(&qm)) / (2.0 * h);
            assert!(
                (tau[j] - f.dot(&dx)).abs() < 1e-5 * (1.0 + tau[j].abs()),
                "joint {j}: {} vs {}",
                tau[j],
                f.dot(&dx)
            );
        }
        // a non-finite measurement gives the zero command and an error
        let mut bad = p.q0.clone();
        bad[0] = f64::NAN;
        let mut t = DVector::from_element(n, 1.0);
        assert!(c.update(&bad, &zero, &f, &mut t).is_err());
        assert!(t.iter().all(|v| *v == 0.0));
    }
}
