//! Joint controller tuning (thesis Appendix A, "Joint Controller Tuning"; Section 2.2.1).
//!
//! The closed loop of one joint (Figure 76) is (A.1):
//!
//! ```text
//!            K_D s² + K_P s + K_I
//! Q/Q_des = ----------------------------
//!           I s³ + K_ND s² + K_P s + K_I
//! ```
//!
//! with `I` the effective inertia past the joint (kg·m², or kg for a prismatic joint),
//! `K_P` (N·m/rad), `K_I` (N·m/(rad·s)), `K_D` (N·m·s/rad) the PID gains on the position
//! error and `K_ND` (N·m·s/rad) the "natural damping" on the negative joint velocity.
//! (A.1) is implemented exactly as printed: the denominator carries `K_ND` alone, i.e.
//! `K_D` acts as a feed-forward of the reference rate and `K_ND` is the only damping on
//! the measured velocity. (A reading with the derivative on the error would put
//! `K_D + K_ND` in the denominator; it does not reproduce Table 17, see below.)
//!
//! **Tuning rule** (Appendix A): ζ = 0.707, bandwidth one decade below the lowest
//! structural resonance (5-9 Hz full scale, so 0.5-0.9 Hz; 1 Hz for the Adept),
//! `K_D = K_ND/2`, `K_I = K_D/4` (the "/4" is a number in SI units, 1/s²; it is not
//! scale-free, which is why the rule fails for very slow loops, see below).
//!
//! **Method** ([`tune_joint`]). Write `K_P = I ω²` and `K_ND = 2 ζ' ω I` (the
//! second-order design form; `K_D`, `K_I` follow from the rule). For fixed ω, the damping
//! ratio of the dominant poles (see [`crate::lti::analysis`]) is a monotonic function of
//! ζ' in practice: an inner scan + bisection on ζ' reaches the target ζ. The resulting
//! bandwidth grows with ω: an outer scan + bisection on `log ω` reaches the target
//! bandwidth. Both searches are bracketed, so they cannot diverge; the result is checked
//! and, if a target is not met (no sign change, or a jump where the dominant mode changes),
//! the nearest point found is returned with `damping_reached`/`bandwidth_reached` false and
//! a note. Nested bisection was preferred to a 2-D Newton iteration because ζ of the
//! dominant poles is only piecewise smooth (the dominant mode can switch).
//!
//! With `K_I = r_i r_d K_ND`, the cubic `s³ + 2ζ'ω s² + ω² s + 2 r_i r_d ζ' ω` is stable
//! only for `ω² > r_i r_d` (Routh), i.e. `ω > 0.354 rad/s` for the thesis's ratios,
//! whatever the inertia: below about 0.05 Hz the rule cannot reach ζ = 0.707.
//!
//! **Table 17** (Adept PD) gives one "D gain". Read as `K_ND = D`, `K_D = 0`, `K_I = 0`,
//! (A.1) becomes `K_P/(I s² + D s + K_P)` and the four joints give 0.95-1.0 Hz and
//! ζ = 0.64-0.80 at the maximum inertias of the table, matching its caption
//! ("1 Hz, ζ = 0.707"); reading it as `K_D = K_ND = D` raises the bandwidth to 1.8-2.5 Hz.
//! [`table17_adept`] therefore uses `K_ND = D, K_D = 0`.

use serde::{Deserialize, Serialize};

use crate::error::{check_non_negative, check_positive, check_range, TuneError};
use crate::lti::{
    bandwidth, dominant_poles, to_values, BandwidthOptions, ComplexValue, DominantKind,
    DominantOptions, DominantPoles, FrequencyResponse, Polynomial, TransferFunction,
};

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// Gains of one joint's PID controller with natural damping (units for a revolute joint;
/// for a prismatic joint read N for N·m and m for rad).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PidGains {
    /// Proportional gain K_P, N·m/rad. Range (0, 1e12]. No default (0).
    pub kp: f64,
    /// Integral gain K_I, N·m/(rad·s). Range [0, 1e12]. Default 0.
    pub ki: f64,
    /// Derivative gain K_D on the error, N·m·s/rad. Range [0, 1e12]. Default 0.
    pub kd: f64,
    /// Natural damping gain K_ND on the measured velocity, N·m·s/rad. Range [0, 1e12].
    pub knd: f64,
}

impl PidGains {
    /// Checks ranges (kp > 0, the others ≥ 0, all finite).
    pub fn validate(&self) -> Result<(), TuneError> {
        check_positive("gains.kp", self.kp)?;
        check_non_negative("gains.ki", self.ki)?;
        check_non_negative("gains.kd", self.kd)?;
        check_non_negative("gains.knd", self.knd)?;
        Ok(())
    }
}

/// The closed loop (A.1) for inertia `inertia` and `gains`. With `K_I = 0` the common
/// factor `s` of numerator and denominator is cancelled exactly (a PD loop is second order).
pub fn closed_loop(inertia: f64, gains: &PidGains) -> Result<TransferFunction, TuneError> {
    check_positive("inertia", inertia)?;
    gains.validate()?;
    if gains.ki == 0.0 {
        return TransferFunction::new(
            Polynomial::new(vec![gains.kp, gains.kd])?,
            Polynomial::new(vec![gains.kp, gains.knd, inertia])?,
        );
    }
    TransferFunction::new(
        Polynomial::new(vec![gains.ki, gains.kp, gains.kd])?,
        Polynomial::new(vec![gains.ki, gains.kp, gains.knd, inertia])?,
    )
}

/// Parameters of [`analyze_joint_loop`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointLoopParams {
    /// Effective inertia past the joint, kg·m² (kg for a prismatic joint). Range (0, 1e9].
    pub inertia: f64,
    /// The gain set.
    pub gains: PidGains,
    /// Bandwidth search options (defaults: 1e-3..1e6 rad/s).
    pub bandwidth_options: BandwidthOptions,
    /// Dominant-pole options (default: modes below 5 % weight are cancelled).
    pub dominant_options: DominantOptions,
}

impl JointLoopParams {
    /// With default search options.
    pub fn new(inertia: f64, gains: PidGains) -> Self {
        Self {
            inertia,
            gains,
            ..Default::default()
        }
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_range("inertia", self.inertia, f64::MIN_POSITIVE, 1e9)?;
        self.gains.validate()?;
        self.bandwidth_options.validate()?;
        self.dominant_options.validate()
    }
}

/// Achieved bandwidth and damping of one joint loop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLoopAnalysis {
    /// Everything used.
    pub params: JointLoopParams,
    /// −3 dB bandwidth, Hz (`None` if unstable or no crossing).
    pub bandwidth_hz: Option<f64>,
    /// Damping ratio of the dominant poles.
    pub damping_ratio: f64,
    /// Natural frequency of the dominant poles, Hz.
    pub natural_frequency_hz: f64,
    /// Kind of the dominant mode.
    pub dominant_kind: DominantKind,
    /// Dominant-pole details.
    pub dominant: DominantPoles,
    /// All closed-loop poles, rad/s.
    pub poles: Vec<ComplexValue>,
    /// Closed-loop zeros, rad/s.
    pub zeros: Vec<ComplexValue>,
    /// All poles in the open left half plane.
    pub stable: bool,
    /// Largest closed-loop gain over frequency relative to DC, dB (resonant peak; ≥ 0).
    pub peak_gain_db: f64,
}

/// Analyses a gain set at an inertia: bandwidth, dominant damping and natural frequency.
pub fn analyze_joint_loop(params: &JointLoopParams) -> Result<JointLoopAnalysis, TuneError> {
    params.validate()?;
    let tf = closed_loop(params.inertia, &params.gains)?;
    let poles = tf.poles()?;
    let zeros = tf.zeros()?;
    let stable = poles.iter().all(|p| p.re < 0.0);
    let dom = dominant_poles(&tf, &params.dominant_options)?;
    let bw = if stable {
        bandwidth(&tf, &params.bandwidth_options).ok()
    } else {
        None
    };
    // resonant peak on a log grid spanning the search band
    let dc = tf.dc_gain().unwrap_or(1.0).abs().max(f64::MIN_POSITIVE);
    let o = &params.bandwidth_options;
    let n = 600;
    let mut peak: f64 = 1.0;
    if stable {
        for i in 0..=n {
            let w =
                (o.omega_min.ln() + (o.omega_max / o.omega_min).ln() * i as f64 / n as f64).exp();
            peak = peak.max(tf.response(w).norm() / dc);
        }
    }
    Ok(JointLoopAnalysis {
        params: *params,
        bandwidth_hz: bw.map(|w| w / TWO_PI),
        damping_ratio: dom.damping_ratio,
        natural_frequency_hz: dom.natural_frequency_rad_s / TWO_PI,
        dominant_kind: dom.kind,
        dominant: dom,
        poles: to_values(&poles),
        zeros: to_values(&zeros),
        stable,
        peak_gain_db: 20.0 * peak.log10(),
    })
}

/// Parameters of [`tune_joint`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointTuningParams {
    /// Effective inertia at the worst configuration, kg·m² (kg for prismatic).
    /// Range (0, 1e9]. No default (1).
    pub inertia: f64,
    /// Lowest structural resonance, Hz. Range (0, 1e4]. Default 9 (full scale, light
    /// payload; 5-9 Hz depending on the payload, Appendix A).
    pub structural_resonance_hz: f64,
    /// Target bandwidth as a fraction of the resonance. Range (0, 1]. Default 0.1 ("a
    /// decade below").
    pub bandwidth_fraction: f64,
    /// Explicit target bandwidth, Hz, overriding `fraction × resonance` (e.g. 1 Hz for the
    /// Adept, Table 17). Range (0, 1e4]. Default `None`.
    pub target_bandwidth_hz: Option<f64>,
    /// Target damping ratio of the dominant poles. Range (0, 5]. Default 0.707.
    pub damping_ratio: f64,
    /// K_D / K_ND. Range [0, 10]. Default 0.5 (Appendix A: "roughly half").
    pub kd_over_knd: f64,
    /// K_I / K_D, 1/s² (a number in SI units). Range [0, 1e3]. Default 0.25 (Appendix A,
    /// "K_I = K_D/4"; 0 gives a PD loop).
    pub ki_over_kd: f64,
    /// Accepted |ζ − target|. Range [1e-9, 0.1]. Default 1e-4.
    pub damping_tolerance: f64,
    /// Accepted relative bandwidth error. Range [1e-9, 0.1]. Default 1e-4.
    pub bandwidth_tolerance: f64,
    /// Dominant-pole options.
    pub dominant_options: DominantOptions,
    /// Bandwidth search options.
    pub bandwidth_options: BandwidthOptions,
}

impl Default for JointTuningParams {
    fn default() -> Self {
        Self {
            inertia: 1.0,
            structural_resonance_hz: 9.0,
            bandwidth_fraction: 0.1,
            target_bandwidth_hz: None,
            damping_ratio: 0.707,
            kd_over_knd: 0.5,
            ki_over_kd: 0.25,
            damping_tolerance: 1e-4,
            bandwidth_tolerance: 1e-4,
            dominant_options: DominantOptions::default(),
            bandwidth_options: BandwidthOptions::default(),
        }
    }
}

impl JointTuningParams {
    /// Defaults with the given inertia.
    pub fn with_inertia(inertia: f64) -> Self {
        Self {
            inertia,
            ..Default::default()
        }
    }

    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_range("inertia", self.inertia, f64::MIN_POSITIVE, 1e9)?;
        check_range(
            "structural_resonance_hz",
            self.structural_resonance_hz,
            f64::MIN_POSITIVE,
            1e4,
        )?;
        check_range(
            "bandwidth_fraction",
            self.bandwidth_fraction,
            f64::MIN_POSITIVE,
            1.0,
        )?;
        if let Some(t) = self.target_bandwidth_hz {
            check_range("target_bandwidth_hz", t, f64::MIN_POSITIVE, 1e4)?;
        }
        check_range("damping_ratio", self.damping_ratio, f64::MIN_POSITIVE, 5.0)?;
        check_range("kd_over_knd", self.kd_over_knd, 0.0, 10.0)?;
        check_range("ki_over_kd", self.ki_over_kd, 0.0, 1e3)?;
        check_range("damping_tolerance", self.damping_tolerance, 1e-9, 0.1)?;
        check_range("bandwidth_tolerance", self.bandwidth_tolerance, 1e-9, 0.1)?;
        self.dominant_options.validate()?;
        self.bandwidth_options.validate()
    }

    /// The target bandwidth, Hz.
    pub fn target_hz(&self) -> f64 {
        self.target_bandwidth_hz
            .unwrap_or(self.bandwidth_fraction * self.structural_resonance_hz)
    }

    /// Gains of the design point (ω rad/s, ζ'): `K_P = Iω²`, `K_ND = 2ζ'ωI`, rule for
    /// `K_D`, `K_I`.
    pub fn gains_at(&self, omega: f64, zeta_design: f64) -> PidGains {
        let kp = self.inertia * omega * omega;
        let knd = 2.0 * zeta_design * omega * self.inertia;
        let kd = self.kd_over_knd * knd;
        PidGains {
            kp,
            ki: self.ki_over_kd * kd,
            kd,
            knd,
        }
    }
}

/// Result of [`tune_joint`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointTuningResult {
    /// Everything used.
    pub params: JointTuningParams,
    /// Target bandwidth, Hz.
    pub target_bandwidth_hz: f64,
    /// The gains found (or the nearest).
    pub gains: PidGains,
    /// Design frequency ω = √(K_P/I), rad/s.
    pub design_frequency_rad_s: f64,
    /// Design damping ζ' = K_ND/(2√(K_P I)).
    pub design_damping: f64,
    /// Achieved loop.
    pub analysis: JointLoopAnalysis,
    /// |ζ − target| within tolerance.
    pub damping_reached: bool,
    /// Bandwidth within tolerance.
    pub bandwidth_reached: bool,
    /// Human-readable note when a target was not reached (empty otherwise).
    pub note: String,
}

/// A memoizing evaluator: `(ln x, best so far) -> g(x)`.
type EvalFn<'a> = dyn FnMut(f64, &mut Option<(f64, f64)>) -> Option<f64> + 'a;

/// Solves `g(x) = target` for `x > 0` by bisection on `ln x`: first on the brackets
/// `[x0/q, x0·q]`, q = 2, 8, 64, … (within `range`), then, if none has a sign change, on the
/// first sign change of a `grid`-point log grid over `range`. Returns the best `(x, g(x))`
/// evaluated (closest to the target), `None` if `g` was never defined.
fn log_solve(
    mut g: impl FnMut(f64) -> Option<f64>,
    target: f64,
    x0: f64,
    range: (f64, f64),
    grid: usize,
    tol_ln: f64,
) -> Option<(f64, f64)> {
    let mut best: Option<(f64, f64)> = None;
    let mut eval = |l: f64, best: &mut Option<(f64, f64)>| -> Option<f64> {
        let v = g(l.exp())?;
        if best.is_none_or(|b| (v - target).abs() < (b.1 - target).abs()) {
            *best = Some((l.exp(), v));
        }
        Some(v)
    };
    let bisect =
        |mut a: f64, mut b: f64, va: f64, eval: &mut EvalFn<'_>, best: &mut Option<(f64, f64)>| {
            let a_low = va < target;
            while b - a > tol_ln {
                let m = 0.5 * (a + b);
                match eval(m, best) {
                    Some(vm) if (vm < target) == a_low => a = m,
                    Some(_) => b = m,
                    None => b = m,
                }
            }
        };
    let (rl, rh) = (range.0.ln(), range.1.ln());
    let l0 = x0.ln().clamp(rl, rh);
    for q in [2f64, 8.0, 64.0] {
        let (a, b) = ((l0 - q.ln()).max(rl), (l0 + q.ln()).min(rh));
        if let (Some(va), Some(vb)) = (eval(a, &mut best), eval(b, &mut best)) {
            if (va - target) * (vb - target) <= 0.0 {
                bisect(a, b, va, &mut eval, &mut best);
                return best;
            }
        }
    }
    let mut prev: Option<(f64, f64)> = None;
    for i in 0..=grid {
        let l = rl + (rh - rl) * i as f64 / grid as f64;
        let Some(v) = eval(l, &mut best) else {
            prev = None;
            continue;
        };
        if let Some((lp, vp)) = prev {
            if (vp - target) * (v - target) <= 0.0 {
                bisect(lp, l, vp, &mut eval, &mut best);
                return best;
            }
        }
        prev = Some((l, v));
    }
    best
}

/// Inner solve: for fixed ω, ζ' such that ζ_dominant = target. Returns (ζ', ζ achieved).
fn solve_design_damping(p: &JointTuningParams, omega: f64) -> (f64, f64) {
    let zeta_of = |zd: f64| -> Option<f64> {
        let g = p.gains_at(omega, zd);
        let tf = closed_loop(p.inertia, &g).ok()?;
        let poles = tf.poles().ok()?;
        if poles.iter().any(|z| z.re >= 0.0) {
            return None;
        }
        dominant_poles(&tf, &p.dominant_options)
            .ok()
            .map(|d| d.damping_ratio)
    };
    log_solve(
        zeta_of,
        p.damping_ratio,
        p.damping_ratio,
        (1e-3, 1e2),
        100,
        1e-10,
    )
    .unwrap_or((f64::NAN, f64::NAN))
}

/// Bandwidth (rad/s) of the design point at ω with the inner solve; `None` if unstable.
fn design_bandwidth(p: &JointTuningParams, omega: f64) -> Option<(f64, f64, f64)> {
    let (zd, z) = solve_design_damping(p, omega);
    if !zd.is_finite() {
        return None;
    }
    let tf = closed_loop(p.inertia, &p.gains_at(omega, zd)).ok()?;
    let bw = bandwidth(&tf, &p.bandwidth_options).ok()?;
    Some((bw, zd, z))
}

/// Finds (K_P, K_ND) with K_D = r_d K_ND, K_I = r_i K_D so that (A.1) has the target
/// dominant damping and bandwidth (see the module doc for the method). Not reaching a
/// target is not an error: the nearest point is returned with a note.
pub fn tune_joint(params: &JointTuningParams) -> Result<JointTuningResult, TuneError> {
    params.validate()?;
    let target_hz = params.target_hz();
    let target = target_hz * TWO_PI;
    // outer solve on the design frequency ω: bandwidth ≈ ω for ζ ≈ 0.7
    let found = log_solve(
        |w| design_bandwidth(params, w).map(|r| r.0),
        target,
        target,
        (target / 100.0, target * 100.0),
        40,
        1e-10,
    );
    let best = found.map(|(w, _)| {
        let (zd, z) = solve_design_damping(params, w);
        (w, zd, z)
    });
    let Some((omega, zd, _)) = best else {
        return Err(TuneError::Search(format!(
            "no stable design found for inertia {} with K_I/K_D = {} (the rule needs a design \
             frequency above √(K_I/K_D · K_D/K_ND) = {:.3} rad/s)",
            params.inertia,
            params.ki_over_kd,
            (params.ki_over_kd * params.kd_over_knd).sqrt()
        )));
    };
    let gains = params.gains_at(omega, zd);
    let analysis = analyze_joint_loop(&JointLoopParams {
        inertia: params.inertia,
        gains,
        bandwidth_options: params.bandwidth_options,
        dominant_options: params.dominant_options,
    })?;
    let damping_reached =
        (analysis.damping_ratio - params.damping_ratio).abs() <= params.damping_tolerance;
    let bandwidth_reached = analysis
        .bandwidth_hz
        .map(|b| (b / target_hz - 1.0).abs() <= params.bandwidth_tolerance)
        .unwrap_or(false);
    let mut note = String::new();
    if !damping_reached {
        note.push_str(&format!(
            "the rule K_D = {}·K_ND, K_I = {}·K_D cannot reach ζ = {} at {:.4} Hz with I = {}: \
             nearest ζ = {:.4} ({:?} dominant mode). ",
            params.kd_over_knd,
            params.ki_over_kd,
            params.damping_ratio,
            target_hz,
            params.inertia,
            analysis.damping_ratio,
            analysis.dominant_kind
        ));
    }
    if !bandwidth_reached {
        note.push_str(&format!(
            "bandwidth target {:.4} Hz not reached: nearest {:?} Hz.",
            target_hz, analysis.bandwidth_hz
        ));
    }
    Ok(JointTuningResult {
        params: *params,
        target_bandwidth_hz: target_hz,
        gains,
        design_frequency_rad_s: omega,
        design_damping: zd,
        analysis,
        damping_reached,
        bandwidth_reached,
        note: note.trim().to_string(),
    })
}

/// The inertia at which `gains` give dominant damping `zeta` in (A.1) (ζ falls as I
/// grows), searched over [1e-6, 1e9]. Useful to compare a published gain table with a
/// model's inertias. Errors if ζ is not bracketed.
pub fn implied_inertia(
    gains: &PidGains,
    zeta: f64,
    opts: &DominantOptions,
) -> Result<f64, TuneError> {
    gains.validate()?;
    check_range("zeta", zeta, f64::MIN_POSITIVE, 5.0)?;
    let zeta_at = |inertia: f64| -> Option<f64> {
        let tf = closed_loop(inertia, gains).ok()?;
        dominant_poles(&tf, opts).ok().map(|d| d.damping_ratio)
    };
    let (lo, hi) = ((1e-6f64).ln(), (1e9f64).ln());
    let n = 150;
    let mut prev: Option<(f64, f64)> = None;
    for i in 0..=n {
        let l = lo + (hi - lo) * i as f64 / n as f64;
        let Some(z) = zeta_at(l.exp()) else {
            prev = None;
            continue;
        };
        if let Some((lp, zp)) = prev {
            if (zp - zeta) * (z - zeta) <= 0.0 {
                let (mut a, mut b) = (lp, l);
                let a_above = zp > zeta;
                for _ in 0..100 {
                    let m = 0.5 * (a + b);
                    match zeta_at(m.exp()) {
                        Some(zm) if (zm > zeta) == a_above => a = m,
                        Some(_) => b = m,
                        None => b = m,
                    }
                    if b - a < 1e-13 {
                        break;
                    }
                }
                return Ok((0.5 * (a + b)).exp());
            }
        }
        prev = Some((l, z));
    }
    Err(TuneError::Search(format!(
        "no inertia in [1e-6, 1e9] gives ζ = {zeta} with these gains"
    )))
}

/// Thesis Table 11: PID gains of the full-scale manipulator with the light payload, joints
/// 1-6 (joint 3 prismatic: N/m, N/(m·s), N·s/m). Copied as printed; `K_I ≈ K_D/4` holds for
/// all joints, `K_D = K_ND/2` for joints 1-4 only (joint 5: 770 vs 815, joint 6: 171 vs 215).
pub fn table11_light_payload() -> [PidGains; 6] {
    let g = |kp, ki, kd, knd| PidGains { kp, ki, kd, knd };
    [
        g(62600.0, 2590.0, 10350.0, 20700.0),
        g(54500.0, 2240.0, 8950.0, 17900.0),
        g(17300.0, 712.0, 2850.0, 5700.0),
        g(6500.0, 265.0, 1060.0, 2120.0),
        g(5000.0, 192.0, 770.0, 1630.0),
        g(1470.0, 43.0, 171.0, 430.0),
    ]
}

/// One row of Table 17 (Adept PD gains, payload 2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AdeptJointRow {
    /// Joint number (1-4).
    pub joint: usize,
    /// Largest effective inertia of the table, kg·m² (kg for joint 3). Joint 1:
    /// `6.23 + 1.69 cos q₂` is largest at q₂ = 0: 7.92 kg·m².
    pub inertia_max: f64,
    /// Gains: `kp` = "P Gain", `knd` = "D Gain", `kd = ki = 0` (see the module doc).
    pub gains: PidGains,
}

/// Thesis Table 17 with the reading of the module doc (D gain = K_ND, K_D = K_I = 0).
pub fn table17_adept() -> [AdeptJointRow; 4] {
    let r = |joint, inertia_max, kp, d| AdeptJointRow {
        joint,
        inertia_max,
        gains: PidGains {
            kp,
            ki: 0.0,
            kd: 0.0,
            knd: d,
        },
    };
    [
        r(1, 6.23 + 1.69, 400.0, 90.0),
        r(2, 1.48, 50.0, 11.0),
        r(3, 3.85, 160.0, 36.0),
        r(4, 0.161, 5.0, 1.2),
    ]
}

/// Parameters of [`worst_case_inertias`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InertiaScanParams {
    /// Grid points per joint over its limits. Range [2, 30]. Default 5 (5⁶ = 15625
    /// configurations for six joints).
    pub points_per_joint: usize,
    /// Coordinate-ascent sweeps refining each joint's worst grid point (each coordinate in
    /// turn: 33-point scan, then golden-section search). Range [0, 10]. Default 2.
    pub refine_sweeps: usize,
}

impl Default for InertiaScanParams {
    fn default() -> Self {
        Self {
            points_per_joint: 5,
            refine_sweeps: 2,
        }
    }
}

impl InertiaScanParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_range("points_per_joint", self.points_per_joint as f64, 2.0, 30.0)?;
        check_range("refine_sweeps", self.refine_sweeps as f64, 0.0, 10.0)
    }
}

/// The largest effective inertia of one joint over the joint limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointWorstInertia {
    /// Joint index (0-based).
    pub joint: usize,
    /// Joint name from the robot file.
    pub name: String,
    /// Largest effective inertia `M_ii`, kg·m² (kg for a prismatic joint).
    pub inertia: f64,
    /// `"kg*m^2"` or `"kg"`.
    pub unit: String,
    /// Configuration where it occurs, joint units (rad, m).
    pub configuration: Vec<f64>,
}

/// Result of [`worst_case_inertias`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InertiaScan {
    /// Everything used.
    pub params: InertiaScanParams,
    /// Robot name.
    pub robot: String,
    /// Scan range per joint actually used, (lower, upper) (infinite angular limits are
    /// replaced by ±π: one revolution covers every inertia).
    pub ranges: Vec<(f64, f64)>,
    /// Per joint.
    pub joints: Vec<JointWorstInertia>,
    /// Configurations evaluated.
    pub evaluations: usize,
}

/// Scans configurations within the joint limits of `model` for the largest effective
/// inertia (diagonal of the CRBA mass matrix) of each joint (Appendix A: "the manipulator
/// should be placed in the position where the lowest structural natural frequency occurs";
/// Appendix B: "the maximum values of inertia are used"). A full grid, then coordinate
/// ascent from the best grid point of each joint.
pub fn worst_case_inertias(
    model: &heavylift_model::Model,
    params: &InertiaScanParams,
) -> Result<InertiaScan, TuneError> {
    params.validate()?;
    let n = model.dof();
    if n == 0 {
        return Err(TuneError::Model("robot has no joints".into()));
    }
    let mut ranges = Vec::with_capacity(n);
    for j in &model.joints {
        let (mut lo, mut hi) = (j.lower, j.upper);
        if j.is_angular() {
            if !lo.is_finite() || !hi.is_finite() || hi - lo > 2.0 * std::f64::consts::PI {
                // inertias are 2π-periodic in an angular coordinate
                let centre = if lo.is_finite() {
                    lo + std::f64::consts::PI
                } else {
                    0.0
                };
                lo = centre - std::f64::consts::PI;
                hi = centre + std::f64::consts::PI;
            }
        } else if !lo.is_finite() || !hi.is_finite() {
            return Err(TuneError::Model(format!(
                "prismatic joint `{}` has an infinite limit: cannot scan",
                j.name
            )));
        }
        if hi < lo {
            return Err(TuneError::Model(format!(
                "joint `{}` has lower limit {lo} above upper limit {hi}",
                j.name
            )));
        }
        ranges.push((lo, hi));
    }
    let mut data = heavylift_model::Data::new(model);
    let mut evaluations = 0usize;
    let eval = |q: &[f64], data: &mut heavylift_model::Data| -> Result<Vec<f64>, TuneError> {
        heavylift_model::crba(model, data, q).map_err(|e| TuneError::Model(format!("{e:?}")))?;
        Ok(data.effective_inertia.iter().copied().collect())
    };
    let k = params.points_per_joint;
    let at = |j: usize, i: usize| -> f64 {
        let (lo, hi) = ranges[j];
        lo + (hi - lo) * i as f64 / (k - 1) as f64
    };
    let mut best: Vec<(f64, Vec<f64>)> = vec![(f64::NEG_INFINITY, Vec::new()); n];
    let mut idx = vec![0usize; n];
    let mut q = vec![0.0; n];
    loop {
        for j in 0..n {
            q[j] = at(j, idx[j]);
        }
        let m = eval(&q, &mut data)?;
        evaluations += 1;
        for j in 0..n {
            if m[j] > best[j].0 {
                best[j] = (m[j], q.clone());
            }
        }
        // odometer increment
        let mut d = 0;
        loop {
            if d == n {
                break;
            }
            idx[d] += 1;
            if idx[d] < k {
                break;
            }
            idx[d] = 0;
            d += 1;
        }
        if d == n {
            break;
        }
    }
    // coordinate ascent per joint
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    for target in 0..n {
        let (mut val, mut qb) = best[target].clone();
        for _ in 0..params.refine_sweeps {
            for c in 0..n {
                let (lo, hi) = ranges[c];
                if hi <= lo {
                    continue;
                }
                let f = |x: f64, data: &mut heavylift_model::Data| -> Result<f64, TuneError> {
                    let mut qq = qb.clone();
                    qq[c] = x;
                    Ok(eval(&qq, data)?[target])
                };
                let pts = 33;
                let mut bi = 0;
                let mut bv = f64::NEG_INFINITY;
                for i in 0..pts {
                    let x = lo + (hi - lo) * i as f64 / (pts - 1) as f64;
                    let v = f(x, &mut data)?;
                    evaluations += 1;
                    if v > bv {
                        bv = v;
                        bi = i;
                    }
                }
                let step = (hi - lo) / (pts - 1) as f64;
                let (mut a, mut b) = (
                    (lo + step * (bi as f64 - 1.0)).max(lo),
                    (lo + step * (bi as f64 + 1.0)).min(hi),
                );
                let mut x1 = b - golden * (b - a);
                let mut x2 = a + golden * (b - a);
                let mut f1 = f(x1, &mut data)?;
                let mut f2 = f(x2, &mut data)?;
                for _ in 0..40 {
                    if f1 > f2 {
                        b = x2;
                        x2 = x1;
                        f2 = f1;
                        x1 = b - golden * (b - a);
                        f1 = f(x1, &mut data)?;
                    } else {
                        a = x1;
                        x1 = x2;
                        f1 = f2;
                        x2 = a + golden * (b - a);
                        f2 = f(x2, &mut data)?;
                    }
                    evaluations += 1;
                }
                let (xg, vg) = if f1 > f2 { (x1, f1) } else { (x2, f2) };
                let xs = lo + step * bi as f64;
                let (xb, vb) = if vg > bv { (xg, vg) } else { (xs, bv) };
                if vb > val {
                    val = vb;
                    qb[c] = xb;
                }
            }
        }
        best[target] = (val, qb);
    }
    let joints = best
        .into_iter()
        .enumerate()
        .map(|(j, (inertia, configuration))| JointWorstInertia {
            joint: j,
            name: model.joints[j].name.clone(),
            inertia,
            unit: if model.joints[j].is_angular() {
                "kg*m^2".into()
            } else {
                "kg".into()
            },
            configuration,
        })
        .collect();
    Ok(InertiaScan {
        params: *params,
        robot: model.name.clone(),
        ranges,
        joints,
        evaluations,
    })
}

/// The thesis's published gains for a built-in robot: Table 11 for `heavy-lift-light`,
/// Table 17 (read as in the module doc) for `adept-one`; `None` otherwise.
pub fn thesis_reference_gains(robot: &str) -> Option<Vec<PidGains>> {
    match robot {
        "heavy-lift-light" => Some(table11_light_payload().to_vec()),
        "adept-one" => Some(table17_adept().iter().map(|r| r.gains).collect()),
        _ => None,
    }
}

/// Parameters of [`tune_model_joints`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModelTuningParams {
    /// Worst-inertia scan.
    pub scan: InertiaScanParams,
    /// Tuning rule and targets; `inertia` is replaced per joint by the scan result.
    pub tuning: JointTuningParams,
    /// Gain sets to analyse at the same inertias (e.g. [`thesis_reference_gains`]); must
    /// have one entry per joint when given. Default `None`.
    pub reference_gains: Option<Vec<PidGains>>,
}

impl ModelTuningParams {
    /// Checks ranges (the tuning's `inertia` is replaced per joint and not checked).
    pub fn validate(&self) -> Result<(), TuneError> {
        self.scan.validate()?;
        JointTuningParams {
            inertia: 1.0,
            ..self.tuning
        }
        .validate()?;
        if let Some(r) = &self.reference_gains {
            for g in r {
                g.validate()?;
            }
        }
        Ok(())
    }
}

/// Per-joint result of [`tune_model_joints`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointReport {
    /// Worst-case inertia and where.
    pub worst: JointWorstInertia,
    /// Gains tuned for that inertia.
    pub tuned: JointTuningResult,
    /// The reference gain set analysed at that inertia, when given.
    pub reference: Option<JointLoopAnalysis>,
}

/// Result of [`tune_model_joints`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelTuning {
    /// Everything used.
    pub params: ModelTuningParams,
    /// The inertia scan.
    pub scan: InertiaScan,
    /// Per joint.
    pub joints: Vec<JointReport>,
}

/// `tune joints ROBOT`: worst-case inertias from the model, gains tuned per joint, and the
/// achieved bandwidth and damping of the reference gains at the same inertias.
pub fn tune_model_joints(
    model: &heavylift_model::Model,
    params: &ModelTuningParams,
) -> Result<ModelTuning, TuneError> {
    params.validate()?;
    let scan = worst_case_inertias(model, &params.scan)?;
    if let Some(r) = &params.reference_gains {
        if r.len() != model.dof() {
            return Err(TuneError::InvalidParameter {
                name: "reference_gains".into(),
                value: r.len() as f64,
                reason: format!("needs one gain set per joint ({})", model.dof()),
            });
        }
    }
    let mut joints = Vec::with_capacity(model.dof());
    for w in &scan.joints {
        let tuned = tune_joint(&JointTuningParams {
            inertia: w.inertia,
            ..params.tuning
        })?;
        let reference = match &params.reference_gains {
            Some(r) => Some(analyze_joint_loop(&JointLoopParams {
                inertia: w.inertia,
                gains: r[w.joint],
                bandwidth_options: params.tuning.bandwidth_options,
                dominant_options: params.tuning.dominant_options,
            })?),
            None => None,
        };
        joints.push(JointReport {
            worst: w.clone(),
            tuned,
            reference,
        });
    }
    Ok(ModelTuning {
        params: params.clone(),
        scan,
        joints,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lti::second_order_bandwidth;

    #[test]
    fn pid_loop_poles_match_closed_form_cubic() {
        // Choose poles -1, -2±3j: (s+1)(s²+4s+13) = s³+5s²+17s+13, times I = 2
        let i = 2.0;
        let gains = PidGains {
            kp: 34.0,
            ki: 26.0,
            kd: 5.0,
            knd: 10.0,
        };
        let a = analyze_joint_loop(&JointLoopParams::new(i, gains)).unwrap();
        assert!(a.stable);
        let want = [(-2.0, -3.0), (-2.0, 3.0), (-1.0, 0.0)];
        for (re, im) in want {
            assert!(
                a.poles
                    .iter()
                    .any(|p| (p.re - re).abs() < 1e-10 && (p.im - im).abs() < 1e-10),
                "pole {re}+{im}j missing in {:?}",
                a.poles
            );
        }
        // the closed loop has unit DC gain (integral action)
        let tf = closed_loop(i, &gains).unwrap();
        assert!((tf.dc_gain().unwrap() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn pd_loop_without_kd_is_standard_second_order() {
        // K_P/(I s² + K_ND s + K_P): ω_n = √(K_P/I), ζ = K_ND/(2√(K_P I))
        let (i, wn, zeta) = (3.85, 6.0, 0.6);
        let gains = PidGains {
            kp: i * wn * wn,
            ki: 0.0,
            kd: 0.0,
            knd: 2.0 * zeta * wn * i,
        };
        let a = analyze_joint_loop(&JointLoopParams::new(i, gains)).unwrap();
        assert!((a.damping_ratio - zeta).abs() < 1e-12);
        assert!((a.natural_frequency_hz * TWO_PI - wn).abs() < 1e-10);
        let bw = a.bandwidth_hz.unwrap() * TWO_PI;
        let want = second_order_bandwidth(wn, zeta);
        assert!((bw - want).abs() < 1e-7 * want);
    }

    #[test]
    fn tuning_reaches_targets_for_various_inertias() {
        for (inertia, f) in [(3422.0, 0.9), (62.9, 0.9), (0.161, 1.0), (3.85, 0.5)] {
            let p = JointTuningParams {
                inertia,
                target_bandwidth_hz: Some(f),
                ..Default::default()
            };
            let r = tune_joint(&p).unwrap();
            assert!(r.damping_reached && r.bandwidth_reached, "{}", r.note);
            assert!((r.analysis.damping_ratio - 0.707).abs() <= 1e-4);
            assert!((r.analysis.bandwidth_hz.unwrap() / f - 1.0).abs() <= 1e-4);
            // the rule holds
            assert!((r.gains.kd - 0.5 * r.gains.knd).abs() <= 1e-12 * r.gains.knd);
            assert!((r.gains.ki - 0.25 * r.gains.kd).abs() <= 1e-12 * r.gains.kd);
            // gains scale with the inertia (K_P ≈ I ω² with ω of order 2π f)
            let w = (r.gains.kp / inertia).sqrt();
            assert!(w > 0.5 * TWO_PI * f && w < 2.0 * TWO_PI * f, "{w}");
        }
    }

    #[test]
    fn pd_rule_tuning_at_zeta_0707_without_kd_has_bw_equal_wn() {
        // K_D = 0, K_I = 0: (A.1) is the standard second order; ζ = 1/√2 gives ω_bw = ω_n
        let p = JointTuningParams {
            inertia: 1.48,
            target_bandwidth_hz: Some(1.0),
            damping_ratio: std::f64::consts::FRAC_1_SQRT_2,
            kd_over_knd: 0.0,
            ki_over_kd: 0.0,
            ..Default::default()
        };
        let r = tune_joint(&p).unwrap();
        assert!(r.damping_reached && r.bandwidth_reached);
        let wn = (r.gains.kp / p.inertia).sqrt();
        assert!((wn / TWO_PI - 1.0).abs() < 1e-3, "{}", wn / TWO_PI);
    }

    #[test]
    fn rule_cannot_reach_target_for_very_slow_loop() {
        // Routh: the rule is unstable for ω² < K_I/K_D·K_D/K_ND = 0.125 (ω < 0.354 rad/s)
        let p = JointTuningParams {
            inertia: 100.0,
            target_bandwidth_hz: Some(0.03),
            ..Default::default()
        };
        let r = tune_joint(&p).unwrap();
        assert!(!(r.damping_reached && r.bandwidth_reached));
        assert!(!r.note.is_empty());
    }

    #[test]
    fn implied_inertia_inverts_the_analysis() {
        let g = table11_light_payload()[0];
        let i = implied_inertia(&g, 0.707, &DominantOptions::default()).unwrap();
        let a = analyze_joint_loop(&JointLoopParams::new(i, g)).unwrap();
        assert!((a.damping_ratio - 0.707).abs() < 1e-8);
    }

    #[test]
    fn table17_reading_gives_about_one_hz() {
        for row in table17_adept() {
            let a = analyze_joint_loop(&JointLoopParams::new(row.inertia_max, row.gains)).unwrap();
            let bw = a.bandwidth_hz.unwrap();
            // caption: 1 Hz, ζ = 0.707 — the gains are rounded to 1-2 digits
            assert!((bw - 1.0).abs() < 0.1, "joint {}: {bw} Hz", row.joint);
            assert!(
                (a.damping_ratio - 0.707).abs() < 0.11,
                "joint {}",
                row.joint
            );
        }
    }

    #[test]
    fn validation_errors_name_the_field() {
        let e = analyze_joint_loop(&JointLoopParams::new(-1.0, table11_light_payload()[0]))
            .unwrap_err();
        assert!(e.to_string().contains("inertia"), "{e}");
        let mut g = table11_light_payload()[0];
        g.ki = f64::NAN;
        let e = analyze_joint_loop(&JointLoopParams::new(1.0, g)).unwrap_err();
        assert!(e.to_string().contains("gains.ki"), "{e}");
        let p = JointTuningParams {
            damping_ratio: 0.0,
            ..Default::default()
        };
        assert!(tune_joint(&p)
            .unwrap_err()
            .to_string()
            .contains("damping_ratio"));
    }

    #[test]
    fn worst_inertia_scan_finds_the_maximum_within_limits() {
        let model = heavylift_model::builtin("adept-one").unwrap();
        let scan = worst_case_inertias(&model, &InertiaScanParams::default()).unwrap();
        let mut data = heavylift_model::Data::new(&model);
        for w in &scan.joints {
            // the reported configuration is within the scanned ranges and reproduces it
            for (c, (lo, hi)) in w.configuration.iter().zip(&scan.ranges) {
                assert!(*c >= *lo - 1e-12 && *c <= *hi + 1e-12);
            }
            heavylift_model::crba(&model, &mut data, &w.configuration).unwrap();
            assert!((data.effective_inertia[w.joint] - w.inertia).abs() <= 1e-12 * w.inertia);
        }
        // no sampled configuration exceeds the maximum (deterministic LCG samples)
        let mut state: u64 = 7;
        let mut u = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..300 {
            let q: Vec<f64> = scan
                .ranges
                .iter()
                .map(|(lo, hi)| lo + (hi - lo) * u())
                .collect();
            heavylift_model::crba(&model, &mut data, &q).unwrap();
            for w in &scan.joints {
                assert!(data.effective_inertia[w.joint] <= w.inertia * (1.0 + 1e-9));
            }
        }
        // Appendix B: the shoulder inertia 5.20 + 1.37 cos q2 (+ payload) is largest at q2 = 0
        let mut q0: Vec<f64> = scan.ranges.iter().map(|(lo, hi)| 0.5 * (lo + hi)).collect();
        q0[1] = 0.0;
        heavylift_model::crba(&model, &mut data, &q0).unwrap();
        assert!(scan.joints[0].inertia >= data.effective_inertia[0] * (1.0 - 1e-12));
    }

    #[test]
    fn model_tuning_tunes_every_joint_and_checks_reference_length() {
        let model = heavylift_model::builtin("adept-one").unwrap();
        let p = ModelTuningParams {
            scan: InertiaScanParams {
                points_per_joint: 3,
                refine_sweeps: 1,
            },
            tuning: JointTuningParams {
                target_bandwidth_hz: Some(1.0),
                ..Default::default()
            },
            reference_gains: thesis_reference_gains("adept-one"),
        };
        let r = tune_model_joints(&model, &p).unwrap();
        assert_eq!(r.joints.len(), 4);
        for j in &r.joints {
            assert!(j.tuned.damping_reached && j.tuned.bandwidth_reached);
            assert!(j.reference.is_some());
        }
        let bad = ModelTuningParams {
            reference_gains: Some(table11_light_payload().to_vec()),
            ..p
        };
        let e = tune_model_joints(&model, &bad).unwrap_err().to_string();
        assert!(e.contains("reference_gains"), "{e}");
        let mut broken = model.clone();
        broken.joints[2].upper = f64::INFINITY;
        let e = worst_case_inertias(&broken, &InertiaScanParams::default())
            .unwrap_err()
            .to_string();
        assert!(e.contains("infinite limit"), "{e}");
    }
}
