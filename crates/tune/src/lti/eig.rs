//! Eigenvalues of a real square matrix: diagonal balancing, then nalgebra's real Schur form.
//!
//! nalgebra's `complex_eigenvalues()` does not balance (its source carries a `TODO: add
//! balancing?`) and iterates without limit; the matrices met here (companion matrices of
//! polynomials whose coefficients span 15 orders of magnitude, mass-spring models with a
//! 1 kg sensor on a 5e6 N/m spring next to a 700 kg robot) need balancing to keep the
//! small eigenvalues accurate. So this file does the Parlett–Reinsch balancing (the
//! `balance` step of LAPACK `dgebal`/Matlab `eig`, powers of two so it is exact) and calls
//! `Schur::try_new` with an iteration cap, turning non-convergence into an error.

use nalgebra::{Complex, DMatrix, Schur};

use crate::error::TuneError;

/// Balances `a` in place by a diagonal similarity `D⁻¹ A D` with power-of-two entries
/// (Parlett & Reinsch 1969), which leaves the eigenvalues unchanged exactly and makes row
/// and column norms comparable.
pub fn balance(a: &mut DMatrix<f64>) {
    const RADIX: f64 = 2.0;
    let n = a.nrows();
    if n < 2 || a.ncols() != n {
        return;
    }
    // Bounded number of sweeps: the classical loop converges in a few sweeps; the bound is
    // a guard against pathological inputs, never reached in practice.
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            let mut cc = c;
            while cc < g {
                f *= RADIX;
                cc *= RADIX * RADIX;
            }
            g = r * RADIX;
            while cc > g {
                f /= RADIX;
                cc /= RADIX * RADIX;
            }
            if (cc + r) / f < 0.95 * s {
                converged = false;
                let inv = 1.0 / f;
                for j in 0..n {
                    a[(i, j)] *= inv;
                }
                for j in 0..n {
                    a[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
}

/// Eigenvalues of the real square matrix `a` (balanced first), in the order of the Schur
/// form. Complex eigenvalues come in exact conjugate pairs.
///
/// Errors: non-square, non-finite entries, or no convergence of the QR iteration.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<Complex<f64>>, TuneError> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(TuneError::InvalidSystem(format!(
            "eigenvalues of a non-square {}x{} matrix",
            n,
            a.ncols()
        )));
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(TuneError::InvalidSystem(
            "matrix has a NaN or infinite entry".to_string(),
        ));
    }
    if n == 0 {
        return Ok(Vec::new());
    }
    if n == 1 {
        return Ok(vec![Complex::new(a[(0, 0)], 0.0)]);
    }
    let mut m = a.clone();
    balance(&mut m);
    // nalgebra's QR iteration can stall on matrices with large clusters of equal eigenvalues
    // (the many exact zeros and ones of a sampled loop's delay lines and unheld directions):
    // retry with a looser deflation threshold, then on a shifted matrix (A + σI has the
    // eigenvalues λ + σ and other QR dynamics).
    let scale = m
        .iter()
        .fold(0.0f64, |a, v| a.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let attempts = [
        (f64::EPSILON, 0.0),
        (1e-14, 0.0),
        (1e-12, 0.0),
        (f64::EPSILON, 0.37 * scale),
        (1e-12, -0.61 * scale),
    ];
    for (eps, shift) in attempts {
        let mut ms = m.clone();
        for i in 0..n {
            ms[(i, i)] += shift;
        }
        let Some(schur) = Schur::try_new(ms, eps, 1000 * n) else {
            continue;
        };
        let out: Vec<Complex<f64>> = schur
            .complex_eigenvalues()
            .iter()
            .map(|z| z - shift)
            .collect();
        if out.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
            return Ok(out);
        }
    }
    Err(TuneError::EigenNoConvergence(n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balancing_keeps_eigenvalues_of_badly_scaled_matrix() {
        // Similar to diag(1, 2, 3) by a badly scaled diagonal: eigenvalues must stay 1, 2, 3.
        let t = DMatrix::from_row_slice(3, 3, &[1.0, 1.0, 1.0, 0.0, 2.0, 1.0, 0.0, 0.0, 3.0]);
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1e-6, 1.0, 1e6]));
        let dinv = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1e6, 1.0, 1e-6]));
        let a = &dinv * &t * &d;
        let mut ev: Vec<f64> = eigenvalues(&a).unwrap().iter().map(|z| z.re).collect();
        ev.sort_by(|x, y| x.partial_cmp(y).unwrap());
        for (got, want) in ev.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
    }

    #[test]
    fn rotation_generator_has_imaginary_pair() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, -3.0, 3.0, 0.0]);
        let ev = eigenvalues(&a).unwrap();
        let mut im: Vec<f64> = ev.iter().map(|z| z.im).collect();
        im.sort_by(|x, y| x.partial_cmp(y).unwrap());
        assert!((im[0] + 3.0).abs() < 1e-12 && (im[1] - 3.0).abs() < 1e-12);
        assert!(ev.iter().all(|z| z.re.abs() < 1e-12));
    }

    #[test]
    fn rejects_nan_and_non_square() {
        let a = DMatrix::from_row_slice(2, 2, &[f64::NAN, 0.0, 0.0, 1.0]);
        assert!(matches!(eigenvalues(&a), Err(TuneError::InvalidSystem(_))));
        let b = DMatrix::<f64>::zeros(2, 3);
        assert!(matches!(eigenvalues(&b), Err(TuneError::InvalidSystem(_))));
    }
}
