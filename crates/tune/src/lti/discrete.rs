//! Sampled-data systems and loop margins: zero-order-hold discretisation, discrete SISO
//! state space, and the gain and phase margins and critical gain of a loop, continuous or
//! sampled.
//!
//! **Zero-order hold.** `Φ = e^{AT}`, `Γ = ∫₀ᵀ e^{Aτ} dτ B`, both read off one matrix
//! exponential of the augmented matrix `[[A, B], [0, 0]]·T` (Van Loan 1978), with
//! nalgebra's `exp` (Padé approximant with scaling and squaring). Exact for a held input.
//!
//! **Margins** of a loop `L` closed with unity negative feedback (characteristic equation
//! `1 + k·L = 0`, nominal `k = 1`):
//! - *phase crossovers* ω where `L(jω)` (or `L(e^{jωT})`) is real and negative; each gives a
//!   gain ratio `−1/L`; the *gain margin* is the smallest ratio above 1;
//! - *gain crossovers* where `|L| = 1`; the *phase margin* is the smallest `180° + ∠L`;
//! - the *critical gain* is the smallest `k > 0` at which the closed loop has a pole on or
//!   outside the stability boundary (`Re s ≥ 0`, `|z| ≥ 1`), found from the closed-loop
//!   eigenvalues (a geometric scan, then bisection), so it is right also where a Nyquist
//!   reading would need care (conditionally stable loops, several crossings).
//!
//! Crossings are located on a logarithmic grid (`MarginOptions::points_per_decade`; dense
//! enough for a 2 %-damped mode) and refined by bisection. A sampled loop is scanned up to
//! its Nyquist frequency `π/T`, where `L(e^{jπ})` is real.

use nalgebra::{Complex, DMatrix, DVector, RowDVector};
use serde::{Deserialize, Serialize};

use super::eig::eigenvalues;
use super::ss::StateSpace;
use crate::error::{check_positive, check_range, TuneError};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// Closed-loop poles with `|z| < 1 + MARGINAL` count as stable in [`OpenLoop`]'s test of a
/// sampled loop: a pole exactly on the unit circle at `z = 1` is the drift of a direction that
/// nothing holds (an integrator without feedback, e.g. a sliding contact's tangent), which
/// rounding puts a few 1e-15 on either side. A growing oscillation sits ≥ 1e-6 outside
/// (σ·T for σ = 0.001/s at 1 kHz).
pub const MARGINAL: f64 = 1e-9;

/// Zero-order-hold discretisation of `ẋ = A x + B u` at period `period_s`: `(Φ, Γ)`.
pub fn zoh(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    period_s: f64,
) -> Result<(DMatrix<f64>, DMatrix<f64>), TuneError> {
    check_positive("period_s", period_s)?;
    let n = a.nrows();
    let m = b.ncols();
    if a.ncols() != n || b.nrows() != n {
        return Err(TuneError::InvalidSystem(format!(
            "zoh: A {}x{}, B {}x{}",
            a.nrows(),
            a.ncols(),
            b.nrows(),
            b.ncols()
        )));
    }
    if a.iter().chain(b.iter()).any(|v| !v.is_finite()) {
        return Err(TuneError::InvalidSystem(
            "zoh: non-finite entry in A or B".into(),
        ));
    }
    let mut aug = DMatrix::zeros(n + m, n + m);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a * period_s));
    aug.view_mut((0, n), (n, m)).copy_from(&(b * period_s));
    let e = aug.exp();
    if e.iter().any(|v| !v.is_finite()) {
        return Err(TuneError::InvalidSystem(
            "zoh: the matrix exponential overflowed".into(),
        ));
    }
    Ok((
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, m)).into_owned(),
    ))
}

/// A SISO discrete-time model `x[k+1] = A x[k] + B u[k]`, `y[k] = C x[k] + D u[k]` with
/// sample period `period_s`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DiscreteSystem {
    /// State matrix, n×n.
    pub a: DMatrix<f64>,
    /// Input vector, n.
    pub b: DVector<f64>,
    /// Output row, n.
    pub c: RowDVector<f64>,
    /// Feedthrough.
    pub d: f64,
    /// Sample period, s.
    pub period_s: f64,
}

impl DiscreteSystem {
    /// Builds and validates (sizes consistent, entries finite, period > 0).
    pub fn new(
        a: DMatrix<f64>,
        b: DVector<f64>,
        c: RowDVector<f64>,
        d: f64,
        period_s: f64,
    ) -> Result<Self, TuneError> {
        // the size and finiteness checks of the continuous model
        let ss = StateSpace::new(a, b, c, d)?;
        check_positive("period_s", period_s)?;
        Ok(Self {
            a: ss.a,
            b: ss.b,
            c: ss.c,
            d: ss.d,
            period_s,
        })
    }

    /// The ZOH equivalent of a continuous SISO model.
    pub fn from_continuous(ss: &StateSpace, period_s: f64) -> Result<Self, TuneError> {
        let b = DMatrix::from_column_slice(ss.order(), 1, ss.b.as_slice());
        let (phi, gamma) = zoh(&ss.a, &b, period_s)?;
        Self::new(
            phi,
            gamma.column(0).into_owned(),
            ss.c.clone(),
            ss.d,
            period_s,
        )
    }

    /// Number of states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// `C (zI − A)⁻¹ B + D` at complex `z`.
    pub fn eval(&self, z: Complex<f64>) -> Complex<f64> {
        let ss = StateSpace {
            a: self.a.clone(),
            b: self.b.clone(),
            c: self.c.clone(),
            d: self.d,
        };
        ss.eval(z)
    }

    /// Frequency response at ω (rad/s): the value at `z = e^{jωT}`.
    pub fn response(&self, omega: f64) -> Complex<f64> {
        self.eval(Complex::from_polar(1.0, omega * self.period_s))
    }

    /// Poles (eigenvalues of A).
    pub fn poles(&self) -> Result<Vec<Complex<f64>>, TuneError> {
        eigenvalues(&self.a)
    }

    /// Largest pole magnitude.
    pub fn spectral_radius(&self) -> Result<f64, TuneError> {
        Ok(self.poles()?.iter().map(|p| p.norm()).fold(0.0, f64::max))
    }

    /// True when every pole lies strictly inside the unit circle.
    pub fn is_stable(&self) -> Result<bool, TuneError> {
        Ok(self.spectral_radius()? < 1.0)
    }

    /// State matrix of the loop closed by `u = −k·y`: `A − k B C / (1 + k D)`.
    pub fn closed_loop_matrix(&self, k: f64) -> DMatrix<f64> {
        &self.a - (&self.b * &self.c) * (k / (1.0 + k * self.d))
    }
}

/// Frequency of the least stable closed-loop mode of `l` closed with gain `k`, Hz: the
/// angle of the largest-modulus eigenvalue of the closed-loop state matrix over `2π·T`
/// (0 for a real positive pole, the Nyquist frequency `1/(2T)` for a real negative one).
/// At (or just above) the critical gain this is the frequency at which the loop starts to
/// oscillate, to set beside the oscillation a simulation shows. None for a loop with no
/// states.
pub fn dominant_mode_hz(l: &DiscreteSystem, k: f64) -> Result<Option<f64>, TuneError> {
    if l.order() == 0 {
        return Ok(None);
    }
    let ev = eigenvalues(&l.closed_loop_matrix(k))?;
    let p = ev
        .iter()
        .copied()
        .max_by(|a, b| a.norm().total_cmp(&b.norm()))
        .ok_or_else(|| TuneError::InvalidSystem("no closed-loop poles".into()))?;
    Ok(Some(
        p.im.atan2(p.re).abs() / (2.0 * std::f64::consts::PI * l.period_s),
    ))
}

/// An open loop whose margins can be computed: its frequency response and the stability of
/// the loop closed with gain `k`.
pub trait OpenLoop {
    /// `L` at ω (rad/s).
    fn response(&self, omega: f64) -> Complex<f64>;
    /// The loop closed with `u = −k·y` is stable.
    fn closed_loop_stable(&self, k: f64) -> Result<bool, TuneError>;
    /// Highest meaningful frequency, rad/s: the Nyquist frequency of a sampled loop.
    fn nyquist_omega(&self) -> Option<f64>;
}

impl OpenLoop for DiscreteSystem {
    fn response(&self, omega: f64) -> Complex<f64> {
        DiscreteSystem::response(self, omega)
    }
    fn closed_loop_stable(&self, k: f64) -> Result<bool, TuneError> {
        if 1.0 + k * self.d == 0.0 {
            return Ok(false);
        }
        let ev = eigenvalues(&self.closed_loop_matrix(k))?;
        Ok(ev.iter().all(|p| p.norm() < 1.0 + MARGINAL))
    }
    fn nyquist_omega(&self) -> Option<f64> {
        Some(std::f64::consts::PI / self.period_s)
    }
}

impl OpenLoop for StateSpace {
    fn response(&self, omega: f64) -> Complex<f64> {
        self.eval(Complex::new(0.0, omega))
    }
    fn closed_loop_stable(&self, k: f64) -> Result<bool, TuneError> {
        if 1.0 + k * self.d == 0.0 {
            return Ok(false);
        }
        let a = &self.a - (&self.b * &self.c) * (k / (1.0 + k * self.d));
        Ok(eigenvalues(&a)?.iter().all(|p| p.re < 0.0))
    }
    fn nyquist_omega(&self) -> Option<f64> {
        None
    }
}

/// Search options of [`margins`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MarginOptions {
    /// Lowest frequency scanned, rad/s. Range (0, omega_max). Default 1e-3.
    pub omega_min: f64,
    /// Highest frequency scanned for a continuous loop, rad/s (a sampled loop stops at its
    /// Nyquist frequency). Range (omega_min, 1e9]. Default 1e5.
    pub omega_max: f64,
    /// Grid density. Range [10, 1e5]. Default 400 (a 2 %-damped mode spans ~10 points).
    pub points_per_decade: f64,
    /// Smallest and largest loop gain factor searched for the critical gain. Range
    /// 0 < min < 1 < max ≤ 1e12. Defaults 1e-6 and 1e6.
    pub gain_min: f64,
    /// See `gain_min`.
    pub gain_max: f64,
    /// Relative tolerance of the bisections. Range [1e-12, 1e-2]. Default 1e-9.
    pub rel_tol: f64,
}

impl Default for MarginOptions {
    fn default() -> Self {
        Self {
            omega_min: 1e-3,
            omega_max: 1e5,
            points_per_decade: 400.0,
            gain_min: 1e-6,
            gain_max: 1e6,
            rel_tol: 1e-9,
        }
    }
}

impl MarginOptions {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_positive("margins.omega_min", self.omega_min)?;
        check_range(
            "margins.omega_max",
            self.omega_max,
            self.omega_min * (1.0 + 1e-9),
            1e9,
        )?;
        check_range(
            "margins.points_per_decade",
            self.points_per_decade,
            10.0,
            1e5,
        )?;
        check_range(
            "margins.gain_min",
            self.gain_min,
            f64::MIN_POSITIVE,
            1.0 - 1e-12,
        )?;
        check_range("margins.gain_max", self.gain_max, 1.0 + 1e-12, 1e12)?;
        check_range("margins.rel_tol", self.rel_tol, 1e-12, 1e-2)
    }
}

/// Margins of a loop (see the module documentation). Frequencies in Hz.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Margins {
    /// The loop closed at the nominal gain (k = 1) is stable.
    pub stable: bool,
    /// Smallest factor > 1 by which the loop gain can grow at a phase crossover (None: no
    /// phase crossover with |L| < 1).
    pub gain_margin: Option<f64>,
    /// `20·log10(gain_margin)`, dB.
    pub gain_margin_db: Option<f64>,
    /// Frequency of that phase crossover, Hz.
    pub phase_crossover_hz: Option<f64>,
    /// Smallest phase margin over the gain crossovers, deg (None: |L| never crosses 1).
    pub phase_margin_deg: Option<f64>,
    /// Frequency of that gain crossover, Hz.
    pub gain_crossover_hz: Option<f64>,
    /// The gain factor at which the closed loop goes unstable (from its eigenvalues; above
    /// 1 when the loop is stable at its nominal gain, see [`critical_gain`]; None: stable up
    /// to `gain_max`).
    pub critical_gain: Option<f64>,
}

fn log_grid(w0: f64, w1: f64, per_decade: f64) -> Vec<f64> {
    let decades = (w1 / w0).log10();
    let n = ((decades * per_decade).ceil() as usize).max(2);
    (0..=n)
        .map(|i| w0 * 10f64.powf(decades * i as f64 / n as f64))
        .collect()
}

/// Bisection on log ω of a sign change of `f` between `a` and `b`.
fn refine(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64, rel_tol: f64) -> f64 {
    let fa0 = f(a);
    for _ in 0..200 {
        if b / a - 1.0 <= rel_tol {
            break;
        }
        let m = (a * b).sqrt();
        let fm = f(m);
        if (fm > 0.0) == (fa0 > 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    (a * b).sqrt()
}

/// Wraps an angle (rad) into (−π, π].
fn wrap(a: f64) -> f64 {
    let mut x = a % TWO_PI;
    if x <= -std::f64::consts::PI {
        x += TWO_PI;
    } else if x > std::f64::consts::PI {
        x -= TWO_PI;
    }
    x
}

/// The gain factor at which the loop closed with `k` goes unstable (None if stable up to
/// `gain_max`): if the loop is stable at the nominal gain (k = 1), the smallest `k` in
/// `[1, gain_max]` at which it is unstable — raising the gain is what destabilises a loop in
/// service, and a conditionally stable loop (a PID with integral action on a double
/// integrator is also unstable at small gains) must not report its low-gain limit; else the
/// smallest `k` in `[gain_min, 1]`. Geometric scan by 2 %, then bisection.
pub fn critical_gain<L: OpenLoop + ?Sized>(
    l: &L,
    opts: &MarginOptions,
) -> Result<Option<f64>, TuneError> {
    opts.validate()?;
    let start = if l.closed_loop_stable(1.0)? {
        1.0
    } else {
        opts.gain_min
    };
    if !l.closed_loop_stable(start)? {
        return Ok(Some(start));
    }
    let mut lo = start;
    loop {
        let hi = (lo * 1.02).min(opts.gain_max);
        if !l.closed_loop_stable(hi)? {
            let (mut a, mut b) = (lo, hi);
            while b / a - 1.0 > opts.rel_tol {
                let m = (a * b).sqrt();
                if l.closed_loop_stable(m)? {
                    a = m;
                } else {
                    b = m;
                }
            }
            return Ok(Some(b));
        }
        if hi >= opts.gain_max {
            return Ok(None);
        }
        lo = hi;
    }
}

/// Gain and phase margins and the critical gain of `l`.
pub fn margins<L: OpenLoop + ?Sized>(l: &L, opts: &MarginOptions) -> Result<Margins, TuneError> {
    opts.validate()?;
    let w_max = match l.nyquist_omega() {
        Some(wn) => wn.min(opts.omega_max.max(wn)),
        None => opts.omega_max,
    };
    if w_max <= opts.omega_min {
        return Err(TuneError::InvalidParameter {
            name: "margins.omega_min".into(),
            value: opts.omega_min,
            reason: format!("must be below the highest frequency {w_max:e} rad/s"),
        });
    }
    let grid = log_grid(opts.omega_min, w_max, opts.points_per_decade);
    let vals: Vec<Complex<f64>> = grid.iter().map(|w| l.response(*w)).collect();
    let im = |w: f64| l.response(w).im;
    let mag = |w: f64| l.response(w).norm() - 1.0;
    let mut gm: Option<(f64, f64)> = None;
    let mut pm: Option<(f64, f64)> = None;
    let mut consider_gm = |w: f64, z: Complex<f64>| {
        if z.re < 0.0 && z.re.is_finite() {
            let ratio = -1.0 / z.re;
            if ratio > 1.0 && !matches!(gm, Some((g, _)) if ratio >= g) {
                gm = Some((ratio, w));
            }
        }
    };
    for i in 0..grid.len() - 1 {
        let (z0, z1) = (vals[i], vals[i + 1]);
        if !(z0.is_finite() && z1.is_finite()) {
            continue;
        }
        if (z0.im > 0.0) != (z1.im > 0.0) && z0.im != 0.0 {
            let w = refine(&im, grid[i], grid[i + 1], opts.rel_tol);
            let z = l.response(w);
            // a sign change of Im through ±∞ (a pole on the boundary) is no crossing
            if z.re.abs() < 1e3 * (z0.norm() + z1.norm()) {
                consider_gm(w, z);
            }
        }
        if (z0.norm() > 1.0) != (z1.norm() > 1.0) {
            let w = refine(&mag, grid[i], grid[i + 1], opts.rel_tol);
            let z = l.response(w);
            let margin = wrap(z.arg() + std::f64::consts::PI).to_degrees();
            if !matches!(pm, Some((p, _)) if margin >= p) {
                pm = Some((margin, w));
            }
        }
    }
    if l.nyquist_omega().is_some() {
        // L(e^{jπ}) is real: a crossing at the Nyquist frequency itself
        let w = w_max;
        consider_gm(w, l.response(w));
    }
    let critical = critical_gain(l, opts)?;
    Ok(Margins {
        stable: l.closed_loop_stable(1.0)?,
        gain_margin: gm.map(|g| g.0),
        gain_margin_db: gm.map(|g| 20.0 * g.0.log10()),
        phase_crossover_hz: gm.map(|g| g.1 / TWO_PI),
        phase_margin_deg: pm.map(|p| p.0),
        gain_crossover_hz: pm.map(|p| p.1 / TWO_PI),
        critical_gain: critical,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(tau: f64) -> StateSpace {
        // 1/(τ s + 1)
        StateSpace::new(
            DMatrix::from_element(1, 1, -1.0 / tau),
            DVector::from_element(1, 1.0 / tau),
            RowDVector::from_element(1, 1.0),
            0.0,
        )
        .unwrap()
    }

    #[test]
    fn zoh_of_a_first_order_lag_is_exact() {
        let (tau, t) = (0.01, 1e-3);
        let d = DiscreteSystem::from_continuous(&first_order(tau), t).unwrap();
        let p = (-t / tau).exp();
        assert!((d.a[(0, 0)] - p).abs() < 1e-15);
        assert!((d.b[0] - (1.0 - p)).abs() < 1e-15);
        // a double integrator: Φ = [[1, T], [0, 1]], Γ = [T²/2, T]
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
        let (phi, gamma) = zoh(&a, &b, 0.1).unwrap();
        assert!((phi[(0, 1)] - 0.1).abs() < 1e-15 && (phi[(0, 0)] - 1.0).abs() < 1e-15);
        assert!((gamma[(0, 0)] - 0.005).abs() < 1e-15 && (gamma[(1, 0)] - 0.1).abs() < 1e-15);
    }

    #[test]
    fn sampled_first_order_loop_critical_gain_is_the_closed_form() {
        // Loop K·(1−p)/(z − p) (ZOH of 1/(τs+1)) closed by unity feedback: the pole
        // z = p − K(1−p) leaves the unit circle at z = −1, K = (1+p)/(1−p); the Nyquist
        // plot crosses the negative real axis at the Nyquist frequency.
        for (tau, t) in [(0.01, 1e-3), (0.005, 2e-3), (1.0, 0.1)] {
            let d = DiscreteSystem::from_continuous(&first_order(tau), t).unwrap();
            let p = (-t / tau).exp();
            let want = (1.0 + p) / (1.0 - p);
            let m = margins(&d, &MarginOptions::default()).unwrap();
            let k = m.critical_gain.unwrap();
            assert!((k / want - 1.0).abs() < 1e-8, "{k} vs {want}");
            let gm = m.gain_margin.unwrap();
            assert!((gm / want - 1.0).abs() < 1e-8, "{gm} vs {want}");
            assert!((m.phase_crossover_hz.unwrap() - 0.5 / t).abs() < 1e-6 / t);
            // the pole that leaves the circle is real negative: it oscillates at Nyquist
            let f = dominant_mode_hz(&d, k).unwrap().unwrap();
            assert!((f - 0.5 / t).abs() < 1e-9 / t, "{f}");
            assert!(dominant_mode_hz(&d, 0.1).unwrap().unwrap() < 1e-12);
            // the continuous loop never goes unstable
            let c = margins(&first_order(tau), &MarginOptions::default()).unwrap();
            assert_eq!(c.critical_gain, None);
            assert_eq!(c.gain_margin, None);
        }
    }

    #[test]
    fn sampled_integrator_with_a_delay_has_the_closed_form_margins() {
        // L(z) = K T/(z − 1) · z^{−N}: a sampled integrator whose output acts N samples
        // late. With θ = ωT, e^{jθ} − 1 = 2j sin(θ/2) e^{jθ/2}, so |L| = K T/(2 sin(θ/2)) and
        // ∠L = −π/2 − (N + ½)θ: the gain crossover is θc = 2 asin(K T/2), the phase margin
        // 90° − (N + ½)θc, the phase crossover θp = (π/2)/(N + ½), the critical gain
        // 2 sin(θp/2)/(K T). N = 0 is the pure sampled integrator (its pole reaches z = −1).
        let t = 1e-3;
        let k = 100.0;
        for n in [0usize, 1, 3] {
            // states: the integrator, then N delay taps
            let size = 1 + n;
            let mut a = DMatrix::zeros(size, size);
            a[(0, 0)] = 1.0;
            for i in 1..size {
                a[(i, i - 1)] = 1.0;
            }
            let mut b = DVector::zeros(size);
            b[0] = k * t;
            let mut c = RowDVector::zeros(size);
            c[size - 1] = 1.0;
            let d = DiscreteSystem::new(a, b, c, 0.0, t).unwrap();
            let m = margins(&d, &MarginOptions::default()).unwrap();
            let nh = n as f64 + 0.5;
            let theta_c = 2.0 * (k * t / 2.0).asin();
            let pm = 90.0 - (nh * theta_c).to_degrees();
            assert!(
                (m.phase_margin_deg.unwrap() - pm).abs() < 1e-6,
                "{n}: {m:?}"
            );
            assert!((m.gain_crossover_hz.unwrap() * TWO_PI * t - theta_c).abs() < 1e-9);
            let theta_p = std::f64::consts::FRAC_PI_2 / nh;
            let kc = 2.0 * (theta_p / 2.0).sin() / (k * t);
            assert!(
                (m.critical_gain.unwrap() / kc - 1.0).abs() < 1e-7,
                "{n}: {m:?}"
            );
            assert!(
                (m.gain_margin.unwrap() / kc - 1.0).abs() < 1e-7,
                "{n}: {m:?}"
            );
            assert!((m.phase_crossover_hz.unwrap() * TWO_PI * t - theta_p).abs() < 1e-7);
            assert!(m.stable);
            // at the critical gain the poles leave the circle at the phase crossover's angle
            // (N = 1: z = (1 ± j√3)/2, one sixth of the sample rate)
            let f = dominant_mode_hz(&d, m.critical_gain.unwrap())
                .unwrap()
                .unwrap();
            assert!((f * TWO_PI * t - theta_p).abs() < 1e-5, "{n}: {f}");
        }
    }

    #[test]
    fn continuous_integrator_has_ninety_degrees_and_no_critical_gain() {
        let ss = StateSpace::new(
            DMatrix::zeros(1, 1),
            DVector::from_element(1, 5.0),
            RowDVector::from_element(1, 1.0),
            0.0,
        )
        .unwrap();
        let m = margins(&ss, &MarginOptions::default()).unwrap();
        assert!((m.phase_margin_deg.unwrap() - 90.0).abs() < 1e-9);
        assert!((m.gain_crossover_hz.unwrap() * TWO_PI - 5.0).abs() < 1e-6);
        assert_eq!(m.critical_gain, None);
        assert!(m.stable);
    }
}
