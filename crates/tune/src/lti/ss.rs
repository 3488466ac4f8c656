//! SISO state-space models `ẋ = A x + B u`, `y = C x + D u`, their frequency response,
//! poles, DC gain, composition and conversion to a transfer function.
//!
//! Frequency response is `C (jωI − A)⁻¹ B + D` by a complex LU solve at each frequency,
//! never through polynomial coefficients, so it stays accurate for stiff mass-spring
//! models whose characteristic polynomial is badly conditioned.
//!
//! State space → transfer function (SISO) uses the exact determinant identity
//! `C adj(sI − A) B = det(sI − A + B C) − det(sI − A)`, so
//! `N(s) = χ(A − BC) − χ(A) + D χ(A)` and `D(s) = χ(A)`, with each characteristic
//! polynomial χ built from balanced eigenvalues. This costs two eigenvalue problems and is
//! backward stable in the eigenvalues; Faddeev–Leverrier was rejected because it forms
//! traces of powers of A, which for these models (entries from 1e-3 to 5e6) lose every
//! digit of the low-order coefficients; interpolating `C(sI−A)⁻¹B` at sample points was
//! rejected because the Vandermonde system is as badly scaled as the coefficients.

use nalgebra::{Complex, DMatrix, DVector, RowDVector};
use serde::{Deserialize, Serialize};

use super::eig::eigenvalues;
use super::poly::Polynomial;
use super::tf::TransferFunction;
use super::FrequencyResponse;
use crate::error::TuneError;

/// A SISO continuous-time state-space model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateSpace {
    /// State matrix, n×n.
    pub a: DMatrix<f64>,
    /// Input vector, n.
    pub b: DVector<f64>,
    /// Output row, n.
    pub c: RowDVector<f64>,
    /// Feedthrough.
    pub d: f64,
}

impl StateSpace {
    /// Builds and validates (sizes consistent, all entries finite).
    pub fn new(
        a: DMatrix<f64>,
        b: DVector<f64>,
        c: RowDVector<f64>,
        d: f64,
    ) -> Result<Self, TuneError> {
        let n = a.nrows();
        if a.ncols() != n || b.len() != n || c.len() != n {
            return Err(TuneError::InvalidSystem(format!(
                "state-space sizes: A {}x{}, B {}, C {}",
                a.nrows(),
                a.ncols(),
                b.len(),
                c.len()
            )));
        }
        if a.iter()
            .chain(b.iter())
            .chain(c.iter())
            .any(|v| !v.is_finite())
            || !d.is_finite()
        {
            return Err(TuneError::InvalidSystem(
                "state-space model has a NaN or infinite entry".into(),
            ));
        }
        Ok(Self { a, b, c, d })
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// Poles = eigenvalues of A.
    pub fn poles(&self) -> Result<Vec<Complex<f64>>, TuneError> {
        eigenvalues(&self.a)
    }

    /// True when every pole has a strictly negative real part.
    pub fn is_stable(&self) -> Result<bool, TuneError> {
        Ok(self.poles()?.iter().all(|p| p.re < 0.0))
    }

    /// Value of the transfer function at complex `s`: `C (sI − A)⁻¹ B + D`. Returns an
    /// infinite/NaN value when `s` is an eigenvalue of A.
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        let n = self.order();
        if n == 0 {
            return Complex::new(self.d, 0.0);
        }
        let m = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| {
            let v = Complex::new(-self.a[(i, j)], 0.0);
            if i == j {
                v + s
            } else {
                v
            }
        });
        let rhs = DVector::<Complex<f64>>::from_fn(n, |i, _| Complex::new(self.b[i], 0.0));
        match m.lu().solve(&rhs) {
            Some(x) => {
                let mut y = Complex::new(self.d, 0.0);
                for i in 0..n {
                    y += x[i] * self.c[i];
                }
                y
            }
            None => Complex::new(f64::INFINITY, 0.0),
        }
    }

    /// Series connection: `self` then `next` (`y = next(self(u))`).
    pub fn series(&self, next: &StateSpace) -> StateSpace {
        let (n1, n2) = (self.order(), next.order());
        let n = n1 + n2;
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&next.a);
        // x2' = A2 x2 + B2 (C1 x1 + D1 u)
        a.view_mut((n1, 0), (n2, n1))
            .copy_from(&(&next.b * &self.c));
        let mut b = DVector::zeros(n);
        b.rows_mut(0, n1).copy_from(&self.b);
        b.rows_mut(n1, n2).copy_from(&(&next.b * self.d));
        let mut c = RowDVector::zeros(n);
        c.columns_mut(0, n1).copy_from(&(&self.c * next.d));
        c.columns_mut(n1, n2).copy_from(&next.c);
        StateSpace {
            a,
            b,
            c,
            d: self.d * next.d,
        }
    }

    /// Parallel connection `self + other`.
    pub fn parallel(&self, other: &StateSpace) -> StateSpace {
        let (n1, n2) = (self.order(), other.order());
        let n = n1 + n2;
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&other.a);
        let mut b = DVector::zeros(n);
        b.rows_mut(0, n1).copy_from(&self.b);
        b.rows_mut(n1, n2).copy_from(&other.b);
        let mut c = RowDVector::zeros(n);
        c.columns_mut(0, n1).copy_from(&self.c);
        c.columns_mut(n1, n2).copy_from(&other.c);
        StateSpace {
            a,
            b,
            c,
            d: self.d + other.d,
        }
    }

    /// Negative feedback: forward `self` (G), return `h` (H): `y = G u`, `u = r − H y`.
    /// Errors when `1 + D_G D_H = 0` (algebraic loop with no solution).
    pub fn feedback(&self, h: &StateSpace) -> Result<StateSpace, TuneError> {
        let e_den = 1.0 + self.d * h.d;
        if e_den.abs() < 1e-14 {
            return Err(TuneError::InvalidSystem(
                "feedback loop is algebraically singular (1 + Dg·Dh = 0)".into(),
            ));
        }
        let e = 1.0 / e_den;
        let (ng, nh) = (self.order(), h.order());
        let n = ng + nh;
        // y = E (Cg xg − Dg Ch xh + Dg r); u = r − Ch xh − Dh y
        let cy_g = &self.c * e;
        let cy_h = &h.c * (-self.d * e);
        let dy = self.d * e;
        // u = −Dh cy_g xg + (−Ch − Dh cy_h) xh + (1 − Dh dy) r
        let cu_g = &cy_g * (-h.d);
        let cu_h = -(&h.c) - &cy_h * h.d;
        let du = 1.0 - h.d * dy;
        let mut a = DMatrix::zeros(n, n);
        // xg' = Ag xg + Bg u
        a.view_mut((0, 0), (ng, ng))
            .copy_from(&(&self.a + &self.b * &cu_g));
        a.view_mut((0, ng), (ng, nh)).copy_from(&(&self.b * &cu_h));
        // xh' = Ah xh + Bh y
        a.view_mut((ng, 0), (nh, ng)).copy_from(&(&h.b * &cy_g));
        a.view_mut((ng, ng), (nh, nh))
            .copy_from(&(&h.a + &h.b * &cy_h));
        let mut b = DVector::zeros(n);
        b.rows_mut(0, ng).copy_from(&(&self.b * du));
        b.rows_mut(ng, nh).copy_from(&(&h.b * dy));
        let mut c = RowDVector::zeros(n);
        c.columns_mut(0, ng).copy_from(&cy_g);
        c.columns_mut(ng, nh).copy_from(&cy_h);
        Ok(StateSpace { a, b, c, d: dy })
    }

    /// Transfer function of this SISO model (see the module doc for the method).
    pub fn to_transfer_function(&self) -> Result<TransferFunction, TuneError> {
        let n = self.order();
        if n == 0 {
            return TransferFunction::gain(self.d);
        }
        let chi_a = Polynomial::from_roots(&eigenvalues(&self.a)?)?;
        let a_bc = &self.a - &self.b * &self.c;
        let chi_abc = Polynomial::from_roots(&eigenvalues(&a_bc)?)?;
        // N = χ(A−BC) − χ(A) + D χ(A); the s^n terms cancel exactly (both monic).
        let mut coeffs: Vec<f64> = (0..=n)
            .map(|k| chi_abc.coeff(k) - chi_a.coeff(k) + self.d * chi_a.coeff(k))
            .collect();
        coeffs[n] = self.d;
        TransferFunction::new(Polynomial::new(coeffs)?, chi_a)
    }
}

impl FrequencyResponse for StateSpace {
    fn response(&self, omega: f64) -> Complex<f64> {
        self.eval(Complex::new(0.0, omega))
    }

    fn dc_gain(&self) -> Result<f64, TuneError> {
        let n = self.order();
        if n == 0 {
            return Ok(self.d);
        }
        let lu = self.a.clone().lu();
        match lu.solve(&self.b) {
            Some(x) if x.iter().all(|v| v.is_finite()) => Ok(self.d - (&self.c * x)[0]),
            _ => Err(TuneError::DcGain(
                "state matrix is singular (pole at s = 0)".into(),
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mass-spring-damper, input force, output position: 1/(m s² + c s + k).
    fn msd(m: f64, c: f64, k: f64) -> StateSpace {
        StateSpace::new(
            DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -k / m, -c / m]),
            DVector::from_vec(vec![0.0, 1.0 / m]),
            RowDVector::from_vec(vec![1.0, 0.0]),
            0.0,
        )
        .unwrap()
    }

    fn first_order(tau: f64, k: f64) -> StateSpace {
        StateSpace::new(
            DMatrix::from_element(1, 1, -1.0 / tau),
            DVector::from_element(1, k / tau),
            RowDVector::from_element(1, 1.0),
            0.0,
        )
        .unwrap()
    }

    #[test]
    fn msd_response_matches_closed_form() {
        let (m, c, k) = (3.0, 2.0, 50.0);
        let g = msd(m, c, k);
        for w in [0.0, 0.3, 4.0, 40.0] {
            let want = Complex::new(1.0, 0.0) / Complex::new(k - m * w * w, c * w);
            assert!((g.response(w) - want).norm() < 1e-14 * (1.0 + want.norm()));
        }
        assert!((g.dc_gain().unwrap() - 1.0 / k).abs() < 1e-15);
        let tf = g.to_transfer_function().unwrap().normalized();
        assert!(tf.num().degree() == Some(0));
        assert!((tf.num().coeff(0) - 1.0 / m).abs() < 1e-12);
        assert!((tf.den().coeff(1) - c / m).abs() < 1e-12);
        assert!((tf.den().coeff(0) - k / m).abs() < 1e-12);
    }

    #[test]
    fn conversion_to_tf_preserves_response_of_stiff_chain() {
        // three masses on stiff springs with widely different scales, force on the first,
        // output the spring force between masses 1 and 2 (nonzero numerator of degree 2).
        let (m1, m2, m3) = (700.0, 1.0, 150.0);
        let (k1, k2, k3) = (5e6, 5.5e5, 2.7e6);
        let (c1, c2, c3) = (500.0, 5000.0, 5000.0);
        let b0 = 3.0e4;
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(6, 6, &[
            0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 1.0, 0.0,
            0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
            -k1 / m1, k1 / m1, 0.0, -(b0 + c1) / m1, c1 / m1, 0.0,
            k1 / m2, -(k1 + k2) / m2, k2 / m2, c1 / m2, -(c1 + c2) / m2, c2 / m2,
            0.0, k2 / m3, -(k2 + k3) / m3, 0.0, c2 / m3, -(c2 + c3) / m3,
        ]);
        let g = StateSpace::new(
            a,
            DVector::from_vec(vec![0.0, 0.0, 0.0, 1.0 / m1, 0.0, 0.0]),
            RowDVector::from_vec(vec![k1, -k1, 0.0, 0.0, 0.0, 0.0]),
            0.0,
        )
        .unwrap();
        let tf = g.to_transfer_function().unwrap();
        for w in [0.5, 5.0, 50.0, 500.0, 5000.0] {
            let a = g.response(w);
            let b = tf.response(w);
            assert!((a - b).norm() <= 1e-6 * a.norm(), "w={w}: {a} vs {b}");
        }
    }

    #[test]
    fn series_parallel_feedback_match_transfer_functions() {
        let g1 = msd(1.0, 0.4, 4.0);
        let g2 = first_order(0.2, 3.0);
        let t1 = g1.to_transfer_function().unwrap();
        let t2 = g2.to_transfer_function().unwrap();
        let s = g1.series(&g2);
        let p = g1.parallel(&g2);
        let f = g1.feedback(&g2).unwrap();
        let ts = t1.series(&t2);
        let tp = t1.parallel(&t2);
        let tfb = t1.feedback(&t2).unwrap();
        for w in [0.1, 1.0, 2.0, 7.0] {
            assert!((s.response(w) - ts.response(w)).norm() < 1e-12);
            assert!((p.response(w) - tp.response(w)).norm() < 1e-12);
            assert!((f.response(w) - tfb.response(w)).norm() < 1e-12);
        }
        // feedback with feedthrough: G = 2 (static), H = 0.5 → 2/(1+1) = 1
        let k2 = StateSpace::new(
            DMatrix::zeros(0, 0),
            DVector::zeros(0),
            RowDVector::zeros(0),
            2.0,
        )
        .unwrap();
        let k05 = StateSpace::new(
            DMatrix::zeros(0, 0),
            DVector::zeros(0),
            RowDVector::zeros(0),
            0.5,
        )
        .unwrap();
        assert!((k2.feedback(&k05).unwrap().dc_gain().unwrap() - 1.0).abs() < 1e-15);
        let km2 = StateSpace::new(
            DMatrix::zeros(0, 0),
            DVector::zeros(0),
            RowDVector::zeros(0),
            -2.0,
        )
        .unwrap();
        assert!(k05.feedback(&km2).is_err());
    }

    #[test]
    fn errors_on_bad_sizes_nan_and_integrator_dc() {
        assert!(StateSpace::new(
            DMatrix::zeros(2, 2),
            DVector::zeros(3),
            RowDVector::zeros(2),
            0.0
        )
        .is_err());
        assert!(StateSpace::new(
            DMatrix::from_element(1, 1, f64::NAN),
            DVector::zeros(1),
            RowDVector::zeros(1),
            0.0
        )
        .is_err());
        let integ = StateSpace::new(
            DMatrix::zeros(1, 1),
            DVector::from_element(1, 1.0),
            RowDVector::from_element(1, 1.0),
            0.0,
        )
        .unwrap();
        assert!(matches!(integ.dc_gain(), Err(TuneError::DcGain(_))));
        assert!(!integ.is_stable().unwrap());
    }
}
