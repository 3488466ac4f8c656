//! Payload identification from the payload contact sensor and the joint encoders (thesis 5.1:
//! "formulate a simple adaptive algorithm using the contact force sensor in conjunction with
//! the joint encoders to identify the position of the payload center of mass").
//!
//! # The model
//! The contact sensor reads the wrench the payload exerts on the robot side (2.1.2; the
//! convention of `heavylift_control::contact_estimate`), in sensor axes, torque about the
//! sensor origin `O`. For a rigid payload of mass `m`, first moment `m·c` (`c` its centre of
//! mass from `O`) and inertia `I_O` about `O`, free of contact, in the apparent gravity
//! `g_app` (gravity minus the base's translational acceleration, 2.2.2), Newton-Euler about
//! `O` gives, with `g' = g_app − a_O` (`a_O` the acceleration of `O` relative to the base)
//! and `ω`, `α` the angular velocity and acceleration of the sensor frame, all in sensor
//! axes:
//!
//! ```text
//! f = m·g' − (α× + ω×ω×)·(m c)                       + b_f
//! τ =      − g'×(m c) − (L(α) + ω×·L(ω))·vech(I_O)    + b_τ
//! ```
//!
//! where `L(v)·vech(I) = I·v` and `b = (b_f, b_τ)` is the sensor's bias. Both are **linear**
//! in the 16 parameters `φ = (m, m c, Ixx, Ixy, Ixz, Iyy, Iyz, Izz, b_f, b_τ)`:
//! `w = Y(g', a, ω, α)·φ` ([`regressor`]). This is the classical inertial-parameter
//! regression (Atkeson, An & Hollerbach 1986); the bias columns make a tare unnecessary.
//!
//! # Two estimators
//! * [`identify_static`] — the short procedure: the payload held still in a few
//!   orientations (`a = ω = α = 0`), where only `m`, `m c` and the bias are observable
//!   (needs at least three orientations whose gravity vectors in the sensor frame do not
//!   lie on one line: with two, the centre of mass along their difference is unobservable).
//!   Weighted least squares (force and torque rows weighted by their own residual spread,
//!   found in a first unweighted pass), with parameter standard errors from the residuals.
//! * [`OnlinePayloadEstimator`] — the adaptive estimate while the operator moves: recursive
//!   least squares on the full regressor (a Kalman filter of a constant parameter vector, with
//!   an optional random-walk drift), started from a prior (the nominal payload and its
//!   uncertainty), so that directions the motion does not excite — usually most of the
//!   inertia — stay at the prior instead of drifting. A chi-square gate on the innovation
//!   skips samples the model cannot explain (a bump, a contact). Allocation-free, fixed-size
//!   matrices: it can run in the control loop. [`PayloadSignalFilter`] turns the raw
//!   readings into its samples: one state-variable filter (critically damped, second order)
//!   per channel gives low-passed signals and, for the sensor velocities, their derivatives
//!   without numerical differentiation; the wrench and the regressor signals pass the same
//!   filter, so their phase lags match.
//!
//! # What it neglects (and says so)
//! A payload on a compliant gripper deflects relative to the sensor (Table 15: about 3 mm
//! under the light payload's weight), so the identified centre of mass is the *loaded* one
//! (what the gravity compensation needs). The accelerations come from the encoders through
//! the kinematics; the base's rotation (a ship's roll rate) enters only if the caller adds
//! the gyro's rate to `ω`.
//!
//! Written by hand: the regression is a 6 × 16 matrix and a 16-state Kalman update, a few
//! lines over nalgebra; no crate provides the inertial-parameter regressor.

use nalgebra::{Matrix3, Matrix6, Rotation3, SMatrix, SVector, Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// Number of identified parameters: mass, first moment (3), inertia about the sensor origin
/// (6), force bias (3), torque bias (3).
pub const N_PARAMS: usize = 16;

/// Indices into the parameter vector `φ`.
pub mod index {
    /// Mass, kg.
    pub const MASS: usize = 0;
    /// First moment `m·c`, kg·m (x, y, z follow).
    pub const FIRST_MOMENT: usize = 1;
    /// Inertia about the sensor origin, kg·m²: Ixx, Ixy, Ixz, Iyy, Iyz, Izz follow.
    pub const INERTIA: usize = 4;
    /// Force bias, N (x, y, z follow).
    pub const FORCE_BIAS: usize = 10;
    /// Torque bias, N·m (x, y, z follow).
    pub const TORQUE_BIAS: usize = 13;
}

/// The 6 × 16 regressor: `wrench = Y·φ` (rows fx, fy, fz, τx, τy, τz).
pub type Regressor = SMatrix<f64, 6, N_PARAMS>;

/// A parameter vector `φ` (see [`index`]).
pub type ParamVector = SVector<f64, N_PARAMS>;

/// The parameter covariance (16 × 16).
pub type ParamCovariance = SMatrix<f64, N_PARAMS, N_PARAMS>;

/// One reading of the contact sensor with the kinematic state of its frame, all in sensor
/// axes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PayloadSample {
    /// Sensor force (the payload on the robot side), sensor axes, N.
    pub force_sensor_n: Vector3<f64>,
    /// Sensor torque about the sensor origin, sensor axes, N·m.
    pub torque_sensor_nm: Vector3<f64>,
    /// Apparent gravity (gravity minus the base's translational acceleration), sensor axes,
    /// m/s² (about (0, 0, −9.81) rotated into the sensor frame on a still floor).
    pub gravity_sensor: Vector3<f64>,
    /// Linear acceleration of the sensor origin relative to the base, sensor axes, m/s².
    pub accel_sensor: Vector3<f64>,
    /// Angular velocity of the sensor frame, sensor axes, rad/s.
    pub omega_sensor: Vector3<f64>,
    /// Angular acceleration of the sensor frame, sensor axes, rad/s².
    pub alpha_sensor: Vector3<f64>,
}

impl PayloadSample {
    /// A static reading: wrench and apparent gravity, no motion.
    pub fn stationary(
        force_sensor_n: Vector3<f64>,
        torque_sensor_nm: Vector3<f64>,
        gravity_sensor: Vector3<f64>,
    ) -> Self {
        Self {
            force_sensor_n,
            torque_sensor_nm,
            gravity_sensor,
            ..Self::default()
        }
    }

    /// The reading as one 6-vector (fx, fy, fz, τx, τy, τz).
    pub fn wrench(&self) -> Vector6<f64> {
        Vector6::new(
            self.force_sensor_n.x,
            self.force_sensor_n.y,
            self.force_sensor_n.z,
            self.torque_sensor_nm.x,
            self.torque_sensor_nm.y,
            self.torque_sensor_nm.z,
        )
    }

    /// Every component finite.
    pub fn is_finite(&self) -> bool {
        [
            self.force_sensor_n,
            self.torque_sensor_nm,
            self.gravity_sensor,
            self.accel_sensor,
            self.omega_sensor,
            self.alpha_sensor,
        ]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// `L(v)` with `L(v)·(Ixx, Ixy, Ixz, Iyy, Iyz, Izz) = I·v`.
fn inertia_map(v: &Vector3<f64>) -> SMatrix<f64, 3, 6> {
    SMatrix::<f64, 3, 6>::from_row_slice(&[
        v.x, v.y, v.z, 0.0, 0.0, 0.0, //
        0.0, v.x, 0.0, v.y, v.z, 0.0, //
        0.0, 0.0, v.x, 0.0, v.y, v.z,
    ])
}

/// The regressor `Y` of a sample (module doc): `wrench = Y·φ`.
pub fn regressor(s: &PayloadSample) -> Regressor {
    let g = s.gravity_sensor - s.accel_sensor;
    let w = skew(&s.omega_sensor);
    let mut y = Regressor::zeros();
    // Force rows.
    y.fixed_view_mut::<3, 1>(0, index::MASS).copy_from(&g);
    y.fixed_view_mut::<3, 3>(0, index::FIRST_MOMENT)
        .copy_from(&(-(skew(&s.alpha_sensor) + w * w)));
    y.fixed_view_mut::<3, 3>(0, index::FORCE_BIAS)
        .copy_from(&Matrix3::identity());
    // Torque rows.
    y.fixed_view_mut::<3, 3>(3, index::FIRST_MOMENT)
        .copy_from(&(-skew(&g)));
    y.fixed_view_mut::<3, 6>(3, index::INERTIA)
        .copy_from(&(-(inertia_map(&s.alpha_sensor) + w * inertia_map(&s.omega_sensor))));
    y.fixed_view_mut::<3, 3>(3, index::TORQUE_BIAS)
        .copy_from(&Matrix3::identity());
    y
}

/// Mass properties of a payload as seen from the sensor frame, with the sensor bias.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PayloadParams {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass from the sensor origin, sensor axes, m.
    pub com_sensor_m: Vector3<f64>,
    /// Inertia about the centre of mass, sensor axes, kg·m².
    pub inertia_com_sensor: Matrix3<f64>,
    /// Sensor force bias, N.
    pub force_bias_n: Vector3<f64>,
    /// Sensor torque bias, N·m.
    pub torque_bias_nm: Vector3<f64>,
}

impl PayloadParams {
    /// A payload without bias.
    pub fn new(mass_kg: f64, com_sensor_m: Vector3<f64>, inertia_com_sensor: Matrix3<f64>) -> Self {
        Self {
            mass_kg,
            com_sensor_m,
            inertia_com_sensor,
            force_bias_n: Vector3::zeros(),
            torque_bias_nm: Vector3::zeros(),
        }
    }

    /// The parameter vector `φ` (inertia moved to the sensor origin by the parallel-axis
    /// theorem).
    pub fn to_vector(&self) -> ParamVector {
        let m = self.mass_kg;
        let c = self.com_sensor_m;
        let io =
            self.inertia_com_sensor + (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * m;
        let mut p = ParamVector::zeros();
        p[index::MASS] = m;
        p.fixed_rows_mut::<3>(index::FIRST_MOMENT)
            .copy_from(&(c * m));
        let v = [
            io[(0, 0)],
            io[(0, 1)],
            io[(0, 2)],
            io[(1, 1)],
            io[(1, 2)],
            io[(2, 2)],
        ];
        for (k, x) in v.iter().enumerate() {
            p[index::INERTIA + k] = *x;
        }
        p.fixed_rows_mut::<3>(index::FORCE_BIAS)
            .copy_from(&self.force_bias_n);
        p.fixed_rows_mut::<3>(index::TORQUE_BIAS)
            .copy_from(&self.torque_bias_nm);
        p
    }

    /// The payload of a parameter vector. A mass at or below `1e-9` kg gives a zero centre of
    /// mass (the first moment cannot be divided).
    pub fn from_vector(p: &ParamVector) -> Self {
        let m = p[index::MASS];
        let mc = Vector3::new(p[1], p[2], p[3]);
        let c = if m > 1e-9 { mc / m } else { Vector3::zeros() };
        let v = |k: usize| p[index::INERTIA + k];
        let io = Matrix3::new(v(0), v(1), v(2), v(1), v(3), v(4), v(2), v(4), v(5));
        let ic = io - (Matrix3::identity() * c.dot(&c) - c * c.transpose()) * m;
        Self {
            mass_kg: m,
            com_sensor_m: c,
            inertia_com_sensor: ic,
            force_bias_n: Vector3::new(p[10], p[11], p[12]),
            torque_bias_nm: Vector3::new(p[13], p[14], p[15]),
        }
    }

    /// The wrench the sensor reads for sample `s`'s kinematics (its wrench fields ignored).
    pub fn predict(&self, s: &PayloadSample) -> Vector6<f64> {
        regressor(s) * self.to_vector()
    }

    /// Mass positive and the inertia about the centre of mass positive semi-definite with
    /// the triangle inequalities (a real rigid body), within `tol` kg·m².
    pub fn is_physical(&self, tol: f64) -> bool {
        if self.mass_kg.is_nan() || self.mass_kg <= 0.0 {
            return false;
        }
        let e = self.inertia_com_sensor.symmetric_eigenvalues();
        let (a, b, c) = (e[0], e[1], e[2]);
        e.iter().all(|x| *x >= -tol) && a + b >= c - tol && a + c >= b - tol && b + c >= a - tol
    }
}

/// Why an identification could not be made.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PayloadIdError {
    /// A configuration value is out of range.
    #[error("invalid configuration `{name}` = {value}: {requirement}")]
    InvalidConfig {
        /// Field name.
        name: &'static str,
        /// Value found.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// A sample is not finite.
    #[error("sample {0} is not finite")]
    NonFinite(usize),
    /// Too few samples for the parameters.
    #[error("{rows} equations for {params} parameters")]
    TooFewSamples {
        /// Equations (6 per sample).
        rows: usize,
        /// Parameters to identify.
        params: usize,
    },
    /// The orientations do not determine the parameters (e.g. gravity in the sensor frame
    /// took only two values, leaving the centre of mass along their difference unobservable).
    #[error(
        "the poses do not determine the payload (condition number {condition:.3e} > {limit:.1e})"
    )]
    NotExcited {
        /// Condition number of the scaled normal matrix.
        condition: f64,
        /// The accepted limit.
        limit: f64,
    },
}

/// Settings of [`identify_static`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StaticIdConfig {
    /// Identify the sensor bias together with the payload (no tare needed). Default true.
    pub estimate_bias: bool,
    /// Largest accepted condition number of the column-scaled normal matrix, > 1. Default
    /// 1e8 (a near-singular pose set is refused rather than answered).
    pub max_condition: f64,
}

impl Default for StaticIdConfig {
    fn default() -> Self {
        Self {
            estimate_bias: true,
            max_condition: 1e8,
        }
    }
}

/// The result of [`identify_static`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StaticPayloadEstimate {
    /// Mass, centre of mass and bias (the inertia is not observable statically: zero).
    pub payload: PayloadParams,
    /// Standard error of the mass, kg (from the residuals, white-noise assumption).
    pub mass_std_kg: f64,
    /// Standard errors of the centre of mass, sensor axes, m.
    pub com_std_m: Vector3<f64>,
    /// RMS of the force residuals, N.
    pub residual_force_rms_n: f64,
    /// RMS of the torque residuals, N·m.
    pub residual_torque_rms_nm: f64,
    /// Condition number of the column-scaled normal matrix.
    pub condition: f64,
    /// Samples used.
    pub samples: usize,
}

/// Columns of `φ` a static identification solves for.
fn static_columns(bias: bool) -> &'static [usize] {
    const WITH: [usize; 10] = [0, 1, 2, 3, 10, 11, 12, 13, 14, 15];
    if bias {
        &WITH
    } else {
        &WITH[..4]
    }
}

/// Least-squares mass, centre of mass (and bias) from readings of the payload held still in
/// several orientations (module doc). Samples are used as given (the sample's acceleration
/// and rates are honoured if non-zero, the inertia is not identified).
pub fn identify_static(
    samples: &[PayloadSample],
    config: &StaticIdConfig,
) -> Result<StaticPayloadEstimate, PayloadIdError> {
    if !(config.max_condition.is_finite() && config.max_condition > 1.0) {
        return Err(PayloadIdError::InvalidConfig {
            name: "max_condition",
            value: config.max_condition,
            requirement: "must be finite and > 1",
        });
    }
    if let Some(i) = samples.iter().position(|s| !s.is_finite()) {
        return Err(PayloadIdError::NonFinite(i));
    }
    let cols = static_columns(config.estimate_bias);
    let k = cols.len();
    if 6 * samples.len() < k + 1 {
        return Err(PayloadIdError::TooFewSamples {
            rows: 6 * samples.len(),
            params: k,
        });
    }
    let rows: Vec<(SMatrix<f64, 6, 10>, Vector6<f64>)> = samples
        .iter()
        .map(|s| {
            let full = regressor(s);
            let mut y = SMatrix::<f64, 6, 10>::zeros();
            for (j, &c) in cols.iter().enumerate() {
                y.set_column(j, &full.column(c));
            }
            (y, s.wrench())
        })
        .collect();
    // Pass 1 unweighted; pass 2 weights force and torque rows by their residual spread.
    let mut w = [1.0, 1.0];
    let mut last = None;
    for _pass in 0..2 {
        let mut a = SMatrix::<f64, 10, 10>::zeros();
        let mut b = SVector::<f64, 10>::zeros();
        for (y, z) in &rows {
            for r in 0..6 {
                let wr = if r < 3 { w[0] } else { w[1] };
                let row = y.row(r);
                a += row.transpose() * row * (wr * wr);
                b += row.transpose() * (z[r] * wr * wr);
            }
        }
        let a = a.view((0, 0), (k, k)).into_owned();
        let b = b.rows(0, k).into_owned();
        // Column scaling (Jacobi) for the condition number and the solve.
        let d: Vec<f64> = (0..k)
            .map(|j| {
                let v = a[(j, j)];
                if v > 0.0 {
                    1.0 / v.sqrt()
                } else {
                    1.0
                }
            })
            .collect();
        let dm = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_vec(d.clone()));
        let scaled = &dm * &a * &dm;
        let svd = scaled.clone().svd(false, false);
        let smax = svd.singular_values.max();
        let smin = svd.singular_values.min();
        let condition = if smin > 0.0 {
            smax / smin
        } else {
            f64::INFINITY
        };
        if condition.is_nan() || condition > config.max_condition {
            return Err(PayloadIdError::NotExcited {
                condition,
                limit: config.max_condition,
            });
        }
        let inv = scaled.try_inverse().ok_or(PayloadIdError::NotExcited {
            condition,
            limit: config.max_condition,
        })?;
        let a_inv = &dm * inv * &dm;
        let x = &a_inv * &b;
        // Residuals.
        let (mut sf, mut st, mut nf) = (0.0, 0.0, 0usize);
        for (y, z) in &rows {
            let pred = y.columns(0, k) * &x;
            for r in 0..6 {
                let e = z[r] - pred[r];
                if r < 3 {
                    sf += e * e;
                } else {
                    st += e * e;
                }
            }
            nf += 3;
        }
        let rms_f = (sf / nf as f64).sqrt();
        let rms_t = (st / nf as f64).sqrt();
        last = Some((x, a_inv, condition, rms_f, rms_t));
        // Weights for the next pass: 1/σ of each row kind (floored so a perfect fit stays
        // well defined).
        let floor = 1e-9;
        w = [1.0 / rms_f.max(floor), 1.0 / rms_t.max(floor)];
    }
    let (x, a_inv, condition, rms_f, rms_t) = last.expect("two passes ran");
    // Covariance of the weighted solution: (AᵀWA)⁻¹ with W from the residual spread; the
    // weighted residual variance is ~1 by construction, corrected for degrees of freedom.
    let dof = (6 * samples.len()).saturating_sub(k).max(1) as f64;
    let scale = 6.0 * samples.len() as f64 / dof;
    let cov = a_inv * scale;
    let mut phi = ParamVector::zeros();
    for (j, &c) in cols.iter().enumerate() {
        phi[c] = x[j];
    }
    let payload = PayloadParams {
        inertia_com_sensor: Matrix3::zeros(),
        ..PayloadParams::from_vector(&phi)
    };
    // Delta method for c = (m c)/m: ∂c/∂m = −c/m, ∂c/∂(m c) = I/m.
    let m = payload.mass_kg;
    let c = payload.com_sensor_m;
    let mut jac = SMatrix::<f64, 3, 4>::zeros();
    if m.abs() > 1e-9 {
        jac.set_column(0, &(-c / m));
        jac.fixed_view_mut::<3, 3>(0, 1)
            .copy_from(&(Matrix3::identity() / m));
    }
    let cov4 = SMatrix::<f64, 4, 4>::from_fn(|i, j| cov[(i, j)]);
    let cov_c = jac * cov4 * jac.transpose();
    Ok(StaticPayloadEstimate {
        payload,
        mass_std_kg: cov[(0, 0)].max(0.0).sqrt(),
        com_std_m: Vector3::new(
            cov_c[(0, 0)].max(0.0).sqrt(),
            cov_c[(1, 1)].max(0.0).sqrt(),
            cov_c[(2, 2)].max(0.0).sqrt(),
        ),
        residual_force_rms_n: rms_f,
        residual_torque_rms_nm: rms_t,
        condition,
        samples: samples.len(),
    })
}

/// Settings of the [`OnlinePayloadEstimator`]. Units per field; every field validated by
/// [`OnlinePayloadParams::validate`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OnlinePayloadParams {
    /// Standard deviation of the force reading's noise after the signal filter, N (the
    /// measurement model's weight; also absorbs model error). > 0. Default 2 N.
    pub force_noise_n: f64,
    /// Standard deviation of the torque reading's noise after the filter, N·m. > 0. Default
    /// 1 N·m.
    pub torque_noise_nm: f64,
    /// Prior standard deviation of the mass, kg. > 0. Default 30 kg (the nominal mass ± a
    /// fifth of the light payload).
    pub prior_mass_std_kg: f64,
    /// Prior standard deviation of the centre of mass, each axis, m (the first moment's prior
    /// is this times the prior mass). > 0. Default 0.1 m ("several centimetres", 5.1).
    pub prior_com_std_m: f64,
    /// Prior standard deviation of each inertia element about the sensor origin, kg·m². > 0.
    /// Default 50 kg·m² (a third of the light payload's 141 kg·m²).
    pub prior_inertia_std: f64,
    /// Prior standard deviation of each force-bias component, N. > 0. Default 50 N.
    pub prior_force_bias_std_n: f64,
    /// Prior standard deviation of each torque-bias component, N·m. > 0. Default 20 N·m.
    pub prior_torque_bias_std_nm: f64,
    /// Random-walk standard deviation of the parameters per second, as a fraction of each
    /// parameter's prior standard deviation (0: the payload is constant, the estimate is the
    /// exact Bayesian posterior). Range [0, 1]. Default 0.
    pub drift_fraction_per_s: f64,
    /// Innovation gate: samples whose normalised innovation squared (6 degrees of freedom)
    /// exceeds this are skipped (a contact or a bump). > 0. Default 50 (the 6-dof chi-square
    /// 99.99 % point is 27.9).
    pub gate_chi2: f64,
    /// Identify the inertia (false: its columns are dropped and the prior kept). Default true.
    pub estimate_inertia: bool,
    /// Identify the sensor bias (false: the prior bias is kept). Default true.
    pub estimate_bias: bool,
}

impl Default for OnlinePayloadParams {
    fn default() -> Self {
        Self {
            force_noise_n: 2.0,
            torque_noise_nm: 1.0,
            prior_mass_std_kg: 30.0,
            prior_com_std_m: 0.1,
            prior_inertia_std: 50.0,
            prior_force_bias_std_n: 50.0,
            prior_torque_bias_std_nm: 20.0,
            drift_fraction_per_s: 0.0,
            gate_chi2: 50.0,
            estimate_inertia: true,
            estimate_bias: true,
        }
    }
}

fn positive(name: &'static str, value: f64) -> Result<(), PayloadIdError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(PayloadIdError::InvalidConfig {
            name,
            value,
            requirement: "must be finite and > 0",
        })
    }
}

impl OnlinePayloadParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), PayloadIdError> {
        positive("force_noise_n", self.force_noise_n)?;
        positive("torque_noise_nm", self.torque_noise_nm)?;
        positive("prior_mass_std_kg", self.prior_mass_std_kg)?;
        positive("prior_com_std_m", self.prior_com_std_m)?;
        positive("prior_inertia_std", self.prior_inertia_std)?;
        positive("prior_force_bias_std_n", self.prior_force_bias_std_n)?;
        positive("prior_torque_bias_std_nm", self.prior_torque_bias_std_nm)?;
        positive("gate_chi2", self.gate_chi2)?;
        if !(0.0..=1.0).contains(&self.drift_fraction_per_s) {
            return Err(PayloadIdError::InvalidConfig {
                name: "drift_fraction_per_s",
                value: self.drift_fraction_per_s,
                requirement: "must be in [0, 1]",
            });
        }
        Ok(())
    }

    /// Prior standard deviations of the 16 parameters for a nominal mass `mass_kg`.
    fn prior_std(&self, mass_kg: f64) -> ParamVector {
        let mut s = ParamVector::zeros();
        s[index::MASS] = self.prior_mass_std_kg;
        let mc = self.prior_com_std_m * (mass_kg.abs() + self.prior_mass_std_kg);
        for k in 0..3 {
            s[index::FIRST_MOMENT + k] = mc;
            s[index::FORCE_BIAS + k] = self.prior_force_bias_std_n;
            s[index::TORQUE_BIAS + k] = self.prior_torque_bias_std_nm;
        }
        for k in 0..6 {
            s[index::INERTIA + k] = self.prior_inertia_std;
        }
        s
    }
}

/// The state of the online estimate (all `Copy`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OnlineEstimate {
    /// The current estimate.
    pub payload: PayloadParams,
    /// Posterior standard deviation of the mass, kg.
    pub mass_std_kg: f64,
    /// Posterior standard deviations of the centre of mass (delta method), sensor axes, m.
    pub com_std_m: Vector3<f64>,
    /// Posterior over prior standard deviation of each parameter (1: nothing learnt about
    /// it; small: identified). See [`index`].
    pub std_ratio: ParamVector,
    /// Samples used so far.
    pub used: u64,
    /// Samples skipped by the innovation gate so far.
    pub gated: u64,
}

/// Recursive least squares of the payload parameters (module doc). `update` allocates
/// nothing and never panics; a non-finite sample is ignored (counted neither used nor
/// gated).
#[derive(Clone, Debug)]
pub struct OnlinePayloadEstimator {
    params: OnlinePayloadParams,
    theta: ParamVector,
    p: ParamCovariance,
    prior_std: ParamVector,
    /// Columns that are estimated (others keep their prior).
    active: [bool; N_PARAMS],
    used: u64,
    gated: u64,
}

impl OnlinePayloadEstimator {
    /// An estimator started at `prior` (e.g. the nominal payload, no bias) with the prior
    /// uncertainty of `params`.
    pub fn new(params: OnlinePayloadParams, prior: &PayloadParams) -> Result<Self, PayloadIdError> {
        params.validate()?;
        let theta = prior.to_vector();
        if !theta.iter().all(|x| x.is_finite()) {
            return Err(PayloadIdError::InvalidConfig {
                name: "prior",
                value: f64::NAN,
                requirement: "must be finite",
            });
        }
        let prior_std = params.prior_std(prior.mass_kg);
        let mut active = [true; N_PARAMS];
        for k in 0..6 {
            active[index::INERTIA + k] = params.estimate_inertia;
            active[index::FORCE_BIAS + k] = params.estimate_bias;
        }
        let mut p = ParamCovariance::zeros();
        for i in 0..N_PARAMS {
            p[(i, i)] = if active[i] { prior_std[i].powi(2) } else { 0.0 };
        }
        Ok(Self {
            params,
            theta,
            p,
            prior_std,
            active,
            used: 0,
            gated: 0,
        })
    }

    /// The settings.
    pub fn params(&self) -> &OnlinePayloadParams {
        &self.params
    }

    /// The parameter vector and its covariance.
    pub fn state(&self) -> (&ParamVector, &ParamCovariance) {
        (&self.theta, &self.p)
    }

    /// Feeds one sample taken `dt` seconds after the previous one (the random walk's time
    /// step). Returns whether the sample was used (false: gated or not finite).
    pub fn update(&mut self, s: &PayloadSample, dt: f64) -> bool {
        if !(s.is_finite() && dt.is_finite() && dt >= 0.0) {
            return false;
        }
        // Random walk of the parameters.
        let q = self.params.drift_fraction_per_s;
        if q > 0.0 {
            for i in 0..N_PARAMS {
                if self.active[i] {
                    self.p[(i, i)] += (q * self.prior_std[i]).powi(2) * dt;
                }
            }
        }
        // Columns that are not estimated have zero prior variance: their gain is zero and
        // they keep their prior values in the prediction.
        let y = regressor(s);
        // Whitening: rows divided by their noise.
        let (sf, st) = (self.params.force_noise_n, self.params.torque_noise_nm);
        let wts = Vector6::new(1.0 / sf, 1.0 / sf, 1.0 / sf, 1.0 / st, 1.0 / st, 1.0 / st);
        let z = s.wrench().component_mul(&wts);
        let mut yw = y;
        for r in 0..6 {
            let mut row = yw.row_mut(r);
            row *= wts[r];
        }
        let innov = z - yw * self.theta;
        let pyt: SMatrix<f64, N_PARAMS, 6> = self.p * yw.transpose();
        let smat: Matrix6<f64> = yw * pyt + Matrix6::identity();
        let Some(chol) = smat.cholesky() else {
            return false;
        };
        let nis = innov.dot(&chol.solve(&innov));
        if nis.is_nan() || nis > self.params.gate_chi2 {
            self.gated += 1;
            return false;
        }
        let k: SMatrix<f64, N_PARAMS, 6> = chol.solve(&pyt.transpose()).transpose();
        let theta = self.theta + k * innov;
        // Joseph form keeps P symmetric positive semi-definite.
        let ikh = ParamCovariance::identity() - k * yw;
        let p = ikh * self.p * ikh.transpose() + k * k.transpose();
        if !(theta.iter().all(|x| x.is_finite()) && p.iter().all(|x| x.is_finite())) {
            return false;
        }
        self.theta = theta;
        self.p = (p + p.transpose()) * 0.5;
        self.used += 1;
        true
    }

    /// The current estimate with its uncertainty.
    pub fn estimate(&self) -> OnlineEstimate {
        let payload = PayloadParams::from_vector(&self.theta);
        let m = payload.mass_kg;
        let c = payload.com_sensor_m;
        let mut jac = SMatrix::<f64, 3, 4>::zeros();
        if m.abs() > 1e-9 {
            jac.set_column(0, &(-c / m));
            jac.fixed_view_mut::<3, 3>(0, 1)
                .copy_from(&(Matrix3::identity() / m));
        }
        let cov4 = SMatrix::<f64, 4, 4>::from_fn(|i, j| self.p[(i, j)]);
        let cov_c = jac * cov4 * jac.transpose();
        let mut ratio = ParamVector::zeros();
        for i in 0..N_PARAMS {
            ratio[i] = if self.active[i] && self.prior_std[i] > 0.0 {
                self.p[(i, i)].max(0.0).sqrt() / self.prior_std[i]
            } else {
                1.0
            };
        }
        OnlineEstimate {
            payload,
            mass_std_kg: self.p[(0, 0)].max(0.0).sqrt(),
            com_std_m: Vector3::new(
                cov_c[(0, 0)].max(0.0).sqrt(),
                cov_c[(1, 1)].max(0.0).sqrt(),
                cov_c[(2, 2)].max(0.0).sqrt(),
            ),
            std_ratio: ratio,
            used: self.used,
            gated: self.gated,
        }
    }
}

/// Settings of the [`PayloadSignalFilter`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SignalFilterParams {
    /// Natural frequency of the critically damped second-order state-variable filter, Hz.
    /// (0, 100]. Default 2 Hz: below the compliant gripper's 9 Hz mode (Table 15) and above
    /// the operator's motions.
    pub cutoff_hz: f64,
    /// Time after a reset during which no sample is returned (the filter's start transient),
    /// s. ≥ 0. Default 2 s (25 time constants 1/ωn at 2 Hz).
    pub settle_s: f64,
}

impl Default for SignalFilterParams {
    fn default() -> Self {
        Self {
            cutoff_hz: 2.0,
            settle_s: 2.0,
        }
    }
}

/// One channel of a critically damped second-order state-variable filter: `y` low-passed,
/// `yd` its derivative.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Svf3 {
    y: Vector3<f64>,
    yd: Vector3<f64>,
}

impl Svf3 {
    fn reset(&mut self, u: &Vector3<f64>) {
        self.y = *u;
        self.yd = Vector3::zeros();
    }

    fn step(&mut self, u: &Vector3<f64>, wn: f64, dt: f64) {
        // ÿ = ωn²(u − y) − 2ωn ẏ, semi-implicit Euler (stable for ωn·dt < 1).
        let ydd = (u - self.y) * (wn * wn) - self.yd * (2.0 * wn);
        self.yd += ydd * dt;
        self.y += self.yd * dt;
    }
}

/// Turns raw readings into [`PayloadSample`]s (module doc): low-passes the wrench, the
/// apparent gravity and the sensor's twist with one state-variable filter each and takes the
/// accelerations from the filter's derivative states. Allocation-free.
#[derive(Clone, Copy, Debug)]
pub struct PayloadSignalFilter {
    params: SignalFilterParams,
    force: Svf3,
    torque: Svf3,
    gravity: Svf3,
    lin_vel: Svf3,
    ang_vel: Svf3,
    elapsed: f64,
    started: bool,
}

impl PayloadSignalFilter {
    /// A filter; the first reading initialises it.
    pub fn new(params: SignalFilterParams) -> Result<Self, PayloadIdError> {
        if !(params.cutoff_hz.is_finite() && params.cutoff_hz > 0.0 && params.cutoff_hz <= 100.0) {
            return Err(PayloadIdError::InvalidConfig {
                name: "cutoff_hz",
                value: params.cutoff_hz,
                requirement: "must be in (0, 100]",
            });
        }
        if !(params.settle_s.is_finite() && params.settle_s >= 0.0) {
            return Err(PayloadIdError::InvalidConfig {
                name: "settle_s",
                value: params.settle_s,
                requirement: "must be finite and >= 0",
            });
        }
        Ok(Self {
            params,
            force: Svf3::default(),
            torque: Svf3::default(),
            gravity: Svf3::default(),
            lin_vel: Svf3::default(),
            ang_vel: Svf3::default(),
            elapsed: 0.0,
            started: false,
        })
    }

    /// Restart (the next reading initialises the filter).
    pub fn reset(&mut self) {
        self.started = false;
        self.elapsed = 0.0;
    }

    /// Filters one reading taken `dt` s after the previous: the sensor wrench (sensor axes,
    /// N and N·m about the sensor origin), the apparent gravity (base axes, m/s²), the
    /// sensor's orientation `rot_base_sensor` (sensor axes → base axes) and its twist in
    /// base axes (`lin_vel_base` of the sensor origin, m/s; `ang_vel_base`, rad/s; e.g. the
    /// base Jacobian times q̇). Returns the filtered sample once the filter has settled,
    /// `None` before or when an input is not finite (the filter state is then untouched).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        force_sensor_n: &Vector3<f64>,
        torque_sensor_nm: &Vector3<f64>,
        gravity_base: &Vector3<f64>,
        rot_base_sensor: &Rotation3<f64>,
        lin_vel_base: &Vector3<f64>,
        ang_vel_base: &Vector3<f64>,
        dt: f64,
    ) -> Option<PayloadSample> {
        let finite = |v: &Vector3<f64>| v.iter().all(|x| x.is_finite());
        if !(finite(force_sensor_n)
            && finite(torque_sensor_nm)
            && finite(gravity_base)
            && finite(lin_vel_base)
            && finite(ang_vel_base)
            && rot_base_sensor.matrix().iter().all(|x| x.is_finite())
            && dt.is_finite()
            && dt > 0.0)
        {
            return None;
        }
        let rt = rot_base_sensor.inverse();
        let g_s = rt * gravity_base;
        if !self.started {
            self.force.reset(force_sensor_n);
            self.torque.reset(torque_sensor_nm);
            self.gravity.reset(&g_s);
            self.lin_vel.reset(lin_vel_base);
            self.ang_vel.reset(ang_vel_base);
            self.started = true;
            self.elapsed = 0.0;
            return None;
        }
        let wn = 2.0 * std::f64::consts::PI * self.params.cutoff_hz;
        // Sub-step so that ωn·h stays small whatever the sample period.
        let n = ((wn * dt / 0.2).ceil() as usize).clamp(1, 1000);
        let h = dt / n as f64;
        for _ in 0..n {
            self.force.step(force_sensor_n, wn, h);
            self.torque.step(torque_sensor_nm, wn, h);
            self.gravity.step(&g_s, wn, h);
            self.lin_vel.step(lin_vel_base, wn, h);
            self.ang_vel.step(ang_vel_base, wn, h);
        }
        self.elapsed += dt;
        if self.elapsed < self.params.settle_s {
            return None;
        }
        Some(PayloadSample {
            force_sensor_n: self.force.y,
            torque_sensor_nm: self.torque.y,
            gravity_sensor: self.gravity.y,
            accel_sensor: rt * self.lin_vel.yd,
            omega_sensor: rt * self.ang_vel.y,
            alpha_sensor: rt * self.ang_vel.yd,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, StandardNormal};

    fn light() -> PayloadParams {
        // A payload like the light one (Table 22), a few centimetres off, with a sensor bias.
        PayloadParams {
            mass_kg: 171.6,
            com_sensor_m: Vector3::new(0.031, 0.2967, -0.022),
            inertia_com_sensor: Matrix3::new(130.0, 1.5, -0.8, 1.5, 128.0, 2.0, -0.8, 2.0, 5.7),
            force_bias_n: Vector3::new(12.0, -7.0, 20.0),
            torque_bias_nm: Vector3::new(-3.0, 1.5, 4.0),
        }
    }

    fn rand_vec(rng: &mut ChaCha8Rng, s: f64) -> Vector3<f64> {
        Vector3::new(
            rng.gen_range(-s..s),
            rng.gen_range(-s..s),
            rng.gen_range(-s..s),
        )
    }

    /// The reading by direct Newton-Euler about the centre of mass (independent of the
    /// regressor's derivation).
    fn newton_euler(p: &PayloadParams, s: &PayloadSample) -> Vector6<f64> {
        let c = p.com_sensor_m;
        let (w, al) = (s.omega_sensor, s.alpha_sensor);
        let a_c = s.accel_sensor + al.cross(&c) + w.cross(&w.cross(&c));
        let f_grav_inertial = (s.gravity_sensor - a_c) * p.mass_kg;
        let i = p.inertia_com_sensor;
        let t = c.cross(&f_grav_inertial) - (i * al + w.cross(&(i * w)));
        let f = f_grav_inertial + p.force_bias_n;
        let t = t + p.torque_bias_nm;
        Vector6::new(f.x, f.y, f.z, t.x, t.y, t.z)
    }

    fn random_sample(rng: &mut ChaCha8Rng, p: &PayloadParams, dynamic: bool) -> PayloadSample {
        let rot = Rotation3::from_scaled_axis(rand_vec(rng, 3.0));
        let mut s = PayloadSample {
            gravity_sensor: rot * Vector3::new(0.0, 0.0, -9.81),
            ..PayloadSample::default()
        };
        if dynamic {
            s.accel_sensor = rand_vec(rng, 1.0);
            s.omega_sensor = rand_vec(rng, 0.6);
            s.alpha_sensor = rand_vec(rng, 1.5);
        }
        let w = newton_euler(p, &s);
        s.force_sensor_n = w.fixed_rows::<3>(0).into_owned();
        s.torque_sensor_nm = w.fixed_rows::<3>(3).into_owned();
        s
    }

    fn add_noise(rng: &mut ChaCha8Rng, s: &mut PayloadSample, sf: f64, st: f64) {
        let mut n = || -> f64 { StandardNormal.sample(rng) };
        s.force_sensor_n += Vector3::new(n(), n(), n()) * sf;
        s.torque_sensor_nm += Vector3::new(n(), n(), n()) * st;
    }

    #[test]
    fn regressor_matches_newton_euler() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let p = light();
        for _ in 0..50 {
            let s = random_sample(&mut rng, &p, true);
            let d = p.predict(&s) - s.wrench();
            assert!(d.norm() < 1e-9 * s.wrench().norm(), "{d}");
        }
        // The vector round trip keeps every field.
        let back = PayloadParams::from_vector(&p.to_vector());
        assert!((back.mass_kg - p.mass_kg).abs() < 1e-12);
        assert!((back.com_sensor_m - p.com_sensor_m).norm() < 1e-12);
        assert!((back.inertia_com_sensor - p.inertia_com_sensor).norm() < 1e-9);
        assert!(p.is_physical(1e-9));
        let mut bad = p;
        bad.inertia_com_sensor[(2, 2)] = -1.0;
        assert!(!bad.is_physical(1e-9));
    }

    /// Readings of `p` held still in `n` orientations (wrist-like rotations), `per` samples
    /// each, with noise.
    fn static_set(
        p: &PayloadParams,
        rots: &[Rotation3<f64>],
        per: usize,
        noise: (f64, f64),
        seed: u64,
    ) -> Vec<PayloadSample> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut out = Vec::new();
        for r in rots {
            for _ in 0..per {
                let mut s = PayloadSample {
                    gravity_sensor: r.inverse() * Vector3::new(0.0, 0.0, -9.81),
                    ..PayloadSample::default()
                };
                let w = newton_euler(p, &s);
                s.force_sensor_n = w.fixed_rows::<3>(0).into_owned();
                s.torque_sensor_nm = w.fixed_rows::<3>(3).into_owned();
                add_noise(&mut rng, &mut s, noise.0, noise.1);
                out.push(s);
            }
        }
        out
    }

    fn four_poses() -> Vec<Rotation3<f64>> {
        vec![
            Rotation3::identity(),
            Rotation3::from_euler_angles(0.0, 0.0, 1.2),
            Rotation3::from_euler_angles(0.9, 0.0, 0.0),
            Rotation3::from_euler_angles(0.0, -1.0, 2.4),
        ]
    }

    #[test]
    fn static_recovers_mass_com_and_bias_exactly() {
        let p = light();
        let set = static_set(&p, &four_poses(), 1, (0.0, 0.0), 1);
        let e = identify_static(&set, &StaticIdConfig::default()).unwrap();
        assert!(
            (e.payload.mass_kg - p.mass_kg).abs() < 1e-8,
            "{}",
            e.payload.mass_kg
        );
        assert!((e.payload.com_sensor_m - p.com_sensor_m).norm() < 1e-9);
        assert!((e.payload.force_bias_n - p.force_bias_n).norm() < 1e-7);
        assert!((e.payload.torque_bias_nm - p.torque_bias_nm).norm() < 1e-7);
        assert!(e.residual_force_rms_n < 1e-8 && e.residual_torque_rms_nm < 1e-8);
        // Without the bias columns the bias leaks into the answer.
        let nb = identify_static(
            &set,
            &StaticIdConfig {
                estimate_bias: false,
                ..StaticIdConfig::default()
            },
        )
        .unwrap();
        assert!((nb.payload.com_sensor_m - p.com_sensor_m).norm() > 1e-3);
    }

    #[test]
    fn static_with_noise_is_within_its_reported_uncertainty() {
        let p = light();
        let mut worst_m: f64 = 0.0;
        let mut worst_c: f64 = 0.0;
        for seed in 0..20 {
            let set = static_set(&p, &four_poses(), 200, (2.0, 1.0), seed);
            let e = identify_static(&set, &StaticIdConfig::default()).unwrap();
            let dm = (e.payload.mass_kg - p.mass_kg) / e.mass_std_kg;
            let dc = (e.payload.com_sensor_m - p.com_sensor_m).component_div(&e.com_std_m);
            worst_m = worst_m.max(dm.abs());
            worst_c = worst_c.max(dc.amax());
            // The residual spread finds the noise levels.
            assert!(
                (e.residual_force_rms_n - 2.0).abs() < 0.2,
                "{}",
                e.residual_force_rms_n
            );
            assert!((e.residual_torque_rms_nm - 1.0).abs() < 0.1);
            assert!(e.mass_std_kg < 0.05 && e.com_std_m.amax() < 5e-4);
        }
        // 20 trials × 4 quantities within 4.5 standard errors.
        assert!(worst_m < 4.5 && worst_c < 4.5, "{worst_m} {worst_c}");
    }

    #[test]
    fn static_refuses_poses_that_do_not_determine_the_payload() {
        let p = light();
        let two = vec![
            Rotation3::identity(),
            Rotation3::from_euler_angles(0.0, 0.0, 1.2),
        ];
        let set = static_set(&p, &two, 10, (0.0, 0.0), 1);
        match identify_static(&set, &StaticIdConfig::default()) {
            Err(PayloadIdError::NotExcited { condition, .. }) => assert!(condition > 1e8),
            other => panic!("expected NotExcited, got {other:?}"),
        }
        assert!(matches!(
            identify_static(&set[..1], &StaticIdConfig::default()),
            Err(PayloadIdError::TooFewSamples { .. })
        ));
        let mut bad = set.clone();
        bad[3].force_sensor_n.x = f64::NAN;
        assert_eq!(
            identify_static(&bad, &StaticIdConfig::default()),
            Err(PayloadIdError::NonFinite(3))
        );
        assert!(identify_static(
            &set,
            &StaticIdConfig {
                max_condition: 0.5,
                ..StaticIdConfig::default()
            }
        )
        .is_err());
    }

    fn nominal() -> PayloadParams {
        PayloadParams::new(
            156.0,
            Vector3::new(0.0, 0.2667, 0.0),
            Matrix3::from_diagonal(&Vector3::new(130.0, 130.0, 0.7)),
        )
    }

    #[test]
    fn online_equals_the_batch_posterior() {
        // With no drift the recursive estimate is the regularised batch solution
        // θ = (P0⁻¹ + YᵀWY)⁻¹ (P0⁻¹ θ0 + YᵀW z).
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let truth = light();
        let params = OnlinePayloadParams {
            gate_chi2: 1e12,
            ..OnlinePayloadParams::default()
        };
        let prior = nominal();
        let mut est = OnlinePayloadEstimator::new(params, &prior).unwrap();
        let theta0 = prior.to_vector();
        let s0 = params.prior_std(prior.mass_kg);
        let mut info = ParamCovariance::from_diagonal(&s0.map(|s| 1.0 / (s * s)));
        let mut rhs = info * theta0;
        let wts = Vector6::new(0.5, 0.5, 0.5, 1.0, 1.0, 1.0);
        for _ in 0..300 {
            let mut s = random_sample(&mut rng, &truth, true);
            add_noise(&mut rng, &mut s, 2.0, 1.0);
            assert!(est.update(&s, 1e-3));
            let y = regressor(&s);
            let w2 = Matrix6::from_diagonal(&wts.component_mul(&wts));
            info += y.transpose() * w2 * y;
            rhs += y.transpose() * w2 * s.wrench();
        }
        let batch = info.cholesky().unwrap().solve(&rhs);
        let (theta, p) = est.state();
        let rel = (theta - batch).norm() / batch.norm();
        assert!(rel < 1e-8, "{rel}");
        let pinv = info.try_inverse().unwrap();
        assert!((p - pinv).norm() < 1e-8 * pinv.norm());
    }

    #[test]
    fn online_identifies_what_the_motion_excites() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let truth = PayloadParams {
            force_bias_n: Vector3::zeros(),
            torque_bias_nm: Vector3::zeros(),
            ..light()
        };
        let mut est =
            OnlinePayloadEstimator::new(OnlinePayloadParams::default(), &nominal()).unwrap();
        // Static orientations only: mass and COM are learnt, the inertia is not.
        for _ in 0..2000 {
            let mut s = random_sample(&mut rng, &truth, false);
            add_noise(&mut rng, &mut s, 2.0, 1.0);
            est.update(&s, 1e-3);
        }
        let e = est.estimate();
        assert!((e.payload.mass_kg - truth.mass_kg).abs() < 0.01 * truth.mass_kg);
        assert!((e.payload.com_sensor_m - truth.com_sensor_m).norm() < 2e-3);
        for k in 0..6 {
            assert!(e.std_ratio[index::INERTIA + k] > 0.99, "{}", e.std_ratio);
        }
        assert!(e.std_ratio[index::MASS] < 0.01);
        // Now with rotations: the inertia is identified too.
        for _ in 0..4000 {
            let mut s = random_sample(&mut rng, &truth, true);
            add_noise(&mut rng, &mut s, 2.0, 1.0);
            est.update(&s, 1e-3);
        }
        let e = est.estimate();
        let di = (e.payload.inertia_com_sensor - truth.inertia_com_sensor).amax();
        assert!(di < 0.5, "{di}");
        assert!(e.mass_std_kg < 0.1 && e.com_std_m.amax() < 1e-3);
        assert_eq!(e.gated, 0);
    }

    #[test]
    fn online_gates_a_contact_and_keeps_inactive_columns() {
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let truth = light();
        let params = OnlinePayloadParams {
            estimate_inertia: false,
            ..OnlinePayloadParams::default()
        };
        let mut est = OnlinePayloadEstimator::new(params, &nominal()).unwrap();
        for _ in 0..1000 {
            let mut s = random_sample(&mut rng, &truth, true);
            add_noise(&mut rng, &mut s, 2.0, 1.0);
            est.update(&s, 1e-3);
        }
        let before = est.estimate();
        // The inertia columns were not estimated: the prior stays (about the sensor origin).
        let io_prior = nominal().to_vector();
        let (theta, _) = est.state();
        for k in 0..6 {
            assert_eq!(theta[index::INERTIA + k], io_prior[index::INERTIA + k]);
        }
        let mut bump = random_sample(&mut rng, &truth, false);
        bump.force_sensor_n.z += 2000.0;
        assert!(!est.update(&bump, 1e-3));
        let after = est.estimate();
        assert_eq!(after.gated, before.gated + 1);
        assert_eq!(after.payload, before.payload);
        // Non-finite input: ignored, not counted.
        bump.torque_sensor_nm.y = f64::INFINITY;
        assert!(!est.update(&bump, 1e-3));
        assert_eq!(est.estimate().gated, after.gated);
        assert!(OnlinePayloadEstimator::new(
            OnlinePayloadParams {
                force_noise_n: 0.0,
                ..OnlinePayloadParams::default()
            },
            &nominal()
        )
        .is_err());
    }

    #[test]
    fn signal_filter_gives_the_derivatives_of_a_smooth_motion() {
        let mut f = PayloadSignalFilter::new(SignalFilterParams::default()).unwrap();
        let dt = 1e-3;
        // A constant linear acceleration and a constant angular acceleration about base z,
        // the sensor frame turned by 90° about x.
        let rot = Rotation3::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        let (acc, alpha) = (Vector3::new(0.3, -0.2, 0.1), Vector3::new(0.0, 0.0, 0.05));
        let g = Vector3::new(0.0, 0.0, -9.81);
        let mut last = None;
        for k in 0..6000 {
            let t = k as f64 * dt;
            let out = f.update(
                &Vector3::new(1.0, 2.0, 3.0),
                &Vector3::new(-1.0, 0.0, 0.5),
                &g,
                &rot,
                &(acc * t),
                &(alpha * t),
                dt,
            );
            assert_eq!(out.is_some(), t >= 2.0 + 0.5 * dt, "{t}");
            last = out.or(last);
        }
        let s = last.unwrap();
        let rt = rot.inverse();
        assert!(
            (s.accel_sensor - rt * acc).norm() < 1e-6,
            "{}",
            s.accel_sensor
        );
        assert!((s.alpha_sensor - rt * alpha).norm() < 1e-6);
        assert!((s.gravity_sensor - rt * g).norm() < 1e-9);
        assert!((s.force_sensor_n - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-9);
        // The filtered angular velocity lags the ramp by 2/ωn (within one sample).
        let lag = 2.0 / (2.0 * std::f64::consts::PI * 2.0);
        let w_expect = rt * (alpha * (5.999 - lag));
        assert!((s.omega_sensor - w_expect).norm() < alpha.norm() * dt);
        // Non-finite input: None, state kept.
        assert!(f
            .update(
                &Vector3::new(f64::NAN, 0.0, 0.0),
                &Vector3::zeros(),
                &g,
                &rot,
                &Vector3::zeros(),
                &Vector3::zeros(),
                dt
            )
            .is_none());
        assert!(PayloadSignalFilter::new(SignalFilterParams {
            cutoff_hz: 0.0,
            ..SignalFilterParams::default()
        })
        .is_err());
    }
}
