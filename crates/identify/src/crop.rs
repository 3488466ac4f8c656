//! Cropping of recorded observer data before a fit (thesis 3.2.2).
//!
//! "The data from the adaptive estimators is sampled at 20 Hz. Data points are then removed if
//! the joint velocity at the point is below a cutoff threshold [...] 0.03 rad/s [joint 4],
//! 0.005 rad/s [joints 5, 6]. Data is also removed if the point is less than 1 second after a
//! joint has started from rest or changed direction, to eliminate transient estimates."
//!
//! # The rules, exactly
//!
//! 1. **Resampling** ([`resample_indices`]): grid times `g_j = t_0 + j/rate`; for each grid
//!    time the first recorded sample with `t ≥ g_j` (to within `10⁻⁶/rate`) is kept, and the
//!    next grid time considered is the first one after that sample. No interpolation: every
//!    kept point is a genuine recording. A gap in the recording skips its grid times.
//! 2. **Motion segments** ([`motion_start_times`], on the *full-rate* data so a start is
//!    timed precisely): a sample is *moving* when `|q̇| ≥ rest_velocity`. A segment is a run
//!    of moving samples of one velocity sign; it starts at its first sample, which is the
//!    moment the joint "started from rest or changed direction". The first sample of the
//!    recording counts as a start when `record_start_is_start` (default true: whether the
//!    observer had converged before the window opened cannot be known).
//! 3. A resampled point is **kept** when its fitted fields are finite, `|q̇| ≥
//!    velocity_threshold`, it is moving, and `t − t_start ≥ transient_s` (to within 1 ns).
//!
//! All functions are pure functions of slices; they allocate only their results.

use serde::{Deserialize, Serialize};

use crate::error::{nonneg, positive};
use crate::{IdentifyError, Sample};

/// Cropping parameters for one joint.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CropConfig {
    /// Resampling rate, Hz. Range > 0. Default 20 (3.2.2).
    pub rate_hz: f64,
    /// Points with `|q̇|` below this are dropped, rad/s (m/s prismatic). Range ≥ 0.
    /// Default 0.005 (joints 5, 6 of 3.2.2; joint 4 uses 0.03).
    pub velocity_threshold: f64,
    /// Speed below which the joint counts as at rest for the transient rule, rad/s.
    /// Range ≥ 0. Default 0.005 (equal to the velocity threshold, so estimator chatter about
    /// zero velocity does not count as a direction change).
    pub rest_velocity: f64,
    /// Points closer than this after a start from rest or a direction change are dropped, s.
    /// Range ≥ 0. Default 1.0 (3.2.2).
    pub transient_s: f64,
    /// Whether the first sample of the recording counts as a start of motion. Default true.
    pub record_start_is_start: bool,
}

impl Default for CropConfig {
    /// Joints 5 and 6 of the thesis (0.005 rad/s).
    fn default() -> Self {
        Self::with_threshold(0.005)
    }
}

impl CropConfig {
    /// 20 Hz, 1 s transient, the given velocity threshold (also used as the rest velocity).
    pub const fn with_threshold(velocity_threshold: f64) -> Self {
        Self {
            rate_hz: 20.0,
            velocity_threshold,
            rest_velocity: velocity_threshold,
            transient_s: 1.0,
            record_start_is_start: true,
        }
    }

    /// Heavy-lift joint 4: threshold 0.03 rad/s (3.2.2).
    pub const fn joint4() -> Self {
        Self::with_threshold(0.03)
    }

    /// Heavy-lift joint 5: threshold 0.005 rad/s (3.2.2).
    pub const fn joint5() -> Self {
        Self::with_threshold(0.005)
    }

    /// Heavy-lift joint 6: threshold 0.005 rad/s (3.2.2).
    pub const fn joint6() -> Self {
        Self::with_threshold(0.005)
    }

    /// Check the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        positive("rate_hz", self.rate_hz)?;
        nonneg("velocity_threshold", self.velocity_threshold)?;
        nonneg("rest_velocity", self.rest_velocity)?;
        nonneg("transient_s", self.transient_s)
    }
}

/// Result of [`crop`]: the kept indices into the input and what was dropped.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct CropReport {
    /// Indices of the kept samples, increasing.
    pub indices: Vec<usize>,
    /// Number of points after resampling (before the other rules).
    pub resampled: usize,
    /// Resampled points dropped for a non-finite field.
    pub dropped_nonfinite: usize,
    /// Resampled points dropped for `|q̇| < velocity_threshold` (or at rest).
    pub dropped_slow: usize,
    /// Resampled points dropped as learning transients.
    pub dropped_transient: usize,
}

fn check_times(samples: &[Sample]) -> Result<(), IdentifyError> {
    let mut prev = f64::NEG_INFINITY;
    for (index, s) in samples.iter().enumerate() {
        if !s.t.is_finite() {
            return Err(IdentifyError::BadSamples {
                index,
                problem: "time is not finite",
            });
        }
        if s.t < prev {
            return Err(IdentifyError::BadSamples {
                index,
                problem: "time goes backwards",
            });
        }
        prev = s.t;
    }
    Ok(())
}

/// Indices of the samples kept by resampling to `rate_hz` (rule 1 of the module doc).
pub fn resample_indices(samples: &[Sample], rate_hz: f64) -> Result<Vec<usize>, IdentifyError> {
    positive("rate_hz", rate_hz)?;
    check_times(samples)?;
    let Some(first) = samples.first() else {
        return Ok(Vec::new());
    };
    let t0 = first.t;
    let period = 1.0 / rate_hz;
    let tol = 1e-6;
    let mut out = Vec::with_capacity(((samples.len() as f64) / 2.0) as usize + 1);
    let mut next_grid = 0.0f64; // grid index j as f64 (exact for j < 2^53)
    for (i, s) in samples.iter().enumerate() {
        let g = t0 + next_grid * period;
        if s.t >= g - tol * period {
            out.push(i);
            next_grid = ((s.t - t0) / period + tol).floor() + 1.0;
        }
    }
    Ok(out)
}

/// For every sample, the start time of the motion segment it belongs to (rule 2 of the
/// module doc), or NaN when the sample is at rest (or its velocity is not finite).
/// A segment continuing from the record start has start `−∞` when
/// `record_start_is_start` is false.
pub fn motion_start_times(
    samples: &[Sample],
    rest_velocity: f64,
    record_start_is_start: bool,
) -> Result<Vec<f64>, IdentifyError> {
    nonneg("rest_velocity", rest_velocity)?;
    check_times(samples)?;
    let mut out = Vec::with_capacity(samples.len());
    let mut state = 0.0f64; // sign of the current segment, 0 at rest
    let mut start = f64::NAN;
    for (i, s) in samples.iter().enumerate() {
        let v = s.qd;
        let moving = v.is_finite() && v != 0.0 && v.abs() >= rest_velocity;
        if !moving {
            state = 0.0;
            out.push(f64::NAN);
            continue;
        }
        let sign = if v > 0.0 { 1.0 } else { -1.0 };
        if sign != state {
            state = sign;
            start = if i == 0 && !record_start_is_start {
                f64::NEG_INFINITY
            } else {
                s.t
            };
        }
        out.push(start);
    }
    Ok(out)
}

/// Apply all cropping rules; returns the kept indices and the drop counts.
pub fn crop(samples: &[Sample], config: &CropConfig) -> Result<CropReport, IdentifyError> {
    config.validate()?;
    let grid = resample_indices(samples, config.rate_hz)?;
    let starts = motion_start_times(samples, config.rest_velocity, config.record_start_is_start)?;
    let mut report = CropReport {
        indices: Vec::with_capacity(grid.len()),
        resampled: grid.len(),
        ..CropReport::default()
    };
    for &i in &grid {
        let (Some(s), Some(&start)) = (samples.get(i), starts.get(i)) else {
            continue;
        };
        if !s.is_finite() {
            report.dropped_nonfinite += 1;
        } else if s.qd.abs() < config.velocity_threshold || start.is_nan() {
            report.dropped_slow += 1;
        } else if s.t - start < config.transient_s - 1e-9 {
            report.dropped_transient += 1;
        } else {
            report.indices.push(i);
        }
    }
    Ok(report)
}

/// [`crop`] returning the kept samples themselves.
pub fn crop_samples(samples: &[Sample], config: &CropConfig) -> Result<Vec<Sample>, IdentifyError> {
    let report = crop(samples, config)?;
    Ok(report
        .indices
        .iter()
        .filter_map(|&i| samples.get(i).copied())
        .collect())
}

/// The trailing part of a recording covering the last `window_s` seconds (samples with
/// `t ≥ t_last − window_s`), for refits on recent data (2.3.2). A non-positive or non-finite
/// window returns the whole slice; an empty slice returns itself. Assumes non-decreasing time.
pub fn last_window(samples: &[Sample], window_s: f64) -> &[Sample] {
    let Some(last) = samples.last() else {
        return samples;
    };
    if !(window_s.is_finite() && window_s > 0.0) {
        return samples;
    }
    let t_min = last.t - window_s;
    let first = samples.partition_point(|s| s.t < t_min);
    samples.get(first..).unwrap_or(samples)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 100 Hz recording, velocity given as a function of time.
    fn record(duration: f64, qd: impl Fn(f64) -> f64) -> Vec<Sample> {
        let n = (duration * 100.0).round() as usize;
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.01;
                Sample {
                    t,
                    estimate: 50.0,
                    qd: qd(t),
                    tau_motor: 10.0,
                    q2: 0.0,
                }
            })
            .collect()
    }

    /// Indices selected by resampling a 100 Hz record to 20 Hz are every 5th.
    #[test]
    fn resample_picks_every_fifth_of_100hz() {
        let s = record(3.0, |_| 1.0);
        let idx = resample_indices(&s, 20.0).unwrap();
        assert_eq!(idx, (0..300).step_by(5).collect::<Vec<_>>());
        // lower rate than the recording keeps everything
        assert_eq!(resample_indices(&s, 500.0).unwrap().len(), s.len());
    }

    #[test]
    fn resample_handles_jitter_and_gaps() {
        // jittered times and a gap between 0.3 and 0.62
        let times = [
            0.0, 0.049, 0.051, 0.1, 0.15, 0.2, 0.25, 0.3, 0.62, 0.64, 0.65, 0.7,
        ];
        let s: Vec<Sample> = times
            .iter()
            .map(|&t| Sample {
                t,
                ..Sample::default()
            })
            .collect();
        let idx = resample_indices(&s, 20.0).unwrap();
        // 0.0 (g0); 0.051 (g=0.05, 0.049 is before it); 0.1; 0.15; 0.2; 0.25; 0.3;
        // 0.62 (first at/after g=0.35); next grid after 0.62 is 0.65 -> 0.65; 0.7
        let expect_t = [0.0, 0.051, 0.1, 0.15, 0.2, 0.25, 0.3, 0.62, 0.65, 0.7];
        let got: Vec<f64> = idx.iter().map(|&i| s[i].t).collect();
        assert_eq!(got, expect_t);
    }

    #[test]
    fn bad_times_are_errors_not_panics() {
        let mut s = record(1.0, |_| 1.0);
        s[10].t = f64::NAN;
        assert!(matches!(
            crop(&s, &CropConfig::default()),
            Err(IdentifyError::BadSamples { index: 10, .. })
        ));
        let mut s = record(1.0, |_| 1.0);
        s[20].t = 0.0;
        assert!(crop(&s, &CropConfig::default()).is_err());
        let cfg = CropConfig {
            rate_hz: 0.0,
            ..CropConfig::default()
        };
        assert!(crop(&s, &cfg).is_err());
        assert!(crop(&[], &CropConfig::default())
            .unwrap()
            .indices
            .is_empty());
    }

    /// Rest 0-1 s, +0.1 for 1-3 s, -0.1 for 3-5 s, 0.01 (below joint 4's threshold) 5-6 s,
    /// +0.1 6-8 s. Kept at 20 Hz: [2.0, 3.0), [4.0, 5.0), [7.0, 8.0) = 3 × 20 points.
    #[test]
    fn crop_removes_exactly_slow_points_and_transients() {
        let qd = |t: f64| {
            if t < 1.0 - 1e-9 {
                0.0
            } else if t < 3.0 - 1e-9 {
                0.1
            } else if t < 5.0 - 1e-9 {
                -0.1
            } else if t < 6.0 - 1e-9 {
                0.01
            } else {
                0.1
            }
        };
        let s = record(8.0, qd);
        let r = crop(&s, &CropConfig::joint4()).unwrap();
        let kept_t: Vec<f64> = r.indices.iter().map(|&i| s[i].t).collect();
        let mut expect = Vec::new();
        for start in [2.0, 4.0, 7.0] {
            for j in 0..20 {
                expect.push(start + j as f64 * 0.05);
            }
        }
        assert_eq!(kept_t.len(), expect.len(), "{kept_t:?}");
        for (a, b) in kept_t.iter().zip(&expect) {
            assert!((a - b).abs() < 1e-9, "{a} vs {b}");
        }
        assert_eq!(r.resampled, 160);
        // slow: 0-1 (20), 5-6 (20); transient: 1-2, 3-4, 6-7 (3 × 20)
        assert_eq!(r.dropped_slow, 40);
        assert_eq!(r.dropped_transient, 60);
        assert_eq!(r.dropped_nonfinite, 0);
        // with joint 5's threshold (0.005) the 0.01 rad/s crawl counts as motion in the
        // same direction as 6-8 s, so its start (5.0 s, after the -0.1 segment) governs
        let r5 = crop(&s, &CropConfig::joint5()).unwrap();
        let kept5: Vec<f64> = r5.indices.iter().map(|&i| s[i].t).collect();
        assert!(kept5.iter().all(|&t| !(5.0..6.0 - 1e-9).contains(&t)));
        assert_eq!(kept5.len(), 20 + 20 + 40);
    }

    #[test]
    fn direction_change_without_rest_restarts_the_transient() {
        // +0.2 then instantly -0.2 at t = 2 s (no sample at rest in between)
        let s = record(4.0, |t| if t < 2.0 - 1e-9 { 0.2 } else { -0.2 });
        let starts = motion_start_times(&s, 0.005, true).unwrap();
        assert_eq!(starts[0], 0.0);
        assert!((starts[250] - 2.0).abs() < 1e-12);
        let r = crop(&s, &CropConfig::default()).unwrap();
        let kept_t: Vec<f64> = r.indices.iter().map(|&i| s[i].t).collect();
        assert_eq!(kept_t.len(), 40);
        assert!((kept_t[0] - 1.0).abs() < 1e-9 && (kept_t[20] - 3.0).abs() < 1e-9);
        // record start not a start: the first segment is kept from t = 0
        let cfg = CropConfig {
            record_start_is_start: false,
            ..CropConfig::default()
        };
        assert_eq!(crop(&s, &cfg).unwrap().indices.len(), 60);
    }

    #[test]
    fn nonfinite_fields_are_dropped_and_counted() {
        let mut s = record(3.0, |_| 0.3);
        s[150].estimate = f64::NAN; // resampled (index multiple of 5), after the transient
        s[200].tau_motor = f64::INFINITY;
        s[201].estimate = f64::NAN; // not on the 20 Hz grid: irrelevant
        let r = crop(&s, &CropConfig::default()).unwrap();
        assert_eq!(r.dropped_nonfinite, 2);
        assert_eq!(r.indices.len(), 40 - 2);
        assert!(!r.indices.contains(&150) && !r.indices.contains(&200));
        // a NaN velocity ends the segment: the next moving sample restarts the transient
        let mut s = record(4.0, |_| 0.3);
        s[200].qd = f64::NAN;
        let r = crop(&s, &CropConfig::default()).unwrap();
        let kept_t: Vec<f64> = r.indices.iter().map(|&i| s[i].t).collect();
        assert!(
            kept_t
                .iter()
                .all(|&t| !(2.0 - 1e-9..3.01 - 1e-9).contains(&t)),
            "{kept_t:?}"
        );
    }

    #[test]
    fn last_window_slices_the_tail() {
        let s = record(10.0, |_| 1.0);
        let w = last_window(&s, 2.0);
        assert!((w[0].t - 7.99).abs() < 1e-9);
        assert_eq!(w.len(), 201);
        assert_eq!(last_window(&s, f64::NAN).len(), s.len());
        assert_eq!(last_window(&s, 100.0).len(), s.len());
        assert!(last_window(&[], 1.0).is_empty());
    }
}
