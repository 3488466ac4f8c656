//! Admittance law tuning (thesis Appendix A, "Admittance Law Tuning", A.3-A.9, Figure 77).
//!
//! ## Plant (A.3-A.5)
//! One axis, three masses: robot `M_R`, sensor `M_S`, payload `M_P`; robot–ground spring
//! and damper `K_R, B_R`; robot–sensor `K_S, B_S`; sensor–payload (the gripper) `K_G, B_G`
//! (written `K_C, B_C` in A.4); payload–environment `K_P/E, B_P/E` (environment fixed).
//! State `x = [X_R, X_S, X_P, V_R, V_S, V_P]`, input the controller force `F` on `M_R`:
//!
//! ```text
//! M_R V_R' = −K_R X_R − B_R V_R + K_S (X_S−X_R) + B_S (V_S−V_R) + F
//! M_S V_S' =  K_S (X_R−X_S) + B_S (V_R−V_S) + K_G (X_P−X_S) + B_G (V_P−V_S)
//! M_P V_P' =  K_G (X_S−X_P) + B_G (V_S−V_P) − K_P/E X_P − B_P/E V_P
//! ```
//!
//! Rows 4-6 of the printed (A.4) are exactly these. Rows 1-3 were printed with 7 columns
//! (`0 0 0 0 1 0 0` / `0 0 0 0 0 1 0` / `0 0 0 0 0 1 0`); restored here as `Ẋ = V`, i.e.
//! `[0 0 0 | I₃]`, the only reading consistent with the state vector (A.3).
//!
//! **Sign of the contact force.** Figure 77 writes `F_C = K_S (X_S − X_R)`, the printed
//! output matrix (A.5) has the row `[K_S, −K_S, 0, 0, 0, 0]`, i.e. `K_S (X_R − X_S)`. We use
//! (A.5): `F_C = K_S (X_R − X_S)`, positive when the robot presses the sensor towards the
//! environment, so `TF_FC(0) = +1` against a fixed environment (with `K_R = 0`). With the
//! Figure 77 sign, `A·PC·TF_FC` has negative DC gain and the unity *negative* feedback of
//! (A.9) would be positive feedback (unstable for every `K_A > 0`).
//!
//! Rotation uses the same equations with inertias (kg·m²), torsional stiffness (N·m/rad)
//! and damping (N·m·s/rad).
//!
//! ## Loops (A.6-A.9)
//! `C(s) = (K_D s² + K_P s + K_I)/s` on the position error (A.6); the natural damping
//! `K_ND` of the controller is the robot damping `B_R` of the plant (A.6 text), so by
//! default `B_R := K_ND`. `PC = C/(1 + TF_XR·C)` (A.7) maps the desired position to the
//! controller force `F` (the thesis calls it "desired position to robot position", but it
//! is multiplied by `TF_FC`, a force-to-force map, so it must output `F`). `A(s) = K_A/s`
//! (A.8, `K_A` in m/s/N — the thesis's "Ns/m" is a slip — or rad/s/(N·m)).
//! `G = A·PC·TF_FC/(1 + A·PC·TF_FC)` (A.9), contact-force reference to contact force.
//!
//! `G` is built as one 8-state model (6 plant states, the integral of the position error —
//! dropped when `K_I = 0` —, the desired position) rather than by multiplying polynomials, so the common factor
//! `det(sI − A)` of `PC` and `TF_FC` cancels exactly and no 14th-degree polynomial with
//! coefficients spanning 40 orders of magnitude is ever formed:
//!
//! ```text
//! x_d' = K_A (r − F_C),  z' = e = x_d − X_R,  ė = K_A (r − F_C) − V_R,
//! F = K_P e + K_I z + K_D ė,  ẋ = A x + B F,  y = F_C.
//! ```
//!
//! The tests check it against the pointwise product of (A.6-A.9) and against the
//! polynomial composition of [`crate::lti`].
//!
//! ## Stable admittance
//! Resonances of the model are the complex eigenvalue pairs of the plant matrix A (with
//! the robot damping used) whose damping ratio is below `resonance_damping_max` (default
//! 1/√2: a second-order mode has a resonant peak only below it); each is reported by its
//! natural frequency `|λ|`. The bandwidth limit is `bandwidth_fraction ×
//! min(structural resonance, every model resonance)`. [`max_stable_admittance`] returns the
//! largest `K_A` for which `G` is stable and its −3 dB bandwidth is at most the limit
//! (geometric scan by factors of 2, then bisection on `log K_A`; assumes the set of
//! admissible `K_A` is an interval from 0, which holds for the bandwidth growing with
//! `K_A`).

//!
//! ## What this model gives (see `examples/thesis_numbers.rs`)
//! The thesis prints no endpoint K_P, K_I, K_D. With the endpoint loop tuned by the joint
//! rule for `I = M_R` (0.9 Hz, ζ = 0.707; full scale K_P ≈ 1.4e4 N/m) the inner loop is
//! about 8× softer than the one the thesis must have used, and (A.9)'s bandwidth is
//! ≈ `K_A·|C(jω)|`, so the largest admittance is larger (2.3e-4 m/s/N, limited by the
//! robot-on-environment mode at 3.9 Hz, which `B_R = K_ND` leaves underdamped). With the
//! thesis-implied gains ([`thesis_inner_loop_full_scale`], [`thesis_inner_loop_adept`])
//! the model reproduces the thesis: 1.0 Hz at 7.2e-5 m/s/N, 0.90 Hz at 30e-5 rad/s/(N·m),
//! and 0.029 m/s/N (Adept payload 1) against "0.01-0.02".

use nalgebra::{Complex, DMatrix, DVector, RowDVector};
use serde::{Deserialize, Serialize};

use crate::error::{check_non_negative, check_positive, check_range, TuneError};
use crate::joints::{analyze_joint_loop, tune_joint, JointLoopParams, JointTuningParams, PidGains};
use crate::joints::{JointLoopAnalysis, JointTuningResult};
use crate::lti::{
    bandwidth, bode, dominant_poles, eigenvalues, to_values, BandwidthOptions, BodeData,
    ComplexValue, DominantOptions, FrequencyGrid, StateSpace, TransferFunction,
};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// Translational or rotational axis (changes only the units of the numbers).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Axis {
    /// kg, N/m, N·s/m; `K_A` in m/s/N.
    #[default]
    Translation,
    /// kg·m², N·m/rad, N·m·s/rad; `K_A` in rad/s/(N·m).
    Rotation,
}

/// Masses, springs and dampers of Figure 77 (units per [`Axis`]). Default: Table 15,
/// translation column ([`MechanicalParams::full_scale_translation`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MechanicalParams {
    /// Robot mass/inertia at the endpoint `M_R` ('cinertia' diagonal). > 0.
    pub robot_mass: f64,
    /// Sensor mass `M_S`. > 0.
    pub sensor_mass: f64,
    /// Payload mass `M_P`. > 0.
    pub payload_mass: f64,
    /// Robot–ground stiffness `K_R` (motors: 0). ≥ 0.
    pub robot_stiffness: f64,
    /// Robot damping `B_R` (= the natural damping gain K_ND; replaced by the inner loop's
    /// K_ND when `robot_damping_from_gains`). ≥ 0.
    pub robot_damping: f64,
    /// Robot–sensor stiffness `K_S`. > 0.
    pub sensor_stiffness: f64,
    /// Robot–sensor damping `B_S`. ≥ 0.
    pub sensor_damping: f64,
    /// Sensor–payload (gripper) stiffness `K_G`. > 0.
    pub gripper_stiffness: f64,
    /// Sensor–payload (gripper) damping `B_G`. ≥ 0.
    pub gripper_damping: f64,
    /// Payload–environment stiffness `K_P/E`. ≥ 0 (0: free payload).
    pub environment_stiffness: f64,
    /// Payload–environment damping `B_P/E`. ≥ 0.
    pub environment_damping: f64,
}

impl Default for MechanicalParams {
    fn default() -> Self {
        Self::full_scale_translation()
    }
}

impl MechanicalParams {
    /// Table 15, translation column (full-scale manipulator, light payload).
    pub fn full_scale_translation() -> Self {
        Self {
            robot_mass: 697.1,
            sensor_mass: 1.0,
            payload_mass: 156.0,
            robot_stiffness: 0.0,
            robot_damping: 36800.0,
            sensor_stiffness: 5e6,
            sensor_damping: 500.0,
            gripper_stiffness: 5.5e5,
            gripper_damping: 5000.0,
            environment_stiffness: 2.7e6,
            environment_damping: 5000.0,
        }
    }

    /// Table 15, rotation column. (`B_P/E` printed "6800 Ns/rad": read as N·m·s/rad.)
    pub fn full_scale_rotation() -> Self {
        Self {
            robot_mass: 239.8,
            sensor_mass: 1.0,
            payload_mass: 130.0,
            robot_stiffness: 0.0,
            robot_damping: 8270.0,
            sensor_stiffness: 5e6,
            sensor_damping: 500.0,
            gripper_stiffness: 5.3e5,
            gripper_damping: 4825.0,
            environment_stiffness: 3.6e6,
            environment_damping: 6800.0,
        }
    }

    /// Table 18, payload 1 (Adept, translation).
    pub fn adept_payload1() -> Self {
        Self {
            robot_mass: 86.0,
            sensor_mass: 0.17,
            payload_mass: 0.24,
            robot_stiffness: 0.0,
            robot_damping: 36.0,
            sensor_stiffness: 5e6,
            sensor_damping: 500.0,
            gripper_stiffness: 5e6,
            gripper_damping: 500.0,
            environment_stiffness: 1.99e5,
            environment_damping: 931.4,
        }
    }

    /// Table 18, payload 2 (Adept, translation).
    pub fn adept_payload2() -> Self {
        Self {
            payload_mass: 1.08,
            environment_stiffness: 1.57e5,
            environment_damping: 1.15e3,
            ..Self::adept_payload1()
        }
    }

    /// Checks ranges (masses and the sensor/gripper springs > 0, the rest ≥ 0, finite).
    pub fn validate(&self) -> Result<(), TuneError> {
        check_positive("mechanics.robot_mass", self.robot_mass)?;
        check_positive("mechanics.sensor_mass", self.sensor_mass)?;
        check_positive("mechanics.payload_mass", self.payload_mass)?;
        check_non_negative("mechanics.robot_stiffness", self.robot_stiffness)?;
        check_non_negative("mechanics.robot_damping", self.robot_damping)?;
        check_positive("mechanics.sensor_stiffness", self.sensor_stiffness)?;
        check_non_negative("mechanics.sensor_damping", self.sensor_damping)?;
        check_positive("mechanics.gripper_stiffness", self.gripper_stiffness)?;
        check_non_negative("mechanics.gripper_damping", self.gripper_damping)?;
        check_non_negative(
            "mechanics.environment_stiffness",
            self.environment_stiffness,
        )?;
        check_non_negative("mechanics.environment_damping", self.environment_damping)?;
        Ok(())
    }

    /// The plant matrix A of (A.4) (restored 6x6) and input vector B.
    pub fn state_matrices(&self) -> (DMatrix<f64>, DVector<f64>) {
        let (mr, ms, mp) = (self.robot_mass, self.sensor_mass, self.payload_mass);
        let (kr, br) = (self.robot_stiffness, self.robot_damping);
        let (ks, bs) = (self.sensor_stiffness, self.sensor_damping);
        let (kg, bg) = (self.gripper_stiffness, self.gripper_damping);
        let (ke, be) = (self.environment_stiffness, self.environment_damping);
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(6, 6, &[
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            -(kr + ks) / mr, ks / mr, 0.0, -(br + bs) / mr, bs / mr, 0.0,
            ks / ms, -(ks + kg) / ms, kg / ms, bs / ms, -(bs + bg) / ms, bg / ms,
            0.0, kg / mp, -(kg + ke) / mp, 0.0, bg / mp, -(bg + be) / mp,
        ]);
        let b = DVector::from_vec(vec![0.0, 0.0, 0.0, 1.0 / mr, 0.0, 0.0]);
        (a, b)
    }

    /// Output row of `X_R` (A.5 row 1).
    pub fn output_robot_position() -> RowDVector<f64> {
        RowDVector::from_vec(vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    }

    /// Output row of `F_C = K_S (X_R − X_S)` (A.5 row 2; sign discussed in the module doc).
    pub fn output_contact_force(&self) -> RowDVector<f64> {
        let ks = self.sensor_stiffness;
        RowDVector::from_vec(vec![ks, -ks, 0.0, 0.0, 0.0, 0.0])
    }

    /// `TF_XR`: controller force → robot position.
    pub fn tf_xr(&self) -> Result<StateSpace, TuneError> {
        let (a, b) = self.state_matrices();
        StateSpace::new(a, b, Self::output_robot_position(), 0.0)
    }

    /// `TF_FC`: controller force → contact force.
    pub fn tf_fc(&self) -> Result<StateSpace, TuneError> {
        let (a, b) = self.state_matrices();
        StateSpace::new(a, b, self.output_contact_force(), 0.0)
    }
}

/// Where the inner position loop gains come from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum InnerLoop {
    /// Tune (A.1) by [`tune_joint`] with these rule parameters; their `inertia` is replaced
    /// by `inner_loop_inertia` (default `M_R`) and their `structural_resonance_hz` by the
    /// admittance parameters' one (as in Appendix A: "tuned to 0.707 ζ and 1/10 structural
    /// natural frequency bandwidth as before").
    Derived(JointTuningParams),
    /// These endpoint gains.
    Given(PidGains),
}

impl Default for InnerLoop {
    fn default() -> Self {
        InnerLoop::Derived(JointTuningParams::default())
    }
}

/// Parameters of the admittance analyses.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdmittanceParams {
    /// Axis (units only). Default translation.
    pub axis: Axis,
    /// Plant of Figure 77. Default Table 15 translation.
    pub mechanics: MechanicalParams,
    /// Inner loop gains. Default derived by the joint tuning rule.
    pub inner_loop: InnerLoop,
    /// Inertia used to derive the inner loop, `None` → `M_R` (Appendix A: "I is the
    /// diagonal of the endpoint inertia matrix"). Range (0, 1e9].
    pub inner_loop_inertia: Option<f64>,
    /// Set `B_R := K_ND` of the inner loop (A.6 text). When false, `mechanics.robot_damping`
    /// is used as given (e.g. Table 15's 36800 N·s/m). Default true.
    pub robot_damping_from_gains: bool,
    /// Lowest structural resonance, Hz. Range (0, 1e4]. Default 9 (full scale); 10 for
    /// the Adept (the thesis caps its bandwidth at 1 Hz, "like the position controllers").
    pub structural_resonance_hz: f64,
    /// Bandwidth limit as a fraction of the lowest resonance. Range (0, 1]. Default 0.1.
    pub bandwidth_fraction: f64,
    /// A plant mode counts as a resonance when its damping ratio is below this. Range
    /// [0, 10]. Default 1/√2.
    pub resonance_damping_max: f64,
    /// `K_A` analysed by [`analyze_admittance`], m/s/N or rad/s/(N·m). Range (0, 1e3].
    /// Default 7.2e-5 (the thesis's translational value).
    pub admittance_gain: f64,
    /// Lowest `K_A` of the search. Range (0, search_max). Default 1e-10.
    pub search_min: f64,
    /// Highest `K_A` of the search. Range (search_min, 1e6]. Default 100.
    pub search_max: f64,
    /// Relative tolerance on the largest `K_A`. Range [1e-12, 0.1]. Default 1e-6.
    pub search_rel_tol: f64,
    /// Bandwidth search options (default 1e-6..1e6 rad/s).
    pub bandwidth_options: BandwidthOptions,
}

impl Default for AdmittanceParams {
    fn default() -> Self {
        Self {
            axis: Axis::Translation,
            mechanics: MechanicalParams::full_scale_translation(),
            inner_loop: InnerLoop::default(),
            inner_loop_inertia: None,
            robot_damping_from_gains: true,
            structural_resonance_hz: 9.0,
            bandwidth_fraction: 0.1,
            resonance_damping_max: std::f64::consts::FRAC_1_SQRT_2,
            admittance_gain: 7.2e-5,
            search_min: 1e-10,
            search_max: 100.0,
            search_rel_tol: 1e-6,
            bandwidth_options: BandwidthOptions {
                omega_min: 1e-6,
                omega_max: 1e6,
                points_per_decade: 50.0,
                rel_tol: 1e-10,
            },
        }
    }
}

impl AdmittanceParams {
    /// Table 15 translation; thesis K_A = 7.2e-5 m/s/N.
    pub fn full_scale_translation() -> Self {
        Self::default()
    }

    /// Table 15 rotation; thesis K_A = 30e-5 rad/s/(N·m).
    pub fn full_scale_rotation() -> Self {
        Self {
            axis: Axis::Rotation,
            mechanics: MechanicalParams::full_scale_rotation(),
            admittance_gain: 30e-5,
            ..Self::default()
        }
    }

    /// Table 18 payload 1; 1 Hz cap (structural 10 Hz); thesis K_A = 0.01 m/s/N.
    pub fn adept_payload1() -> Self {
        Self {
            mechanics: MechanicalParams::adept_payload1(),
            structural_resonance_hz: 10.0,
            admittance_gain: 0.01,
            ..Self::default()
        }
    }

    /// Table 18 payload 2; as payload 1.
    pub fn adept_payload2() -> Self {
        Self {
            mechanics: MechanicalParams::adept_payload2(),
            ..Self::adept_payload1()
        }
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        self.mechanics.validate()?;
        match &self.inner_loop {
            InnerLoop::Derived(p) => {
                // inertia and resonance are replaced; validate the rest with them
                let mut q = *p;
                q.inertia = 1.0;
                q.structural_resonance_hz = 1.0;
                q.validate()?
            }
            InnerLoop::Given(g) => g.validate()?,
        }
        if let Some(i) = self.inner_loop_inertia {
            check_range("inner_loop_inertia", i, f64::MIN_POSITIVE, 1e9)?;
        }
        check_range(
            "structural_resonance_hz",
            self.structural_resonance_hz,
            f64::MIN_POSITIVE,
            1e4,
        )?;
        check_range(
            "bandwidth_fraction",
            self.bandwidth_fraction,
            f64::MIN_POSITIVE,
            1.0,
        )?;
        check_range(
            "resonance_damping_max",
            self.resonance_damping_max,
            0.0,
            10.0,
        )?;
        check_range(
            "admittance_gain",
            self.admittance_gain,
            f64::MIN_POSITIVE,
            1e3,
        )?;
        check_positive("search_min", self.search_min)?;
        check_range("search_max", self.search_max, self.search_min * 2.0, 1e6)?;
        check_range("search_rel_tol", self.search_rel_tol, 1e-12, 0.1)?;
        self.bandwidth_options.validate()
    }
}

/// A mode of the plant (complex eigenvalue pair of A).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Natural frequency |λ|, Hz.
    pub natural_frequency_hz: f64,
    /// Damping ratio −Re λ/|λ|.
    pub damping_ratio: f64,
}

/// The inner loop and plant resolved from [`AdmittanceParams`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResolvedLoop {
    /// Endpoint gains of the inner position loop (K_P, K_I, K_D; K_ND).
    pub gains: PidGains,
    /// Tuning details when derived.
    pub tuning: Option<JointTuningResult>,
    /// The plant used (robot damping possibly replaced by K_ND).
    pub mechanics: MechanicalParams,
    /// Analysis of the endpoint loop (A.1) with I = inertia used, for information.
    pub endpoint_loop: JointLoopAnalysis,
}

/// Resolves the inner-loop gains and the plant (robot damping) from the parameters.
pub fn resolve_loop(params: &AdmittanceParams) -> Result<ResolvedLoop, TuneError> {
    params.validate()?;
    let inertia = params
        .inner_loop_inertia
        .unwrap_or(params.mechanics.robot_mass);
    let (gains, tuning) = match params.inner_loop {
        InnerLoop::Given(g) => (g, None),
        InnerLoop::Derived(p) => {
            let q = JointTuningParams {
                inertia,
                structural_resonance_hz: params.structural_resonance_hz,
                ..p
            };
            let r = tune_joint(&q)?;
            (r.gains, Some(r))
        }
    };
    let mut mechanics = params.mechanics;
    if params.robot_damping_from_gains {
        mechanics.robot_damping = gains.knd;
    }
    let endpoint_loop = analyze_joint_loop(&JointLoopParams::new(inertia, gains))?;
    Ok(ResolvedLoop {
        gains,
        tuning,
        mechanics,
        endpoint_loop,
    })
}

/// The closed loop G (A.9) as an 8-state model (see the module doc).
pub fn closed_loop_state_space(
    mechanics: &MechanicalParams,
    gains: &PidGains,
    admittance_gain: f64,
) -> Result<StateSpace, TuneError> {
    mechanics.validate()?;
    gains.validate()?;
    check_positive("admittance_gain", admittance_gain)?;
    build_closed_loop(mechanics, gains, admittance_gain)
}

/// [`closed_loop_state_space`] without the sign check (tests use a negative `K_A` to
/// emulate the Figure 77 sign of the contact force).
fn build_closed_loop(
    mechanics: &MechanicalParams,
    gains: &PidGains,
    admittance_gain: f64,
) -> Result<StateSpace, TuneError> {
    let (a, b) = mechanics.state_matrices();
    let cxr = MechanicalParams::output_robot_position();
    let cvr = RowDVector::from_vec(vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    let cfc = mechanics.output_contact_force();
    let ka = admittance_gain;
    let (kp, ki, kd) = (gains.kp, gains.ki, gains.kd);
    // F = fx·x + K_I z + K_P x_d + K_D K_A r
    let fx = -(&cxr * kp) - &cfc * (kd * ka) - &cvr * kd;
    // States: 6 plant, then z = ∫e (only when K_I ≠ 0: with K_I = 0 it would be an
    // uncontrollable pole at s = 0), then x_d.
    let has_z = ki != 0.0;
    let n = if has_z { 8 } else { 7 };
    let xd = n - 1;
    let mut acl = DMatrix::zeros(n, n);
    acl.view_mut((0, 0), (6, 6)).copy_from(&(&a + &b * &fx));
    acl.view_mut((0, xd), (6, 1)).copy_from(&(&b * kp));
    if has_z {
        acl.view_mut((0, 6), (6, 1)).copy_from(&(&b * ki));
        // z' = x_d − X_R
        acl.view_mut((6, 0), (1, 6)).copy_from(&(-&cxr));
        acl[(6, xd)] = 1.0;
    }
    // x_d' = −K_A F_C + K_A r
    acl.view_mut((xd, 0), (1, 6)).copy_from(&(-&cfc * ka));
    let mut bcl = DVector::zeros(n);
    bcl.rows_mut(0, 6).copy_from(&(&b * (kd * ka)));
    bcl[xd] = ka;
    let mut ccl = RowDVector::zeros(n);
    ccl.columns_mut(0, 6).copy_from(&cfc);
    StateSpace::new(acl, bcl, ccl, 0.0)
}

/// `G(jω)` by the pointwise product of (A.6)-(A.9) (a cross-check of the state space).
pub fn closed_loop_response_pointwise(
    mechanics: &MechanicalParams,
    gains: &PidGains,
    admittance_gain: f64,
    omega: f64,
) -> Result<Complex<f64>, TuneError> {
    let s = Complex::new(0.0, omega);
    let xr = mechanics.tf_xr()?.eval(s);
    let fc = mechanics.tf_fc()?.eval(s);
    let c = (s * s * gains.kd + s * gains.kp + gains.ki) / s;
    let pc = c / (1.0 + xr * c);
    let l = admittance_gain / s * pc * fc;
    Ok(l / (1.0 + l))
}

/// Bandwidth (Hz) and stability of G for one `K_A`. `Ok(None)` bandwidth with
/// `stable = false` when unstable; a bandwidth below the lowest searched frequency is
/// returned as that frequency (it is only compared with a limit).
fn bandwidth_of(
    mechanics: &MechanicalParams,
    gains: &PidGains,
    ka: f64,
    opts: &BandwidthOptions,
) -> Result<(bool, Option<f64>, StateSpace), TuneError> {
    let g = closed_loop_state_space(mechanics, gains, ka)?;
    let stable = g.is_stable()?;
    if !stable {
        return Ok((false, None, g));
    }
    match bandwidth(&g, opts) {
        Ok(w) => Ok((true, Some(w / TWO_PI), g)),
        Err(TuneError::BandwidthBelowSearch { omega_min }) => {
            Ok((true, Some(omega_min / TWO_PI), g))
        }
        Err(TuneError::Bandwidth(_)) => Ok((true, None, g)),
        Err(e) => Err(e),
    }
}

/// Modes of the plant and the resonances (natural frequencies, Hz, ascending).
pub fn plant_modes(
    mechanics: &MechanicalParams,
    resonance_damping_max: f64,
) -> Result<(Vec<Mode>, Vec<f64>), TuneError> {
    let (a, _) = mechanics.state_matrices();
    let ev = eigenvalues(&a)?;
    let mut modes: Vec<Mode> = ev
        .iter()
        .filter(|z| z.im > 0.0)
        .map(|z| Mode {
            natural_frequency_hz: z.norm() / TWO_PI,
            damping_ratio: -z.re / z.norm(),
        })
        .collect();
    modes.sort_by(|a, b| a.natural_frequency_hz.total_cmp(&b.natural_frequency_hz));
    let res = modes
        .iter()
        .filter(|m| m.damping_ratio < resonance_damping_max)
        .map(|m| m.natural_frequency_hz)
        .collect();
    Ok((modes, res))
}

/// Result of [`max_stable_admittance`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdmittanceLimit {
    /// Bandwidth limit, Hz.
    pub bandwidth_limit_hz: f64,
    /// What sets the limit (`"structural resonance"` or `"model resonance at X Hz"`).
    pub limit_source: String,
    /// Largest admissible `K_A`, m/s/N or rad/s/(N·m).
    pub max_stable_admittance: f64,
    /// Bandwidth of G at that `K_A`, Hz.
    pub bandwidth_at_max_hz: f64,
    /// Smallest `K_A` at which G becomes unstable (searched upwards from the limit to
    /// `search_max`; `None` if G stays stable), m/s/N or rad/s/(N·m).
    pub instability_admittance: Option<f64>,
}

/// Largest `K_A` with G stable and bandwidth ≤ limit, for a resolved loop.
pub fn max_stable_admittance(
    params: &AdmittanceParams,
    resolved: &ResolvedLoop,
) -> Result<AdmittanceLimit, TuneError> {
    params.validate()?;
    let (_, res) = plant_modes(&resolved.mechanics, params.resonance_damping_max)?;
    let mut limit_base = params.structural_resonance_hz;
    let mut source = "structural resonance".to_string();
    if let Some(&r) = res.first() {
        if r < limit_base {
            limit_base = r;
            source = format!("model resonance at {r:.4} Hz");
        }
    }
    let limit = params.bandwidth_fraction * limit_base;
    let ok = |ka: f64| -> Result<(bool, Option<f64>, bool), TuneError> {
        let (stable, bw, _) = bandwidth_of(
            &resolved.mechanics,
            &resolved.gains,
            ka,
            &params.bandwidth_options,
        )?;
        Ok((
            stable && bw.map(|b| b <= limit).unwrap_or(false),
            bw,
            stable,
        ))
    };
    let mut ka = params.search_min;
    let (first_ok, _, _) = ok(ka)?;
    if !first_ok {
        return Err(TuneError::Search(format!(
            "even K_A = {ka:e} violates the bandwidth limit {limit:.4} Hz or is unstable"
        )));
    }
    let mut good = ka;
    let mut bad = None;
    while ka < params.search_max {
        ka = (ka * 2.0).min(params.search_max);
        let (k_ok, _, _) = ok(ka)?;
        if k_ok {
            good = ka;
        } else {
            bad = Some(ka);
            break;
        }
    }
    let Some(mut hi) = bad else {
        return Err(TuneError::Search(format!(
            "K_A up to search_max = {:e} still meets the limit; raise search_max",
            params.search_max
        )));
    };
    let mut lo = good;
    while hi / lo - 1.0 > params.search_rel_tol {
        let mid = (lo * hi).sqrt();
        let (m_ok, _, _) = ok(mid)?;
        if m_ok {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let (_, bw, _) = ok(lo)?;
    // pure stability limit: continue upwards from the bandwidth limit until G is unstable
    let stable_at = |ka: f64| -> Result<bool, TuneError> {
        closed_loop_state_space(&resolved.mechanics, &resolved.gains, ka)?.is_stable()
    };
    let mut unstable_at = None;
    let mut s_lo = lo;
    let mut k = lo;
    while k < params.search_max {
        k = (k * 2.0).min(params.search_max);
        if !stable_at(k)? {
            let mut s_hi = k;
            while s_hi / s_lo - 1.0 > params.search_rel_tol {
                let mid = (s_lo * s_hi).sqrt();
                if stable_at(mid)? {
                    s_lo = mid;
                } else {
                    s_hi = mid;
                }
            }
            unstable_at = Some(s_hi);
            break;
        }
        s_lo = k;
    }
    Ok(AdmittanceLimit {
        bandwidth_limit_hz: limit,
        limit_source: source,
        max_stable_admittance: lo,
        bandwidth_at_max_hz: bw.unwrap_or(f64::NAN),
        instability_admittance: unstable_at,
    })
}

/// Full result of [`analyze_admittance`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdmittanceAnalysis {
    /// Everything used.
    pub params: AdmittanceParams,
    /// Inner loop gains, tuning and the plant actually used.
    pub inner_loop: ResolvedLoop,
    /// Robot damping B_R used (= K_ND when `robot_damping_from_gains`).
    pub robot_damping: f64,
    /// Plant modes (complex pairs of A).
    pub modes: Vec<Mode>,
    /// Resonances (modes with ζ below `resonance_damping_max`), Hz.
    pub resonances_hz: Vec<f64>,
    /// `K_A` analysed.
    pub admittance_gain: f64,
    /// G stable at `admittance_gain`.
    pub stable: bool,
    /// −3 dB bandwidth of G at `admittance_gain`, Hz.
    pub bandwidth_hz: Option<f64>,
    /// Damping ratio of the dominant closed-loop poles of G at `admittance_gain`.
    pub damping_ratio: Option<f64>,
    /// Closed-loop poles of G at `admittance_gain`, rad/s.
    pub closed_loop_poles: Vec<ComplexValue>,
    /// The largest stable admittance and its limit.
    pub limit: AdmittanceLimit,
}

/// Bandwidth of G and the largest stable admittance for one axis.
pub fn analyze_admittance(params: &AdmittanceParams) -> Result<AdmittanceAnalysis, TuneError> {
    params.validate()?;
    let resolved = resolve_loop(params)?;
    let (modes, resonances_hz) = plant_modes(&resolved.mechanics, params.resonance_damping_max)?;
    let (stable, bw, g) = bandwidth_of(
        &resolved.mechanics,
        &resolved.gains,
        params.admittance_gain,
        &params.bandwidth_options,
    )?;
    let poles = g.poles()?;
    let damping_ratio = g
        .to_transfer_function()
        .ok()
        .and_then(|tf: TransferFunction| dominant_poles(&tf, &DominantOptions::default()).ok())
        .map(|d| d.damping_ratio);
    let limit = max_stable_admittance(params, &resolved)?;
    Ok(AdmittanceAnalysis {
        params: *params,
        robot_damping: resolved.mechanics.robot_damping,
        inner_loop: resolved,
        modes,
        resonances_hz,
        admittance_gain: params.admittance_gain,
        stable,
        bandwidth_hz: bw,
        damping_ratio,
        closed_loop_poles: to_values(&poles),
        limit,
    })
}

impl AdmittanceAnalysis {
    /// Markers for the Bode plot (Figures 78, 82): the bandwidth of G at the analysed
    /// `K_A`, the bandwidth limit, and every model resonance.
    pub fn bode_markers(&self) -> Vec<crate::plot::BodeMarker> {
        let mut v = Vec::new();
        if let Some(b) = self.bandwidth_hz {
            v.push(crate::plot::BodeMarker::new(b, "bandwidth"));
        }
        v.push(crate::plot::BodeMarker::new(
            self.limit.bandwidth_limit_hz,
            "bandwidth limit",
        ));
        for r in &self.resonances_hz {
            v.push(crate::plot::BodeMarker::new(*r, "resonance"));
        }
        v
    }
}

/// Bode data of G at `admittance_gain` (Figures 78, 82).
pub fn admittance_bode(
    params: &AdmittanceParams,
    admittance_gain: f64,
    grid: &FrequencyGrid,
) -> Result<BodeData, TuneError> {
    let resolved = resolve_loop(params)?;
    let g = closed_loop_state_space(&resolved.mechanics, &resolved.gains, admittance_gain)?;
    bode(&g, grid)
}

/// The endpoint gains the thesis's Table 15 implies for the full-scale inner loop: Table 11
/// joint-1 gains scaled by `robot_damping / K_ND,1` so that `K_ND = B_R` (A.6 text). For
/// translation, `B_R = 36800 N·s/m = 20700 N·m·s/rad / (0.75 m)²`, i.e. joint 1's gains seen
/// at a 0.75 m lever arm; rotation (8270 N·m·s/rad) uses the same proportions. This is a
/// reconstruction (the thesis prints no endpoint K_P, K_I, K_D); with it (A.9) gives 1.0 Hz
/// at 7.2e-5 m/s/N and 0.90 Hz at 30e-5 rad/s/(N·m), against the thesis's 0.9 Hz for both.
pub fn thesis_inner_loop_full_scale(robot_damping: f64) -> PidGains {
    let j1 = crate::joints::table11_light_payload()[0];
    let f = robot_damping / j1.knd;
    PidGains {
        kp: j1.kp * f,
        ki: j1.ki * f,
        kd: j1.kd * f,
        knd: j1.knd * f,
    }
}

/// The Adept inner loop the thesis's Table 18 implies: Table 17 joint 3 (the vertical
/// prismatic insertion axis), whose D gain 36 N·s/m is Table 18's `B_R`; read as in
/// [`crate::joints`] (`K_P = 160 N/m`, `K_ND = 36 N·s/m`, `K_D = K_I = 0`).
pub fn thesis_inner_loop_adept() -> PidGains {
    crate::joints::table17_adept()[2].gains
}

/// Translational and rotational results together (for `tune admittance ROBOT`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotAdmittance {
    /// Translational axis.
    pub translation: AdmittanceAnalysis,
    /// Rotational axis, if parameters exist.
    pub rotation: Option<AdmittanceAnalysis>,
}

/// Runs [`analyze_admittance`] on both axes.
pub fn analyze_robot_admittance(
    translation: &AdmittanceParams,
    rotation: Option<&AdmittanceParams>,
) -> Result<RobotAdmittance, TuneError> {
    Ok(RobotAdmittance {
        translation: analyze_admittance(translation)?,
        rotation: rotation.map(analyze_admittance).transpose()?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::FrequencyResponse;

    fn example_gains() -> PidGains {
        PidGains {
            kp: 2000.0,
            ki: 50.0,
            kd: 200.0,
            knd: 400.0,
        }
    }

    #[test]
    fn plant_static_gains_match_springs_in_series() {
        let m = MechanicalParams::adept_payload1();
        // K_R = 0: static X_R = F (1/K_S + 1/K_G + 1/K_PE), F_C = F
        let xr = m.tf_xr().unwrap().dc_gain().unwrap();
        let want =
            1.0 / m.sensor_stiffness + 1.0 / m.gripper_stiffness + 1.0 / m.environment_stiffness;
        assert!((xr - want).abs() < 1e-9 * want);
        let fc = m.tf_fc().unwrap().dc_gain().unwrap();
        assert!((fc - 1.0).abs() < 1e-9, "{fc}");
    }

    #[test]
    fn rigid_limit_mode_matches_b1() {
        // With stiff sensor and gripper the lowest mode is all masses on K_P/E (B.1).
        let m = MechanicalParams {
            robot_damping: 0.0,
            sensor_damping: 0.0,
            gripper_damping: 0.0,
            environment_damping: 0.0,
            sensor_stiffness: 1e12,
            gripper_stiffness: 1e12,
            ..MechanicalParams::adept_payload1()
        };
        let (modes, res) = plant_modes(&m, 0.7).unwrap();
        let total = m.robot_mass + m.sensor_mass + m.payload_mass;
        let want = (m.environment_stiffness / total).sqrt() / TWO_PI;
        assert!((modes[0].natural_frequency_hz - want).abs() < 1e-6 * want);
        assert_eq!(res.len(), modes.len());
    }

    #[test]
    fn state_space_g_matches_pointwise_and_polynomial_composition() {
        let m = MechanicalParams {
            robot_damping: 400.0,
            ..MechanicalParams::adept_payload1()
        };
        let g = example_gains();
        let ka = 0.01;
        let ss = closed_loop_state_space(&m, &g, ka).unwrap();
        // polynomial route through lti composition
        let xr = m.tf_xr().unwrap().to_transfer_function().unwrap();
        let fc = m.tf_fc().unwrap().to_transfer_function().unwrap();
        let c = TransferFunction::from_descending(&[g.kd, g.kp, g.ki], &[1.0, 0.0]).unwrap();
        let pc = c.feedback(&xr).unwrap();
        let a = TransferFunction::from_descending(&[ka], &[1.0, 0.0]).unwrap();
        let l = a.series(&pc).series(&fc);
        let gpoly = l.unity_feedback().unwrap();
        for w in [0.3, 3.0, 30.0, 300.0] {
            let x = ss.response(w);
            let y = closed_loop_response_pointwise(&m, &g, ka, w).unwrap();
            let z = gpoly.response(w);
            assert!(
                (x - y).norm() < 1e-9 * x.norm().max(1e-3),
                "w={w}: {x} vs {y}"
            );
            assert!(
                (x - z).norm() < 1e-5 * x.norm().max(1e-3),
                "w={w}: {x} vs {z}"
            );
        }
        // unit DC gain: the admittance integrator drives the force error to zero
        assert!((ss.dc_gain().unwrap() - 1.0).abs() < 1e-9);
    }

    #[test]
    fn figure77_sign_would_be_positive_feedback() {
        // Negating F_C (Figure 77's K_S(X_S − X_R)) is the same loop as negating K_A (with
        // the reference and output negated): unstable for every K_A, while the (A.5) sign
        // is stable for small K_A.
        let m = MechanicalParams {
            robot_damping: 400.0,
            ..MechanicalParams::adept_payload1()
        };
        for ka in [1e-6, 1e-4, 1e-2] {
            let good = build_closed_loop(&m, &example_gains(), ka).unwrap();
            let flipped = build_closed_loop(&m, &example_gains(), -ka).unwrap();
            assert!(good.is_stable().unwrap(), "{ka}");
            assert!(!flipped.is_stable().unwrap(), "{ka}");
        }
    }

    #[test]
    fn bandwidth_grows_with_admittance_and_limit_is_respected() {
        let p = AdmittanceParams {
            inner_loop: InnerLoop::Given(example_gains()),
            ..AdmittanceParams::adept_payload1()
        };
        let r = resolve_loop(&p).unwrap();
        let (_, b1, _) = bandwidth_of(&r.mechanics, &r.gains, 1e-3, &p.bandwidth_options).unwrap();
        let (_, b2, _) = bandwidth_of(&r.mechanics, &r.gains, 4e-3, &p.bandwidth_options).unwrap();
        assert!(b2.unwrap() > b1.unwrap());
        let lim = max_stable_admittance(&p, &r).unwrap();
        assert!(lim.bandwidth_at_max_hz <= lim.bandwidth_limit_hz * (1.0 + 1e-9));
        // slightly above the maximum the limit is violated
        let (st, b3, _) = bandwidth_of(
            &r.mechanics,
            &r.gains,
            lim.max_stable_admittance * 1.01,
            &p.bandwidth_options,
        )
        .unwrap();
        assert!(!st || b3.map(|b| b > lim.bandwidth_limit_hz).unwrap_or(true));
    }

    #[test]
    fn validation_names_fields() {
        let mut p = AdmittanceParams::adept_payload1();
        p.mechanics.payload_mass = 0.0;
        let e = analyze_admittance(&p).unwrap_err().to_string();
        assert!(e.contains("mechanics.payload_mass"), "{e}");
        let p = AdmittanceParams {
            admittance_gain: f64::NAN,
            ..AdmittanceParams::adept_payload1()
        };
        assert!(analyze_admittance(&p)
            .unwrap_err()
            .to_string()
            .contains("admittance_gain"));
    }

    #[test]
    fn thesis_inner_loops_reproduce_the_thesis_figures() {
        // Full scale, rotation: thesis 0.9 Hz at 30e-5 rad/s/(N·m). The endpoint gains are
        // reconstructed (see thesis_inner_loop_full_scale), so agreement is approximate:
        // 5 % for rotation, 15 % for translation (1.0 Hz vs 0.9 Hz).
        let rot = AdmittanceParams {
            inner_loop: InnerLoop::Given(thesis_inner_loop_full_scale(8270.0)),
            ..AdmittanceParams::full_scale_rotation()
        };
        let a = analyze_admittance(&rot).unwrap();
        assert!(
            (a.bandwidth_hz.unwrap() / 0.9 - 1.0).abs() < 0.05,
            "{:?}",
            a.bandwidth_hz
        );
        let tr = AdmittanceParams {
            inner_loop: InnerLoop::Given(thesis_inner_loop_full_scale(36800.0)),
            ..AdmittanceParams::full_scale_translation()
        };
        let a = analyze_admittance(&tr).unwrap();
        assert!(
            (a.bandwidth_hz.unwrap() / 0.9 - 1.0).abs() < 0.15,
            "{:?}",
            a.bandwidth_hz
        );
        // Adept: thesis "0.02 fits these requirements", 0.01 also good.
        for p in [
            AdmittanceParams::adept_payload1(),
            AdmittanceParams::adept_payload2(),
        ] {
            let q = AdmittanceParams {
                inner_loop: InnerLoop::Given(thesis_inner_loop_adept()),
                ..p
            };
            let a = analyze_admittance(&q).unwrap();
            assert!(a.limit.max_stable_admittance >= 0.02, "{:?}", a.limit);
            assert!(a.limit.max_stable_admittance < 0.04, "{:?}", a.limit);
        }
    }

    #[test]
    fn results_serialize_to_json_with_the_issue_field_names() {
        let p = AdmittanceParams {
            inner_loop: InnerLoop::Given(thesis_inner_loop_adept()),
            ..AdmittanceParams::adept_payload1()
        };
        let a = analyze_admittance(&p).unwrap();
        let json = serde_json::to_string(&a).unwrap();
        for key in [
            "\"bandwidth_hz\"",
            "\"max_stable_admittance\"",
            "\"damping_ratio\"",
            "\"resonances_hz\"",
            "\"kp\"",
        ] {
            assert!(json.contains(key), "{key} missing");
        }
        let back: AdmittanceAnalysis = serde_json::from_str(&json).unwrap();
        assert_eq!(
            back.limit.max_stable_admittance,
            a.limit.max_stable_admittance
        );
        // the stability limit lies above the bandwidth limit
        if let Some(u) = a.limit.instability_admittance {
            assert!(u > a.limit.max_stable_admittance);
            let g = closed_loop_state_space(&a.inner_loop.mechanics, &a.inner_loop.gains, u * 1.01)
                .unwrap();
            assert!(!g.is_stable().unwrap());
        }
    }

    #[test]
    fn transfer_function_of_g_keeps_the_state_space_poles() {
        // the damping ratio reported comes from the TF of G: its poles must be the
        // eigenvalues of the closed-loop state matrix
        for p in [
            AdmittanceParams::full_scale_translation(),
            AdmittanceParams::adept_payload2(),
        ] {
            let r = resolve_loop(&p).unwrap();
            let g = closed_loop_state_space(&r.mechanics, &r.gains, p.admittance_gain).unwrap();
            let ev = g.poles().unwrap();
            let tf = g.to_transfer_function().unwrap();
            let tp = tf.poles().unwrap();
            assert_eq!(ev.len(), tp.len());
            for e in &ev {
                let d = tp
                    .iter()
                    .map(|z| (z - e).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(d <= 1e-6 * e.norm().max(1.0), "{e}: {d}");
            }
            for w in [0.1, 1.0, 10.0, 100.0] {
                let a = g.response(w);
                assert!((a - tf.response(w)).norm() <= 1e-6 * a.norm().max(1e-6));
            }
        }
    }
}
