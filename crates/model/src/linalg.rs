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

/// The largest matrix [`determinant_small`] takes: the model's joint count is at most 6
/// (one task axis per joint).
pub const SMALL: usize = 6;

/// Determinant of the leading `n × n` block of `a` (`n ≤ 6`, row-major) by Gaussian
/// elimination with partial pivoting; destroys the block. The same operations in the same
/// order as [`determinant_in_place`] (so the same bits), on a fixed-size buffer the compiler
/// unrolls for each `n`. Returns 0 for `n` = 0 or above 6, a zero or non-finite pivot.
pub fn determinant_small(a: &mut [[f64; SMALL]; SMALL], n: usize) -> f64 {
    match n {
        1 => determinant_n::<1>(a),
        2 => determinant_n::<2>(a),
        3 => determinant_n::<3>(a),
        4 => determinant_n::<4>(a),
        5 => determinant_n::<5>(a),
        6 => determinant_n::<6>(a),
        _ => 0.0,
    }
}

#[inline(always)]
fn determinant_n<const N: usize>(a: &mut [[f64; SMALL]; SMALL]) -> f64 {
    let mut det = 1.0;
    for k in 0..N {
        let mut p = k;
        let mut best = a[k][k].abs();
        for r in (k + 1)..N {
            if a[r][k].abs() > best {
                best = a[r][k].abs();
                p = r;
            }
        }
        if best == 0.0 || !best.is_finite() {
            return 0.0;
        }
        if p != k {
            a.swap(p, k);
            det = -det;
        }
        let pivot = a[k][k];
        det *= pivot;
        for r in (k + 1)..N {
            let f = a[r][k] / pivot;
            if f != 0.0 {
                for c in k..N {
                    let v = a[k][c];
                    a[r][c] -= f * v;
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

    /// The fixed-size determinant has the dynamic one's bits, for every size and for
    /// matrices that need row swaps, are singular or hold a non-finite entry.
    #[test]
    fn determinant_small_equals_determinant_in_place() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for n in 0..=SMALL {
            for case in 0..200 {
                let mut small = [[0.0; SMALL]; SMALL];
                let mut dynamic = DMatrix::zeros(n, n);
                for r in 0..n {
                    for c in 0..n {
                        let v = match case % 4 {
                            // Rank-deficient: row 1 a multiple of row 0.
                            1 if r == 1 => dynamic[(0, c)] * 0.5,
                            2 if r == n - 1 && c == 0 => f64::NAN,
                            _ => next(),
                        };
                        small[r][c] = v;
                        dynamic[(r, c)] = v;
                    }
                }
                let want = if n == 0 {
                    0.0
                } else {
                    determinant_in_place(&mut dynamic)
                };
                let got = determinant_small(&mut small, n);
                assert_eq!(got.to_bits(), want.to_bits(), "n {n} case {case}");
            }
        }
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
