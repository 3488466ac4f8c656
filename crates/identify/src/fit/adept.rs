//! Fits of the AdeptOne friction forms (thesis 4.3.4, Appendix C).
//!
//! * (C.1)/(4.6), joint 1, per velocity sign: `|F| = a1 + a2·cos(q2 − a3) + |q̇1|·(a4 + a5·cos(q2 − a3))`
//!   — nonlinear in `a3` only. Start points: the previous branch and a linear one: with
//!   `cos(q2 − a3) = cos a3·cos q2 + sin a3·sin q2` the model is linear in
//!   `(a1, b1, b2, a4, b3, b4)` over the basis `(1, cos q2, sin q2, v, v cos q2, v sin q2)`;
//!   `a3 = atan2(b2 + v̄b4, b1 + v̄b3)` (v̄ the mean speed) and `a2, a5` are the projections of
//!   `(b1, b2)`, `(b3, b4)` on that direction. After the fit the branch is normalised to
//!   `a2 ≥ 0` (flipping `a2, a5` and shifting `a3` by π describes the same curve) and
//!   `a3 ∈ (−π, π]`. Bounds: `a1, a4 ≥ 0`.
//! * (4.7), joint 2: `|F| = a1` — linear; LM's first step is exact. Bound `a1 ≥ 0`.
//! * (4.8), joint 3, per sign: `|F| = a1 + a2·|q̇|` — linear; bounds `a1, a2 ≥ 0`.
//!
//! The linear forms go through the same engine as the nonlinear ones so that bounds,
//! refusals and statistics are identical.

use heavylift_model::friction::{
    AdeptJoint1Branch, AdeptJoint1Friction, AsymmetricCoulombViscous, CoulombFriction,
    CoulombViscous,
};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

use super::engine::ParamModel;
use super::{
    check_points, check_velocity_spread, drive, rms, select, weights, FitConfig, FitOutcome,
    FitReport, PerSign, Refusal, SignSelection, Spec,
};
use crate::error::nonneg;
use crate::{IdentifyError, Sample};

/// Configuration of the joint-1 (C.1) fit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdeptJoint1FitConfig {
    /// Shared settings. Default [`FitConfig::default`].
    pub fit: FitConfig,
    /// Least range `max q2 − min q2` of the joint-2 angle, rad; without it `a2` cannot be
    /// told from `a1` (Appendix C collected "sinusoidal tests at several angles of joint 2").
    /// Range ≥ 0. Default 0.2.
    pub min_q2_spread: f64,
}

impl Default for AdeptJoint1FitConfig {
    fn default() -> Self {
        Self {
            fit: FitConfig::default(),
            min_q2_spread: 0.2,
        }
    }
}

impl AdeptJoint1FitConfig {
    /// Check the documented ranges.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        self.fit.validate()?;
        nonneg("min_q2_spread", self.min_q2_spread)
    }
}

struct ModelC1;

fn branch(p: &[f64]) -> AdeptJoint1Branch {
    AdeptJoint1Branch {
        a1: p[0],
        a2: p[1],
        a3: p[2],
        a4: p[3],
        a5: p[4],
    }
}

impl ParamModel for ModelC1 {
    fn n_params(&self) -> usize {
        5
    }

    fn eval(&self, p: &[f64], s: &Sample, grad: &mut [f64]) -> f64 {
        let b = branch(p);
        grad.copy_from_slice(&b.magnitude_gradient(s.qd, s.q2));
        b.magnitude_unclamped(s.qd, s.q2)
    }
}

fn linear_start_c1(samples: &[Sample], w: &[f64]) -> Option<Vec<f64>> {
    let m = samples.len();
    let mut a = DMatrix::zeros(m, 6);
    let mut b = DVector::zeros(m);
    let mut v_mean = 0.0;
    for (i, (s, wi)) in samples.iter().zip(w).enumerate() {
        let v = s.qd.abs();
        v_mean += v / m as f64;
        let (sn, cs) = s.q2.sin_cos();
        for (j, x) in [1.0, cs, sn, v, v * cs, v * sn].into_iter().enumerate() {
            a[(i, j)] = wi * x;
        }
        b[i] = wi * s.estimate;
    }
    let x = a.svd(true, true).solve(&b, 1e-12).ok()?;
    let a3 = (x[2] + v_mean * x[5]).atan2(x[1] + v_mean * x[4]);
    let (s3, c3) = a3.sin_cos();
    let p = vec![x[0], x[1] * c3 + x[2] * s3, a3, x[3], x[4] * c3 + x[5] * s3];
    p.iter().all(|v| v.is_finite()).then_some(p)
}

fn normalise(mut b: AdeptJoint1Branch) -> AdeptJoint1Branch {
    if b.a2 < 0.0 {
        b.a2 = -b.a2;
        b.a5 = -b.a5;
        b.a3 += PI;
    }
    b.a3 -= 2.0 * PI * (b.a3 / (2.0 * PI)).round();
    if b.a3 <= -PI {
        b.a3 += 2.0 * PI;
    }
    b
}

fn fit_c1_sign(
    samples: &[Sample],
    previous: &AdeptJoint1Branch,
    sign: SignSelection,
    config: &AdeptJoint1FitConfig,
) -> Result<FitReport<AdeptJoint1Branch>, Refusal> {
    let what = if sign == SignSelection::Positive {
        "eq. C.1 (q̇1 > 0)"
    } else {
        "eq. C.1 (q̇1 < 0)"
    };
    let data = select(samples, sign)?;
    check_points(&data, 5, &config.fit, what)?;
    check_velocity_spread(&data, &config.fit, what)?;
    let (lo, hi) = data
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), s| {
            (l.min(s.q2), h.max(s.q2))
        });
    if hi - lo < config.min_q2_spread {
        return Err(Refusal::NotEnough(format!(
            "{what}: joint 2 angle range {:.3} rad < {} rad (a2, a5 cannot be separated \
             from a1, a4)",
            hi - lo,
            config.min_q2_spread
        )));
    }
    let level = rms(data.iter().map(|s| s.estimate));
    let v_max = data.iter().map(|s| s.qd.abs()).fold(0.0, f64::max);
    let scales = [level, level, 1.0, level / v_max, level / v_max];
    let w = weights(&data, &config.fit);
    let mut candidates = vec![vec![
        previous.a1,
        previous.a2,
        previous.a3,
        previous.a4,
        previous.a5,
    ]];
    if let Some(p) = linear_start_c1(&data, &w) {
        candidates.push(p);
    }
    let (p, stats) = drive(&Spec {
        model: &ModelC1,
        samples: &data,
        candidates,
        lower: &[0.0, -1e4, -1e4, 0.0, -1e4],
        upper: &[1e4, 1e4, 1e4, 1e4, 1e4],
        fixed: &[false; 5],
        scales: &scales,
        cfg: &config.fit,
        what,
    })?;
    let law = normalise(branch(&p));
    law.validate()
        .map_err(|e| Refusal::Solver(format!("{what}: fitted law invalid: {e}")))?;
    Ok(FitReport { law, stats })
}

/// Fit (C.1)/(4.6) for AdeptOne joint 1, separately for each velocity sign (Appendix C),
/// starting from `previous`. Samples need `q2` (joint 2 angle, rad). Each sign is refused
/// independently; a refused sign keeps its previous branch in [`PerSign::law`].
pub fn fit_adept_joint1(
    samples: &[Sample],
    previous: &AdeptJoint1Friction,
    config: &AdeptJoint1FitConfig,
) -> Result<PerSign<FitOutcome<AdeptJoint1Branch>>, IdentifyError> {
    config.validate()?;
    previous.validate()?;
    let one = |prev: &AdeptJoint1Branch, sign| match fit_c1_sign(samples, prev, sign, config) {
        Ok(r) => FitOutcome::Fitted(r),
        Err(e) => e.into_outcome(*prev),
    };
    Ok(PerSign {
        positive: one(&previous.positive, SignSelection::Positive),
        negative: one(&previous.negative, SignSelection::Negative),
    })
}

struct ModelCoulomb;

impl ParamModel for ModelCoulomb {
    fn n_params(&self) -> usize {
        1
    }

    fn eval(&self, p: &[f64], _s: &Sample, grad: &mut [f64]) -> f64 {
        grad[0] = 1.0;
        p[0]
    }
}

/// Fit the symmetric Coulomb law (4.7) (AdeptOne joint 2) to samples of both signs: the
/// least-squares `a1` is the (weighted) mean of the estimates, bounded ≥ 0.
pub fn fit_coulomb(
    samples: &[Sample],
    previous: &CoulombFriction,
    config: &FitConfig,
) -> Result<FitOutcome<CoulombFriction>, IdentifyError> {
    config.validate()?;
    previous.validate()?;
    let inner = || -> Result<FitReport<CoulombFriction>, Refusal> {
        let what = "eq. 4.7";
        let data = select(samples, SignSelection::Both)?;
        check_points(&data, 1, config, what)?;
        let level = rms(data.iter().map(|s| s.estimate));
        let mean = data.iter().map(|s| s.estimate).sum::<f64>() / data.len() as f64;
        let (p, stats) = drive(&Spec {
            model: &ModelCoulomb,
            samples: &data,
            candidates: vec![vec![previous.a1], vec![mean]],
            lower: &[0.0],
            upper: &[1e6],
            fixed: &[false],
            scales: &[level],
            cfg: config,
            what,
        })?;
        let law = CoulombFriction { a1: p[0] };
        law.validate()
            .map_err(|e| Refusal::Solver(format!("{what}: fitted law invalid: {e}")))?;
        Ok(FitReport { law, stats })
    };
    Ok(match inner() {
        Ok(r) => FitOutcome::Fitted(r),
        Err(e) => e.into_outcome(*previous),
    })
}

struct ModelCoulombViscous;

impl ParamModel for ModelCoulombViscous {
    fn n_params(&self) -> usize {
        2
    }

    fn eval(&self, p: &[f64], s: &Sample, grad: &mut [f64]) -> f64 {
        let v = s.qd.abs();
        grad[0] = 1.0;
        grad[1] = v;
        p[0] + p[1] * v
    }
}

fn fit_cv_sign(
    samples: &[Sample],
    previous: &CoulombViscous,
    sign: SignSelection,
    config: &FitConfig,
) -> Result<FitReport<CoulombViscous>, Refusal> {
    let what = if sign == SignSelection::Positive {
        "eq. 4.8 (q̇ > 0)"
    } else {
        "eq. 4.8 (q̇ < 0)"
    };
    let data = select(samples, sign)?;
    check_points(&data, 2, config, what)?;
    check_velocity_spread(&data, config, what)?;
    let level = rms(data.iter().map(|s| s.estimate));
    let v_max = data.iter().map(|s| s.qd.abs()).fold(0.0, f64::max);
    // closed-form unweighted line fit as a second start
    let n = data.len() as f64;
    let (sv, se) = data
        .iter()
        .fold((0.0, 0.0), |(a, b), s| (a + s.qd.abs(), b + s.estimate));
    let (mv, me) = (sv / n, se / n);
    let (sxy, sxx) = data.iter().fold((0.0, 0.0), |(a, b), s| {
        let dv = s.qd.abs() - mv;
        (a + dv * (s.estimate - me), b + dv * dv)
    });
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let (p, stats) = drive(&Spec {
        model: &ModelCoulombViscous,
        samples: &data,
        candidates: vec![
            vec![previous.coulomb, previous.viscous],
            vec![me - slope * mv, slope],
        ],
        lower: &[0.0, 0.0],
        upper: &[1e6, 1e6],
        fixed: &[false, false],
        scales: &[level, level / v_max],
        cfg: config,
        what,
    })?;
    let law = CoulombViscous {
        coulomb: p[0],
        viscous: p[1],
    };
    law.validate()
        .map_err(|e| Refusal::Solver(format!("{what}: fitted law invalid: {e}")))?;
    Ok(FitReport { law, stats })
}

/// Fit the asymmetric Coulomb + viscous law (4.8) (AdeptOne joint 3), one branch per
/// velocity sign, starting from `previous`.
pub fn fit_asymmetric_coulomb_viscous(
    samples: &[Sample],
    previous: &AsymmetricCoulombViscous,
    config: &FitConfig,
) -> Result<PerSign<FitOutcome<CoulombViscous>>, IdentifyError> {
    config.validate()?;
    previous.validate()?;
    let one = |prev: &CoulombViscous, sign| match fit_cv_sign(samples, prev, sign, config) {
        Ok(r) => FitOutcome::Fitted(r),
        Err(e) => e.into_outcome(*prev),
    };
    Ok(PerSign {
        positive: one(&previous.positive, SignSelection::Positive),
        negative: one(&previous.negative, SignSelection::Negative),
    })
}
