//! Measurement validation helpers and a latched [`Fault`] (issue 4 item 8, issue 6 item 5).
//!
//! The controller validates every measurement before any block uses it: non-finite and
//! out-of-range values, encoder jumps larger than physically possible in one sample, and
//! stale sensors (a timestamp that stops advancing or gets old, a sequence counter that
//! repeats or goes backwards). The first fault found is latched in a [`FaultLatch`] until
//! cleared by the operator; the controller then commands its safe behaviour (hold with
//! gravity compensation and no friction compensation, or brake). Everything here is
//! `Copy`, allocation-free and panic-free.

use serde::{Deserialize, Serialize};

use crate::util::check_pos;
use crate::ParamError;

/// Which measurement a fault is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "signal", content = "index")]
pub enum Signal {
    /// Joint position encoder of joint `i` (0-based).
    JointPosition(u8),
    /// Joint velocity of joint `i` (0-based).
    JointVelocity(u8),
    /// Load cell of actuator `i` (0 right base, 1 left base, 2 joint 3).
    LoadCell(u8),
    /// User force handle sensor.
    HandleWrench,
    /// Payload contact force sensor.
    ContactWrench,
    /// Base accelerometer (apparent gravity).
    Accelerometer,
    /// Joystick command.
    Joystick,
    /// The measurement as a whole (its timestamp and sequence counter).
    Measurement,
    /// The sample period passed to the controller.
    Period,
    /// The motor-torque command of actuator `i` (0-based), as computed.
    MotorCommand(u8),
    /// The controller clock: the `time_s` passed to successive `update`s.
    Clock,
    /// The joint-side estimate of the external wrench (momentum observer on the load cells
    /// and motor torques, [`crate::supervisor`]).
    JointSide,
}

/// Why a reading is implausible although finite and within its range
/// ([`crate::supervisor`], issue 14 item 2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Implausibility {
    /// Bit-for-bit the same reading for `frozen_s` while the arm moved.
    Frozen,
    /// (Almost) zero while the other channel carries a load.
    ZeroUnderLoad,
    /// A handle force beyond what a person applies, held too long.
    BeyondPerson,
    /// An accelerometer reading whose magnitude or direction disagrees with gravity seen
    /// through the tilt sensors, by more than the ship's own acceleration can explain.
    Gravity,
}

/// A measurement fault.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "fault")]
pub enum Fault {
    /// A value was NaN or infinite.
    NonFinite {
        /// The measurement.
        signal: Signal,
    },
    /// A value was outside its allowed range.
    OutOfRange {
        /// The measurement.
        signal: Signal,
        /// The value.
        value: f64,
    },
    /// A sensor reading is at its rated range (saturated).
    Saturated {
        /// The measurement.
        signal: Signal,
        /// The value.
        value: f64,
    },
    /// An encoder moved more in one sample than `max_step`.
    EncoderJump {
        /// The joint (0-based).
        joint: u8,
        /// The step, rad (m for a prismatic joint).
        step: f64,
    },
    /// The sample's timestamp is older than `max_age_s`.
    Stale {
        /// The measurement.
        signal: Signal,
        /// Age of the sample, s.
        age_s: f64,
    },
    /// The sequence counter did not advance for more than `max_repeats` samples.
    Frozen {
        /// The measurement.
        signal: Signal,
        /// Consecutive samples with the same counter.
        repeats: u32,
    },
    /// The sequence counter or timestamp went backwards.
    OutOfOrder {
        /// The measurement.
        signal: Signal,
    },
    /// A measurement or command buffer does not have the length the model needs.
    WrongLength {
        /// The buffer.
        signal: Signal,
        /// Its length.
        got: u32,
        /// The length required.
        expected: u32,
    },
    /// The base actuators are too close to their singular configuration to produce the
    /// joint 1-2 torques (σ_min of ∂l/∂q below the configured lever arm).
    ActuatorsNearSingular {
        /// σ_min(∂l/∂q), m/rad.
        lever_arm_m: f64,
    },
    /// A reading is finite and in range but implausible ([`Implausibility`]).
    Implausible {
        /// The measurement.
        signal: Signal,
        /// The rule it broke.
        reason: Implausibility,
    },
    /// The two force channels disagree: on joint `joint` the joint-side external torque
    /// and the one the force sensors explain differ by more than their documented bound,
    /// for longer than the cross-check's persistence ([`crate::supervisor`]).
    ChannelDisagreement {
        /// The joint (0-based).
        joint: u8,
        /// Joint-side minus sensor-side external torque, N·m (N prismatic).
        residual: f64,
        /// The bound it exceeded, N·m (N).
        bound: f64,
    },
}

/// `Ok` when `value` is finite.
pub fn check_finite(signal: Signal, value: f64) -> Result<(), Fault> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(Fault::NonFinite { signal })
    }
}

/// `Ok` when every value is finite (the first offender is reported).
pub fn check_all_finite(signal: Signal, values: &[f64]) -> Result<(), Fault> {
    values.iter().try_for_each(|v| check_finite(signal, *v))
}

/// Joint positions: each finite, reported per joint.
pub fn check_joint_positions(q: &[f64]) -> Result<(), Fault> {
    q.iter()
        .enumerate()
        .try_for_each(|(i, v)| check_finite(Signal::JointPosition(i.min(255) as u8), *v))
}

/// Joint velocities: each finite, reported per joint.
pub fn check_joint_velocities(qd: &[f64]) -> Result<(), Fault> {
    qd.iter()
        .enumerate()
        .try_for_each(|(i, v)| check_finite(Signal::JointVelocity(i.min(255) as u8), *v))
}

/// An allowed interval `[min, max]` of a measurement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeLimits {
    /// Smallest allowed value. Finite, ≤ `max`.
    pub min: f64,
    /// Largest allowed value. Finite.
    pub max: f64,
}

impl Default for RangeLimits {
    /// The widest finite range (every finite value passes).
    fn default() -> Self {
        Self {
            min: f64::MIN,
            max: f64::MAX,
        }
    }
}

impl RangeLimits {
    /// Checks `min ≤ max`, both finite.
    pub fn validate(&self) -> Result<(), ParamError> {
        crate::util::check_finite("min", self.min)?;
        crate::util::check_finite("max", self.max)?;
        if self.min > self.max {
            return Err(ParamError::new("min", "must be ≤ max"));
        }
        Ok(())
    }

    /// `NonFinite` for NaN/inf, `OutOfRange` outside `[min, max]`.
    pub fn check(&self, signal: Signal, value: f64) -> Result<(), Fault> {
        check_finite(signal, value)?;
        if value < self.min || value > self.max {
            Err(Fault::OutOfRange { signal, value })
        } else {
            Ok(())
        }
    }

    /// `Saturated` when `|value| ≥ range` (a sensor at its rated range).
    pub fn check_saturation(signal: Signal, value: f64, range: f64) -> Result<(), Fault> {
        check_finite(signal, value)?;
        if value.abs() >= range {
            Err(Fault::Saturated { signal, value })
        } else {
            Ok(())
        }
    }
}

/// Parameters of the encoder jump check.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EncoderJumpParams {
    /// Largest plausible change of an encoder between two samples, rad (m for a prismatic
    /// joint). Range > 0. Default 0.02 (thesis silent; 20 rad/s at 1 kHz, ≈ 20× the fastest
    /// joint speed of the representative task).
    pub max_step: f64,
}

impl Default for EncoderJumpParams {
    fn default() -> Self {
        Self { max_step: 0.02 }
    }
}

impl EncoderJumpParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_pos("max_step", self.max_step)
    }
}

/// Detects encoder jumps on one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderJumpDetector {
    params: EncoderJumpParams,
    joint: u8,
    last: Option<f64>,
}

impl EncoderJumpDetector {
    /// Builds a detector for joint `joint` (0-based).
    pub fn new(params: EncoderJumpParams, joint: u8) -> Result<Self, ParamError> {
        params.validate().map_err(|e| e.within("encoder_jump"))?;
        Ok(Self {
            params,
            joint,
            last: None,
        })
    }

    /// Forgets the previous sample (e.g. after a homing or re-activation).
    pub fn reset(&mut self) {
        self.last = None;
    }

    /// Checks the new position `q` against the previous one. A non-finite `q` is a
    /// `NonFinite` fault and does not replace the previous sample; after a jump the new
    /// value is kept so that a single glitch is reported once.
    pub fn check(&mut self, q: f64) -> Result<(), Fault> {
        check_finite(Signal::JointPosition(self.joint), q)?;
        let prev = self.last.replace(q);
        match prev {
            Some(p) if (q - p).abs() > self.params.max_step => Err(Fault::EncoderJump {
                joint: self.joint,
                step: q - p,
            }),
            _ => Ok(()),
        }
    }
}

/// Parameters of the stale-sensor checks.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StaleParams {
    /// Largest age of a sample (controller time − sample timestamp), s. Range > 0.
    /// Default 0.005 (5 periods at 1 kHz; thesis silent).
    pub max_age_s: f64,
    /// Largest number of consecutive samples with an unchanged sequence counter. Range ≥ 1.
    /// Default 5.
    pub max_repeats: u32,
}

impl Default for StaleParams {
    fn default() -> Self {
        Self {
            max_age_s: 0.005,
            max_repeats: 5,
        }
    }
}

impl StaleParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_pos("max_age_s", self.max_age_s)?;
        if self.max_repeats == 0 {
            return Err(ParamError::new("max_repeats", "must be ≥ 1"));
        }
        Ok(())
    }
}

/// Detects a stale sensor by its timestamp and/or its sequence counter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StaleDetector {
    params: StaleParams,
    signal: Signal,
    last_seq: Option<u64>,
    repeats: u32,
    last_stamp: Option<f64>,
}

impl StaleDetector {
    /// Builds a detector for `signal`.
    pub fn new(params: StaleParams, signal: Signal) -> Result<Self, ParamError> {
        params.validate().map_err(|e| e.within("stale"))?;
        Ok(Self {
            params,
            signal,
            last_seq: None,
            repeats: 0,
            last_stamp: None,
        })
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        self.last_seq = None;
        self.repeats = 0;
        self.last_stamp = None;
    }

    /// Checks a sample's timestamp `stamp_s` against the controller time `now_s` (both s,
    /// same clock): too old → `Stale`; earlier than the previous stamp → `OutOfOrder`.
    pub fn check_timestamp(&mut self, now_s: f64, stamp_s: f64) -> Result<(), Fault> {
        check_finite(self.signal, stamp_s)?;
        check_finite(self.signal, now_s)?;
        if let Some(prev) = self.last_stamp {
            if stamp_s < prev {
                return Err(Fault::OutOfOrder {
                    signal: self.signal,
                });
            }
        }
        self.last_stamp = Some(stamp_s);
        let age = now_s - stamp_s;
        if age > self.params.max_age_s {
            Err(Fault::Stale {
                signal: self.signal,
                age_s: age,
            })
        } else {
            Ok(())
        }
    }

    /// Checks a sample's sequence counter: more than `max_repeats` consecutive repeats →
    /// `Frozen`; a decrease → `OutOfOrder` (a wrap of u64 is not expected).
    pub fn check_sequence(&mut self, seq: u64) -> Result<(), Fault> {
        let prev = self.last_seq.replace(seq);
        match prev {
            Some(p) if seq < p => Err(Fault::OutOfOrder {
                signal: self.signal,
            }),
            Some(p) if seq == p => {
                self.repeats = self.repeats.saturating_add(1);
                if self.repeats > self.params.max_repeats {
                    Err(Fault::Frozen {
                        signal: self.signal,
                        repeats: self.repeats,
                    })
                } else {
                    Ok(())
                }
            }
            _ => {
                self.repeats = 0;
                Ok(())
            }
        }
    }
}

/// Keeps the first fault until cleared, and counts all of them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FaultLatch {
    first: Option<Fault>,
    count: u32,
}

impl FaultLatch {
    /// An empty latch.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records a check result; returns true when it was a fault.
    pub fn record(&mut self, r: Result<(), Fault>) -> bool {
        match r {
            Ok(()) => false,
            Err(f) => {
                self.latch(f);
                true
            }
        }
    }

    /// Latches `fault` (kept only if nothing is latched yet).
    pub fn latch(&mut self, fault: Fault) {
        if self.first.is_none() {
            self.first = Some(fault);
        }
        self.count = self.count.saturating_add(1);
    }

    /// The first fault since the last clear.
    pub fn fault(&self) -> Option<Fault> {
        self.first
    }

    /// Whether a fault is latched.
    pub fn is_faulted(&self) -> bool {
        self.first.is_some()
    }

    /// Faults recorded since the last clear (including the first).
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Clears the latch (operator acknowledgement).
    pub fn clear(&mut self) {
        self.first = None;
        self.count = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_values() {
        assert!(check_finite(Signal::Accelerometer, 1.0).is_ok());
        assert_eq!(
            check_finite(Signal::Accelerometer, f64::NAN),
            Err(Fault::NonFinite {
                signal: Signal::Accelerometer
            })
        );
        assert_eq!(
            check_all_finite(Signal::HandleWrench, &[0.0, 1.0, f64::NEG_INFINITY]),
            Err(Fault::NonFinite {
                signal: Signal::HandleWrench
            })
        );
        assert_eq!(
            check_joint_positions(&[0.0, 0.1, f64::NAN, 0.2]),
            Err(Fault::NonFinite {
                signal: Signal::JointPosition(2)
            })
        );
        assert_eq!(
            check_joint_velocities(&[0.0, f64::INFINITY]),
            Err(Fault::NonFinite {
                signal: Signal::JointVelocity(1)
            })
        );
        assert!(check_joint_positions(&[0.0; 6]).is_ok());
    }

    #[test]
    fn out_of_range_and_saturation() {
        let r = RangeLimits {
            min: -0.5,
            max: 1.5,
        };
        r.validate().unwrap();
        let s = Signal::JointPosition(4);
        assert!(r.check(s, 1.5).is_ok());
        assert_eq!(
            r.check(s, 1.6),
            Err(Fault::OutOfRange {
                signal: s,
                value: 1.6
            })
        );
        assert_eq!(
            r.check(s, -0.6),
            Err(Fault::OutOfRange {
                signal: s,
                value: -0.6
            })
        );
        assert_eq!(r.check(s, f64::NAN), Err(Fault::NonFinite { signal: s }));
        let c = Signal::ContactWrench;
        assert!(RangeLimits::check_saturation(c, 199.9, 200.0).is_ok());
        assert_eq!(
            RangeLimits::check_saturation(c, -200.0, 200.0),
            Err(Fault::Saturated {
                signal: c,
                value: -200.0
            })
        );
        assert!(RangeLimits { min: 1.0, max: 0.0 }.validate().is_err());
        assert!(RangeLimits::default().check(s, 1e300).is_ok());
    }

    #[test]
    fn encoder_jump() {
        let mut d = EncoderJumpDetector::new(EncoderJumpParams::default(), 5).unwrap();
        assert!(d.check(0.0).is_ok());
        assert!(d.check(0.019).is_ok());
        assert_eq!(
            d.check(0.06),
            Err(Fault::EncoderJump {
                joint: 5,
                step: 0.06 - 0.019
            })
        );
        // A single glitch is reported once; normal motion from there is fine.
        assert!(d.check(0.061).is_ok());
        // NaN does not replace the last good sample.
        assert_eq!(
            d.check(f64::NAN),
            Err(Fault::NonFinite {
                signal: Signal::JointPosition(5)
            })
        );
        assert!(d.check(0.07).is_ok());
        d.reset();
        assert!(d.check(3.0).is_ok());
    }

    #[test]
    fn stale_by_timestamp() {
        let mut d = StaleDetector::new(StaleParams::default(), Signal::ContactWrench).unwrap();
        assert!(d.check_timestamp(1.000, 0.999).is_ok());
        assert!(d.check_timestamp(1.0035, 0.999).is_ok());
        assert_eq!(
            d.check_timestamp(1.0061, 0.999),
            Err(Fault::Stale {
                signal: Signal::ContactWrench,
                age_s: 1.0061 - 0.999
            })
        );
        assert_eq!(
            d.check_timestamp(1.007, 0.998),
            Err(Fault::OutOfOrder {
                signal: Signal::ContactWrench
            })
        );
        assert!(d.check_timestamp(f64::NAN, 1.0).is_err());
    }

    #[test]
    fn stale_by_sequence_counter() {
        let mut d = StaleDetector::new(StaleParams::default(), Signal::LoadCell(2)).unwrap();
        assert!(d.check_sequence(10).is_ok());
        for _ in 0..5 {
            assert!(d.check_sequence(10).is_ok());
        }
        assert_eq!(
            d.check_sequence(10),
            Err(Fault::Frozen {
                signal: Signal::LoadCell(2),
                repeats: 6
            })
        );
        assert!(d.check_sequence(11).is_ok());
        assert_eq!(
            d.check_sequence(9),
            Err(Fault::OutOfOrder {
                signal: Signal::LoadCell(2)
            })
        );
    }

    #[test]
    fn latch_keeps_the_first_fault() {
        let mut l = FaultLatch::new();
        assert!(!l.record(Ok(())));
        assert!(!l.is_faulted());
        let f1 = Fault::NonFinite {
            signal: Signal::Joystick,
        };
        let f2 = Fault::EncoderJump {
            joint: 0,
            step: 1.0,
        };
        assert!(l.record(Err(f1)));
        assert!(l.record(Err(f2)));
        assert_eq!(l.fault(), Some(f1));
        assert_eq!(l.count(), 2);
        l.clear();
        assert_eq!(l.fault(), None);
        assert_eq!(l.count(), 0);
    }

    #[test]
    fn params_validate_and_serialise() {
        assert!(EncoderJumpParams { max_step: 0.0 }.validate().is_err());
        assert!(StaleParams {
            max_repeats: 0,
            ..Default::default()
        }
        .validate()
        .is_err());
        let f = Fault::Stale {
            signal: Signal::JointPosition(3),
            age_s: 0.01,
        };
        let s = serde_json::to_string(&f).unwrap();
        let back: Fault = serde_json::from_str(&s).unwrap();
        assert_eq!(back, f);
    }
}
