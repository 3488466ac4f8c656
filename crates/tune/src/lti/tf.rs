//! SISO transfer functions `N(s)/D(s)` with real polynomial numerator and denominator, and
//! their composition (series, parallel, feedback).
//!
//! Composition multiplies polynomials and does not cancel common factors (as Matlab's
//! `series`/`feedback` without `minreal`); the frequency response stays exact, and
//! [`TransferFunction::poles`] then lists the uncancelled factors too. Where exact
//! cancellation matters (the admittance loop), the closed loop is built in state space
//! instead (see `admittance`).

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use super::poly::Polynomial;
use super::FrequencyResponse;
use crate::error::TuneError;

/// A SISO transfer function `num(s)/den(s)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransferFunction {
    num: Polynomial,
    den: Polynomial,
}

impl TransferFunction {
    /// From numerator and denominator polynomials; the denominator must not be zero.
    pub fn new(num: Polynomial, den: Polynomial) -> Result<Self, TuneError> {
        if den.is_zero() {
            return Err(TuneError::InvalidSystem(
                "transfer function denominator is zero".into(),
            ));
        }
        Ok(Self { num, den })
    }

    /// From descending coefficient slices (Matlab `tf(num, den)`).
    pub fn from_descending(num: &[f64], den: &[f64]) -> Result<Self, TuneError> {
        Self::new(
            Polynomial::from_descending(num)?,
            Polynomial::from_descending(den)?,
        )
    }

    /// The constant gain `k`.
    pub fn gain(k: f64) -> Result<Self, TuneError> {
        Self::new(Polynomial::constant(k)?, Polynomial::constant(1.0)?)
    }

    /// Numerator.
    pub fn num(&self) -> &Polynomial {
        &self.num
    }

    /// Denominator.
    pub fn den(&self) -> &Polynomial {
        &self.den
    }

    /// Value at complex `s`.
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        self.num.eval(s) / self.den.eval(s)
    }

    /// True when deg(num) ≤ deg(den).
    pub fn is_proper(&self) -> bool {
        match (self.num.degree(), self.den.degree()) {
            (None, _) => true,
            (Some(n), Some(d)) => n <= d,
            (Some(_), None) => false,
        }
    }

    /// Scaled so the denominator is monic (same system).
    pub fn normalized(&self) -> Self {
        let l = self.den.leading();
        Self {
            num: self.num.scale(1.0 / l),
            den: self.den.scale(1.0 / l),
        }
    }

    /// Poles (roots of the denominator).
    pub fn poles(&self) -> Result<Vec<Complex<f64>>, TuneError> {
        self.den.roots()
    }

    /// Zeros (roots of the numerator); none for a zero numerator.
    pub fn zeros(&self) -> Result<Vec<Complex<f64>>, TuneError> {
        if self.num.is_zero() {
            return Ok(Vec::new());
        }
        self.num.roots()
    }

    /// Residue at a simple pole `p`: `N(p)/D'(p)`. Infinite for a repeated pole.
    pub fn residue(&self, p: Complex<f64>) -> Complex<f64> {
        self.num.eval(p) / self.den.derivative().eval(p)
    }

    /// `other · self` (signal goes through `self` then `other`).
    pub fn series(&self, other: &TransferFunction) -> TransferFunction {
        TransferFunction {
            num: self.num.mul(&other.num),
            den: self.den.mul(&other.den),
        }
    }

    /// `self + other`.
    pub fn parallel(&self, other: &TransferFunction) -> TransferFunction {
        TransferFunction {
            num: self.num.mul(&other.den).add(&other.num.mul(&self.den)),
            den: self.den.mul(&other.den),
        }
    }

    /// Negative feedback of `self` (forward path) with `h` (return path): `G/(1 + G·H)`.
    /// Errors if the loop is algebraically singular (closed-loop denominator zero).
    pub fn feedback(&self, h: &TransferFunction) -> Result<TransferFunction, TuneError> {
        let den = self.den.mul(&h.den).add(&self.num.mul(&h.num));
        Self::new(self.num.mul(&h.den), den)
    }

    /// Unity negative feedback `G/(1 + G)`.
    pub fn unity_feedback(&self) -> Result<TransferFunction, TuneError> {
        let den = self.den.add(&self.num);
        Self::new(self.num.clone(), den)
    }
}

impl FrequencyResponse for TransferFunction {
    fn response(&self, omega: f64) -> Complex<f64> {
        self.eval(Complex::new(0.0, omega))
    }

    fn dc_gain(&self) -> Result<f64, TuneError> {
        let d = self.den.coeff(0);
        let n = self.num.coeff(0);
        if d == 0.0 {
            if n == 0.0 {
                // cancel common powers of s
                let kn = self.num.coeffs().iter().take_while(|&&c| c == 0.0).count();
                let kd = self.den.coeffs().iter().take_while(|&&c| c == 0.0).count();
                if kn >= kd {
                    return if kn > kd {
                        Ok(0.0)
                    } else {
                        Ok(self.num.coeff(kn) / self.den.coeff(kd))
                    };
                }
            }
            return Err(TuneError::DcGain(
                "transfer function has a pole at s = 0".into(),
            ));
        }
        Ok(n / d)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_response_and_dc() {
        // 1/(τ s + 1), τ = 0.5
        let g = TransferFunction::from_descending(&[1.0], &[0.5, 1.0]).unwrap();
        let w = 2.0; // = 1/τ: |G| = 1/√2, phase −45°
        let r = g.response(w);
        assert!((r.norm() - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-14);
        assert!((r.arg().to_degrees() + 45.0).abs() < 1e-12);
        assert_eq!(g.dc_gain().unwrap(), 1.0);
        let integ = TransferFunction::from_descending(&[1.0], &[1.0, 0.0]).unwrap();
        assert!(matches!(integ.dc_gain(), Err(TuneError::DcGain(_))));
        // s/s has DC gain 1, s²/s has 0
        let ss = TransferFunction::from_descending(&[1.0, 0.0], &[1.0, 0.0]).unwrap();
        assert_eq!(ss.dc_gain().unwrap(), 1.0);
        assert!(TransferFunction::from_descending(&[1.0], &[0.0]).is_err());
    }

    #[test]
    fn feedback_of_integrator_is_first_order() {
        // K/s in unity feedback = K/(s + K): pole at -K
        let k = 3.0;
        let g = TransferFunction::from_descending(&[k], &[1.0, 0.0]).unwrap();
        let cl = g.unity_feedback().unwrap();
        let p = cl.poles().unwrap();
        assert_eq!(p.len(), 1);
        assert!((p[0].re + k).abs() < 1e-14);
        // feedback with H = 1 equals unity feedback
        let cl2 = g.feedback(&TransferFunction::gain(1.0).unwrap()).unwrap();
        for w in [0.1, 1.0, 10.0] {
            assert!((cl.response(w) - cl2.response(w)).norm() < 1e-14);
        }
    }

    #[test]
    fn mass_under_pd_feedback_is_second_order() {
        // plant 1/(m s²), controller kp + kd s: closed loop (kd s + kp)/(m s² + kd s + kp)
        let (m, kp, kd) = (2.0, 8.0, 4.0);
        let plant = TransferFunction::from_descending(&[1.0], &[m, 0.0, 0.0]).unwrap();
        let ctrl = TransferFunction::from_descending(&[kd, kp], &[1.0]).unwrap();
        let cl = ctrl.series(&plant).unity_feedback().unwrap();
        let want = TransferFunction::from_descending(&[kd, kp], &[m, kd, kp]).unwrap();
        for w in [0.01, 0.5, 2.0, 30.0] {
            assert!((cl.response(w) - want.response(w)).norm() < 1e-13);
        }
        // ωn = 2, ζ = kd/(2√(m kp)) = 0.5 → poles -1 ± j√3
        let mut p = cl.poles().unwrap();
        p.sort_by(|a, b| a.im.partial_cmp(&b.im).unwrap());
        assert!((p[0] - Complex::new(-1.0, -3f64.sqrt())).norm() < 1e-12);
        assert!((p[1] - Complex::new(-1.0, 3f64.sqrt())).norm() < 1e-12);
    }

    #[test]
    fn parallel_adds_responses_and_residue_of_simple_pole() {
        let a = TransferFunction::from_descending(&[1.0], &[1.0, 1.0]).unwrap();
        let b = TransferFunction::from_descending(&[2.0], &[1.0, 3.0]).unwrap();
        let p = a.parallel(&b);
        for w in [0.2, 4.0] {
            assert!((p.response(w) - a.response(w) - b.response(w)).norm() < 1e-14);
        }
        // residue of p at -1 is 1, at -3 is 2 (partial fractions)
        assert!((p.residue(Complex::new(-1.0, 0.0)).re - 1.0).abs() < 1e-14);
        assert!((p.residue(Complex::new(-3.0, 0.0)).re - 2.0).abs() < 1e-14);
    }
}
