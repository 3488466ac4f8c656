//! Fixed-capacity ring buffer of friction-observer samples (thesis 2.3.2: "the adaptive
//! friction estimate, motor torque, and joint velocity are recorded during the position
//! control mode" for the feed-forward model fit).
//!
//! The buffer is allocated once, when it is built from a duration and the rate at which
//! [`Recorder::push`] is called; `push` then never allocates and overwrites the oldest
//! sample when full, so the fitter always sees the most recent `duration_s` ("by using only
//! recent friction estimates, the model … tracks time-varying friction"). Copying out
//! ([`Recorder::snapshot_into`]) is for the fitter, outside the real-time loop. A
//! hand-written ring is used instead of `VecDeque` so that the no-growth property is
//! structural (the `Vec` is never pushed to after construction).

use serde::{Deserialize, Serialize};

use crate::util::check_pos;
use crate::ParamError;

/// One recorded sample of one joint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrictionSample {
    /// Controller time, s.
    pub t_s: f64,
    /// Joint position q, rad.
    pub q: f64,
    /// Joint velocity q̇, rad/s.
    pub qd: f64,
    /// Friction estimate â for the current direction, N·m.
    pub estimate_nm: f64,
    /// Motor torque τ_motor (the load variable of eq. 2.19), N·m.
    pub tau_motor_nm: f64,
    /// An auxiliary joint position, rad: q2 for the AdeptOne's joint-1 model (eq. 4.6);
    /// 0 when unused.
    pub q_aux: f64,
}

/// The fitter's view of a recorded sample (`heavylift_identify::Sample`): `estimate` is the
/// friction magnitude â (τ_fc = â·sgn q̇), `q2` the auxiliary joint-2 angle.
impl From<FrictionSample> for heavylift_identify::Sample {
    fn from(s: FrictionSample) -> Self {
        heavylift_identify::Sample {
            t: s.t_s,
            estimate: s.estimate_nm,
            qd: s.qd,
            tau_motor: s.tau_motor_nm,
            q2: s.q_aux,
        }
    }
}

impl FrictionSample {
    fn is_finite(&self) -> bool {
        [
            self.t_s,
            self.q,
            self.qd,
            self.estimate_nm,
            self.tau_motor_nm,
            self.q_aux,
        ]
        .iter()
        .all(|x| x.is_finite())
    }
}

/// Size and decimation of a recorder.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecorderParams {
    /// Length of history kept, s. Range > 0. Default 60 (thesis silent; one minute covers
    /// several training motions of the representative task).
    pub duration_s: f64,
    /// Record one sample out of `decimation` calls to `push`. Range ≥ 1. Default 1 (the
    /// fitter decimates further, 2.3.2).
    pub decimation: u32,
}

impl Default for RecorderParams {
    fn default() -> Self {
        Self {
            duration_s: 60.0,
            decimation: 1,
        }
    }
}

impl RecorderParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_pos("duration_s", self.duration_s)?;
        if self.decimation == 0 {
            return Err(ParamError::new("decimation", "must be ≥ 1"));
        }
        Ok(())
    }

    /// Number of samples kept for calls to `push` at `push_rate_hz`.
    pub fn capacity(&self, push_rate_hz: f64) -> usize {
        (self.duration_s * push_rate_hz / f64::from(self.decimation)).ceil() as usize
    }
}

/// Hard cap on the capacity (samples), to turn a mistyped duration into an error rather
/// than an out-of-memory: 10⁷ samples ≈ 480 MB.
pub const MAX_CAPACITY: usize = 10_000_000;

/// A ring buffer of [`FrictionSample`]s for one joint.
#[derive(Clone, Debug)]
pub struct Recorder {
    params: RecorderParams,
    buf: Vec<FrictionSample>,
    /// Index of the next write.
    head: usize,
    len: usize,
    skip: u32,
    recorded: u64,
    rejected: u64,
}

impl Recorder {
    /// Allocates a buffer of `duration_s × push_rate_hz / decimation` samples.
    pub fn new(params: RecorderParams, push_rate_hz: f64) -> Result<Self, ParamError> {
        params.validate().map_err(|e| e.within("recorder"))?;
        check_pos("recorder.push_rate_hz", push_rate_hz)?;
        let cap = params.capacity(push_rate_hz);
        if cap == 0 || cap > MAX_CAPACITY {
            return Err(ParamError::new(
                "recorder.duration_s",
                format!("gives {cap} samples; allowed 1..={MAX_CAPACITY}"),
            ));
        }
        Ok(Self {
            params,
            buf: vec![FrictionSample::default(); cap],
            head: 0,
            len: 0,
            skip: 0,
            recorded: 0,
            rejected: 0,
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &RecorderParams {
        &self.params
    }

    /// Maximum number of samples kept.
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    /// Number of samples currently held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when no sample is held.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Samples written since construction (including overwritten ones).
    pub fn recorded(&self) -> u64 {
        self.recorded
    }

    /// Samples refused because a field was not finite.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Real-time: offers a sample. Every `decimation`-th call stores it (overwriting the
    /// oldest when full); non-finite samples are counted and dropped so the fitter never
    /// sees NaN. Returns whether the sample was stored. Never allocates.
    pub fn push(&mut self, sample: FrictionSample) -> bool {
        if self.skip > 0 {
            self.skip -= 1;
            return false;
        }
        if !sample.is_finite() {
            self.rejected += 1;
            return false;
        }
        self.skip = self.params.decimation - 1;
        let cap = self.buf.len();
        if let Some(slot) = self.buf.get_mut(self.head) {
            *slot = sample;
        }
        self.head = if self.head + 1 >= cap {
            0
        } else {
            self.head + 1
        };
        self.len = (self.len + 1).min(cap);
        self.recorded += 1;
        true
    }

    /// Forgets every sample (capacity kept). Real-time safe.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
        self.skip = 0;
    }

    /// The held samples, oldest first, as two slices (the second may be empty).
    pub fn as_slices(&self) -> (&[FrictionSample], &[FrictionSample]) {
        let cap = self.buf.len();
        if self.len < cap {
            (self.buf.get(..self.len).unwrap_or(&[]), &[])
        } else {
            let (newer, older) = self.buf.split_at(self.head.min(cap));
            (older, newer)
        }
    }

    /// Iterates over the held samples, oldest first.
    pub fn iter(&self) -> impl Iterator<Item = &FrictionSample> {
        let (a, b) = self.as_slices();
        a.iter().chain(b.iter())
    }

    /// The most recent sample.
    pub fn latest(&self) -> Option<&FrictionSample> {
        if self.len == 0 {
            return None;
        }
        let i = if self.head == 0 {
            self.buf.len() - 1
        } else {
            self.head - 1
        };
        self.buf.get(i)
    }

    /// Not real-time: clears `out` and copies the held samples into it, oldest first
    /// (reuse `out` between calls to avoid reallocating).
    pub fn snapshot_into(&self, out: &mut Vec<FrictionSample>) {
        out.clear();
        let (a, b) = self.as_slices();
        out.extend_from_slice(a);
        out.extend_from_slice(b);
    }

    /// Not real-time: the held samples, oldest first, in a new `Vec`.
    pub fn snapshot(&self) -> Vec<FrictionSample> {
        let mut v = Vec::with_capacity(self.len);
        self.snapshot_into(&mut v);
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(t: f64) -> FrictionSample {
        FrictionSample {
            t_s: t,
            q: 2.0 * t,
            qd: 1.0,
            estimate_nm: 3.0,
            tau_motor_nm: 4.0,
            q_aux: 0.5,
        }
    }

    #[test]
    fn converts_to_the_fitters_sample() {
        let f: heavylift_identify::Sample = s(2.0).into();
        assert_eq!(
            (f.t, f.estimate, f.qd, f.tau_motor, f.q2),
            (2.0, 3.0, 1.0, 4.0, 0.5)
        );
    }

    #[test]
    fn capacity_from_seconds_and_rate() {
        let r = Recorder::new(
            RecorderParams {
                duration_s: 2.5,
                decimation: 10,
            },
            1000.0,
        )
        .unwrap();
        assert_eq!(r.capacity(), 250);
        assert!(r.is_empty());
        assert!(r.latest().is_none());
    }

    #[test]
    fn wraps_keeping_the_most_recent_in_order() {
        let mut r = Recorder::new(
            RecorderParams {
                duration_s: 0.005,
                decimation: 1,
            },
            1000.0,
        )
        .unwrap();
        assert_eq!(r.capacity(), 5);
        let ptr = r.buf.as_ptr();
        for i in 0..13 {
            assert!(r.push(s(i as f64)));
        }
        // The storage never moved (no reallocation).
        assert_eq!(ptr, r.buf.as_ptr());
        assert_eq!(r.len(), 5);
        assert_eq!(r.recorded(), 13);
        let ts: Vec<f64> = r.iter().map(|x| x.t_s).collect();
        assert_eq!(ts, vec![8.0, 9.0, 10.0, 11.0, 12.0]);
        assert_eq!(r.latest().unwrap().t_s, 12.0);
        let snap = r.snapshot();
        assert_eq!(snap.iter().map(|x| x.t_s).collect::<Vec<_>>(), ts);
        // Partially filled buffer.
        r.clear();
        r.push(s(1.0));
        r.push(s(2.0));
        assert_eq!(
            r.snapshot().iter().map(|x| x.t_s).collect::<Vec<_>>(),
            vec![1.0, 2.0]
        );
    }

    #[test]
    fn decimation_and_non_finite_rejection() {
        let mut r = Recorder::new(
            RecorderParams {
                duration_s: 1.0,
                decimation: 3,
            },
            30.0,
        )
        .unwrap();
        let stored: Vec<bool> = (0..7).map(|i| r.push(s(i as f64))).collect();
        assert_eq!(stored, vec![true, false, false, true, false, false, true]);
        let mut bad = s(7.0);
        bad.estimate_nm = f64::NAN;
        // A rejected sample does not consume the decimation slot.
        r.push(s(7.0));
        r.push(s(8.0));
        assert!(!r.push(bad));
        assert_eq!(r.rejected(), 1);
        assert!(r.push(s(9.0)));
        assert!(r.iter().all(|x| x.estimate_nm.is_finite()));
    }

    #[test]
    fn invalid_sizes_are_errors() {
        assert!(Recorder::new(RecorderParams::default(), 0.0).is_err());
        assert!(Recorder::new(
            RecorderParams {
                duration_s: 1e9,
                decimation: 1
            },
            1000.0
        )
        .is_err());
        assert_eq!(
            RecorderParams {
                duration_s: 1.0,
                decimation: 0
            }
            .validate()
            .unwrap_err()
            .param,
            "decimation"
        );
    }
}
