//! Small in-place dense linear algebra on preallocated nalgebra matrices.
//!
//! nalgebra's decompositions of dynamically sized matrices (`Cholesky::new`, `LU::new`)
//! take their input by value and allocate their results; the real-time path must not
//! allocate, and our matrices are at most 6 × 6, so these few lines factor in place.

use nalgebra::{DMatrix, DVector};

/// Determinant by Gaussian elimination with partial pivoting; destroys `a`.
pub fn determinant_in_place(a: &mut DMatrix<f64>) -> f64 {
    let n = a.nrows();
    if n != a.ncols() {
        return 0.0;
    }
    let mut det = 1.0;
    for k in 0..n {
        let mut p = k;
        let mut best = a[(k, k)].abs();
        for r in (k + 1)..n {
            if a[(r, k)].abs() > best {
                best = a[(r, k)].abs();
                p = r;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return 0.0;
        }
        if p != k {
            a.swap_rows(p, k);
            det = -det;
        }
        let pivot = a[(k, k)];
        det *= pivot;
        for r in (k + 1)..n {
            let f = a[(r, k)] / pivot;
            if f != 0.0 {
                for c in k..n {
                    let v = a[(k, c)];
                    a[(r, c)] -= f * v;
                }
            }
        }
    }
    det
}

/// Factor symmetric positive-definite `a` into `l` (lower triangle, `a = l·lᵀ`).
/// Returns `false` (and leaves `l` unspecified) when `a` is not positive definite.
pub fn cholesky_into(a: &DMatrix<f64>, l: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / d;
        }
        for i in 0..j {
            l[(i, j)] = 0.0;
        }
    }
    true
}

/// Solve `l·lᵀ·x = b` in place (`b` becomes `x`).
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut DVector<f64>) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn determinant_matches_nalgebra() {
        let a = DMatrix::from_row_slice(3, 3, &[2.0, 1.0, 0.5, -1.0, 3.0, 2.0, 0.0, 4.0, 1.0]);
        let mut b = a.clone();
        let d = determinant_in_place(&mut b);
        assert!((d - a.determinant()).abs() < 1e-12);
    }

    #[test]
    fn cholesky_solves() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let mut l = DMatrix::zeros(3, 3);
        assert!(cholesky_into(&a, &mut l));
        let mut x = DVector::from_vec(vec![1.0, 2.0, 3.0]);
        let b = x.clone();
        cholesky_solve_in_place(&l, &mut x);
        assert!((&a * x - b).norm() < 1e-12);
        let not_pd = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        let mut l2 = DMatrix::zeros(2, 2);
        assert!(!cholesky_into(&not_pd, &mut l2));
    }
}
