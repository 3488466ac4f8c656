//! Allocation-free solve of a small square linear system (the resolved-rate step
//! `J_task·q̇ = ẋ`, eq. 2.3 / 2.13) by Gaussian elimination with partial pivoting on a fixed
//! 6 × 6 buffer.
//!
//! nalgebra's `LU` of a dynamically sized matrix takes the matrix by value and allocates;
//! its fixed-size `Matrix6` LU would need the system padded to 6 × 6 for a 4-joint robot.
//! These few lines solve the leading `n × n` block in place, with a relative pivot
//! tolerance that turns a numerically singular Jacobian into a refusal instead of huge
//! joint rates.

use crate::mode::MAX_JOINTS;

/// A fixed-capacity square system `A x = b` of size `n ≤ 6`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct SmallSystem {
    /// Row-major `A`; only the leading `n × n` block is used.
    pub a: [[f64; MAX_JOINTS]; MAX_JOINTS],
    /// Right-hand side; becomes the solution.
    pub b: [f64; MAX_JOINTS],
}

impl SmallSystem {
    /// Solves the leading `n × n` system in place (`b` becomes `x`; `a` is destroyed).
    /// Returns `false` — leaving `b` unspecified — when `n` is 0 or above 6, an entry is
    /// not finite, or a pivot is at most `rel_tol` times the largest |entry| of `A`.
    pub fn solve(&mut self, n: usize, rel_tol: f64) -> bool {
        // One copy of the elimination per size, so the compiler unrolls each.
        match n {
            1 => self.solve_n::<1>(rel_tol),
            2 => self.solve_n::<2>(rel_tol),
            3 => self.solve_n::<3>(rel_tol),
            4 => self.solve_n::<4>(rel_tol),
            5 => self.solve_n::<5>(rel_tol),
            6 => self.solve_n::<6>(rel_tol),
            _ => false,
        }
    }

    #[inline(always)]
    fn solve_n<const N: usize>(&mut self, rel_tol: f64) -> bool {
        let mut scale: f64 = 0.0;
        for r in 0..N {
            for c in 0..N {
                let v = self.a[r][c];
                if !v.is_finite() {
                    return false;
                }
                scale = scale.max(v.abs());
            }
            if !self.b[r].is_finite() {
                return false;
            }
        }
        if scale == 0.0 {
            return false;
        }
        let tol = rel_tol * scale;
        for k in 0..N {
            let mut p = k;
            let mut best = self.a[k][k].abs();
            for r in (k + 1)..N {
                let v = self.a[r][k].abs();
                if v > best {
                    best = v;
                    p = r;
                }
            }
            if best <= tol {
                return false;
            }
            if p != k {
                self.a.swap(p, k);
                self.b.swap(p, k);
            }
            let pivot = self.a[k][k];
            for r in (k + 1)..N {
                let f = self.a[r][k] / pivot;
                if f != 0.0 {
                    for c in k..N {
                        self.a[r][c] -= f * self.a[k][c];
                    }
                    self.b[r] -= f * self.b[k];
                }
            }
        }
        for k in (0..N).rev() {
            let mut s = self.b[k];
            for c in (k + 1)..N {
                s -= self.a[k][c] * self.b[c];
            }
            self.b[k] = s / self.a[k][k];
        }
        self.b[..N].iter().all(|x| x.is_finite())
    }

    /// Inverts the leading `n × n` block of `a` into `inv` (Gauss-Jordan with partial
    /// pivoting; `a` is destroyed, `b` untouched). Returns `false` — `inv` unspecified —
    /// in the cases [`Self::solve`] refuses.
    pub fn invert(
        &mut self,
        n: usize,
        rel_tol: f64,
        inv: &mut [[f64; MAX_JOINTS]; MAX_JOINTS],
    ) -> bool {
        if n == 0 || n > MAX_JOINTS {
            return false;
        }
        let mut scale: f64 = 0.0;
        for r in 0..n {
            for c in 0..n {
                let v = self.a[r][c];
                if !v.is_finite() {
                    return false;
                }
                scale = scale.max(v.abs());
            }
        }
        if scale == 0.0 {
            return false;
        }
        *inv = [[0.0; MAX_JOINTS]; MAX_JOINTS];
        for (k, row) in inv.iter_mut().enumerate().take(n) {
            row[k] = 1.0;
        }
        let tol = rel_tol * scale;
        for k in 0..n {
            let mut p = k;
            let mut best = self.a[k][k].abs();
            for r in (k + 1)..n {
                let v = self.a[r][k].abs();
                if v > best {
                    best = v;
                    p = r;
                }
            }
            if best <= tol {
                return false;
            }
            if p != k {
                self.a.swap(p, k);
                inv.swap(p, k);
            }
            let pivot = self.a[k][k];
            for c in 0..n {
                self.a[k][c] /= pivot;
                inv[k][c] /= pivot;
            }
            for r in 0..n {
                let f = self.a[r][k];
                if r != k && f != 0.0 {
                    for c in 0..n {
                        self.a[r][c] -= f * self.a[k][c];
                        inv[r][c] -= f * inv[k][c];
                    }
                }
            }
        }
        inv[..n]
            .iter()
            .all(|row| row[..n].iter().all(|x| x.is_finite()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    #[test]
    fn matches_nalgebra_on_random_systems() {
        // Deterministic pseudo-random entries (LCG).
        let mut s: u64 = 12345;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for n in 1..=6 {
            for _ in 0..20 {
                let mut sys = SmallSystem::default();
                let mut a = DMatrix::zeros(n, n);
                let mut b = DVector::zeros(n);
                for r in 0..n {
                    for c in 0..n {
                        a[(r, c)] = next();
                        sys.a[r][c] = a[(r, c)];
                    }
                    b[r] = next();
                    sys.b[r] = b[r];
                }
                let x = a.clone().lu().solve(&b).unwrap();
                assert!(sys.solve(n, 1e-12));
                for r in 0..n {
                    assert!((sys.b[r] - x[r]).abs() < 1e-8 * (1.0 + x[r].abs()), "n {n}");
                }
            }
        }
    }

    #[test]
    fn invert_matches_nalgebra() {
        let mut s: u64 = 777;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for n in 1..=6 {
            let mut sys = SmallSystem::default();
            let mut a = DMatrix::zeros(n, n);
            for r in 0..n {
                for c in 0..n {
                    a[(r, c)] = next();
                    sys.a[r][c] = a[(r, c)];
                }
            }
            let want = a.try_inverse().unwrap();
            let mut inv = [[0.0; MAX_JOINTS]; MAX_JOINTS];
            assert!(sys.invert(n, 1e-12, &mut inv));
            for r in 0..n {
                for c in 0..n {
                    assert!((inv[r][c] - want[(r, c)]).abs() < 1e-8 * (1.0 + want[(r, c)].abs()));
                }
            }
        }
        let mut sys = SmallSystem::default();
        sys.a[0] = [1.0, 2.0, 0.0, 0.0, 0.0, 0.0];
        sys.a[1] = [2.0, 4.0, 0.0, 0.0, 0.0, 0.0];
        assert!(!sys.invert(2, 1e-9, &mut [[0.0; MAX_JOINTS]; MAX_JOINTS]));
    }

    #[test]
    fn singular_and_bad_inputs_are_refused() {
        let mut sys = SmallSystem::default();
        sys.a[0] = [1.0, 2.0, 0.0, 0.0, 0.0, 0.0];
        sys.a[1] = [2.0, 4.0, 0.0, 0.0, 0.0, 0.0];
        sys.b[0] = 1.0;
        assert!(!sys.solve(2, 1e-9));
        let mut sys = SmallSystem::default();
        assert!(!sys.solve(3, 1e-9), "zero matrix");
        let mut sys = SmallSystem::default();
        sys.a[0][0] = f64::NAN;
        assert!(!sys.solve(1, 1e-9));
        assert!(!SmallSystem::default().solve(0, 1e-9));
        assert!(!SmallSystem::default().solve(7, 1e-9));
    }
}
