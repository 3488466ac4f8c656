//! Fit of eq. (2.19) (heavy-lift joints 4-6) for `α1..α4` with `C` fixed (3.2.2, Table 2).
//!
//! Bounds are box bounds handled by the engine's active set (see `engine.rs`). Start points:
//! the previous fit (clamped into the bounds) and two linear least-squares starts — eq. 2.19
//! is linear in `(α2, α3, α4)` once `α1` is fixed, so with `α1` = the previous value and with
//! `α1 = 0` the best `(α2, α3, α4)` is solved directly; the cheapest of the three starts LM.

use heavylift_model::friction::{MotorTorqueFriction, MotorTorqueFrictionPerSign};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::engine::ParamModel;
use super::{
    check_points, check_velocity_spread, drive, relative_spread, rms, select, weights, FitConfig,
    FitOutcome, FitReport, PerSign, Refusal, SignSelection, Spec,
};
use crate::{IdentifyError, Sample};

/// Configuration of an eq. (2.19) fit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorTorqueFitConfig {
    /// Shared settings. Default [`FitConfig::default`].
    pub fit: FitConfig,
    /// Lower bounds of `[α1, α2, α3, α4]` (s/rad, in·lbf, –, 1/in·lbf). `α1, α2 ≥ 0`
    /// required. Default `[0, 0, 0, −1e-3]`.
    pub lower: [f64; 4],
    /// Upper bounds of `[α1, α2, α3, α4]`. Default `[1e3, 1e5, 10, 1e-3]` (generous physical
    /// envelopes around Table 24's `[10, 150..500, 0.187, −1e-6]`).
    pub upper: [f64; 4],
    /// Parameters held at the previous law's value (e.g. `α3, α4` when the recorded motor
    /// torque does not vary). Default all false.
    pub fixed: [bool; 4],
}

impl Default for MotorTorqueFitConfig {
    fn default() -> Self {
        Self {
            fit: FitConfig::default(),
            lower: [0.0, 0.0, 0.0, -1e-3],
            upper: [1e3, 1e5, 10.0, 1e-3],
            fixed: [false; 4],
        }
    }
}

impl MotorTorqueFitConfig {
    /// Check the documented ranges.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        self.fit.validate()?;
        const NAMES: [&str; 4] = [
            "lower.alpha1",
            "lower.alpha2",
            "lower.alpha3",
            "lower.alpha4",
        ];
        for k in 0..4 {
            let (lo, hi) = (self.lower[k], self.upper[k]);
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(IdentifyError::InvalidConfig {
                    name: NAMES[k],
                    value: lo,
                    requirement: "bounds must be finite with lower <= upper",
                });
            }
        }
        for k in 0..2 {
            if self.lower[k] < 0.0 {
                return Err(IdentifyError::InvalidConfig {
                    name: NAMES[k],
                    value: self.lower[k],
                    requirement: "alpha1 and alpha2 must be bounded below by >= 0",
                });
            }
        }
        Ok(())
    }
}

struct Model219 {
    c: f64,
}

impl ParamModel for Model219 {
    fn n_params(&self) -> usize {
        4
    }

    fn eval(&self, p: &[f64], s: &Sample, grad: &mut [f64]) -> f64 {
        let law = MotorTorqueFriction {
            alpha1: p[0],
            alpha2: p[1],
            alpha3: p[2],
            alpha4: p[3],
            c: self.c,
        };
        grad.copy_from_slice(&law.magnitude_gradient(s.qd, s.tau_motor));
        law.magnitude_unclamped(s.qd, s.tau_motor)
    }
}

/// Linear least squares for the free ones of `(α2, α3, α4)` at a given `α1`.
fn linear_start(
    samples: &[Sample],
    w: &[f64],
    alpha1: f64,
    base: [f64; 4],
    fixed: &[bool; 4],
    c: f64,
    scales: &[f64; 4],
) -> Option<Vec<f64>> {
    let free: Vec<usize> = (1..4).filter(|&k| !fixed[k]).collect();
    if free.is_empty() {
        return None;
    }
    let m = samples.len();
    let mut a = DMatrix::zeros(m, free.len());
    let mut b = DVector::zeros(m);
    for (i, (s, wi)) in samples.iter().zip(w).enumerate() {
        let x = c * s.tau_motor;
        let g = (1.0 + alpha1 * s.qd.abs()) / c;
        let cols = [g, g * x.abs(), g * x * x];
        let mut rhs = s.estimate;
        for k in 1..4 {
            if fixed[k] {
                rhs -= cols[k - 1] * base[k];
            }
        }
        b[i] = wi * rhs;
        for (j, &k) in free.iter().enumerate() {
            a[(i, j)] = wi * cols[k - 1] * scales[k];
        }
    }
    let sol = a.svd(true, true).solve(&b, 1e-12).ok()?;
    let mut out = base.to_vec();
    out[0] = alpha1;
    for (j, &k) in free.iter().enumerate() {
        out[k] = sol[j] * scales[k];
    }
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Fit eq. (2.19) to `samples` of the selected velocity sign, starting from `previous` (whose
/// `C` is kept). Refusals keep `previous`.
///
/// Excitation tests (each skipped when the parameters it concerns are fixed): enough points,
/// non-zero estimates, speed spread (α1), motor-torque spread (α3, α4), `cond(JᵀJ)`.
pub fn fit_motor_torque(
    samples: &[Sample],
    previous: &MotorTorqueFriction,
    sign: SignSelection,
    config: &MotorTorqueFitConfig,
) -> Result<FitOutcome<MotorTorqueFriction>, IdentifyError> {
    config.validate()?;
    previous.validate()?;
    Ok(match fit_inner(samples, previous, sign, config) {
        Ok(report) => FitOutcome::Fitted(report),
        Err(refusal) => refusal.into_outcome(*previous),
    })
}

fn fit_inner(
    samples: &[Sample],
    previous: &MotorTorqueFriction,
    sign: SignSelection,
    config: &MotorTorqueFitConfig,
) -> Result<FitReport<MotorTorqueFriction>, Refusal> {
    let what = match sign {
        SignSelection::Both => "eq. 2.19",
        SignSelection::Positive => "eq. 2.19 (q̇ > 0)",
        SignSelection::Negative => "eq. 2.19 (q̇ < 0)",
    };
    let data = select(samples, sign)?;
    let n_free = config.fixed.iter().filter(|f| !**f).count();
    check_points(&data, n_free, &config.fit, what)?;
    if !config.fixed[0] {
        check_velocity_spread(&data, &config.fit, what)?;
    }
    if !(config.fixed[2] && config.fixed[3]) {
        let spread = relative_spread(data.iter().map(|s| s.tau_motor));
        if spread < config.fit.min_torque_spread {
            return Err(Refusal::NotEnough(format!(
                "{what}: relative motor-torque spread {spread:.3} < {} (α3, α4 cannot be \
                 separated from α2; fix them or record a richer trajectory)",
                config.fit.min_torque_spread
            )));
        }
    }

    let c = previous.c;
    let v_max = data.iter().map(|s| s.qd.abs()).fold(0.0, f64::max);
    let x_max = data
        .iter()
        .map(|s| (c * s.tau_motor).abs())
        .fold(0.0, f64::max);
    let level = c * rms(data.iter().map(|s| s.estimate));
    let s1 = if v_max > 0.0 { 1.0 / v_max } else { 1.0 };
    let s3 = if x_max > 0.0 { level / x_max } else { 1.0 };
    let s4 = if x_max > 0.0 {
        level / (x_max * x_max)
    } else {
        1.0
    };
    let scales = [s1, level, s3, s4];

    let prev = previous.alphas();
    let w = weights(&data, &config.fit);
    let mut candidates = vec![prev.to_vec()];
    for a1 in [prev[0], 0.0] {
        if let Some(p) = linear_start(&data, &w, a1, prev, &config.fixed, c, &scales) {
            candidates.push(p);
        }
    }
    let model = Model219 { c };
    let (p, stats) = drive(&Spec {
        model: &model,
        samples: &data,
        candidates,
        lower: &config.lower,
        upper: &config.upper,
        fixed: &config.fixed,
        scales: &scales,
        cfg: &config.fit,
        what,
    })?;
    let law = previous.with_alphas([p[0], p[1], p[2], p[3]]);
    law.validate()
        .map_err(|e| Refusal::Solver(format!("{what}: fitted law invalid: {e}")))?;
    Ok(FitReport { law, stats })
}

/// Fit eq. (2.19) separately for positive and negative velocities, each starting from its
/// branch of `previous`.
pub fn fit_motor_torque_per_sign(
    samples: &[Sample],
    previous: &MotorTorqueFrictionPerSign,
    config: &MotorTorqueFitConfig,
) -> Result<PerSign<FitOutcome<MotorTorqueFriction>>, IdentifyError> {
    Ok(PerSign {
        positive: fit_motor_torque(samples, &previous.positive, SignSelection::Positive, config)?,
        negative: fit_motor_torque(samples, &previous.negative, SignSelection::Negative, config)?,
    })
}
