//! Seeded sensor imperfection models: bias, white noise, saturation, quantisation.
//!
//! Each model is a small `Copy` struct with `apply(&mut rng, value)`. Every `apply` draws the
//! **same number** of random numbers whatever the parameters (a zero standard deviation still
//! draws), so switching one channel's noise on or off never shifts the random sequence seen by
//! the others. Use one [`sensor_rng`] stream per sensor so sensors are independent of each
//! other's sample counts. ChaCha8 is portable and reproducible: the same seed gives the same
//! readings on every machine.
//!
//! Thesis section 3.1 assumes perfect sensors in simulation (assumption 2), so every default
//! here is the ideal sensor (no bias, no noise, no quantisation, no saturation); the
//! `typical_*` constructors give plausible non-ideal values (documented where chosen).
//!
//! Order of operations in [`ChannelModel::apply`]: `x + bias + σ·n` → saturate to
//! `±full_scale` → quantise to the nearest multiple of `resolution`. A NaN input gives NaN
//! (a failed reading must stay visible to the controller's supervisor); ±∞ saturates when a
//! full scale is set.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{ensure, ensure_non_negative, ConfigError};

/// The RNG of one sensor: ChaCha8 seeded with `seed`, on its own `stream`.
pub fn sensor_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// One scalar channel: bias, Gaussian white noise, saturation, quantisation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ChannelModel {
    /// Constant offset [channel unit], finite; default 0.
    pub bias: f64,
    /// Standard deviation of the white noise per sample [channel unit], `>= 0`; default 0.
    pub noise_std: f64,
    /// Quantisation step [channel unit], `>= 0` (0 = none); default 0.
    pub resolution: f64,
    /// Saturation limit `±full_scale` [channel unit], `>= 0` (0 = none); default 0.
    pub full_scale: f64,
}

impl ChannelModel {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        ensure(self.bias.is_finite(), "sensor.bias", "must be finite")?;
        ensure_non_negative(self.noise_std, "sensor.noise_std")?;
        ensure_non_negative(self.resolution, "sensor.resolution")?;
        ensure_non_negative(self.full_scale, "sensor.full_scale")
    }

    /// The measured value of `value`. Draws exactly one normal sample.
    #[inline]
    pub fn apply(&self, rng: &mut ChaCha8Rng, value: f64) -> f64 {
        let n: f64 = StandardNormal.sample(rng);
        let mut y = value + self.bias + self.noise_std * n;
        if self.full_scale > 0.0 {
            y = y.clamp(-self.full_scale, self.full_scale);
        }
        if self.resolution > 0.0 && y.is_finite() {
            y = (y / self.resolution).round() * self.resolution;
        }
        y
    }
}

/// Joint encoder: quantisation (and optional noise) of a joint position.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EncoderModel {
    /// Position channel [rad or m].
    pub channel: ChannelModel,
}

impl EncoderModel {
    /// An encoder of `counts_per_rev` counts per revolution (rotary joint) [rad per count
    /// = 2π/counts]. "High-accuracy encoders" (section 2.1.2) give no count; e.g. 2^17.
    pub fn rotary(counts_per_rev: u32) -> Self {
        Self {
            channel: ChannelModel {
                resolution: 2.0 * std::f64::consts::PI / counts_per_rev.max(1) as f64,
                ..Default::default()
            },
        }
    }

    /// A linear encoder with the given resolution [m per count].
    pub fn linear(resolution_m: f64) -> Self {
        Self {
            channel: ChannelModel {
                resolution: resolution_m.abs(),
                ..Default::default()
            },
        }
    }

    /// Checks the channel.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.channel.validate()
    }

    /// Measured position.
    #[inline]
    pub fn apply(&self, rng: &mut ChaCha8Rng, position: f64) -> f64 {
        self.channel.apply(rng, position)
    }
}

/// Six-axis force/torque sensor: one channel model for the three forces \[N\] and one for the
/// three torques [N·m] (applied per axis, in the sensor frame).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ForceTorqueModel {
    /// Force channels \[N\].
    pub force: ChannelModel,
    /// Torque channels [N·m].
    pub torque: ChannelModel,
}

impl ForceTorqueModel {
    /// A JR3 67M25A-like sensor (section 4.1: 50 lbf and 65 in·lbf maximum load, i.e.
    /// 222.4 N and 7.34 N·m). Noise and resolution are not in the thesis; chosen: resolution
    /// full scale / 4096 (12 bit), noise σ of two counts, no bias.
    pub fn jr3_67m25a() -> Self {
        let f = 50.0 * 4.448_221_615;
        let t = 65.0 * 0.112_984_829;
        Self {
            force: ChannelModel {
                bias: 0.0,
                noise_std: 2.0 * f / 4096.0,
                resolution: f / 4096.0,
                full_scale: f,
            },
            torque: ChannelModel {
                bias: 0.0,
                noise_std: 2.0 * t / 4096.0,
                resolution: t / 4096.0,
                full_scale: t,
            },
        }
    }

    /// Checks both channels.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.force.validate()?;
        self.torque.validate()
    }

    /// Measured (force, torque). Draws six normal samples (fx, fy, fz, tx, ty, tz order).
    #[inline]
    pub fn apply(
        &self,
        rng: &mut ChaCha8Rng,
        force: &Vector3<f64>,
        torque: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let f = Vector3::new(
            self.force.apply(rng, force.x),
            self.force.apply(rng, force.y),
            self.force.apply(rng, force.z),
        );
        let t = Vector3::new(
            self.torque.apply(rng, torque.x),
            self.torque.apply(rng, torque.y),
            self.torque.apply(rng, torque.z),
        );
        (f, t)
    }
}

/// Three-axis accelerometer (base accelerometer of section 2.1.2) reading specific force
/// [m/s²] in its own frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AccelerometerModel {
    /// Per-axis channel [m/s²].
    pub channel: ChannelModel,
}

impl AccelerometerModel {
    /// Plausible MEMS-class values (chosen; the thesis gives none): bias 0.02 m/s², noise σ
    /// 0.01 m/s² per sample, 16-bit over ±2 g.
    pub fn typical() -> Self {
        let fs = 2.0 * 9.81;
        Self {
            channel: ChannelModel {
                bias: 0.02,
                noise_std: 0.01,
                resolution: 2.0 * fs / 65536.0,
                full_scale: fs,
            },
        }
    }

    /// Checks the channel.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.channel.validate()
    }

    /// Measured specific force. Draws three normal samples.
    #[inline]
    pub fn apply(&self, rng: &mut ChaCha8Rng, specific_force: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            self.channel.apply(rng, specific_force.x),
            self.channel.apply(rng, specific_force.y),
            self.channel.apply(rng, specific_force.z),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_channel_is_identity() {
        let mut rng = sensor_rng(1, 0);
        let c = ChannelModel::default();
        for x in [0.0, 1.234_567_89, -1e9, 3e-12] {
            assert_eq!(c.apply(&mut rng, x), x);
        }
        assert!(c.apply(&mut rng, f64::NAN).is_nan());
    }

    #[test]
    fn quantisation_and_saturation() {
        let mut rng = sensor_rng(1, 0);
        let e = EncoderModel::rotary(4096);
        let res = 2.0 * std::f64::consts::PI / 4096.0;
        let y = e.apply(&mut rng, 1.0);
        assert!((y / res - (y / res).round()).abs() < 1e-9);
        assert!((y - 1.0).abs() <= 0.5 * res + 1e-15);
        let f = ForceTorqueModel::jr3_67m25a();
        let (fm, _) = f.apply(
            &mut rng,
            &Vector3::new(1e4, -1e4, f64::INFINITY),
            &Vector3::zeros(),
        );
        assert!(fm.iter().all(|x| x.abs() <= f.force.full_scale + 1e-12));
    }

    #[test]
    fn noise_statistics_and_determinism() {
        let c = ChannelModel {
            bias: 0.5,
            noise_std: 2.0,
            ..Default::default()
        };
        let n = 20_000;
        let mut rng = sensor_rng(42, 3);
        let xs: Vec<f64> = (0..n).map(|_| c.apply(&mut rng, 1.0)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // Mean within 4 standard errors (σ/√n = 0.0141); variance within 4 s.e. (σ²√(2/n)).
        assert!((mean - 1.5).abs() < 4.0 * 2.0 / (n as f64).sqrt(), "{mean}");
        assert!(
            (var - 4.0).abs() < 4.0 * 4.0 * (2.0 / n as f64).sqrt(),
            "{var}"
        );
        let mut rng2 = sensor_rng(42, 3);
        let ys: Vec<f64> = (0..n).map(|_| c.apply(&mut rng2, 1.0)).collect();
        assert!(xs.iter().zip(&ys).all(|(a, b)| a.to_bits() == b.to_bits()));
        // Another stream differs.
        let mut rng3 = sensor_rng(42, 4);
        assert_ne!(c.apply(&mut rng3, 1.0).to_bits(), xs[0].to_bits());
    }

    #[test]
    fn draw_count_does_not_depend_on_parameters() {
        let mut a = sensor_rng(9, 0);
        let mut b = sensor_rng(9, 0);
        let noisy = ChannelModel {
            noise_std: 1.0,
            ..Default::default()
        };
        noisy.apply(&mut a, 0.0);
        ChannelModel::default().apply(&mut b, 0.0);
        assert_eq!(noisy.apply(&mut a, 0.0), noisy.apply(&mut b, 0.0));
    }
}
