//! Frequency-domain and pole analyses: −3 dB bandwidth, dominant poles (damping ratio and
//! natural frequency), Bode data.
//!
//! **Bandwidth** is the first frequency at which `|G(jω)|` falls below `|G(0)|/√2`
//! (−3 dB from the DC gain), found on a logarithmic grid and refined by bisection in
//! `log ω`. A resonant peak above the DC gain before the roll-off is allowed (the loops
//! of Appendix A peak slightly); a later resonance after the first crossing does not
//! change the result.
//!
//! **Dominant poles.** Each pole `p` of `N/D` contributes `(r/p)·e^{pt}` to the step
//! response (`r = N(p)/D'(p)` its residue). Poles whose modal weight `|r/p|` is below
//! `min_modal_weight` times the largest weight are considered cancelled by a nearby zero
//! (the slow integral pole of (A.1) sits within 1 % of the zero `≈ −K_I/K_P`). Among the
//! remaining poles, the one with the smallest `|Re p|` (slowest decay) dominates: a complex
//! pair gives `ω_n = |p|`, `ζ = −Re p/|p|`; two real poles give the equivalent second order
//! `ω_n = √(p₁p₂)`, `ζ = −(p₁+p₂)/(2ω_n)` (≥ 1); a lone real pole is reported as
//! [`DominantKind::SingleReal`] with `ζ = 1` (non-oscillatory) and `ω_n = |p|`.

use nalgebra::Complex;
use serde::{Deserialize, Serialize};

use super::tf::TransferFunction;
use super::FrequencyResponse;
use crate::error::{check_positive, check_range, TuneError};

/// A complex number in results (serializable as `{"re": .., "im": ..}`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ComplexValue {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl From<Complex<f64>> for ComplexValue {
    fn from(z: Complex<f64>) -> Self {
        Self { re: z.re, im: z.im }
    }
}

/// Converts and sorts (by real part, then imaginary part) for stable output.
pub fn to_values(v: &[Complex<f64>]) -> Vec<ComplexValue> {
    let mut out: Vec<ComplexValue> = v.iter().map(|&z| z.into()).collect();
    out.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    out
}

/// Options of the bandwidth search.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct BandwidthOptions {
    /// Lowest frequency searched, rad/s. Range (0, omega_max). Default 1e-3.
    pub omega_min: f64,
    /// Highest frequency searched, rad/s. Default 1e6.
    pub omega_max: f64,
    /// Grid density, points per decade. Range [5, 10000]. Default 100.
    pub points_per_decade: f64,
    /// Relative tolerance of the bisection on ω. Range [1e-14, 1e-2]. Default 1e-10.
    pub rel_tol: f64,
}

impl Default for BandwidthOptions {
    fn default() -> Self {
        Self {
            omega_min: 1e-3,
            omega_max: 1e6,
            points_per_decade: 100.0,
            rel_tol: 1e-10,
        }
    }
}

impl BandwidthOptions {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_positive("omega_min", self.omega_min)?;
        check_range("omega_max", self.omega_max, self.omega_min * 1.0001, 1e12)?;
        check_range("points_per_decade", self.points_per_decade, 5.0, 1e4)?;
        check_range("rel_tol", self.rel_tol, 1e-14, 1e-2)?;
        Ok(())
    }
}

/// −3 dB bandwidth in rad/s (see the module doc). Errors: zero or non-finite DC gain
/// ([`TuneError::Bandwidth`]), the response already below −3 dB at `omega_min`
/// ([`TuneError::BandwidthBelowSearch`]), or no crossing below `omega_max`.
pub fn bandwidth<S: FrequencyResponse + ?Sized>(
    sys: &S,
    opts: &BandwidthOptions,
) -> Result<f64, TuneError> {
    opts.validate()?;
    let dc = sys.dc_gain()?.abs();
    if dc == 0.0 || !dc.is_finite() {
        return Err(TuneError::Bandwidth(format!(
            "DC gain is {dc}; the −3 dB bandwidth is defined relative to a finite nonzero DC gain"
        )));
    }
    let thr = dc * std::f64::consts::FRAC_1_SQRT_2;
    let below = |w: f64| -> Result<bool, TuneError> {
        let m = sys.response(w).norm();
        if !m.is_finite() {
            return Err(TuneError::Bandwidth(format!(
                "response is not finite at ω = {w} rad/s (pole on the imaginary axis)"
            )));
        }
        Ok(m < thr)
    };
    let (lmin, lmax) = (opts.omega_min.ln(), opts.omega_max.ln());
    let n = ((lmax - lmin) / std::f64::consts::LN_10 * opts.points_per_decade).ceil() as usize;
    let n = n.max(2);
    if below(opts.omega_min)? {
        return Err(TuneError::BandwidthBelowSearch {
            omega_min: opts.omega_min,
        });
    }
    let mut prev = lmin;
    for i in 1..=n {
        let l = lmin + (lmax - lmin) * i as f64 / n as f64;
        if below(l.exp())? {
            // bisection in log ω between prev (above) and l (below)
            let (mut lo, mut hi) = (prev, l);
            while hi - lo > opts.rel_tol {
                let mid = 0.5 * (lo + hi);
                if below(mid.exp())? {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Ok((0.5 * (lo + hi)).exp());
        }
        prev = l;
    }
    Err(TuneError::Bandwidth(format!(
        "no −3 dB crossing below {} rad/s",
        opts.omega_max
    )))
}

/// Which poles dominate (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DominantKind {
    /// A complex-conjugate pair.
    ComplexPair,
    /// Two real poles, reported as the equivalent (overdamped) second order.
    RealPair,
    /// A single real pole (first-order behaviour), ζ reported as 1.
    SingleReal,
}

/// Options of [`dominant_poles`].
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct DominantOptions {
    /// A pole whose step-response weight `|r/p|` is below this fraction of the largest is
    /// treated as cancelled by a zero. Range [0, 1). Default 0.05.
    pub min_modal_weight: f64,
}

impl Default for DominantOptions {
    fn default() -> Self {
        Self {
            min_modal_weight: 0.05,
        }
    }
}

impl DominantOptions {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_range("min_modal_weight", self.min_modal_weight, 0.0, 0.999)
    }
}

/// The dominant poles of a transfer function.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DominantPoles {
    /// Kind of dominant mode.
    pub kind: DominantKind,
    /// Natural frequency, rad/s.
    pub natural_frequency_rad_s: f64,
    /// Damping ratio (negative if unstable; 1 for [`DominantKind::SingleReal`]).
    pub damping_ratio: f64,
    /// The dominant pole(s).
    pub poles: Vec<ComplexValue>,
    /// The least-damped complex pair among all poles (ω_n rad/s, ζ), if any.
    pub least_damped_pair: Option<(f64, f64)>,
    /// Poles judged cancelled by zeros (weight below the threshold).
    pub cancelled_poles: Vec<ComplexValue>,
}

/// Dominant poles of `tf` (see the module doc). Errors on a zero numerator or no poles.
pub fn dominant_poles(
    tf: &TransferFunction,
    opts: &DominantOptions,
) -> Result<DominantPoles, TuneError> {
    opts.validate()?;
    if tf.num().is_zero() {
        return Err(TuneError::InvalidSystem(
            "dominant poles of a zero transfer function".into(),
        ));
    }
    let poles = tf.poles()?;
    if poles.is_empty() {
        return Err(TuneError::InvalidSystem(
            "transfer function has no poles".into(),
        ));
    }
    let weights: Vec<f64> = poles
        .iter()
        .map(|&p| {
            let r = tf.residue(p);
            let w = r.norm() / p.norm();
            if w.is_nan() {
                f64::INFINITY
            } else {
                w
            }
        })
        .collect();
    let max_finite = weights
        .iter()
        .copied()
        .filter(|w| w.is_finite())
        .fold(0.0, f64::max);
    let mut significant = Vec::new();
    let mut cancelled = Vec::new();
    for (&p, &w) in poles.iter().zip(&weights) {
        if !w.is_finite() || max_finite == 0.0 || w >= opts.min_modal_weight * max_finite {
            significant.push(p);
        } else {
            cancelled.push(p);
        }
    }
    significant.sort_by(|a, b| {
        a.re.abs()
            .total_cmp(&b.re.abs())
            .then(a.im.total_cmp(&b.im))
    });
    let least_damped_pair = poles
        .iter()
        .filter(|p| p.im > 0.0)
        .map(|p| (p.norm(), -p.re / p.norm()))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    // significant is non-empty: weights are all finite-or-inf and the max element passes.
    let first = significant[0];
    let (kind, wn, zeta, dom) = if first.im != 0.0 {
        let p = Complex::new(first.re, first.im.abs());
        (
            DominantKind::ComplexPair,
            p.norm(),
            -p.re / p.norm(),
            vec![p, p.conj()],
        )
    } else {
        match significant.get(1) {
            Some(&q) if q.im == 0.0 => {
                let wn = (first.re * q.re).abs().sqrt();
                (
                    DominantKind::RealPair,
                    wn,
                    if wn > 0.0 {
                        -(first.re + q.re) / (2.0 * wn)
                    } else {
                        1.0
                    },
                    vec![first, q],
                )
            }
            _ => (DominantKind::SingleReal, first.norm(), 1.0, vec![first]),
        }
    };
    Ok(DominantPoles {
        kind,
        natural_frequency_rad_s: wn,
        damping_ratio: zeta,
        poles: to_values(&dom),
        least_damped_pair,
        cancelled_poles: to_values(&cancelled),
    })
}

/// Bode data on a log grid: magnitude in dB, phase in degrees (unwrapped, continuous
/// from the lowest frequency), frequency in Hz and rad/s.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodeData {
    /// Frequencies, Hz.
    pub frequency_hz: Vec<f64>,
    /// Magnitude, dB (20 log10 |G|).
    pub magnitude_db: Vec<f64>,
    /// Phase, degrees, unwrapped.
    pub phase_deg: Vec<f64>,
}

/// A log-spaced frequency grid in Hz.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct FrequencyGrid {
    /// Lowest frequency, Hz, > 0. Default 0.01.
    pub f_min_hz: f64,
    /// Highest frequency, Hz, > f_min_hz. Default 1000.
    pub f_max_hz: f64,
    /// Number of points, [2, 100000]. Default 500.
    pub points: usize,
}

impl Default for FrequencyGrid {
    fn default() -> Self {
        Self {
            f_min_hz: 0.01,
            f_max_hz: 1000.0,
            points: 500,
        }
    }
}

impl FrequencyGrid {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_positive("f_min_hz", self.f_min_hz)?;
        check_range("f_max_hz", self.f_max_hz, self.f_min_hz * 1.0001, 1e12)?;
        check_range("points", self.points as f64, 2.0, 1e5)?;
        Ok(())
    }

    /// The grid, Hz.
    pub fn frequencies_hz(&self) -> Vec<f64> {
        let (a, b) = (self.f_min_hz.ln(), self.f_max_hz.ln());
        (0..self.points)
            .map(|i| (a + (b - a) * i as f64 / (self.points - 1) as f64).exp())
            .collect()
    }
}

/// Bode data of `sys` on `grid`.
pub fn bode<S: FrequencyResponse + ?Sized>(
    sys: &S,
    grid: &FrequencyGrid,
) -> Result<BodeData, TuneError> {
    grid.validate()?;
    let f = grid.frequencies_hz();
    let mut mag = Vec::with_capacity(f.len());
    let mut ph = Vec::with_capacity(f.len());
    let mut prev: Option<f64> = None;
    for &fh in &f {
        let g = sys.response(2.0 * std::f64::consts::PI * fh);
        if !g.re.is_finite() || !g.im.is_finite() {
            return Err(TuneError::InvalidSystem(format!(
                "frequency response not finite at {fh} Hz"
            )));
        }
        mag.push(20.0 * g.norm().log10());
        let mut p = g.arg().to_degrees();
        if let Some(q) = prev {
            while p - q > 180.0 {
                p -= 360.0;
            }
            while p - q < -180.0 {
                p += 360.0;
            }
        }
        prev = Some(p);
        ph.push(p);
    }
    Ok(BodeData {
        frequency_hz: f,
        magnitude_db: mag,
        phase_deg: ph,
    })
}

/// Closed-form −3 dB bandwidth of the standard second order `ω_n²/(s² + 2ζω_n s + ω_n²)`,
/// rad/s: `ω_n √(1 − 2ζ² + √(4ζ⁴ − 4ζ² + 2))`. Used by tests and as a design estimate.
pub fn second_order_bandwidth(natural_frequency: f64, damping_ratio: f64) -> f64 {
    let z2 = damping_ratio * damping_ratio;
    natural_frequency * (1.0 - 2.0 * z2 + (4.0 * z2 * z2 - 4.0 * z2 + 2.0).sqrt()).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn first_order_bandwidth_is_inverse_time_constant() {
        for tau in [0.01, 0.5, 20.0] {
            let g = TransferFunction::from_descending(&[3.0], &[tau, 1.0]).unwrap();
            let bw = bandwidth(&g, &BandwidthOptions::default()).unwrap();
            assert!((bw * tau - 1.0).abs() < 1e-8, "tau={tau} bw={bw}");
        }
    }

    #[test]
    fn second_order_bandwidth_matches_closed_form() {
        let wn = 7.0;
        for zeta in [0.2, 0.5, std::f64::consts::FRAC_1_SQRT_2, 1.0, 2.0] {
            let g = TransferFunction::from_descending(&[wn * wn], &[1.0, 2.0 * zeta * wn, wn * wn])
                .unwrap();
            let bw = bandwidth(&g, &BandwidthOptions::default()).unwrap();
            let want = second_order_bandwidth(wn, zeta);
            assert!((bw - want).abs() < 1e-8 * want, "ζ={zeta}: {bw} vs {want}");
        }
        // ζ = 1/√2 (the thesis's 0.707) has ω_bw = ω_n exactly
        assert!((second_order_bandwidth(wn, std::f64::consts::FRAC_1_SQRT_2) - wn).abs() < 1e-12);
        // and 0.707 itself within 0.1 %
        let g = TransferFunction::from_descending(&[wn * wn], &[1.0, 2.0 * 0.707 * wn, wn * wn])
            .unwrap();
        let bw = bandwidth(&g, &BandwidthOptions::default()).unwrap();
        assert!((bw / wn - 1.0).abs() < 1e-3);
    }

    #[test]
    fn bandwidth_errors() {
        let integ = TransferFunction::from_descending(&[1.0], &[1.0, 0.0]).unwrap();
        assert!(matches!(
            bandwidth(&integ, &BandwidthOptions::default()),
            Err(TuneError::DcGain(_))
        ));
        let hp = TransferFunction::from_descending(&[1.0, 0.0], &[1.0, 1.0]).unwrap();
        assert!(matches!(
            bandwidth(&hp, &BandwidthOptions::default()),
            Err(TuneError::Bandwidth(_))
        ));
        let slow = TransferFunction::from_descending(&[1.0], &[1e5, 1.0]).unwrap();
        assert!(matches!(
            bandwidth(&slow, &BandwidthOptions::default()),
            Err(TuneError::BandwidthBelowSearch { .. })
        ));
        // a very fast pole: no crossing below omega_max
        let fast = TransferFunction::from_descending(&[1.0], &[1e-9, 1.0]).unwrap();
        assert!(matches!(
            bandwidth(&fast, &BandwidthOptions::default()),
            Err(TuneError::Bandwidth(_))
        ));
        let bad = BandwidthOptions {
            omega_min: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            bandwidth(&fast, &bad),
            Err(TuneError::InvalidParameter { .. })
        ));
    }

    #[test]
    fn dominant_poles_of_second_order_and_with_far_pole() {
        let (wn, zeta) = (3.0, 0.4);
        let g = TransferFunction::from_descending(&[wn * wn], &[1.0, 2.0 * zeta * wn, wn * wn])
            .unwrap();
        let d = dominant_poles(&g, &DominantOptions::default()).unwrap();
        assert_eq!(d.kind, DominantKind::ComplexPair);
        assert!((d.natural_frequency_rad_s - wn).abs() < 1e-12);
        assert!((d.damping_ratio - zeta).abs() < 1e-12);
        // add a far pole at -100: pair still dominant
        let far = TransferFunction::from_descending(&[100.0], &[1.0, 100.0]).unwrap();
        let d = dominant_poles(&g.series(&far), &DominantOptions::default()).unwrap();
        assert_eq!(d.kind, DominantKind::ComplexPair);
        assert!((d.damping_ratio - zeta).abs() < 1e-10);
        // overdamped: (s+1)(s+4) → ω_n = 2, ζ = 5/4
        let od = TransferFunction::from_descending(&[4.0], &[1.0, 5.0, 4.0]).unwrap();
        let d = dominant_poles(&od, &DominantOptions::default()).unwrap();
        assert_eq!(d.kind, DominantKind::RealPair);
        assert!((d.natural_frequency_rad_s - 2.0).abs() < 1e-12);
        assert!((d.damping_ratio - 1.25).abs() < 1e-12);
    }

    #[test]
    fn near_cancelled_pole_is_ignored_but_uncancelled_slow_pole_dominates() {
        let (wn, zeta) = (3.0, 0.5);
        let pair = TransferFunction::from_descending(&[wn * wn], &[1.0, 2.0 * zeta * wn, wn * wn])
            .unwrap();
        // (s + 0.0505)/(s + 0.05) * 0.05/0.0505: pole at -0.05 nearly cancelled by a zero
        let lag = TransferFunction::from_descending(&[0.05 / 0.0505, 0.05], &[1.0, 0.05]).unwrap();
        let d = dominant_poles(&pair.series(&lag), &DominantOptions::default()).unwrap();
        assert_eq!(d.kind, DominantKind::ComplexPair);
        assert!((d.damping_ratio - zeta).abs() < 1e-9);
        assert_eq!(d.cancelled_poles.len(), 1);
        // a plain slow pole (no zero) is dominant and first order
        let slow = TransferFunction::from_descending(&[0.05], &[1.0, 0.05]).unwrap();
        let d = dominant_poles(&pair.series(&slow), &DominantOptions::default()).unwrap();
        assert_eq!(d.kind, DominantKind::SingleReal);
        assert!((d.natural_frequency_rad_s - 0.05).abs() < 1e-12);
        let (w, z) = d.least_damped_pair.unwrap();
        assert!((w - wn).abs() < 1e-9 && (z - zeta).abs() < 1e-9);
    }

    #[test]
    fn bode_of_integrator_and_phase_unwrap() {
        let integ = TransferFunction::from_descending(&[1.0], &[1.0, 0.0]).unwrap();
        let grid = FrequencyGrid {
            f_min_hz: 0.1,
            f_max_hz: 10.0,
            points: 3,
        };
        let b = bode(&integ, &grid).unwrap();
        for (f, m) in b.frequency_hz.iter().zip(&b.magnitude_db) {
            let want = -20.0 * (2.0 * std::f64::consts::PI * f).log10();
            assert!((m - want).abs() < 1e-12);
        }
        assert!(b.phase_deg.iter().all(|p| (p + 90.0).abs() < 1e-12));
        // fourth order lag: phase goes continuously to −360°
        let p4 = TransferFunction::from_descending(&[1.0], &[1.0, 4.0, 6.0, 4.0, 1.0]).unwrap();
        let b = bode(
            &p4,
            &FrequencyGrid {
                f_min_hz: 1e-3,
                f_max_hz: 1e3,
                points: 400,
            },
        )
        .unwrap();
        let last = *b.phase_deg.last().unwrap();
        assert!((last + 360.0).abs() < 1.0, "{last}");
        assert!(b.phase_deg.windows(2).all(|w| w[1] <= w[0] + 1e-9));
    }
}
