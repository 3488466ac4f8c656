//! Bounded, scaled Levenberg-Marquardt shared by every fit.
//!
//! The minimiser is the `levenberg-marquardt` crate (a port of MINPACK's `lmder`); this file
//! adds what it lacks:
//!
//! * **Scaling**: the solver works on `p_k = α_k / s_k` with per-parameter scales `s_k` chosen
//!   by the caller from the data (e.g. for eq. 2.19 `α4` multiplies `(Cτ)² ~ 10⁷`), so the
//!   scaled Jacobian columns are O(1).
//! * **Box bounds by an active set**: run LM over the free parameters; any parameter that
//!   leaves `[lower, upper]` is pinned on the violated bound and the fit is repeated over the
//!   rest; a pinned parameter is released again when the gradient of the cost says the
//!   optimum lies inside (KKT check). At most `2·n + 2` rounds. User-fixed parameters never
//!   move. (Reparametrisations such as `α = lo + (hi−lo)·sin²θ` were rejected: they flatten
//!   the cost at the bound and distort the reported standard errors.)
//! * **Statistics**: the condition number of `JᵀJ` with unit-norm columns (a unit-free
//!   measure of excitation: ~1 for orthogonal regressors, ∞ when one parameter's effect is
//!   a combination of the others') and parameter standard errors
//!   `√diag(σ̂²(JᵀJ)⁻¹)`, `σ̂² = Σr²/(m − n_free)`.

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt, TerminationReason};
use nalgebra::{storage::Owned, DMatrix, DVector, Dyn};

use crate::Sample;

/// A model `f(params, sample)` with its gradient w.r.t. the (unscaled) parameters.
pub(crate) trait ParamModel {
    /// Number of parameters.
    fn n_params(&self) -> usize;
    /// Value of the model at `sample`; writes `∂f/∂params` into `grad` (length `n_params`).
    fn eval(&self, params: &[f64], sample: &Sample, grad: &mut [f64]) -> f64;
}

/// Inputs of [`bounded_fit`].
pub(crate) struct EngineInput<'a> {
    pub samples: &'a [Sample],
    /// Residual weight per sample.
    pub weights: &'a [f64],
    pub start: &'a [f64],
    pub lower: &'a [f64],
    pub upper: &'a [f64],
    pub fixed: &'a [bool],
    pub scales: &'a [f64],
    pub patience: usize,
    pub tolerance: f64,
}

/// Result of [`bounded_fit`].
pub(crate) struct EngineOutput {
    pub params: Vec<f64>,
    pub evaluations: usize,
    pub converged: bool,
    pub termination: String,
    pub at_bound: Vec<bool>,
}

struct Problem<'a, M: ParamModel> {
    model: &'a M,
    samples: &'a [Sample],
    weights: &'a [f64],
    scales: &'a [f64],
    full: Vec<f64>,
    free: Vec<usize>,
    p: DVector<f64>,
}

impl<M: ParamModel> Problem<'_, M> {
    fn sync(&mut self) {
        for (j, &k) in self.free.iter().enumerate() {
            self.full[k] = self.p[j] * self.scales[k];
        }
    }
}

impl<M: ParamModel> LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, M> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.p.copy_from(x);
        self.sync();
    }

    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        let mut g = vec![0.0; self.model.n_params()];
        let mut r = DVector::zeros(self.samples.len());
        for (i, (s, w)) in self.samples.iter().zip(self.weights).enumerate() {
            let v = w * (self.model.eval(&self.full, s, &mut g) - s.estimate);
            if !v.is_finite() {
                return None;
            }
            r[i] = v;
        }
        Some(r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let mut g = vec![0.0; self.model.n_params()];
        let mut jac = DMatrix::zeros(self.samples.len(), self.free.len());
        for (i, (s, w)) in self.samples.iter().zip(self.weights).enumerate() {
            self.model.eval(&self.full, s, &mut g);
            for (j, &k) in self.free.iter().enumerate() {
                let v = w * g[k] * self.scales[k];
                if !v.is_finite() {
                    return None;
                }
                jac[(i, j)] = v;
            }
        }
        Some(jac)
    }
}

/// Weighted residuals `w·(f − estimate)` and the full Jacobian (all parameters, columns
/// multiplied by `scales`) at `params`. `None` if anything is non-finite.
pub(crate) fn residuals_and_jacobian<M: ParamModel>(
    model: &M,
    samples: &[Sample],
    weights: &[f64],
    params: &[f64],
    scales: &[f64],
) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let n = model.n_params();
    let mut g = vec![0.0; n];
    let mut r = DVector::zeros(samples.len());
    let mut jac = DMatrix::zeros(samples.len(), n);
    for (i, (s, w)) in samples.iter().zip(weights).enumerate() {
        let f = model.eval(params, s, &mut g);
        r[i] = w * (f - s.estimate);
        for k in 0..n {
            jac[(i, k)] = w * g[k] * scales[k];
        }
    }
    let ok = r.iter().all(|v| v.is_finite()) && jac.iter().all(|v| v.is_finite());
    ok.then_some((r, jac))
}

/// Condition number of `JᵀJ` after scaling every column of `J` to unit norm (∞ when a column
/// is zero or the matrix is singular).
pub(crate) fn normalized_condition(jac: &DMatrix<f64>) -> f64 {
    let mut j = jac.clone();
    for mut col in j.column_iter_mut() {
        let n = col.norm();
        if !(n.is_finite() && n > 0.0) {
            return f64::INFINITY;
        }
        col /= n;
    }
    let jtj = j.transpose() * &j;
    let eig = jtj.symmetric_eigenvalues();
    let max = eig.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let min = eig.iter().cloned().fold(f64::INFINITY, f64::min);
    if !(min > 0.0 && max.is_finite()) {
        return f64::INFINITY;
    }
    max / min
}

/// Standard errors of the parameters from the scaled Jacobian `jac` (columns ↔ `free`),
/// unscaled by `scales`; 0 for parameters not in `free`, ∞ if `JᵀJ` is singular.
pub(crate) fn standard_errors(
    residuals: &DVector<f64>,
    jac: &DMatrix<f64>,
    free: &[usize],
    scales: &[f64],
    n_params: usize,
) -> Vec<f64> {
    let mut out = vec![0.0; n_params];
    let m = residuals.len();
    if free.is_empty() {
        return out;
    }
    let dof = m.saturating_sub(free.len()).max(1) as f64;
    let sigma2 = residuals.norm_squared() / dof;
    let sub = jac.select_columns(free);
    let jtj = sub.transpose() * &sub;
    match jtj.try_inverse() {
        Some(inv) => {
            for (j, &k) in free.iter().enumerate() {
                let var = sigma2 * inv[(j, j)];
                out[k] = if var >= 0.0 {
                    var.sqrt() * scales[k].abs()
                } else {
                    f64::INFINITY
                };
            }
        }
        None => {
            for &k in free {
                out[k] = f64::INFINITY;
            }
        }
    }
    out
}

fn cost<M: ParamModel>(model: &M, samples: &[Sample], weights: &[f64], params: &[f64]) -> f64 {
    let mut g = vec![0.0; model.n_params()];
    samples
        .iter()
        .zip(weights)
        .map(|(s, w)| {
            let r = w * (model.eval(params, s, &mut g) - s.estimate);
            r * r
        })
        .sum::<f64>()
}

/// The lower-cost of several candidate start points (each clamped into the bounds).
pub(crate) fn best_start<M: ParamModel>(
    model: &M,
    samples: &[Sample],
    weights: &[f64],
    candidates: &[Vec<f64>],
    lower: &[f64],
    upper: &[f64],
) -> Option<Vec<f64>> {
    let mut best: Option<(f64, Vec<f64>)> = None;
    for c in candidates {
        let p: Vec<f64> = c
            .iter()
            .zip(lower.iter().zip(upper))
            .map(|(&v, (&lo, &hi))| v.clamp(lo, hi))
            .collect();
        if p.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let f = cost(model, samples, weights, &p);
        if f.is_finite() && best.as_ref().is_none_or(|(bf, _)| f < *bf) {
            best = Some((f, p));
        }
    }
    best.map(|(_, p)| p)
}

/// Bounded, scaled LM (see the module doc). `Err(reason)` on a numerical failure.
pub(crate) fn bounded_fit<M: ParamModel>(
    model: &M,
    input: &EngineInput<'_>,
) -> Result<EngineOutput, String> {
    let n = model.n_params();
    let mut params: Vec<f64> = input
        .start
        .iter()
        .zip(input.lower.iter().zip(input.upper))
        .map(|(&v, (&lo, &hi))| v.clamp(lo, hi))
        .collect();
    let mut pinned: Vec<bool> = input.fixed.to_vec();
    let mut at_bound = vec![false; n];
    let mut evaluations = 0;
    let mut converged = false;
    let mut termination = String::from("no free parameters");
    let solver = LevenbergMarquardt::new()
        .with_patience(input.patience)
        .with_ftol(input.tolerance)
        .with_xtol(input.tolerance);

    for _round in 0..(2 * n + 2) {
        let free: Vec<usize> = (0..n).filter(|&k| !pinned[k]).collect();
        if !free.is_empty() {
            let p0 = DVector::from_iterator(
                free.len(),
                free.iter().map(|&k| params[k] / input.scales[k]),
            );
            let problem = Problem {
                model,
                samples: input.samples,
                weights: input.weights,
                scales: input.scales,
                full: params.clone(),
                free: free.clone(),
                p: p0,
            };
            let (solved, report) = solver.minimize(problem);
            evaluations += report.number_of_evaluations;
            termination = format!("{:?}", report.termination);
            match report.termination {
                TerminationReason::ResidualsZero
                | TerminationReason::Orthogonal
                | TerminationReason::Converged { .. }
                | TerminationReason::NoImprovementPossible(_) => converged = true,
                TerminationReason::LostPatience => converged = false,
                ref other => return Err(format!("Levenberg-Marquardt failed: {other:?}")),
            }
            if solved.full.iter().any(|v| !v.is_finite()) {
                return Err("Levenberg-Marquardt produced non-finite parameters".into());
            }
            params = solved.full;
        }
        // pin violators
        let mut changed = false;
        for &k in &free {
            if params[k] < input.lower[k] {
                params[k] = input.lower[k];
                pinned[k] = true;
                at_bound[k] = true;
                changed = true;
            } else if params[k] > input.upper[k] {
                params[k] = input.upper[k];
                pinned[k] = true;
                at_bound[k] = true;
                changed = true;
            }
        }
        if changed {
            continue;
        }
        // KKT: release a bound-pinned parameter whose descent direction points inside
        let Some((r, jac)) =
            residuals_and_jacobian(model, input.samples, input.weights, &params, input.scales)
        else {
            return Err("non-finite residuals at the solution".into());
        };
        let grad = jac.transpose() * &r; // ∂(½Σr²)/∂p_k
        let mut released = false;
        for k in 0..n {
            if at_bound[k] && !input.fixed[k] {
                let inward = if params[k] <= input.lower[k] {
                    grad[k] < 0.0
                } else {
                    grad[k] > 0.0
                };
                if inward {
                    pinned[k] = false;
                    at_bound[k] = false;
                    released = true;
                }
            }
        }
        if !released {
            break;
        }
    }
    Ok(EngineOutput {
        params,
        evaluations,
        converged,
        termination,
        at_bound,
    })
}
