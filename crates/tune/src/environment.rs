//! Environment identification from a force step response (thesis Appendix B, "Environmental
//! Parameters", Figures 79-81, equation B.1).
//!
//! Input: a log of time `t` (s), contact force `F` (N, or N·m) and position `x` (m, or rad)
//! along the pressing axis, covering a press on the environment and a step change of the
//! commanded force, with the oscillation that follows.
//!
//! 1. **Stiffness** (Figure 79, "quasi-static evaluation"): least-squares slope of force
//!    against position over the samples in contact (`|F|` above `contact_fraction × max|F|`).
//!    The fit is `F ≈ k x + b ẋ + f₀` with `ẋ` from central differences over a tenth of the
//!    damped period found in step 2 (noise rejection), so that the damper
//!    force during the oscillation does not bias the slope; for a truly quasi-static press
//!    `ẋ ≈ const` and the fit reduces to the plain slope (the collinear column is dropped by
//!    the SVD rank cut). `k = |slope|` (pressing may run towards −x).
//! 2. **Natural frequency** (Figure 80): the residual `y = F − F_ss` (`F_ss` the mean over
//!    the last `settle_fraction` of the log) is cut into half-cycles at its zero crossings
//!    after the step (with hysteresis against noise); each half-cycle's extremum is located
//!    by a least-squares parabola over the middle ±20 % of the half-cycle around its largest
//!    sample (averaging noise; three samples when the half-cycle is shorter than ~10
//!    samples). The extrema of a damped sinusoid are
//!    exactly half a damped period apart: a line through (index, time) gives `T_d/2`, so
//!    `ω_d = π/slope`.
//! 3. **Damping** (Figure 81): the slope of `ln|y_k|` against `t_k` is `−σ` (the decay
//!    rate), fitted with weights `|y_k|²` (the variance of `ln|y_k|` is ≈ (noise/|y_k|)²); `ω_n = √(ω_d² + σ²)`, `ζ = σ/ω_n`, log decrement `δ = σ T_d`.
//! 4. **Mass** (B.1): `ω_n = √(k/(M_R + M_S + M_P))`, so `M_R = k/ω_n² − M_S − M_P`; the
//!    environment damping is `B_P/E = 2 σ (M_R + M_S + M_P)`.
//!
//! The CSV reader uses the `csv` crate, as real robot logs need: a UTF-8 byte-order mark is
//! skipped, the delimiter is `,`, `;` or a tab (the one the header line uses), fields may be
//! quoted, `#` comment lines and blank lines are skipped, one header line names the columns;
//! with `;` a decimal comma (`0,25`) is read as a decimal point.

use std::path::Path;

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::{check_range, TuneError};

/// A recorded force step response, borrowed slices of equal length.
#[derive(Clone, Copy, Debug)]
pub struct StepLog<'a> {
    /// Time, s, strictly increasing.
    pub time: &'a [f64],
    /// Contact force along the pressing axis, N (N·m for a rotational axis).
    pub force: &'a [f64],
    /// Position along the same axis, m (rad).
    pub position: &'a [f64],
}

/// An owned log, as read from CSV.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OwnedStepLog {
    /// Time, s.
    pub time: Vec<f64>,
    /// Contact force, N.
    pub force: Vec<f64>,
    /// Position, m.
    pub position: Vec<f64>,
}

impl OwnedStepLog {
    /// Borrowed view.
    pub fn as_log(&self) -> StepLog<'_> {
        StepLog {
            time: &self.time,
            force: &self.force,
            position: &self.position,
        }
    }
}

/// Column names of the CSV log.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct CsvColumns {
    /// Time column. Default `"time"`.
    pub time: String,
    /// Contact force column. Default `"contact_force"`.
    pub force: String,
    /// Position column. Default `"position"`.
    pub position: String,
}

impl Default for CsvColumns {
    fn default() -> Self {
        Self {
            time: "time".into(),
            force: "contact_force".into(),
            position: "position".into(),
        }
    }
}

impl CsvColumns {
    /// Checks that the names are non-empty and distinct.
    pub fn validate(&self) -> Result<(), TuneError> {
        let names = [&self.time, &self.force, &self.position];
        if names.iter().any(|n| n.trim().is_empty()) {
            return Err(TuneError::BadLog(format!("empty column name in {self:?}")));
        }
        if self.time == self.force || self.time == self.position || self.force == self.position {
            return Err(TuneError::BadLog(format!(
                "column names must be distinct: {self:?}"
            )));
        }
        Ok(())
    }
}

/// Parses a CSV log (see the module doc for the format).
pub fn parse_step_log_csv(text: &str, columns: &CsvColumns) -> Result<OwnedStepLog, TuneError> {
    columns.validate()?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // The delimiter is the one the header line (the first non-comment line) uses most.
    let header_line = text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'))
        .ok_or_else(|| TuneError::BadLog("empty CSV: no header line naming the columns".into()))?;
    let delimiter = [b',', b';', b'\t']
        .into_iter()
        .max_by_key(|d| header_line.bytes().filter(|b| b == d).count())
        .unwrap_or(b',');
    let mut reader = csv::ReaderBuilder::new()
        .delimiter(delimiter)
        .comment(Some(b'#'))
        .trim(csv::Trim::All)
        .has_headers(true)
        .from_reader(text.as_bytes());
    let names: Vec<String> = reader
        .headers()
        .map_err(|e| TuneError::BadLog(format!("header: {e}")))?
        .iter()
        .map(str::to_string)
        .collect();
    let find = |want: &str| -> Result<usize, TuneError> {
        names.iter().position(|n| n == want).ok_or_else(|| {
            TuneError::BadLog(format!(
                "missing column `{want}` (columns present: {})",
                names.join(", ")
            ))
        })
    };
    let (it, ifo, ip) = (
        find(&columns.time)?,
        find(&columns.force)?,
        find(&columns.position)?,
    );
    let mut log = OwnedStepLog::default();
    for record in reader.records() {
        let record = record.map_err(|e| match e.kind() {
            csv::ErrorKind::UnequalLengths {
                pos,
                expected_len,
                len,
            } => TuneError::BadLog(format!(
                "line {}: {len} fields, the header has {expected_len}",
                pos.as_ref().map_or(0, |p| p.line())
            )),
            _ => TuneError::BadLog(e.to_string()),
        })?;
        let line = record.position().map_or(0, |p| p.line());
        let get = |i: usize| -> Result<f64, TuneError> {
            let raw = record.get(i).unwrap_or("");
            let parsed = raw.parse::<f64>().or_else(|e| {
                if delimiter == b';' {
                    raw.replace(',', ".").parse::<f64>()
                } else {
                    Err(e)
                }
            });
            parsed.map_err(|_| {
                TuneError::BadLog(format!(
                    "line {line}: column `{}` is not a number: `{raw}`",
                    names[i]
                ))
            })
        };
        log.time.push(get(it)?);
        log.force.push(get(ifo)?);
        log.position.push(get(ip)?);
    }
    Ok(log)
}

/// Reads and parses a CSV log file.
pub fn read_step_log_csv(path: &Path, columns: &CsvColumns) -> Result<OwnedStepLog, TuneError> {
    let text = std::fs::read_to_string(path).map_err(|e| TuneError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })?;
    parse_step_log_csv(&text, columns)
}

/// Parameters of [`identify_environment`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvironmentIdParams {
    /// Sensor mass `M_S` subtracted in (B.1), kg. Range [0, 1e6]. Default 0.
    pub sensor_mass: f64,
    /// Payload mass `M_P` subtracted in (B.1), kg. Range [0, 1e6]. Default 0.
    pub payload_mass: f64,
    /// Samples with `|F| ≥ contact_fraction · max|F|` are "in contact" for the stiffness
    /// fit. Range [0, 1). Default 0.05.
    pub contact_fraction: f64,
    /// Trailing fraction of the log taken as settled (steady-state force, noise level).
    /// Range [0.01, 0.9]. Default 0.2.
    pub settle_fraction: f64,
    /// Extrema smaller than this fraction of the first one end the decay analysis.
    /// Range [0, 1). Default 0.02.
    pub peak_fraction: f64,
    /// Fewest oscillation extrema (half-cycles) needed. Range [3, 1000]. Default 3.
    pub min_peaks: usize,
    /// Fewest samples accepted. Range [10, 1e9]. Default 20.
    pub min_samples: usize,
    /// Ignore the oscillation before this time, s (e.g. a contact transient before the
    /// force step). `None`: start at the step, found as the first sample where
    /// `|F − F_ss|` falls below half its initial value. Default `None`.
    pub start_time: Option<f64>,
}

impl Default for EnvironmentIdParams {
    fn default() -> Self {
        Self {
            sensor_mass: 0.0,
            payload_mass: 0.0,
            contact_fraction: 0.05,
            settle_fraction: 0.2,
            peak_fraction: 0.02,
            min_peaks: 3,
            min_samples: 20,
            start_time: None,
        }
    }
}

impl EnvironmentIdParams {
    /// Checks ranges.
    pub fn validate(&self) -> Result<(), TuneError> {
        check_range("sensor_mass", self.sensor_mass, 0.0, 1e6)?;
        check_range("payload_mass", self.payload_mass, 0.0, 1e6)?;
        check_range("contact_fraction", self.contact_fraction, 0.0, 0.999)?;
        check_range("settle_fraction", self.settle_fraction, 0.01, 0.9)?;
        check_range("peak_fraction", self.peak_fraction, 0.0, 0.999)?;
        check_range("min_peaks", self.min_peaks as f64, 3.0, 1000.0)?;
        check_range("min_samples", self.min_samples as f64, 10.0, 1e9)?;
        if let Some(t) = self.start_time {
            check_range("start_time", t, -1e12, 1e12)?;
        }
        Ok(())
    }
}

/// One oscillation extremum (Figure 81 point).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Time, s.
    pub time: f64,
    /// |F − F_ss| at the extremum, N.
    pub amplitude: f64,
}

/// Identified environment and robot parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnvironmentIdResult {
    /// Everything used.
    pub params: EnvironmentIdParams,
    /// Samples in the log.
    pub samples: usize,
    /// Samples used for the stiffness fit.
    pub contact_samples: usize,
    /// Environment stiffness `K_P/E`, N/m (|slope| of force on position).
    pub stiffness: f64,
    /// +1 if the force grows with the position, −1 if the press runs towards −x.
    pub press_direction: f64,
    /// Coefficient of determination of the stiffness fit.
    pub stiffness_fit_r2: f64,
    /// Damping coefficient from the same regression (cross-check of `environment_damping`),
    /// N·s/m.
    pub regression_damping: f64,
    /// Settled force `F_ss`, N.
    pub steady_force: f64,
    /// Oscillation extrema used.
    pub peaks: Vec<Peak>,
    /// Damped natural frequency, Hz.
    pub damped_frequency_hz: f64,
    /// Decay rate σ = ζ ω_n, 1/s (slope of ln peak vs t, negated).
    pub decay_rate: f64,
    /// Logarithmic decrement per period, σ T_d.
    pub log_decrement: f64,
    /// Undamped natural frequency, Hz.
    pub natural_frequency_hz: f64,
    /// Natural frequency, rad/s.
    pub natural_frequency_rad_s: f64,
    /// Damping ratio ζ.
    pub damping_ratio: f64,
    /// Total oscillating mass k/ω_n², kg.
    pub oscillating_mass: f64,
    /// Robot mass by (B.1), kg (may be negative if the masses given exceed the estimate:
    /// see `note`).
    pub robot_mass: f64,
    /// Environment damping `B_P/E = 2 σ m`, N·s/m.
    pub environment_damping: f64,
    /// Warnings (empty if none).
    pub note: String,
}

fn check_log(log: &StepLog<'_>, p: &EnvironmentIdParams) -> Result<(), TuneError> {
    let n = log.time.len();
    if log.force.len() != n || log.position.len() != n {
        return Err(TuneError::BadLog(format!(
            "columns have different lengths: time {}, force {}, position {}",
            n,
            log.force.len(),
            log.position.len()
        )));
    }
    if n < p.min_samples {
        return Err(TuneError::BadLog(format!(
            "only {n} samples; at least {} are needed",
            p.min_samples
        )));
    }
    for (name, col) in [
        ("time", log.time),
        ("force", log.force),
        ("position", log.position),
    ] {
        if let Some(i) = col.iter().position(|v| !v.is_finite()) {
            return Err(TuneError::BadLog(format!(
                "column `{name}` sample {i} is {}",
                col[i]
            )));
        }
    }
    if let Some(i) = log.time.windows(2).position(|w| w[1] <= w[0]) {
        return Err(TuneError::BadLog(format!(
            "time is not strictly increasing at sample {} ({} then {})",
            i + 1,
            log.time[i],
            log.time[i + 1]
        )));
    }
    Ok(())
}

/// Least squares `F ≈ k x + b ẋ + f₀` over the contact samples: (k, b, r²).
fn stiffness_fit(
    t: &[f64],
    f: &[f64],
    x: &[f64],
    contact_fraction: f64,
    h: usize,
) -> Result<(f64, f64, f64, usize), TuneError> {
    let n = t.len();
    let fmax = f.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if fmax == 0.0 {
        return Err(TuneError::BadLog(
            "force is zero throughout: no contact".into(),
        ));
    }
    let h = h.clamp(1, (n - 1) / 2);
    let idx: Vec<usize> = (h..n - h)
        .filter(|&i| f[i].abs() >= contact_fraction * fmax)
        .collect();
    if idx.len() < 5 {
        return Err(TuneError::BadLog(format!(
            "only {} samples in contact (|F| ≥ {:.3} N); at least 5 are needed for the \
             stiffness fit",
            idx.len(),
            contact_fraction * fmax
        )));
    }
    let m = idx.len();
    let v: Vec<f64> = idx
        .iter()
        .map(|&i| (x[i + h] - x[i - h]) / (t[i + h] - t[i - h]))
        .collect();
    let mean = |it: &mut dyn Iterator<Item = f64>| {
        let (s, c) = it.fold((0.0, 0usize), |(s, c), y| (s + y, c + 1));
        s / c as f64
    };
    let xm = mean(&mut idx.iter().map(|&i| x[i]));
    let vm = mean(&mut v.iter().copied());
    let fm = mean(&mut idx.iter().map(|&i| f[i]));
    let xs = idx.iter().map(|&i| (x[i] - xm).powi(2)).sum::<f64>().sqrt();
    let vs = v.iter().map(|y| (y - vm).powi(2)).sum::<f64>().sqrt();
    if xs == 0.0 || xs <= 1e-12 * xm.abs() {
        return Err(TuneError::BadLog(
            "position does not vary while in contact: cannot fit the stiffness".into(),
        ));
    }
    let vs = if vs > 0.0 { vs } else { 1.0 };
    let mut a = DMatrix::zeros(m, 2);
    let mut b = DVector::zeros(m);
    for (r, &i) in idx.iter().enumerate() {
        a[(r, 0)] = (x[i] - xm) / xs;
        a[(r, 1)] = (v[r] - vm) / vs;
        b[r] = f[i] - fm;
    }
    let svd = a.clone().svd(true, true);
    let sol = svd
        .solve(&b, 1e-9 * svd.singular_values.max())
        .map_err(|e| TuneError::BadLog(format!("stiffness fit failed: {e}")))?;
    let k = sol[0] / xs;
    let c = sol[1] / vs;
    let res = &b - &a * &sol;
    let ss_tot = b.norm_squared();
    let r2 = if ss_tot > 0.0 {
        1.0 - res.norm_squared() / ss_tot
    } else {
        0.0
    };
    Ok((k, c, r2, m))
}

/// Vertex of the parabola through three points: (t, y).
fn parabola_vertex(t: [f64; 3], y: [f64; 3]) -> (f64, f64) {
    let d1 = (y[1] - y[0]) / (t[1] - t[0]);
    let d2 = (y[2] - y[1]) / (t[2] - t[1]);
    let a = (d2 - d1) / (t[2] - t[0]);
    if a == 0.0 || !a.is_finite() {
        return (t[1], y[1]);
    }
    let b = d1 - a * (t[0] + t[1]);
    let tv = -b / (2.0 * a);
    if tv < t[0] || tv > t[2] {
        return (t[1], y[1]);
    }
    // the interpolant in Newton form
    let yv = y[0] + d1 * (tv - t[0]) + a * (tv - t[0]) * (tv - t[1]);
    (tv, yv)
}

/// Extremum of the least-squares parabola through the samples `lo..=hi` around `k`: (t, y).
/// `None` when the fit is degenerate or its vertex is not an extremum inside the window
/// of the same sign as `y[k]`.
fn window_vertex(t: &[f64], y: &[f64], k: usize, lo: usize, hi: usize) -> Option<(f64, f64)> {
    let half = (t[hi] - t[k]).max(t[k] - t[lo]);
    if hi < lo + 2 || half <= 0.0 {
        return None;
    }
    // y ≈ a + b u + c u², u = (t − t_k)/half ∈ [−1, 1]
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut aty = nalgebra::Vector3::<f64>::zeros();
    for i in lo..=hi {
        let u = (t[i] - t[k]) / half;
        let row = nalgebra::Vector3::new(1.0, u, u * u);
        ata += row * row.transpose();
        aty += row * y[i];
    }
    let sol = ata.lu().solve(&aty)?;
    let (a, b, c) = (sol[0], sol[1], sol[2]);
    // an extremum of the sign of y[k]: a maximum (c < 0) above zero, a minimum below
    let curvature = c * y[k].signum();
    if curvature.is_nan() || curvature >= 0.0 {
        return None;
    }
    let uv = -b / (2.0 * c);
    let (ulo, uhi) = ((t[lo] - t[k]) / half, (t[hi] - t[k]) / half);
    if uv.is_nan() || uv < ulo || uv > uhi {
        return None;
    }
    let yv = a + b * uv + c * uv * uv;
    yv.is_finite().then_some((t[k] + uv * half, yv))
}

/// Half-cycle extrema of `y` after index `start` (see the module doc).
fn half_cycle_extrema(t: &[f64], y: &[f64], start: usize, hysteresis: f64) -> Vec<(f64, f64)> {
    let n = y.len();
    // find the first crossing of zero after `start`
    let Some(s0) =
        (start..n).find(|&i| y[i].abs() <= hysteresis || y[i].signum() != y[start].signum())
    else {
        return Vec::new();
    };
    // (extremum index, first and last index of its half-cycle)
    let mut out: Vec<(usize, usize, usize)> = Vec::new();
    let mut sign = 0.0f64;
    let mut best: Option<usize> = None;
    let mut began = s0;
    for i in s0..n {
        let v = y[i];
        if sign == 0.0 {
            if v.abs() > hysteresis {
                sign = v.signum();
                best = Some(i);
                began = i;
            }
            continue;
        }
        if v * sign < -hysteresis {
            // half-cycle ended: record its extremum
            if let Some(k) = best {
                out.push((k, began, i - 1));
            }
            sign = -sign;
            best = Some(i);
            began = i;
        } else if let Some(k) = best {
            if v * sign > y[k] * sign {
                best = Some(i);
            }
        }
    }
    // the last, unfinished half-cycle is not used
    out.into_iter()
        .filter(|&(k, _, _)| k > 0 && k + 1 < n)
        .map(|(k, began, ended)| {
            // a parabola fitted over the middle ±20 % of the half-cycle averages sensor
            // noise (the three samples around the largest one would be biased upwards by
            // it); three samples when the half-cycle is too short
            let w = ((ended - began) as f64 * 0.2).round() as usize;
            let (lo, hi) = (k.saturating_sub(w), (k + w).min(n - 1));
            let (tv, yv) = (w >= 2)
                .then(|| window_vertex(t, y, k, lo, hi))
                .flatten()
                .unwrap_or_else(|| {
                    parabola_vertex([t[k - 1], t[k], t[k + 1]], [y[k - 1], y[k], y[k + 1]])
                });
            (tv, yv.abs())
        })
        .collect()
}

/// Linear least squares slope and intercept of `y` on `x`.
fn line_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let n = x.len() as f64;
    let xm = x.iter().sum::<f64>() / n;
    let ym = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - xm) * (b - ym)).sum();
    let sxx: f64 = x.iter().map(|a| (a - xm).powi(2)).sum();
    let slope = sxy / sxx;
    (slope, ym - slope * xm)
}

/// Weighted least squares slope and intercept of `y` on `x` (weights > 0).
fn weighted_line_fit(x: &[f64], y: &[f64], w: &[f64]) -> (f64, f64) {
    let sw: f64 = w.iter().sum();
    let xm = x.iter().zip(w).map(|(a, w)| a * w).sum::<f64>() / sw;
    let ym = y.iter().zip(w).map(|(a, w)| a * w).sum::<f64>() / sw;
    let sxy: f64 = x
        .iter()
        .zip(y)
        .zip(w)
        .map(|((a, b), w)| w * (a - xm) * (b - ym))
        .sum();
    let sxx: f64 = x.iter().zip(w).map(|(a, w)| w * (a - xm).powi(2)).sum();
    let slope = sxy / sxx;
    (slope, ym - slope * xm)
}

/// Identifies stiffness, natural frequency, damping and robot mass from a step log (see
/// the module doc). Errors say what is missing from the log.
pub fn identify_environment(
    log: &StepLog<'_>,
    params: &EnvironmentIdParams,
) -> Result<EnvironmentIdResult, TuneError> {
    params.validate()?;
    check_log(log, params)?;
    let (t, f, x) = (log.time, log.force, log.position);
    let n = t.len();
    // steady state and noise from the settled tail
    let tail = ((n as f64 * params.settle_fraction).ceil() as usize).clamp(2, n - 1);
    let settled = &f[n - tail..];
    let f_ss = settled.iter().sum::<f64>() / tail as f64;
    let noise = (settled.iter().map(|v| (v - f_ss).powi(2)).sum::<f64>() / tail as f64).sqrt();
    let y: Vec<f64> = f.iter().map(|v| v - f_ss).collect();
    // step: the first sample after which |y| has fallen to half its initial value
    let first = match params.start_time {
        Some(ts) => t.iter().position(|&ti| ti >= ts).ok_or_else(|| {
            TuneError::BadLog(format!(
                "start_time {ts} s is after the last sample ({} s)",
                t[n - 1]
            ))
        })?,
        None => 0,
    };
    let y0 = y[first].abs();
    let start = (first..n).find(|&i| y[i].abs() < 0.5 * y0).unwrap_or(first);
    let hysteresis = (3.0 * noise).max(1e-12 * f_ss.abs().max(1.0));
    let raw = half_cycle_extrema(t, &y, start, hysteresis);
    if raw.is_empty() {
        return Err(TuneError::BadLog(format!(
            "no oscillation peaks found around the settled force {f_ss:.4} N (noise {noise:.3e} N); \
             the log must contain the oscillation after a force step"
        )));
    }
    let thr = (params.peak_fraction * raw[0].1).max(4.0 * noise);
    let peaks: Vec<(f64, f64)> = raw.into_iter().take_while(|p| p.1 > thr).collect();
    if peaks.len() < params.min_peaks {
        return Err(TuneError::BadLog(format!(
            "found {} oscillation peaks above {:.3e} N; at least {} are needed (is the response \
             overdamped, or the log too short after the step?)",
            peaks.len(),
            thr,
            params.min_peaks
        )));
    }
    let idx: Vec<f64> = (0..peaks.len()).map(|i| i as f64).collect();
    let times: Vec<f64> = peaks.iter().map(|p| p.0).collect();
    let logs: Vec<f64> = peaks.iter().map(|p| p.1.ln()).collect();
    let (half_period, _) = line_fit(&idx, &times);
    // ln A has variance ≈ (noise/A)²: weight each peak by A² so that the small late peaks,
    // whose amplitude the noise biases upwards, do not flatten the envelope
    let weights: Vec<f64> = peaks.iter().map(|p| p.1 * p.1).collect();
    let (slope, _) = weighted_line_fit(&times, &logs, &weights);
    let sigma = -slope;
    if half_period <= 0.0 || !sigma.is_finite() || sigma <= 0.0 {
        return Err(TuneError::BadLog(format!(
            "the oscillation does not decay (ln-peak slope {slope:.4} 1/s)"
        )));
    }
    let wd = std::f64::consts::PI / half_period;
    // velocity for the stiffness fit: central differences over ≈ T_d/10, which rejects
    // encoder noise and biases a sinusoid's velocity by < 2 %·(π/10)²/6 ≈ 0.2 %.
    let dt_mean = (t[n - 1] - t[0]) / (n - 1) as f64;
    let h = ((half_period / 10.0) / dt_mean).round().max(1.0) as usize;
    let (k_signed, c_reg, r2, contact_samples) =
        stiffness_fit(t, f, x, params.contact_fraction, h)?;
    let k = k_signed.abs();
    if k == 0.0 {
        return Err(TuneError::BadLog(
            "force does not change with position: zero stiffness".into(),
        ));
    }
    let wn = (wd * wd + sigma * sigma).sqrt();
    let zeta = sigma / wn;
    let m_total = k / (wn * wn);
    let robot_mass = m_total - params.sensor_mass - params.payload_mass;
    let note = if robot_mass <= 0.0 {
        format!(
            "sensor + payload mass ({} kg) exceeds the oscillating mass k/ω_n² = {m_total:.4} kg",
            params.sensor_mass + params.payload_mass
        )
    } else {
        String::new()
    };
    Ok(EnvironmentIdResult {
        params: *params,
        samples: n,
        contact_samples,
        stiffness: k,
        press_direction: k_signed.signum(),
        stiffness_fit_r2: r2,
        regression_damping: c_reg * k_signed.signum(),
        steady_force: f_ss,
        peaks: peaks
            .iter()
            .map(|&(time, amplitude)| Peak { time, amplitude })
            .collect(),
        damped_frequency_hz: wd / (2.0 * std::f64::consts::PI),
        decay_rate: sigma,
        log_decrement: sigma * 2.0 * half_period,
        natural_frequency_hz: wn / (2.0 * std::f64::consts::PI),
        natural_frequency_rad_s: wn,
        damping_ratio: zeta,
        oscillating_mass: m_total,
        robot_mass,
        environment_damping: 2.0 * sigma * m_total,
        note,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Mass m on spring k and damper c (the environment), force stepping from `f0` to `f1`
    /// at `t_step`, in closed form. Position runs along `dir` from `x_contact`.
    #[allow(clippy::too_many_arguments)]
    fn synth(
        m: f64,
        k: f64,
        c: f64,
        f0: f64,
        f1: f64,
        t_step: f64,
        dt: f64,
        t_end: f64,
        x_contact: f64,
        dir: f64,
    ) -> OwnedStepLog {
        synth_steps(m, k, c, f0, &[(t_step, f1 - f0)], dt, t_end, x_contact, dir)
    }

    /// Unit step response of m ẍ + c ẋ + k x = k u: (x, ẋ) at time τ ≥ 0.
    fn unit_step(m: f64, k: f64, c: f64, tau: f64) -> (f64, f64) {
        let wn = (k / m).sqrt();
        let zeta = c / (2.0 * (k * m).sqrt());
        if zeta < 1.0 {
            let s = zeta * wn;
            let wd = wn * (1.0 - zeta * zeta).sqrt();
            let e = (-s * tau).exp();
            (
                1.0 - e * ((wd * tau).cos() + s / wd * (wd * tau).sin()),
                e * wn * wn / wd * (wd * tau).sin(),
            )
        } else {
            // overdamped: two real poles
            let r = (zeta * zeta - 1.0).sqrt();
            let (p1, p2) = (-wn * (zeta - r), -wn * (zeta + r));
            let a = p2 / (p2 - p1);
            let b = -p1 / (p2 - p1);
            (
                1.0 - a * (p1 * tau).exp() - b * (p2 * tau).exp(),
                -a * p1 * (p1 * tau).exp() - b * p2 * (p2 * tau).exp(),
            )
        }
    }

    /// Superposition of force steps `(time, ΔF)` from the preload `f0`.
    #[allow(clippy::too_many_arguments)]
    fn synth_steps(
        m: f64,
        k: f64,
        c: f64,
        f0: f64,
        steps: &[(f64, f64)],
        dt: f64,
        t_end: f64,
        x_contact: f64,
        dir: f64,
    ) -> OwnedStepLog {
        let mut log = OwnedStepLog::default();
        let count = (t_end / dt).round() as usize;
        for i in 0..=count {
            let t = i as f64 * dt;
            let (mut pen, mut pen_rate) = (f0 / k, 0.0);
            for &(ts, df) in steps {
                if t >= ts {
                    let (u, du) = unit_step(m, k, c, t - ts);
                    pen += df / k * u;
                    pen_rate += df / k * du;
                }
            }
            log.time.push(t);
            log.force.push(k * pen + c * pen_rate);
            log.position.push(x_contact + dir * pen);
        }
        log
    }

    #[test]
    fn recovers_table18_like_environment_within_2_percent() {
        // Table 18 payload 1 magnitudes: k = 1.99e5 N/m, ω_n = 45.4 rad/s → m = 96.5 kg,
        // B_P/E = 931.4 N·s/m (ζ ≈ 0.106).
        let (m, k, c) = (96.5, 1.99e5, 931.4);
        for dir in [1.0, -1.0] {
            let log = synth(m, k, c, 10.0, 60.0, 0.05, 2e-4, 1.0, 0.3, dir);
            let p = EnvironmentIdParams {
                sensor_mass: 0.17,
                payload_mass: 0.24,
                ..Default::default()
            };
            let r = identify_environment(&log.as_log(), &p).unwrap();
            let rel = |a: f64, b: f64| (a / b - 1.0).abs();
            assert!(rel(r.stiffness, k) < 0.02, "k {}", r.stiffness);
            assert!(rel(r.natural_frequency_rad_s, (k / m).sqrt()) < 0.02);
            assert!(
                rel(r.environment_damping, c) < 0.02,
                "c {}",
                r.environment_damping
            );
            assert!(rel(r.oscillating_mass, m) < 0.02);
            assert!(rel(r.robot_mass, m - 0.41) < 0.02);
            assert!(
                rel(r.regression_damping, c) < 0.02,
                "{}",
                r.regression_damping
            );
            assert_eq!(r.press_direction, dir);
            assert!(r.peaks.len() >= 3);
            assert!(r.note.is_empty());
        }
    }

    #[test]
    fn recovers_lightly_and_heavily_damped_cases() {
        for (m, k, c) in [(5.0f64, 2e4f64, 4.0f64), (700.0, 2.7e6, 1.5e4)] {
            let wn: f64 = (k / m).sqrt();
            let zeta = c / (2.0 * (k * m).sqrt());
            let t_end = (6.0 / (zeta * wn)).min(400.0 / wn);
            let dt = 2.0 * std::f64::consts::PI / wn / 200.0;
            let log = synth(m, k, c, 0.0, 100.0, 10.0 * dt, dt, t_end, 0.0, 1.0);
            let r = identify_environment(&log.as_log(), &EnvironmentIdParams::default()).unwrap();
            assert!((r.stiffness / k - 1.0).abs() < 0.02);
            assert!(
                (r.damping_ratio / zeta - 1.0).abs() < 0.02,
                "ζ {} vs {zeta}",
                r.damping_ratio
            );
            assert!((r.oscillating_mass / m - 1.0).abs() < 0.02);
        }
    }

    #[test]
    fn overdamped_log_has_no_oscillation_peaks() {
        let log = synth(10.0, 1e4, 1000.0, 0.0, 50.0, 0.01, 1e-3, 2.0, 0.0, 1.0); // ζ = 1.58
        let e = identify_environment(&log.as_log(), &EnvironmentIdParams::default()).unwrap_err();
        assert!(e.to_string().contains("peaks"), "{e}");
    }

    #[test]
    fn log_errors_say_what_is_missing() {
        let p = EnvironmentIdParams::default();
        let short = OwnedStepLog {
            time: vec![0.0, 1.0],
            force: vec![0.0, 1.0],
            position: vec![0.0, 1.0],
        };
        let e = identify_environment(&short.as_log(), &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 samples") && e.contains("20"), "{e}");
        let mut log = synth(96.5, 1.99e5, 931.4, 10.0, 60.0, 0.05, 1e-3, 1.0, 0.3, 1.0);
        log.force[7] = f64::NAN;
        let e = identify_environment(&log.as_log(), &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("force") && e.contains("sample 7"), "{e}");
        let mut log = synth(96.5, 1.99e5, 931.4, 10.0, 60.0, 0.05, 1e-3, 1.0, 0.3, 1.0);
        log.time[9] = log.time[8];
        let e = identify_environment(&log.as_log(), &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("strictly increasing"), "{e}");
        let mut log = synth(96.5, 1.99e5, 931.4, 10.0, 60.0, 0.05, 1e-3, 1.0, 0.3, 1.0);
        log.position.pop();
        let e = identify_environment(&log.as_log(), &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("different lengths"), "{e}");
        let mut flat = synth(96.5, 1.99e5, 931.4, 10.0, 60.0, 0.05, 1e-3, 1.0, 0.3, 1.0);
        flat.position.iter_mut().for_each(|x| *x = 0.1);
        let e = identify_environment(&flat.as_log(), &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("position does not vary"), "{e}");
        let still = OwnedStepLog {
            time: (0..50).map(|i| i as f64).collect(),
            force: vec![5.0; 50],
            position: vec![0.1; 50],
        };
        let e = identify_environment(&still.as_log(), &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no oscillation peaks"), "{e}");
    }

    #[test]
    fn csv_roundtrip_and_errors() {
        let log = synth(96.5, 1.99e5, 931.4, 10.0, 60.0, 0.05, 2e-4, 1.0, 0.3, -1.0);
        let mut text = String::from("# press test\ntime,position,contact_force,other\n");
        for i in 0..log.time.len() {
            text.push_str(&format!(
                "{},{},{},0\n",
                log.time[i], log.position[i], log.force[i]
            ));
        }
        let parsed = parse_step_log_csv(&text, &CsvColumns::default()).unwrap();
        assert_eq!(parsed, log);
        let r = identify_environment(&parsed.as_log(), &EnvironmentIdParams::default()).unwrap();
        assert!((r.stiffness / 1.99e5 - 1.0).abs() < 0.02);
        // custom column names
        let cols = CsvColumns {
            time: "t".into(),
            force: "f".into(),
            position: "x".into(),
        };
        let e = parse_step_log_csv(&text, &cols).unwrap_err().to_string();
        assert!(
            e.contains("missing column `t`") && e.contains("contact_force"),
            "{e}"
        );
        let ok = parse_step_log_csv("t,x,f\n0,1,2\n1,2,3\n", &cols).unwrap();
        assert_eq!(ok.force, vec![2.0, 3.0]);
        let dup = CsvColumns {
            force: "t".into(),
            ..cols.clone()
        };
        assert!(parse_step_log_csv("t,x\n", &dup)
            .unwrap_err()
            .to_string()
            .contains("distinct"));
        let e = parse_step_log_csv("", &cols).unwrap_err().to_string();
        assert!(e.contains("no header"), "{e}");
        let e = parse_step_log_csv("t,x,f\n0,1\n", &cols)
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("2 fields"), "{e}");
        let e = parse_step_log_csv("t,x,f\n0,abc,1\n", &cols)
            .unwrap_err()
            .to_string();
        assert!(e.contains("column `x`") && e.contains("abc"), "{e}");
        // Real robot logs: a byte-order mark, `;` with decimal commas, quoted fields, CRLF.
        let bom = parse_step_log_csv("\u{feff}t;x;f\r\n0;1,5;2\r\n1;2,25;3\r\n", &cols).unwrap();
        assert_eq!(bom.position, vec![1.5, 2.25]);
        let quoted = parse_step_log_csv("\"t\",\"x\",\"f\"\n\"0\",\"1\",\" 2\"\n", &cols).unwrap();
        assert_eq!(quoted.force, vec![2.0]);
        let tabs = parse_step_log_csv("# log\nt\tx\tf\n\n0\t1\t2\n", &cols).unwrap();
        assert_eq!(tabs.time, vec![0.0]);
        let e = read_step_log_csv(Path::new("/nonexistent/log.csv"), &cols)
            .unwrap_err()
            .to_string();
        assert!(e.contains("/nonexistent/log.csv"), "{e}");
    }

    #[test]
    fn tolerates_sensor_noise() {
        // 0.1 N (0.2 % of the 50 N step) uniform noise from a fixed LCG, 10 µm encoder noise
        let (m, k, c) = (96.5, 1.99e5, 931.4);
        let mut log = synth(m, k, c, 10.0, 60.0, 0.05, 5e-4, 1.0, 0.3, 1.0);
        let mut state: u64 = 12345;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for i in 0..log.time.len() {
            log.force[i] += 0.2 * uniform();
            log.position[i] += 2e-5 * uniform();
        }
        let r = identify_environment(&log.as_log(), &EnvironmentIdParams::default()).unwrap();
        // noise adds to every peak amplitude, which biases the decay envelope upwards at the
        // small late peaks; windowed peak fits and the A²-weighted envelope keep it small
        assert!((r.stiffness / k - 1.0).abs() < 0.02, "{}", r.stiffness / k);
        assert!((r.natural_frequency_rad_s / (k / m).sqrt() - 1.0).abs() < 0.01);
        assert!(
            (r.environment_damping / c - 1.0).abs() < 0.01,
            "{}",
            r.environment_damping / c
        );
        // ten times the noise (1 N rms on a 50 N step)
        let mut log = synth(m, k, c, 10.0, 60.0, 0.05, 5e-4, 1.0, 0.3, 1.0);
        for i in 0..log.time.len() {
            log.force[i] += 2.0 * 1.7320508 * uniform();
        }
        let r = identify_environment(&log.as_log(), &EnvironmentIdParams::default()).unwrap();
        // (the three-sample peaks and an unweighted envelope gave −11 % here)
        assert!(
            (r.environment_damping / c - 1.0).abs() < 0.03,
            "{}",
            r.environment_damping / c
        );
        assert!((r.natural_frequency_rad_s / (k / m).sqrt() - 1.0).abs() < 0.01);
    }

    #[test]
    fn start_time_skips_an_earlier_transient() {
        // press to 100 N, then step down to 60 N at 0.3 s: the automatic start would take the
        // first press's overshoot as a half-cycle; start_time isolates the last step.
        let (m, k, c) = (96.5, 1.99e5, 931.4);
        let log = synth_steps(
            m,
            k,
            c,
            0.0,
            &[(0.0, 100.0), (0.3, -40.0)],
            2e-4,
            1.2,
            0.3,
            1.0,
        );
        let p = EnvironmentIdParams {
            start_time: Some(0.3),
            ..Default::default()
        };
        let r = identify_environment(&log.as_log(), &p).unwrap();
        assert!((r.stiffness / k - 1.0).abs() < 0.02);
        assert!((r.natural_frequency_rad_s / (k / m).sqrt() - 1.0).abs() < 0.02);
        assert!((r.environment_damping / c - 1.0).abs() < 0.02);
        let late = EnvironmentIdParams {
            start_time: Some(5.0),
            ..Default::default()
        };
        let e = identify_environment(&log.as_log(), &late)
            .unwrap_err()
            .to_string();
        assert!(e.contains("start_time"), "{e}");
    }
}
