//! Accuracy of a fitted friction model against the true (simulated) law (thesis 3.2.2).
//!
//! * [`point_errors`] — Table 3: the error between the fitted and the true law *at the
//!   points used in the fit*, mean and max, in percent and in N·m.
//! * [`range_error`] — Table 4 and Figures 22-24: the signed percent error
//!   `100·(g·|F̂| − |F|)/|F|` over a grid of velocity × motor torque (the expected range:
//!   the joint's velocity range × torques up to 150 % of the largest recorded), where `g` is
//!   the compensation gain (1 for the raw model, 0.94 for the compensation actually applied).
//!   Negative values are under-compensation, positive over-compensation.
//!
//! Grid points where the true friction is zero, or the speed is below `min_abs_velocity`
//! (the law's sign is undefined at rest), are excluded from the statistics and stored as
//! `None` in the grid (serialised as JSON `null`).

use heavylift_model::friction::{FrictionInput, FrictionLaw};
use serde::{Deserialize, Serialize};

use crate::error::{nonneg, positive};
use crate::{IdentifyError, Sample};

/// Table-3 style errors at given points.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct PointErrors {
    /// Points evaluated (points with zero true friction are skipped).
    pub points: usize,
    /// Mean of `|g·|F̂| − |F||/|F|`, percent.
    pub pct_mean: f64,
    /// Max of the same, percent.
    pub pct_max: f64,
    /// Mean of `|g·|F̂| − |F||`, N·m.
    pub abs_mean: f64,
    /// Max of the same, N·m.
    pub abs_max: f64,
}

/// Error of `gain·fitted` against `truth` at the samples' `(q̇, τ_motor, q2)`.
/// Non-finite results are skipped. Zero points → all-zero result.
pub fn point_errors(
    fitted: &FrictionLaw,
    truth: &FrictionLaw,
    samples: &[Sample],
    gain: f64,
) -> PointErrors {
    let mut out = PointErrors::default();
    let (mut sum_pct, mut sum_abs) = (0.0, 0.0);
    for s in samples {
        let input = s.input();
        let t = truth.magnitude(&input);
        let f = gain * fitted.magnitude(&input);
        let e = (f - t).abs();
        if !(t > 0.0 && e.is_finite()) {
            continue;
        }
        let pct = 100.0 * e / t;
        out.points += 1;
        sum_pct += pct;
        sum_abs += e;
        out.pct_max = out.pct_max.max(pct);
        out.abs_max = out.abs_max.max(e);
    }
    if out.points > 0 {
        out.pct_mean = sum_pct / out.points as f64;
        out.abs_mean = sum_abs / out.points as f64;
    }
    out
}

/// The evaluation grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeSpec {
    /// Lowest velocity, rad/s (signed). Default −0.5.
    pub velocity_min: f64,
    /// Highest velocity, rad/s (signed, ≥ `velocity_min`). Default 0.5.
    pub velocity_max: f64,
    /// Velocity grid points (≥ 2). Default 41.
    pub n_velocity: usize,
    /// Lowest motor torque, N·m. Default −1000.
    pub torque_min: f64,
    /// Highest motor torque, N·m (≥ `torque_min`). Default 1000.
    pub torque_max: f64,
    /// Torque grid points (≥ 2). Default 41.
    pub n_torque: usize,
    /// Speeds below this are excluded, rad/s. Range ≥ 0. Default 0.005 (the crop threshold
    /// of joints 5-6; the feed-forward is meaningless at rest).
    pub min_abs_velocity: f64,
    /// Joint 2 angle used for the AdeptOne joint-1 law, rad. Default 0.
    pub q2: f64,
}

impl Default for RangeSpec {
    fn default() -> Self {
        Self {
            velocity_min: -0.5,
            velocity_max: 0.5,
            n_velocity: 41,
            torque_min: -1000.0,
            torque_max: 1000.0,
            n_torque: 41,
            min_abs_velocity: 0.005,
            q2: 0.0,
        }
    }
}

impl RangeSpec {
    /// The thesis's expected range: velocities `[velocity_min, velocity_max]` (the joint's
    /// full range) and motor torques `±torque_factor·max|τ_motor|` of `samples`
    /// (`torque_factor` = 1.5 in 3.2.2). Other fields default.
    pub fn from_samples(
        samples: &[Sample],
        velocity_min: f64,
        velocity_max: f64,
        torque_factor: f64,
    ) -> Self {
        let t = samples
            .iter()
            .map(|s| s.tau_motor.abs())
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
            * torque_factor;
        Self {
            velocity_min,
            velocity_max,
            torque_min: -t,
            torque_max: t,
            ..Self::default()
        }
    }

    /// Check the documented ranges.
    pub fn validate(&self) -> Result<(), IdentifyError> {
        for (name, lo, hi) in [
            ("velocity_max", self.velocity_min, self.velocity_max),
            ("torque_max", self.torque_min, self.torque_max),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(IdentifyError::InvalidConfig {
                    name,
                    value: hi,
                    requirement: "range must be finite with min <= max",
                });
            }
        }
        for (name, n) in [("n_velocity", self.n_velocity), ("n_torque", self.n_torque)] {
            if n < 2 {
                return Err(IdentifyError::InvalidConfig {
                    name,
                    value: n as f64,
                    requirement: "must be >= 2",
                });
            }
        }
        nonneg("min_abs_velocity", self.min_abs_velocity)?;
        if !self.q2.is_finite() {
            return Err(IdentifyError::InvalidConfig {
                name: "q2",
                value: self.q2,
                requirement: "must be finite",
            });
        }
        Ok(())
    }
}

/// The signed percent-error map and its statistics.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct RangeError {
    /// Velocity grid, rad/s (rows).
    pub velocities: Vec<f64>,
    /// Motor torque grid, N·m (columns).
    pub torques: Vec<f64>,
    /// `error_pct[i][j]` at `(velocities[i], torques[j])`, percent; `None` where excluded.
    pub error_pct: Vec<Vec<Option<f64>>>,
    /// Most negative error (largest under-compensation), percent.
    pub min: f64,
    /// Largest error (over-compensation if > 0), percent.
    pub max: f64,
    /// Mean error, percent.
    pub mean: f64,
    /// `(velocity, torque)` of the minimum.
    pub min_at: (f64, f64),
    /// `(velocity, torque)` of the maximum.
    pub max_at: (f64, f64),
    /// Grid points included in the statistics.
    pub points: usize,
}

fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// Percent error map of `gain·fitted` against `truth` over `spec` (module doc). `gain` must
/// be finite and > 0. With no included point, `min = max = mean = 0` and `points = 0`.
pub fn range_error(
    fitted: &FrictionLaw,
    truth: &FrictionLaw,
    spec: &RangeSpec,
    gain: f64,
) -> Result<RangeError, IdentifyError> {
    spec.validate()?;
    positive("gain", gain)?;
    let velocities = linspace(spec.velocity_min, spec.velocity_max, spec.n_velocity);
    let torques = linspace(spec.torque_min, spec.torque_max, spec.n_torque);
    let mut out = RangeError {
        min: f64::INFINITY,
        max: f64::NEG_INFINITY,
        ..RangeError::default()
    };
    let mut sum = 0.0;
    for &v in &velocities {
        let mut row = Vec::with_capacity(torques.len());
        for &tau in &torques {
            let input = FrictionInput {
                velocity: v,
                motor_torque: tau,
                load_force: 0.0,
                q2: spec.q2,
            };
            let t = truth.magnitude(&input);
            let f = gain * fitted.magnitude(&input);
            let e = 100.0 * (f - t) / t;
            let included = v.abs() >= spec.min_abs_velocity && t > 0.0 && e.is_finite();
            if !included {
                row.push(None);
                continue;
            }
            row.push(Some(e));
            sum += e;
            out.points += 1;
            if e < out.min {
                out.min = e;
                out.min_at = (v, tau);
            }
            if e > out.max {
                out.max = e;
                out.max_at = (v, tau);
            }
        }
        out.error_pct.push(row);
    }
    if out.points > 0 {
        out.mean = sum / out.points as f64;
    } else {
        out.min = 0.0;
        out.max = 0.0;
    }
    out.velocities = velocities;
    out.torques = torques;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use heavylift_model::friction::MotorTorqueFriction;

    #[test]
    fn scaled_law_gives_constant_error() {
        // fitted = 0.9 × truth in α2..α4 → error exactly −10 % everywhere (linear in α2..α4)
        let truth = MotorTorqueFriction::joint4();
        let mut f = truth;
        f.alpha2 *= 0.9;
        f.alpha3 *= 0.9;
        f.alpha4 *= 0.9;
        let r = range_error(
            &FrictionLaw::MotorTorque(f),
            &FrictionLaw::MotorTorque(truth),
            &RangeSpec::default(),
            1.0,
        )
        .unwrap();
        assert!((r.min + 10.0).abs() < 1e-9 && (r.max + 10.0).abs() < 1e-9);
        assert!((r.mean + 10.0).abs() < 1e-9);
        // the v = 0 column is excluded: 41 velocities, the middle one is 0
        assert_eq!(r.points, 40 * 41);
        assert!(r.error_pct[20].iter().all(|e| e.is_none()));
        // gain composes multiplicatively: 0.94·0.9 − 1
        let g = range_error(
            &FrictionLaw::MotorTorque(f),
            &FrictionLaw::MotorTorque(truth),
            &RangeSpec::default(),
            0.94,
        )
        .unwrap();
        assert!((g.max - 100.0 * (0.94 * 0.9 - 1.0)).abs() < 1e-9);
    }

    #[test]
    fn extremes_are_located() {
        // fitted has a larger α1: over-compensation grows with speed, max at |v| = 0.5
        let truth = MotorTorqueFriction::joint6();
        let mut f = truth;
        f.alpha1 = 11.0;
        let r = range_error(
            &FrictionLaw::MotorTorque(f),
            &FrictionLaw::MotorTorque(truth),
            &RangeSpec::default(),
            1.0,
        )
        .unwrap();
        let expect = 100.0 * ((1.0 + 11.0 * 0.5) / (1.0 + 10.0 * 0.5) - 1.0);
        assert!((r.max - expect).abs() < 1e-9, "{} vs {expect}", r.max);
        assert!((r.max_at.0.abs() - 0.5).abs() < 1e-12);
        assert!(r.min > 0.0);
        let bad = RangeSpec {
            n_torque: 1,
            ..RangeSpec::default()
        };
        assert!(range_error(&FrictionLaw::None, &FrictionLaw::None, &bad, 1.0).is_err());
        let none = range_error(
            &FrictionLaw::None,
            &FrictionLaw::None,
            &RangeSpec::default(),
            1.0,
        )
        .unwrap();
        assert_eq!((none.points, none.min, none.max), (0, 0.0, 0.0));
    }

    #[test]
    fn point_errors_closed_form() {
        let truth = FrictionLaw::MotorTorque(MotorTorqueFriction::joint5());
        let s: Vec<Sample> = (1..=10)
            .map(|k| Sample {
                qd: 0.05 * k as f64,
                tau_motor: 30.0 * k as f64,
                ..Sample::default()
            })
            .collect();
        let e = point_errors(&truth, &truth, &s, 0.94);
        assert_eq!(e.points, 10);
        assert!((e.pct_mean - 6.0).abs() < 1e-9 && (e.pct_max - 6.0).abs() < 1e-9);
        let exact = point_errors(&truth, &truth, &s, 1.0);
        assert_eq!(exact.abs_max, 0.0);
    }

    #[test]
    fn from_samples_uses_150_percent_of_max_torque() {
        let s = [
            Sample {
                tau_motor: -400.0,
                ..Sample::default()
            },
            Sample {
                tau_motor: 250.0,
                ..Sample::default()
            },
        ];
        let r = RangeSpec::from_samples(&s, -0.3, 0.3, 1.5);
        assert_eq!((r.torque_min, r.torque_max), (-600.0, 600.0));
    }
}
