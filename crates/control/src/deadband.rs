//! Smooth (C¹) magnitude dead band for force and torque vectors (thesis 4.4.1: "a small dead
//! zone was used on the user and contact force sensors to prevent movement of the desired
//! position of the manipulator due to sensor noise").
//!
//! A step dead band (zero below the width, unchanged above) makes the commanded velocity
//! jump when the force crosses the width; a plain shifted one (`m − w` above `w`) is
//! continuous but its slope jumps. This one acts on the vector's magnitude `m` with a
//! quadratic blend of width `t` centred on `w`:
//!
//! ```text
//! g(m) = 0                           m ≤ w − t/2
//!      = (m − w + t/2)² / (2t)       w − t/2 < m < w + t/2
//!      = m − w                       m ≥ w + t/2
//! out  = v · g(|v|)/|v|              (direction preserved)
//! ```
//!
//! `g` is continuous with a continuous slope (0 → 1), its slope never exceeds 1 (the band
//! never amplifies), and far from the band it is the exact shift `m − w`. With `t = 0` it
//! is the (only C⁰) shifted dead band. Acting on the magnitude keeps the direction of the
//! force, unlike per-component dead bands that bend a diagonal push toward the axes.
//! Defaults follow Universal Robots' admittance example (3 N / 0.5 N transition, 0.2 N·m /
//! 0.05 N·m), because the thesis does not give its values.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::util::{check_nonneg, vec_finite};
#[cfg(test)]
use crate::wrench;
use crate::{ParamError, Wrench};

/// One magnitude dead band. Units are those of the vector it is applied to.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeadbandParams {
    /// Width `w`: the magnitude subtracted far outside the band. Range ≥ 0. Default 3 (N).
    pub width: f64,
    /// Transition width `t` of the quadratic blend, centred on `w`. Range [0, 2w].
    /// Default 0.5 (N).
    pub transition: f64,
}

impl Default for DeadbandParams {
    fn default() -> Self {
        Self {
            width: 3.0,
            transition: 0.5,
        }
    }
}

impl DeadbandParams {
    /// No dead band (identity).
    pub const NONE: DeadbandParams = DeadbandParams {
        width: 0.0,
        transition: 0.0,
    };

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_nonneg("width", self.width)?;
        check_nonneg("transition", self.transition)?;
        if self.transition > 2.0 * self.width {
            return Err(ParamError::new(
                "transition",
                format!(
                    "must be ≤ 2·width = {} (the blend would start below zero), got {}",
                    2.0 * self.width,
                    self.transition
                ),
            ));
        }
        Ok(())
    }

    /// The shaped magnitude `g(m)` for a magnitude `m ≥ 0` (non-finite or negative → 0).
    pub fn shape_magnitude(&self, m: f64) -> f64 {
        if !(m.is_finite() && m > 0.0) {
            return 0.0;
        }
        let lo = self.width - 0.5 * self.transition;
        let hi = self.width + 0.5 * self.transition;
        if m <= lo {
            0.0
        } else if m >= hi {
            m - self.width
        } else {
            let x = m - lo;
            x * x / (2.0 * self.transition)
        }
    }

    /// Applies the band to a vector, preserving its direction. Non-finite input → zero.
    pub fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        if !vec_finite(v) {
            return Vector3::zeros();
        }
        let m = v.norm();
        let g = self.shape_magnitude(m);
        if g <= 0.0 || m <= 0.0 {
            Vector3::zeros()
        } else {
            v * (g / m)
        }
    }
}

/// Dead bands for a wrench: one on the force magnitude, one on the torque magnitude.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WrenchDeadbandParams {
    /// On |force|, N. Default 3 N width, 0.5 N transition.
    pub force: DeadbandParams,
    /// On |torque|, N·m. Default 0.2 N·m width, 0.05 N·m transition.
    pub torque: DeadbandParams,
}

impl Default for WrenchDeadbandParams {
    fn default() -> Self {
        Self {
            force: DeadbandParams::default(),
            torque: DeadbandParams {
                width: 0.2,
                transition: 0.05,
            },
        }
    }
}

impl WrenchDeadbandParams {
    /// Checks both bands.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.force.validate().map_err(|e| e.within("force"))?;
        self.torque.validate().map_err(|e| e.within("torque"))?;
        Ok(())
    }

    /// Applies the bands (frame-independent: magnitudes only). Non-finite parts → zero.
    pub fn apply(&self, w: &Wrench) -> Wrench {
        Wrench {
            force: self.force.apply(&w.force),
            torque: self.torque.apply(&w.torque),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_inside_exact_shift_outside() {
        let d = DeadbandParams::default();
        assert_eq!(d.shape_magnitude(0.0), 0.0);
        assert_eq!(d.shape_magnitude(2.75), 0.0);
        assert_eq!(d.shape_magnitude(10.0), 7.0);
        assert_eq!(d.shape_magnitude(3.25), 0.25);
        // Centre of the blend: (0.25)²/(2·0.5).
        assert!((d.shape_magnitude(3.0) - 0.0625).abs() < 1e-15);
    }

    #[test]
    fn magnitude_map_is_c1_numerically() {
        let d = DeadbandParams::default();
        let h = 1e-7;
        let deriv = |m: f64| (d.shape_magnitude(m + h) - d.shape_magnitude(m - h)) / (2.0 * h);
        // Sweep across both knots (2.75 and 3.25) in tiny steps: the value never moves
        // faster than slope 1 and the slope never moves faster than 1/t (no jump).
        let dm = 1e-4;
        let mut m = 2.0;
        let mut prev_g = d.shape_magnitude(m);
        let mut prev_d = deriv(m);
        let mut max_slope_jump: f64 = 0.0;
        while m < 4.0 {
            m += dm;
            let g = d.shape_magnitude(m);
            let s = deriv(m);
            assert!(
                (g - prev_g).abs() <= dm * (1.0 + 1e-9),
                "C0/Lipschitz at {m}"
            );
            assert!((-1e-6..=1.0 + 1e-6).contains(&s), "slope {s} at {m}");
            max_slope_jump = max_slope_jump.max((s - prev_d).abs());
            prev_g = g;
            prev_d = s;
        }
        // Second derivative is 1/t = 2 inside the blend: slope changes ≤ 2·dm per step
        // (plus finite-difference noise). A step in slope would show as ~1.
        assert!(max_slope_jump < 2.0 * dm * 1.5, "{max_slope_jump}");
        // Slopes at the knots from both sides.
        for knot in [2.75, 3.25] {
            let left = (d.shape_magnitude(knot) - d.shape_magnitude(knot - 1e-6)) / 1e-6;
            let right = (d.shape_magnitude(knot + 1e-6) - d.shape_magnitude(knot)) / 1e-6;
            assert!(
                (left - right).abs() < 1e-4,
                "knot {knot}: {left} vs {right}"
            );
        }
    }

    #[test]
    fn vector_map_is_c1_across_the_band_and_keeps_direction() {
        let d = DeadbandParams::default();
        let dir = Vector3::new(0.3, -0.5, 0.8).normalize();
        let other = Vector3::new(0.9, 0.1, -0.2);
        // Jacobian column along `other` by central differences, swept across the band.
        let h = 1e-6;
        let jac =
            |v: Vector3<f64>| (d.apply(&(v + other * h)) - d.apply(&(v - other * h))) / (2.0 * h);
        let mut prev = jac(dir * 2.0);
        let mut m = 2.0;
        while m < 4.0 {
            m += 1e-4;
            let j = jac(dir * m);
            assert!((j - prev).norm() < 2e-3, "Jacobian jump at |v| = {m}");
            prev = j;
        }
        let out = d.apply(&(dir * 8.0));
        assert!((out.normalize() - dir).norm() < 1e-12);
        assert!((out.norm() - 5.0).abs() < 1e-12);
    }

    #[test]
    fn wrench_bands_and_safety() {
        let w = WrenchDeadbandParams::default();
        w.validate().unwrap();
        let noisy = wrench(Vector3::new(1.0, -1.5, 0.5), Vector3::new(0.05, 0.1, -0.02));
        assert_eq!(w.apply(&noisy), Wrench::zero());
        let bad = wrench(
            Vector3::new(f64::NAN, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 5.0),
        );
        let out = w.apply(&bad);
        assert_eq!(out.force, Vector3::zeros());
        assert!((out.torque.z - 4.8).abs() < 1e-12);
        assert_eq!(
            DeadbandParams::NONE.apply(&Vector3::new(1e-9, 0.0, 0.0)).x,
            1e-9
        );
        let bad = DeadbandParams {
            width: 1.0,
            transition: 2.5,
        };
        assert_eq!(bad.validate().unwrap_err().param, "transition");
    }
}
