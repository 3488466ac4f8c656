//! Shared test helpers: a tiny deterministic random generator and sampling in joint limits.
#![allow(dead_code, missing_docs)]

use heavylift_model::Model;

/// xorshift64* — deterministic, dependency-free.
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    pub fn config(&mut self, model: &Model) -> Vec<f64> {
        model
            .joints
            .iter()
            .map(|j| self.range(j.lower, j.upper))
            .collect()
    }
    pub fn vector(&mut self, n: usize, scale: f64) -> Vec<f64> {
        (0..n).map(|_| self.range(-scale, scale)).collect()
    }
}

pub fn robots() -> Vec<Model> {
    ["heavy-lift-light", "heavy-lift-heavy", "adept-one"]
        .iter()
        .map(|n| heavylift_model::builtin(n).expect("built-in robot parses"))
        .collect()
}
