//! Real polynomials in `s` with `f64` coefficients, and their roots.
//!
//! Coefficients are stored in **ascending** powers (`c[0] + c[1] s + c[2] s² + …`), so that
//! index = power; [`Polynomial::from_descending`] takes the Matlab order. Trailing exact
//! zeros are trimmed, so [`Polynomial::degree`] is the true degree.
//!
//! Roots: eigenvalues of the balanced companion matrix (what Matlab's `roots` does), then
//! at most a few Newton steps on the original polynomial, kept only where they lower
//! |p(r)|. The companion approach is backward stable for balanced matrices and needs no
//! starting guesses; a hand-written Durand–Kerner or Jenkins–Traub iteration would buy
//! nothing for the low degrees (≤ ~15) met in this crate. Roots at `s = 0` (trailing zero
//! low-order coefficients) are split off exactly.

use nalgebra::{Complex, DMatrix};
use serde::{Deserialize, Serialize};

use super::eig::eigenvalues;
use crate::error::TuneError;

/// A real polynomial in `s`, coefficients in ascending powers.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Polynomial {
    coeffs: Vec<f64>,
}

impl Polynomial {
    /// From ascending coefficients `c[0] + c[1] s + …`. Errors on NaN/inf.
    pub fn new(ascending: Vec<f64>) -> Result<Self, TuneError> {
        if ascending.iter().any(|c| !c.is_finite()) {
            return Err(TuneError::InvalidSystem(format!(
                "polynomial coefficient is NaN or infinite: {ascending:?}"
            )));
        }
        let mut p = Polynomial { coeffs: ascending };
        p.trim();
        Ok(p)
    }

    /// From descending coefficients (Matlab order: `[a_n, …, a_1, a_0]`).
    pub fn from_descending(descending: &[f64]) -> Result<Self, TuneError> {
        Self::new(descending.iter().rev().copied().collect())
    }

    /// The constant polynomial `c`.
    pub fn constant(c: f64) -> Result<Self, TuneError> {
        Self::new(vec![c])
    }

    /// The polynomial `s`.
    pub fn s() -> Self {
        Polynomial {
            coeffs: vec![0.0, 1.0],
        }
    }

    /// The monic polynomial with the given roots. Complex roots must come in conjugate
    /// pairs (within `1e-9` relative); the result's coefficients are real.
    pub fn from_roots(roots: &[Complex<f64>]) -> Result<Self, TuneError> {
        let mut p = Polynomial { coeffs: vec![1.0] };
        let mut used = vec![false; roots.len()];
        for i in 0..roots.len() {
            if used[i] {
                continue;
            }
            used[i] = true;
            let r = roots[i];
            if !r.re.is_finite() || !r.im.is_finite() {
                return Err(TuneError::InvalidSystem("root is NaN or infinite".into()));
            }
            if r.im == 0.0 {
                p = p.mul(&Polynomial {
                    coeffs: vec![-r.re, 1.0],
                });
                continue;
            }
            // find the conjugate partner
            let tol = 1e-9 * r.norm().max(1e-300);
            let partner =
                (0..roots.len()).find(|&j| !used[j] && (roots[j] - r.conj()).norm() <= tol);
            match partner {
                Some(j) => {
                    used[j] = true;
                    let re = 0.5 * (r.re + roots[j].re);
                    let im2 = r.im.abs() * 0.5 + roots[j].im.abs() * 0.5;
                    p = p.mul(&Polynomial {
                        coeffs: vec![re * re + im2 * im2, -2.0 * re, 1.0],
                    });
                }
                None if r.im.abs() <= 1e-12 * r.norm() => {
                    p = p.mul(&Polynomial {
                        coeffs: vec![-r.re, 1.0],
                    });
                }
                None => {
                    return Err(TuneError::InvalidSystem(format!(
                        "complex root {r} has no conjugate partner"
                    )))
                }
            }
        }
        Ok(p)
    }

    fn trim(&mut self) {
        while let Some(&last) = self.coeffs.last() {
            if last == 0.0 {
                self.coeffs.pop();
            } else {
                break;
            }
        }
    }

    /// Ascending coefficients (empty for the zero polynomial).
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// Descending coefficients (Matlab order).
    pub fn coeffs_descending(&self) -> Vec<f64> {
        self.coeffs.iter().rev().copied().collect()
    }

    /// Coefficient of `s^k` (0 beyond the degree).
    pub fn coeff(&self, k: usize) -> f64 {
        self.coeffs.get(k).copied().unwrap_or(0.0)
    }

    /// Degree; `None` for the zero polynomial.
    pub fn degree(&self) -> Option<usize> {
        self.coeffs.len().checked_sub(1)
    }

    /// True for the zero polynomial.
    pub fn is_zero(&self) -> bool {
        self.coeffs.is_empty()
    }

    /// Leading (highest-power) coefficient, 0 for the zero polynomial.
    pub fn leading(&self) -> f64 {
        self.coeffs.last().copied().unwrap_or(0.0)
    }

    /// Value at complex `s` (Horner).
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        let mut acc = Complex::new(0.0, 0.0);
        for &c in self.coeffs.iter().rev() {
            acc = acc * s + c;
        }
        acc
    }

    /// Value at real `x`.
    pub fn eval_real(&self, x: f64) -> f64 {
        let mut acc = 0.0;
        for &c in self.coeffs.iter().rev() {
            acc = acc * x + c;
        }
        acc
    }

    /// Derivative d/ds.
    pub fn derivative(&self) -> Polynomial {
        let coeffs: Vec<f64> = self
            .coeffs
            .iter()
            .enumerate()
            .skip(1)
            .map(|(k, &c)| k as f64 * c)
            .collect();
        let mut p = Polynomial { coeffs };
        p.trim();
        p
    }

    /// Sum.
    pub fn add(&self, other: &Polynomial) -> Polynomial {
        let n = self.coeffs.len().max(other.coeffs.len());
        let coeffs = (0..n).map(|k| self.coeff(k) + other.coeff(k)).collect();
        let mut p = Polynomial { coeffs };
        p.trim();
        p
    }

    /// Difference `self − other`.
    pub fn sub(&self, other: &Polynomial) -> Polynomial {
        self.add(&other.scale(-1.0))
    }

    /// Product.
    pub fn mul(&self, other: &Polynomial) -> Polynomial {
        if self.is_zero() || other.is_zero() {
            return Polynomial::default();
        }
        let mut coeffs = vec![0.0; self.coeffs.len() + other.coeffs.len() - 1];
        for (i, &a) in self.coeffs.iter().enumerate() {
            for (j, &b) in other.coeffs.iter().enumerate() {
                coeffs[i + j] += a * b;
            }
        }
        let mut p = Polynomial { coeffs };
        p.trim();
        p
    }

    /// Multiplied by the scalar `k`.
    pub fn scale(&self, k: f64) -> Polynomial {
        let mut p = Polynomial {
            coeffs: self.coeffs.iter().map(|c| c * k).collect(),
        };
        p.trim();
        p
    }

    /// All complex roots (with multiplicity). Complex roots come in conjugate pairs. The
    /// zero polynomial has no defined roots and is an error; a constant has none.
    pub fn roots(&self) -> Result<Vec<Complex<f64>>, TuneError> {
        let n = match self.degree() {
            None => {
                return Err(TuneError::InvalidSystem(
                    "roots of the zero polynomial".into(),
                ))
            }
            Some(n) => n,
        };
        // split off exact roots at zero
        let zeros_at_origin = self.coeffs.iter().take_while(|&&c| c == 0.0).count();
        let reduced = &self.coeffs[zeros_at_origin..];
        let mut out = vec![Complex::new(0.0, 0.0); zeros_at_origin];
        let m = n - zeros_at_origin;
        if m == 0 {
            return Ok(out);
        }
        let lead = reduced[m];
        if m == 1 {
            out.push(Complex::new(-reduced[0] / lead, 0.0));
            return Ok(out);
        }
        // Companion matrix (top-row form): first row -a_{m-1}/a_m … -a_0/a_m.
        let mut c = DMatrix::<f64>::zeros(m, m);
        for j in 0..m {
            c[(0, j)] = -reduced[m - 1 - j] / lead;
        }
        for i in 1..m {
            c[(i, i - 1)] = 1.0;
        }
        let raw = eigenvalues(&c)?;
        let reduced_poly = Polynomial {
            coeffs: reduced.to_vec(),
        };
        let dp = reduced_poly.derivative();
        // Polish the representatives (real ones and those with im > 0); rebuild conjugates
        // so that pairs stay exact.
        let mut reals = Vec::new();
        let mut uppers = Vec::new();
        let mut lowers = 0usize;
        for z in raw {
            if z.im == 0.0 {
                reals.push(z);
            } else if z.im > 0.0 {
                uppers.push(z);
            } else {
                lowers += 1;
            }
        }
        let paired = lowers == uppers.len();
        for z in reals {
            let mut r = polish(&reduced_poly, &dp, z);
            r.im = 0.0;
            out.push(r);
        }
        for z in uppers {
            let r = polish(&reduced_poly, &dp, z);
            out.push(r);
            if paired {
                out.push(r.conj());
            }
        }
        if !paired {
            // Should not happen for a real Schur form; fall back to the unpaired values.
            return Err(TuneError::InvalidSystem(
                "eigenvalues of the companion matrix are not conjugate-paired".into(),
            ));
        }
        Ok(out)
    }
}

/// A few Newton steps on `p` from `z`, each kept only if it lowers |p|.
fn polish(p: &Polynomial, dp: &Polynomial, z: Complex<f64>) -> Complex<f64> {
    let mut best = z;
    let mut best_res = p.eval(z).norm();
    for _ in 0..4 {
        let d = dp.eval(best);
        if d.norm() == 0.0 || !d.norm().is_finite() {
            break;
        }
        let cand = best - p.eval(best) / d;
        let res = p.eval(cand).norm();
        if res.is_finite() && res < best_res {
            best = cand;
            best_res = res;
        } else {
            break;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<Complex<f64>>) -> Vec<Complex<f64>> {
        v.sort_by(|a, b| {
            a.re.partial_cmp(&b.re)
                .unwrap()
                .then(a.im.partial_cmp(&b.im).unwrap())
        });
        v
    }

    #[test]
    fn arithmetic_and_eval() {
        let a = Polynomial::from_descending(&[1.0, 2.0, 3.0]).unwrap(); // s²+2s+3
        let b = Polynomial::new(vec![1.0, 1.0]).unwrap(); // 1+s
        let prod = a.mul(&b); // s³+3s²+5s+3
        assert_eq!(prod.coeffs_descending(), vec![1.0, 3.0, 5.0, 3.0]);
        assert_eq!(a.sub(&a).degree(), None);
        assert_eq!(a.derivative().coeffs(), &[2.0, 2.0]);
        let v = a.eval(Complex::new(0.0, 1.0)); // -1 + 2j + 3
        assert!((v - Complex::new(2.0, 2.0)).norm() < 1e-15);
        assert!(Polynomial::new(vec![1.0, f64::NAN]).is_err());
    }

    #[test]
    fn roots_of_known_polynomials() {
        // (s+1)(s+2)(s²+2s+5): roots -1, -2, -1±2j
        let p = Polynomial::from_descending(&[1.0, 3.0, 2.0])
            .unwrap()
            .mul(&Polynomial::from_descending(&[1.0, 2.0, 5.0]).unwrap());
        let r = p.roots().unwrap();
        assert_eq!(r.len(), 4);
        let want = [
            Complex::new(-2.0, 0.0),
            Complex::new(-1.0, -2.0),
            Complex::new(-1.0, 0.0),
            Complex::new(-1.0, 2.0),
        ];
        for w in want {
            let nearest = r
                .iter()
                .map(|g| (g - w).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 1e-12, "{w} not found in {r:?}");
        }
        // roots at zero split off exactly: s²(s-3)
        let q = Polynomial::new(vec![0.0, 0.0, -3.0, 1.0]).unwrap();
        let r = sorted(q.roots().unwrap());
        assert_eq!(r[0], Complex::new(0.0, 0.0));
        assert_eq!(r[1], Complex::new(0.0, 0.0));
        assert!((r[2].re - 3.0).abs() < 1e-14);
        assert!(Polynomial::default().roots().is_err());
        assert!(Polynomial::constant(2.0)
            .unwrap()
            .roots()
            .unwrap()
            .is_empty());
    }

    #[test]
    fn roots_widely_spread_magnitudes() {
        // roots at -0.01, -1, -100, -1e4: coefficients span 1e-2 .. 1e4 range cubed
        let want = [-1e4, -100.0, -1.0, -0.01];
        let roots: Vec<Complex<f64>> = want.iter().map(|&r| Complex::new(r, 0.0)).collect();
        let p = Polynomial::from_roots(&roots).unwrap();
        let got = sorted(p.roots().unwrap());
        for (g, w) in got.iter().zip(want) {
            assert!((g.re - w).abs() <= 1e-9 * w.abs(), "{g} vs {w}");
            assert!(g.im.abs() <= 1e-9 * w.abs());
        }
    }

    #[test]
    fn from_roots_roundtrip_and_errors() {
        let roots = [Complex::new(-1.0, 3.0), Complex::new(-1.0, -3.0)];
        let p = Polynomial::from_roots(&roots).unwrap();
        assert_eq!(p.coeffs_descending(), vec![1.0, 2.0, 10.0]);
        assert!(Polynomial::from_roots(&[Complex::new(-1.0, 3.0)]).is_err());
    }
}
