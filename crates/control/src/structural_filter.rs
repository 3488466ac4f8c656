//! Structural-mode filter on the contact wrench of the admittance law (insertion mode; off by
//! default): a notch or a second-order low-pass, per wrench component.
//!
//! The admittance loop drives the contact force through the arm's structure; a lightly
//! damped mode of the structure in that loop (2.2.1, Appendix A: 5-9 Hz; in contact the mode
//! the loop sees moves, see `heavylift tune admittance` and the `admittance-stability`
//! experiment) limits the admittance. Filtering the measured contact wrench before the law
//! removes the loop gain at the mode:
//!
//! ```text
//! notch:     H(s) = (s² + 2 ζ_z ω s + ω²) / (s² + 2 ζ_p ω s + ω²)     depth ζ_z/ζ_p at ω
//! low-pass:  H(s) = ω² / (s² + 2 ζ ω s + ω²)
//! ```
//!
//! both discretised by the bilinear (Tustin) transform with the frequency pre-warped to `ω`
//! (so the notch is exactly at `ω` and the low-pass's −3 dB point with ζ = 1/√2 is exactly
//! there), run as a direct-form-II-transposed biquad. Unit DC gain: the steady contact force,
//! and so k_U·F, is unchanged. [`Biquad::coefficients`] are the numbers the sampled-data
//! analysis of `heavylift-tune` uses, so prediction and controller cannot disagree.
//!
//! Real-time: [`StructuralFilter::apply`] allocates nothing, cannot panic, and turns a
//! non-finite input into a reset (output = the input's safe value zero, state cleared): a bad
//! sample must not ring in the filter. The first sample (and the first after a reset) primes
//! the state to the steady state of its input, so switching the filter on, or the first
//! contact reading, causes no transient. Written by hand: a biquad is six multiplications,
//! and the controller's crates carry no DSP dependency.

use serde::{Deserialize, Serialize};

use crate::util::{check_pos, check_range};
use crate::{ParamError, Wrench};

/// Which filter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilterKind {
    /// No filter (the thesis's controller). Default.
    #[default]
    Off,
    /// A notch at `frequency_hz`.
    Notch,
    /// A second-order low-pass with corner `frequency_hz`.
    LowPass,
}

/// Parameters of the structural filter. `Default`: off.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StructuralFilterParams {
    /// The filter. Default off.
    pub kind: FilterKind,
    /// Notch centre or low-pass corner, Hz. Range (0, 0.45 × the control rate). Default 7
    /// (the middle of the 5-9 Hz structural range).
    pub frequency_hz: f64,
    /// Notch: damping of the poles (its width: the band where the notch acts is about
    /// `2 ζ_p f`); low-pass: its damping ratio. Range (0, 2]. Default 0.5 (notch) — a low-pass
    /// uses 1/√2 for Butterworth.
    pub pole_damping: f64,
    /// Notch only: damping of the zeros; the depth at the centre is `ζ_z/ζ_p`. Range
    /// [0, pole_damping]. Default 0.05 (−20 dB with the default width).
    pub zero_damping: f64,
    /// Filter the three force components. Default true.
    pub forces: bool,
    /// Filter the three torque components. Default true.
    pub torques: bool,
}

impl Default for StructuralFilterParams {
    fn default() -> Self {
        Self {
            kind: FilterKind::Off,
            frequency_hz: 7.0,
            pole_damping: 0.5,
            zero_damping: 0.05,
            forces: true,
            torques: true,
        }
    }
}

impl StructuralFilterParams {
    /// Checks every field (also when off, so a bad file fails at once); `rate_hz` is the
    /// control rate.
    pub fn validate(&self, rate_hz: f64) -> Result<(), ParamError> {
        check_pos("rate_hz", rate_hz)?;
        check_range("frequency_hz", self.frequency_hz, 1e-6, 0.45 * rate_hz)?;
        check_range("pole_damping", self.pole_damping, 1e-6, 2.0)?;
        check_range("zero_damping", self.zero_damping, 0.0, self.pole_damping)?;
        Ok(())
    }
}

/// A biquad `y = (b0 + b1 z⁻¹ + b2 z⁻²)/(1 + a1 z⁻¹ + a2 z⁻²) x`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Biquad {
    /// Numerator.
    pub b: [f64; 3],
    /// Denominator `a1, a2`.
    pub a: [f64; 2],
}

impl Biquad {
    /// The identity.
    pub const IDENTITY: Biquad = Biquad {
        b: [1.0, 0.0, 0.0],
        a: [0.0, 0.0],
    };

    /// The discretised filter of `p` at period `dt` (s); the identity when off. Not real-time
    /// critical (called at configuration).
    pub fn coefficients(p: &StructuralFilterParams, dt: f64) -> Biquad {
        let w = 2.0 * std::f64::consts::PI * p.frequency_hz;
        // Tustin with pre-warping: s = c (1 − z⁻¹)/(1 + z⁻¹), c = ω / tan(ω T/2)
        let c = w / (w * dt / 2.0).tan();
        // H(s) = (n2 s² + n1 s + n0)/(s² + d1 s + d0)
        let (n2, n1, n0, d1, d0) = match p.kind {
            FilterKind::Off => return Self::IDENTITY,
            FilterKind::Notch => (
                1.0,
                2.0 * p.zero_damping * w,
                w * w,
                2.0 * p.pole_damping * w,
                w * w,
            ),
            FilterKind::LowPass => (0.0, 0.0, w * w, 2.0 * p.pole_damping * w, w * w),
        };
        let c2 = c * c;
        let a0 = c2 + d1 * c + d0;
        Biquad {
            b: [
                (n2 * c2 + n1 * c + n0) / a0,
                (2.0 * n0 - 2.0 * n2 * c2) / a0,
                (n2 * c2 - n1 * c + n0) / a0,
            ],
            a: [(2.0 * d0 - 2.0 * c2) / a0, (c2 - d1 * c + d0) / a0],
        }
    }
}

/// One biquad channel's state (direct form II transposed).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Channel {
    s1: f64,
    s2: f64,
}

impl Channel {
    fn prime(&mut self, q: &Biquad, x: f64) {
        // steady state of input x (unit DC gain: y = x)
        let [_, b1, b2] = q.b;
        let [a1, a2] = q.a;
        let y = x;
        self.s2 = b2 * x - a2 * y;
        self.s1 = b1 * x - a1 * y + self.s2;
    }

    fn step(&mut self, q: &Biquad, x: f64) -> f64 {
        let [b0, b1, b2] = q.b;
        let [a1, a2] = q.a;
        let y = b0 * x + self.s1;
        self.s1 = b1 * x - a1 * y + self.s2;
        self.s2 = b2 * x - a2 * y;
        y
    }
}

/// The filter with its state (six channels: force x, y, z, torque x, y, z).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StructuralFilter {
    params: StructuralFilterParams,
    coef: Biquad,
    channels: [Channel; 6],
    primed: bool,
}

impl StructuralFilter {
    /// Builds the filter for control period `dt` (s); validates against the rate `1/dt`.
    pub fn new(params: StructuralFilterParams, dt: f64) -> Result<Self, ParamError> {
        check_pos("dt", dt)?;
        params
            .validate(1.0 / dt)
            .map_err(|e| e.within("structural_filter"))?;
        Ok(Self {
            params,
            coef: Biquad::coefficients(&params, dt),
            channels: [Channel::default(); 6],
            primed: false,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &StructuralFilterParams {
        &self.params
    }

    /// The coefficients in use.
    pub fn coefficients(&self) -> Biquad {
        self.coef
    }

    /// Clears the state; the next sample primes it.
    pub fn reset(&mut self) {
        self.channels = [Channel::default(); 6];
        self.primed = false;
    }

    /// One sample: the filtered wrench (the input itself while off or for unfiltered
    /// components). Allocation-free, panic-free; a non-finite input resets the filter and
    /// returns zero for every component.
    pub fn apply(&mut self, w: &Wrench) -> Wrench {
        if self.params.kind == FilterKind::Off {
            return *w;
        }
        if !w.is_finite() {
            self.reset();
            return Wrench::zero();
        }
        let x = [
            w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
        ];
        let mut y = x;
        for (i, (ch, xi)) in self.channels.iter_mut().zip(x).enumerate() {
            let on = if i < 3 {
                self.params.forces
            } else {
                self.params.torques
            };
            if !on {
                continue;
            }
            if !self.primed {
                ch.prime(&self.coef, xi);
            }
            y[i] = ch.step(&self.coef, xi);
        }
        self.primed = true;
        Wrench {
            force: nalgebra::Vector3::new(y[0], y[1], y[2]),
            torque: nalgebra::Vector3::new(y[3], y[4], y[5]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Complex, Vector3};

    fn response(q: &Biquad, f_hz: f64, dt: f64) -> Complex<f64> {
        let z = Complex::from_polar(1.0, 2.0 * std::f64::consts::PI * f_hz * dt);
        let zi = 1.0 / z;
        (q.b[0] + q.b[1] * zi + q.b[2] * zi * zi) / (1.0 + q.a[0] * zi + q.a[1] * zi * zi)
    }

    fn params(kind: FilterKind) -> StructuralFilterParams {
        StructuralFilterParams {
            kind,
            ..Default::default()
        }
    }

    #[test]
    fn notch_is_exactly_at_its_frequency_with_its_depth_and_unit_dc() {
        let dt = 1e-3;
        let p = params(FilterKind::Notch);
        let q = Biquad::coefficients(&p, dt);
        assert!((response(&q, 0.0, dt).norm() - 1.0).abs() < 1e-12);
        let depth = response(&q, p.frequency_hz, dt).norm();
        assert!(
            (depth - p.zero_damping / p.pole_damping).abs() < 1e-9,
            "{depth}"
        );
        // the centre is the minimum
        for f in [6.5, 7.5] {
            assert!(response(&q, f, dt).norm() > depth);
        }
        // the continuous notch at 2 Hz, with Tustin's small warping away from 7 Hz
        let w0 = 2.0 * std::f64::consts::PI * 7.0;
        let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * 2.0);
        let h = (s * s + 2.0 * p.zero_damping * w0 * s + w0 * w0)
            / (s * s + 2.0 * p.pole_damping * w0 * s + w0 * w0);
        assert!(
            (response(&q, 2.0, dt) - h).norm() < 2e-3,
            "{}",
            response(&q, 2.0, dt)
        );
    }

    #[test]
    fn low_pass_is_butterworth_at_its_corner() {
        let dt = 1e-3;
        let p = StructuralFilterParams {
            kind: FilterKind::LowPass,
            frequency_hz: 10.0,
            pole_damping: std::f64::consts::FRAC_1_SQRT_2,
            ..Default::default()
        };
        let q = Biquad::coefficients(&p, dt);
        assert!((response(&q, 0.0, dt).norm() - 1.0).abs() < 1e-12);
        assert!((response(&q, 10.0, dt).norm() - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-9);
        assert!(response(&q, 100.0, dt).norm() < 0.011);
        // a zero at the Nyquist frequency (Tustin)
        assert!(response(&q, 500.0, dt).norm() < 1e-9);
    }

    #[test]
    fn filter_runs_the_difference_equation_primes_without_a_step_and_resets_on_nan() {
        let dt = 1e-3;
        let mut f = StructuralFilter::new(params(FilterKind::Notch), dt).unwrap();
        let w = Wrench {
            force: Vector3::new(10.0, -500.0, 3.0),
            torque: Vector3::new(1.0, 2.0, -3.0),
        };
        // a constant input passes unchanged from the first sample on (primed)
        for _ in 0..5 {
            let y = f.apply(&w);
            assert!((y.force - w.force).norm() < 1e-9 && (y.torque - w.torque).norm() < 1e-9);
        }
        // a 7 Hz sinusoid is attenuated to the notch's depth once settled
        let q = f.coefficients();
        let mut f = StructuralFilter::new(params(FilterKind::Notch), dt).unwrap();
        let mut peak: f64 = 0.0;
        for k in 0..20_000 {
            let x = (2.0 * std::f64::consts::PI * 7.0 * k as f64 * dt).sin();
            let y = f.apply(&Wrench {
                force: Vector3::new(x, 0.0, 0.0),
                torque: Vector3::zeros(),
            });
            if k > 15_000 {
                peak = peak.max(y.force.x.abs());
            }
        }
        assert!((peak - response(&q, 7.0, dt).norm()).abs() < 2e-3, "{peak}");
        // NaN: zero out and reset; the next finite sample primes again
        let bad = Wrench {
            force: Vector3::new(f64::NAN, 0.0, 0.0),
            torque: Vector3::zeros(),
        };
        assert_eq!(f.apply(&bad), Wrench::zero());
        let y = f.apply(&w);
        assert!((y.force - w.force).norm() < 1e-9);
        // off: the identity; validation names the field
        let mut off = StructuralFilter::new(StructuralFilterParams::default(), dt).unwrap();
        assert!(off.apply(&bad).force.x.is_nan());
        let e = StructuralFilter::new(
            StructuralFilterParams {
                frequency_hz: 600.0,
                ..params(FilterKind::LowPass)
            },
            dt,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("structural_filter") && e.contains("frequency_hz"),
            "{e}"
        );
    }

    #[test]
    fn components_can_be_left_unfiltered() {
        let dt = 1e-3;
        let mut f = StructuralFilter::new(
            StructuralFilterParams {
                torques: false,
                ..params(FilterKind::LowPass)
            },
            dt,
        )
        .unwrap();
        f.apply(&Wrench::zero());
        let step = Wrench {
            force: Vector3::new(1.0, 0.0, 0.0),
            torque: Vector3::new(1.0, 0.0, 0.0),
        };
        let y = f.apply(&step);
        assert!(y.force.x < 0.1 && y.torque.x == 1.0, "{y:?}");
    }
}
