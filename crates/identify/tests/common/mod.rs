//! Synthetic recordings for the identification tests.
#![allow(dead_code)]

use heavylift_identify::Sample;
use heavylift_model::friction::FrictionLaw;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::TAU;

/// A 200 Hz, `duration`-second joint 4-6 style trajectory: two-tone velocity (peak
/// ≈ 0.45 rad/s, several reversals) and two-tone motor torque (peak ≈ 1050 N·m), with the
/// observer estimate equal to the law's magnitude (a perfect observer).
pub fn heavy_joint_recording(law: &FrictionLaw, duration: f64) -> Vec<Sample> {
    let n = (duration * 200.0) as usize;
    (0..n)
        .map(|k| {
            let t = k as f64 / 200.0;
            let qd = 0.3 * (TAU * t / 12.0).sin() + 0.15 * (TAU * t / 4.1).sin();
            let tau_motor = 700.0 * (TAU * t / 9.7).sin() + 350.0 * (TAU * t / 3.3 + 0.5).sin();
            let mut s = Sample {
                t,
                estimate: 0.0,
                qd,
                tau_motor,
                q2: 0.0,
            };
            s.estimate = law.magnitude(&s.input());
            s
        })
        .collect()
}

/// AdeptOne joint-1 style recording: sinusoidal joint 1 (peak 0.8 rad/s) while joint 2 sweeps
/// slowly over ±1.5 rad ("sinusoidal tests at several angles of joint 2", App. C).
pub fn adept_joint1_recording(law: &FrictionLaw, duration: f64) -> Vec<Sample> {
    let n = (duration * 200.0) as usize;
    (0..n)
        .map(|k| {
            let t = k as f64 / 200.0;
            let qd = 0.6 * (TAU * t / 5.0).sin() + 0.2 * (TAU * t / 1.7).sin();
            let q2 = 1.5 * (TAU * t / 47.0).sin();
            let mut s = Sample {
                t,
                estimate: 0.0,
                qd,
                tau_motor: 0.0,
                q2,
            };
            s.estimate = law.magnitude(&s.input());
            s
        })
        .collect()
}

/// Multiply every estimate by `1 + rel·N(0, 1)` (seeded, deterministic).
pub fn add_relative_noise(samples: &mut [Sample], rel: f64, seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let normal = Normal::new(0.0, 1.0).unwrap();
    for s in samples {
        s.estimate *= 1.0 + rel * normal.sample(&mut rng);
    }
}

pub fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}
