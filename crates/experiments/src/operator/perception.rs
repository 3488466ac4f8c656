//! What the operator perceives, and the eyes that make it from the plant's truth.
//!
//! A person at the handle sees the payload and the slot: poses with an error of a few
//! millimetres and a fraction of a degree, refreshed a few times a second, and late by the
//! visual-motor delay. [`Eyes`] turns the rig's true payload pose into exactly that
//! ([`Perception`]): every `1/rate_hz` it takes the scene as it was `delay_s` ago and adds
//! Gaussian noise (per axis: `position_noise_m`, `rotation_noise_deg`) plus a constant bias
//! drawn once per run (`position_bias_m`, `rotation_bias_deg`: a person's systematic
//! misjudgement); between frames the last frame is held. The slot is seen the same way. The
//! operator also knows the wrench it applies at the handle (it feels its own push). It is
//! given nothing else: no joint states, no contact points or forces, no true poses.

use std::collections::VecDeque;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::ConfigError;

/// How the operator sees. Units SI; ranges are checked by [`EyesParams::validate`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EyesParams {
    /// Standard deviation of the per-frame position error of each seen pose, per axis, m.
    /// Range [0, 0.05]. Default 0.002 (issue 13: "about 2 mm").
    pub position_noise_m: f64,
    /// Standard deviation of the per-frame rotation error, per axis, deg. Range [0, 10].
    /// Default 0.5.
    pub rotation_noise_deg: f64,
    /// Standard deviation of the per-run constant position bias, per axis, m. Range
    /// [0, 0.05]. Default 0 (the sweep envelope may draw it).
    pub position_bias_m: f64,
    /// Standard deviation of the per-run rotation bias, per axis, deg. Range [0, 10].
    /// Default 0.
    pub rotation_bias_deg: f64,
    /// Visual-motor delay: a frame shows the scene as it was this long ago, s. Range
    /// [0, 1]. Default 0.2 (McRuer's effective delay 0.1-0.4 s).
    pub delay_s: f64,
    /// Frames per second. Range [1, 1000]. Default 10.
    pub rate_hz: f64,
}

impl Default for EyesParams {
    fn default() -> Self {
        Self {
            position_noise_m: 0.002,
            rotation_noise_deg: 0.5,
            position_bias_m: 0.0,
            rotation_bias_deg: 0.0,
            delay_s: 0.2,
            rate_hz: 10.0,
        }
    }
}

pub(crate) fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            key: key.into(),
            problem: format!("{v} is outside [{lo}, {hi}]"),
        })
    }
}

impl EyesParams {
    /// Checks every field; `prefix` is the TOML path of the block (e.g. `operator.eyes`).
    pub fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        let k = |f: &str| format!("{prefix}.{f}");
        in_range(&k("position_noise_m"), self.position_noise_m, 0.0, 0.05)?;
        in_range(&k("rotation_noise_deg"), self.rotation_noise_deg, 0.0, 10.0)?;
        in_range(&k("position_bias_m"), self.position_bias_m, 0.0, 0.05)?;
        in_range(&k("rotation_bias_deg"), self.rotation_bias_deg, 0.0, 10.0)?;
        in_range(&k("delay_s"), self.delay_s, 0.0, 1.0)?;
        in_range(&k("rate_hz"), self.rate_hz, 1.0, 1000.0)
    }
}

/// A wrench the operator applies at the handle, base frame: force (N) and torque about the
/// handle origin (N·m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AppliedWrench {
    /// Force, base frame, N.
    pub force: Vector3<f64>,
    /// Torque about the handle origin, base frame, N·m.
    pub torque: Vector3<f64>,
}

/// Everything the operator's decisions may use: the poses as seen and its own push.
///
/// There is no way from here to the plant: no joint state, no contact, no true pose. The
/// operator's step takes this type only, so a rig's truth cannot be passed to it:
///
/// ```compile_fail
/// use heavylift_experiments::operator::{Operator, OperatorParams, TaskKnowledge};
/// use heavylift_experiments::rig::View;
/// fn decide(op: &mut Operator, truth: &View) {
///     op.step(truth); // a View is not a Perception
/// }
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Perception {
    /// The present time, s.
    pub t: f64,
    /// A new frame arrived this control period.
    pub fresh: bool,
    /// How old the scene in the current frame is, s (the delay plus the time since the
    /// frame).
    pub age_s: f64,
    /// The payload pose as seen, base frame.
    pub payload_seen: Isometry3<f64>,
    /// The slot's (mating) frame as seen, base frame.
    pub slot_seen: Isometry3<f64>,
    /// The wrench the operator applied in the previous control period (felt).
    pub applied: AppliedWrench,
}

/// The eyes: the true payload pose in, [`Perception`] out (see the module doc).
#[derive(Clone, Debug)]
pub struct Eyes {
    params: EyesParams,
    rng: ChaCha8Rng,
    slot_true: Isometry3<f64>,
    bias_payload: Isometry3<f64>,
    bias_slot: Isometry3<f64>,
    /// True payload poses of the last `delay_s` (and a little more), oldest first.
    history: VecDeque<(f64, Isometry3<f64>)>,
    next_frame_s: f64,
    frame_s: f64,
    payload_seen: Isometry3<f64>,
    slot_seen: Isometry3<f64>,
    started: bool,
}

impl Eyes {
    /// Eyes with `params`, looking at a slot whose true frame is `slot_true` (base frame);
    /// `seed` draws the noise and the run's bias.
    pub fn new(params: EyesParams, slot_true: Isometry3<f64>, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xE7E5_0B5E_57A7_E000);
        let bias_payload = perturbation(
            &mut rng,
            params.position_bias_m,
            params.rotation_bias_deg.to_radians(),
        );
        let bias_slot = perturbation(
            &mut rng,
            params.position_bias_m,
            params.rotation_bias_deg.to_radians(),
        );
        Self {
            params,
            rng,
            slot_true,
            bias_payload,
            bias_slot,
            history: VecDeque::new(),
            next_frame_s: f64::NEG_INFINITY,
            frame_s: 0.0,
            payload_seen: Isometry3::identity(),
            slot_seen: slot_true,
            started: false,
        }
    }

    /// The parameters.
    pub fn params(&self) -> &EyesParams {
        &self.params
    }

    /// The perception at time `t` of a payload truly at `payload_true` (base frame), with
    /// `applied` the operator's last wrench. Call once per control period, in time order.
    pub fn perceive(
        &mut self,
        t: f64,
        payload_true: &Isometry3<f64>,
        applied: AppliedWrench,
    ) -> Perception {
        self.history.push_back((t, *payload_true));
        // Keep one sample older than the delay (the scene at t − delay).
        let cutoff = t - self.params.delay_s;
        while self.history.len() > 1 && self.history[1].0 <= cutoff {
            self.history.pop_front();
        }
        let mut fresh = false;
        if !self.started || t >= self.next_frame_s - 1e-12 {
            let seen_at = self.history.front().map(|h| h.1).unwrap_or(*payload_true);
            let (sp, rp) = (
                self.params.position_noise_m,
                self.params.rotation_noise_deg.to_radians(),
            );
            let np = perturbation(&mut self.rng, sp, rp);
            let ns = perturbation(&mut self.rng, sp, rp);
            self.payload_seen = seen_at * self.bias_payload * np;
            self.slot_seen = self.slot_true * self.bias_slot * ns;
            self.frame_s = t;
            self.next_frame_s = if self.started {
                self.next_frame_s + 1.0 / self.params.rate_hz
            } else {
                t + 1.0 / self.params.rate_hz
            };
            self.started = true;
            fresh = true;
        }
        Perception {
            t,
            fresh,
            age_s: (t - self.frame_s) + self.params.delay_s,
            payload_seen: self.payload_seen,
            slot_seen: self.slot_seen,
            applied,
        }
    }
}

/// A random rigid perturbation: translation and rotation vector with independent Gaussian
/// components of standard deviations `sp` (m) and `sr` (rad), about the frame's own origin.
fn perturbation(rng: &mut ChaCha8Rng, sp: f64, sr: f64) -> Isometry3<f64> {
    let mut g = || -> f64 { StandardNormal.sample(rng) };
    let p = Vector3::new(g(), g(), g()) * sp;
    let r = Vector3::new(g(), g(), g()) * sr;
    Isometry3::from_parts(Translation3::from(p), UnitQuaternion::from_scaled_axis(r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_delayed_held_and_noisy_as_configured() {
        let p = EyesParams {
            position_noise_m: 0.0,
            rotation_noise_deg: 0.0,
            delay_s: 0.2,
            rate_hz: 10.0,
            ..EyesParams::default()
        };
        let mut eyes = Eyes::new(p, Isometry3::identity(), 3);
        // The payload moves along x at 1 m/s; control at 1 kHz.
        let mut frames = 0;
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            let truth = Isometry3::translation(t, 0.0, 0.0);
            let s = eyes.perceive(t, &truth, AppliedWrench::default());
            frames += s.fresh as usize;
            if t > 0.25 {
                // What is seen is 0.2-0.3 s old.
                let lag = t - s.payload_seen.translation.vector.x;
                assert!((0.2 - 1e-9..0.3 + 1e-9).contains(&lag), "t {t}: lag {lag}");
                assert!((s.age_s - lag).abs() < 1.5e-3, "{} {lag}", s.age_s);
            }
        }
        assert_eq!(frames, 10);
        // With noise: the spread of many frames matches the configured σ.
        let mut eyes = Eyes::new(EyesParams::default(), Isometry3::identity(), 5);
        let mut xs = Vec::new();
        for k in 0..20000 {
            let t = k as f64 * 0.1;
            let s = eyes.perceive(t, &Isometry3::identity(), AppliedWrench::default());
            xs.push(s.payload_seen.translation.vector.x);
        }
        let sd = crate::metrics::rms(&xs);
        assert!((sd - 0.002).abs() < 1e-4, "{sd}");
        // Same seed, same frames.
        let mut a = Eyes::new(EyesParams::default(), Isometry3::identity(), 9);
        let mut b = Eyes::new(EyesParams::default(), Isometry3::identity(), 9);
        for k in 0..50 {
            let t = k as f64 * 0.05;
            let x = Isometry3::translation(0.1 * t, 0.0, 0.0);
            assert_eq!(
                a.perceive(t, &x, AppliedWrench::default()),
                b.perceive(t, &x, AppliedWrench::default())
            );
        }
    }

    #[test]
    fn validation_names_the_key() {
        let p = EyesParams {
            delay_s: 2.0,
            ..EyesParams::default()
        };
        let e = p.validate("operator.eyes").unwrap_err().to_string();
        assert!(e.contains("operator.eyes.delay_s"), "{e}");
    }
}
