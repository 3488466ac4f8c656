//! Joint friction **laws**: pure, allocation-free functions of velocity (and, per law, motor
//! torque, actuator load or the AdeptOne's joint-2 angle) shared by the plant (`heavylift-sim`),
//! the controller's feed-forward compensation (`heavylift-control`) and the fitter
//! (`heavylift-identify`).
//!
//! # Conventions
//!
//! * Every law returns the friction **torque acting on the joint** (or actuator), i.e. a value
//!   that *opposes* motion: `torque = −magnitude · sgn(velocity)`.
//! * `sgn(0) = 0` (see [`sgn`]): at exactly zero velocity every law returns zero torque.
//!   Sticking (static friction holding a joint at rest) is *not* a law property — it is the
//!   plant's job (it must compare the other forces with the break-away level, e.g.
//!   [`FrictionLaw::magnitude`] at zero velocity).
//! * `magnitude(..)` is the non-negative size of the friction. Where a fitted polynomial could
//!   become negative (e.g. eq. 2.19 with `α4 < 0` at huge torques) it is clamped at 0; the
//!   clamp is documented on each law.
//! * Non-finite inputs (NaN, ±∞) give a **defined safe result: zero friction torque and zero
//!   magnitude**, never NaN. Parameters are checked once by `validate()`, at configure time.
//! * SI units throughout, except where the thesis's own law is written in other units
//!   (eq. 2.19's constant `C` converts N·m to in·lbf internally; its `α2..α4` therefore live in
//!   in·lbf units — documented on [`MotorTorqueFriction`]).
//!
//! # The laws and where they come from
//!
//! | type | equation | used for |
//! |---|---|---|
//! | [`LoadDependentFriction`] | (2.1)/(E.1), Table 23 | heavy-lift joints 1-3 (roller-screw linear actuators) |
//! | [`MotorTorqueFriction`] | (2.19)/(3.1), Table 24 | heavy-lift joints 4-6 (direct-drive motors) |
//! | [`MotorTorqueFrictionPerSign`] | (2.19) fitted per velocity sign | fitted feed-forward when the data is asymmetric |
//! | [`AdeptJoint1Friction`] | (4.6)/(C.1), Tables 8/19 | AdeptOne joint 1 |
//! | [`CoulombFriction`] | (4.7) | AdeptOne joint 2 |
//! | [`AsymmetricCoulombViscous`] | (4.8), Table 9 | AdeptOne joint 3 (prismatic) |
//!
//! [`FrictionLaw`] wraps them in one serde-tagged enum (`law = "motor-torque"`, ...) so a robot
//! file or an experiment TOML selects a law by name; [`FrictionInput`] carries every quantity
//! any law may need.
//!
//! Each law is hand-written (a few lines of arithmetic); no crate provides these specific
//! thesis models.

use serde::{Deserialize, Serialize};

/// The constant `C` of eq. (2.19): in·lbf per N·m, 8.8504 as printed in the thesis
/// (section 2.1.3, Table 24). (The exact conversion is 8.8507; the thesis value is kept.)
pub const C_IN_LBF_PER_N_M: f64 = 8.8504;

/// Sign function with `sgn(0) = 0` and `sgn(NaN) = 0`; `+1` for positive, `−1` for negative.
#[inline]
pub fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Returns `x` if finite, else 0 (the "defined safe result" of every law).
#[inline]
fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// A friction parameter failed validation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("friction parameter `{name}` = {value}: {requirement}")]
pub struct FrictionParamError {
    /// Dotted name of the offending field (e.g. `positive.a1`).
    pub name: &'static str,
    /// The value found.
    pub value: f64,
    /// What the value must satisfy.
    pub requirement: &'static str,
}

fn check_finite(name: &'static str, value: f64) -> Result<(), FrictionParamError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(FrictionParamError {
            name,
            value,
            requirement: "must be finite",
        })
    }
}

fn check_nonneg(name: &'static str, value: f64) -> Result<(), FrictionParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(FrictionParamError {
            name,
            value,
            requirement: "must be finite and >= 0",
        })
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), FrictionParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(FrictionParamError {
            name,
            value,
            requirement: "must be finite and > 0",
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Eq. (2.1) / (E.1): static-load-dependent friction of the linear actuators (joints 1-3).
// ---------------------------------------------------------------------------------------------

/// Static-load-dependent friction of the heavy-lift roller-screw actuators (joints 1-3),
/// eq. (2.1)/(E.1), read (OCR lost the β subscripts; see docs/conventions.md §2) as
///
/// `τ = −[(α2 + α1·|F_load|)·(β1 + β2·(1 − e^(−β3·|ω|))) + α3·|ω|]·sgn(ω)`.
///
/// # Units and coordinates (assumption — the thesis only says "kilograms, meters, seconds,
/// and radians")
///
/// The law lives in **actuator (motor-shaft) coordinates**, not joint coordinates:
/// * `ω` is the actuator **motor-shaft angular velocity**, rad/s. With Table 23's
///   `β3 = 0.1 s/rad` the shaping term saturates at tens of rad/s, which is a motor speed; at a
///   screw's linear speed (centimetres per second) the β-shaping would never act.
/// * `F_load` is the **axial actuator force** measured by the joint's load cell, N
///   (section 2.2.3.1). Its magnitude is used: screw friction rises with load in tension and
///   compression alike.
/// * The output is the **friction torque on the motor shaft**, N·m. With Table 23 values and a
///   20 kN load it is 0.47 N·m at rest to 0.79 N·m at speed, i.e. (through eq. 2.7,
///   `F = τ·2πR_g/L`, e.g. a 5 mm lead) 3-5 % of the actuator force — plausible, whereas
///   reading the output as newtons of actuator force would give a negligible 0.8 N.
///
/// The plant maps motor-shaft torque and speed to joint space through its screw lead, gear
/// ratio and linkage geometry; that mapping is not part of the law.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadDependentFriction {
    /// Load coefficient `α1`, N·m of friction torque per N of actuator load (= m).
    /// Range ≥ 0. Default 37.4·10⁻⁶ (Table 23, base actuators).
    pub alpha1: f64,
    /// Zero-load Coulomb level `α2`, N·m. Range ≥ 0. Default 0.04 (Table 23).
    pub alpha2: f64,
    /// Viscous coefficient `α3`, N·m·s/rad. Range ≥ 0. Default 1·10⁻⁴ (Table 23).
    pub alpha3: f64,
    /// Shaping level at rest `β1`, dimensionless. Range ≥ 0. Default 0.6 (Table 23).
    pub beta1: f64,
    /// Shaping rise `β2`, dimensionless (the shaping tends to `β1 + β2` at speed).
    /// Range ≥ 0. Default 0.4 (Table 23).
    pub beta2: f64,
    /// Shaping rate `β3`, s/rad. Range ≥ 0. Default 0.1 (Table 23, base actuators).
    pub beta3: f64,
}

impl Default for LoadDependentFriction {
    /// The right-base actuator of Table 23.
    fn default() -> Self {
        Self::right_base()
    }
}

impl LoadDependentFriction {
    /// Right base actuator, Table 23: α = (37.4·10⁻⁶, 0.04, 1·10⁻⁴), β = (0.6, 0.4, 0.1).
    pub const fn right_base() -> Self {
        Self {
            alpha1: 37.4e-6,
            alpha2: 0.04,
            alpha3: 1e-4,
            beta1: 0.6,
            beta2: 0.4,
            beta3: 0.1,
        }
    }

    /// Left base actuator, Table 23 (identical to the right base).
    pub const fn left_base() -> Self {
        Self::right_base()
    }

    /// Joint 3 (arm extension) actuator, Table 23: α = (90.0·10⁻⁶, 0.04, 1·10⁻⁴),
    /// β = (0.6, 0.4, 0.05).
    pub const fn joint3() -> Self {
        Self {
            alpha1: 90.0e-6,
            alpha2: 0.04,
            alpha3: 1e-4,
            beta1: 0.6,
            beta2: 0.4,
            beta3: 0.05,
        }
    }

    /// Check every field (finite and ≥ 0).
    pub fn validate(&self) -> Result<(), FrictionParamError> {
        check_nonneg("alpha1", self.alpha1)?;
        check_nonneg("alpha2", self.alpha2)?;
        check_nonneg("alpha3", self.alpha3)?;
        check_nonneg("beta1", self.beta1)?;
        check_nonneg("beta2", self.beta2)?;
        check_nonneg("beta3", self.beta3)
    }

    /// Friction magnitude, N·m (motor shaft), ≥ 0 for valid parameters.
    /// `velocity`: motor-shaft speed, rad/s; `load_force`: actuator axial force, N.
    /// Non-finite inputs → 0.
    #[inline]
    pub fn magnitude(&self, velocity: f64, load_force: f64) -> f64 {
        let w = velocity.abs();
        let shaping = self.beta1 + self.beta2 * (1.0 - (-self.beta3 * w).exp());
        let m = (self.alpha2 + self.alpha1 * load_force.abs()) * shaping + self.alpha3 * w;
        finite_or_zero(m).max(0.0)
    }

    /// Friction torque on the motor shaft, N·m: `−magnitude·sgn(velocity)` (0 at rest).
    #[inline]
    pub fn torque(&self, velocity: f64, load_force: f64) -> f64 {
        -sgn(velocity) * self.magnitude(velocity, load_force)
    }
}

// ---------------------------------------------------------------------------------------------
// Eq. (2.19): motor-torque-dependent friction of the direct-drive motors (joints 4-6).
// ---------------------------------------------------------------------------------------------

/// Motor-torque-dependent friction of the direct-drive motors (heavy-lift joints 4-6),
/// eq. (2.19)/(3.1):
///
/// `τ = −(1 + α1·|q̇|)·(α2 + α3·|Cτ_m| + α4·(Cτ_m)²)/C · sgn(q̇)`
///
/// with `τ_m` the motor torque, N·m, and `C = 8.8504` in·lbf per N·m.
///
/// # Units
/// The load polynomial is evaluated in **C-scaled torque units (in·lbf)** and the result
/// divided by `C`, so: `α1` s/rad; `α2` in·lbf (Table 24's joint 4 value 500 means
/// 500/8.8504 = 56.5 N·m at zero velocity and zero load); `α3` dimensionless; `α4` 1/(in·lbf).
/// (Table 2's headers label α2 "Nm" and α4 "N⁻¹m⁻¹"; with the `/C` of the equation the
/// in·lbf reading is the consistent one. The numbers are used exactly as printed.)
///
/// # Clamp
/// With `α4 < 0` the polynomial turns negative above `|Cτ_m| ≈ (α3 + √(α3² + 4α2|α4|))/(2|α4|)`
/// (≈ 21 kN·m for Table 24's joint 4 — far outside the motors' range). [`Self::magnitude`]
/// clamps at 0 there; [`Self::magnitude_unclamped`] and the gradients do not clamp.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorTorqueFriction {
    /// Velocity factor `α1`, s/rad. Range ≥ 0. Default 10 (Table 24).
    pub alpha1: f64,
    /// Zero-velocity, zero-load level `α2`, in·lbf (see the type doc). Range ≥ 0.
    /// Default 500 (Table 24, joint 4).
    pub alpha2: f64,
    /// Linear load coefficient `α3`, dimensionless. Range: finite (typically 0..1).
    /// Default 0.187 (Table 24).
    pub alpha3: f64,
    /// Quadratic load coefficient `α4`, 1/(in·lbf). Range: finite (typically small, negative).
    /// Default −1·10⁻⁶ (Table 24).
    pub alpha4: f64,
    /// Unit constant `C`, in·lbf per N·m. Range > 0. Default 8.8504 ([`C_IN_LBF_PER_N_M`]);
    /// the fitter keeps it fixed.
    pub c: f64,
}

impl Default for MotorTorqueFriction {
    /// Joint 4 of Table 24.
    fn default() -> Self {
        Self::joint4()
    }
}

impl MotorTorqueFriction {
    /// Joint 4, Table 24: α = (10, 500, 0.187, −1·10⁻⁶), C = 8.8504.
    pub const fn joint4() -> Self {
        Self::new(10.0, 500.0, 0.187, -1e-6)
    }

    /// Joint 5, Table 24: α = (10, 150, 0.187, −1·10⁻⁶), C = 8.8504.
    pub const fn joint5() -> Self {
        Self::new(10.0, 150.0, 0.187, -1e-6)
    }

    /// Joint 6, Table 24: α = (10, 350, 0.187, −1·10⁻⁶), C = 8.8504.
    pub const fn joint6() -> Self {
        Self::new(10.0, 350.0, 0.187, -1e-6)
    }

    /// A law with the given `α1..α4` and the thesis `C` ([`C_IN_LBF_PER_N_M`]).
    pub const fn new(alpha1: f64, alpha2: f64, alpha3: f64, alpha4: f64) -> Self {
        Self {
            alpha1,
            alpha2,
            alpha3,
            alpha4,
            c: C_IN_LBF_PER_N_M,
        }
    }

    /// The parameters as an array `[α1, α2, α3, α4]`.
    pub const fn alphas(&self) -> [f64; 4] {
        [self.alpha1, self.alpha2, self.alpha3, self.alpha4]
    }

    /// The same law with `α1..α4` replaced by `alphas` (C kept).
    pub const fn with_alphas(&self, alphas: [f64; 4]) -> Self {
        Self {
            alpha1: alphas[0],
            alpha2: alphas[1],
            alpha3: alphas[2],
            alpha4: alphas[3],
            c: self.c,
        }
    }

    /// Check the fields: `α1, α2 ≥ 0`, `α3, α4` finite, `C > 0`.
    pub fn validate(&self) -> Result<(), FrictionParamError> {
        check_nonneg("alpha1", self.alpha1)?;
        check_nonneg("alpha2", self.alpha2)?;
        check_finite("alpha3", self.alpha3)?;
        check_finite("alpha4", self.alpha4)?;
        check_positive("c", self.c)
    }

    /// Eq. (2.19)'s magnitude without the clamp, N·m (may be negative; NaN/∞ propagate).
    /// `qd`: joint velocity, rad/s; `tau_motor`: motor torque, N·m.
    #[inline]
    pub fn magnitude_unclamped(&self, qd: f64, tau_motor: f64) -> f64 {
        let x = self.c * tau_motor;
        (1.0 + self.alpha1 * qd.abs()) * (self.alpha2 + self.alpha3 * x.abs() + self.alpha4 * x * x)
            / self.c
    }

    /// Friction magnitude, N·m: eq. (2.19) without the sign, clamped at ≥ 0 (see the type
    /// doc). Non-finite inputs → 0.
    #[inline]
    pub fn magnitude(&self, qd: f64, tau_motor: f64) -> f64 {
        finite_or_zero(self.magnitude_unclamped(qd, tau_motor)).max(0.0)
    }

    /// Friction torque, N·m: `−magnitude(qd, tau_motor)·sgn(qd)` (0 at `qd = 0`).
    #[inline]
    pub fn torque(&self, qd: f64, tau_motor: f64) -> f64 {
        -sgn(qd) * self.magnitude(qd, tau_motor)
    }

    /// Partial derivatives of [`Self::magnitude_unclamped`] with respect to `[α1, α2, α3, α4]`
    /// (C fixed), for the fitter's Jacobian. Units: N·m per unit of each parameter.
    ///
    /// With `v = |q̇|`, `x = Cτ_m`, `P = α2 + α3|x| + α4x²`:
    /// `∂/∂α1 = vP/C`, `∂/∂α2 = (1+α1v)/C`, `∂/∂α3 = (1+α1v)|x|/C`, `∂/∂α4 = (1+α1v)x²/C`.
    #[inline]
    pub fn magnitude_gradient(&self, qd: f64, tau_motor: f64) -> [f64; 4] {
        let v = qd.abs();
        let x = self.c * tau_motor;
        let p = self.alpha2 + self.alpha3 * x.abs() + self.alpha4 * x * x;
        let g = (1.0 + self.alpha1 * v) / self.c;
        [v * p / self.c, g, g * x.abs(), g * x * x]
    }

    /// Partial derivatives of the (unclamped) signed torque `−sgn(q̇)·magnitude` with respect
    /// to `[α1, α2, α3, α4]`; zero at `qd = 0`.
    #[inline]
    pub fn torque_gradient(&self, qd: f64, tau_motor: f64) -> [f64; 4] {
        let s = -sgn(qd);
        let g = self.magnitude_gradient(qd, tau_motor);
        [s * g[0], s * g[1], s * g[2], s * g[3]]
    }
}

/// Eq. (2.19) with separate parameters for positive and negative velocity (what the fitter
/// produces when the data asks for a per-sign fit, issue 5 item 3).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorTorqueFrictionPerSign {
    /// Law used for `q̇ ≥ 0` (at `q̇ = 0` the torque is 0 anyway). Default: Table 24 joint 4.
    pub positive: MotorTorqueFriction,
    /// Law used for `q̇ < 0`. Default: Table 24 joint 4.
    pub negative: MotorTorqueFriction,
}

impl MotorTorqueFrictionPerSign {
    /// Validate both branches.
    pub fn validate(&self) -> Result<(), FrictionParamError> {
        self.positive.validate()?;
        self.negative.validate()
    }

    /// The branch for velocity `qd` (`qd ≥ 0` or NaN → positive).
    #[inline]
    pub fn branch(&self, qd: f64) -> &MotorTorqueFriction {
        if qd < 0.0 {
            &self.negative
        } else {
            &self.positive
        }
    }

    /// Friction magnitude, N·m, of the branch selected by `sgn(qd)`.
    #[inline]
    pub fn magnitude(&self, qd: f64, tau_motor: f64) -> f64 {
        self.branch(qd).magnitude(qd, tau_motor)
    }

    /// Friction torque, N·m: `−magnitude·sgn(qd)`.
    #[inline]
    pub fn torque(&self, qd: f64, tau_motor: f64) -> f64 {
        -sgn(qd) * self.magnitude(qd, tau_motor)
    }
}

// ---------------------------------------------------------------------------------------------
// AdeptOne forms (chapter 4, Appendix C).
// ---------------------------------------------------------------------------------------------

/// One velocity-sign branch of the AdeptOne joint-1 law (C.1)/(4.6):
/// `magnitude = a1 + a2·cos(q2 − a3) + |q̇1|·(a4 + a5·cos(q2 − a3))`.
///
/// The viscous term uses `|q̇1|` (see [`AdeptJoint1Friction`] for why).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdeptJoint1Branch {
    /// Mean Coulomb level `a1`, N·m. Range ≥ 0.
    pub a1: f64,
    /// Amplitude of the Coulomb variation with joint 2 angle `a2`, N·m. Range: finite.
    pub a2: f64,
    /// Joint 2 angle about which the variation is symmetric `a3`, rad. Range: finite.
    pub a3: f64,
    /// Mean viscous coefficient `a4`, N·m·s/rad. Range: finite (physically ≥ 0).
    pub a4: f64,
    /// Amplitude of the viscous variation with joint 2 angle `a5`, N·m·s/rad. Range: finite.
    pub a5: f64,
}

impl AdeptJoint1Branch {
    /// Validate: `a1 ≥ 0`, the rest finite.
    pub fn validate(&self) -> Result<(), FrictionParamError> {
        check_nonneg("a1", self.a1)?;
        check_finite("a2", self.a2)?;
        check_finite("a3", self.a3)?;
        check_finite("a4", self.a4)?;
        check_finite("a5", self.a5)
    }

    /// Unclamped magnitude, N·m (may be negative for odd parameters; NaN propagates).
    #[inline]
    pub fn magnitude_unclamped(&self, qd1: f64, q2: f64) -> f64 {
        let c = (q2 - self.a3).cos();
        self.a1 + self.a2 * c + qd1.abs() * (self.a4 + self.a5 * c)
    }

    /// Magnitude, N·m, clamped at ≥ 0; non-finite inputs → 0.
    #[inline]
    pub fn magnitude(&self, qd1: f64, q2: f64) -> f64 {
        finite_or_zero(self.magnitude_unclamped(qd1, q2)).max(0.0)
    }

    /// Partial derivatives of the unclamped magnitude w.r.t. `[a1, a2, a3, a4, a5]`.
    #[inline]
    pub fn magnitude_gradient(&self, qd1: f64, q2: f64) -> [f64; 5] {
        let v = qd1.abs();
        let (s, c) = (q2 - self.a3).sin_cos();
        [1.0, c, (self.a2 + v * self.a5) * s, v, v * c]
    }
}

/// AdeptOne joint 1 friction, eq. (4.6)/(C.1), one [`AdeptJoint1Branch`] per velocity sign:
/// `τ = −sgn(q̇1)·max(0, a1 + a2·cos(q2 − a3) + |q̇1|·(a4 + a5·cos(q2 − a3)))`,
/// `q̇1` in rad/s, `q2` (joint 2 angle) in rad, torque in N·m.
///
/// # Restoration of Tables 8/19 (OCR damage) — the defaults
///
/// Printed: positive `3.18 .142 -2.1 .28 27`, negative `4.12 .42 74 77 62`.
/// Restored (SI):
///
/// | | a1 N·m | a2 N·m | a3 | a4 N·m·s/rad | a5 N·m·s/rad |
/// |---|---|---|---|---|---|
/// | positive | 3.18 | 0.142 | −2.1° = −0.03665 rad | 0.28 | 0.27 |
/// | negative | 4.12 | 0.42 | −7.4° = −0.12915 rad | 0.77 | 0.62 |
///
/// Why:
/// * **a5 "27" → 0.27, "62" → 0.62, a4 "77" → 0.77**: Appendix C says `a1`/`a4` are the *mean*
///   Coulomb/viscous values and `a2`/`a5` their *variation* with q2. A variation larger than
///   the mean would make the viscous coefficient negative over part of the q2 range, so
///   `|a5| ≤ a4` and `|a2| ≤ a1` are expected: 0.27 ≤ 0.28, 0.62 ≤ 0.77, 0.142 ≤ 3.18,
///   0.42 ≤ 4.12 all hold with the lost leading "." restored (as it survived in ".142", ".28",
///   ".42"). Magnitudes then are 3.0–3.9 N·m (positive) and 3.7–5.9 N·m (negative) for
///   `|q̇1| ≤ 1 rad/s` over all q2 — "a few N·m", and with joint 1's P gain of 400 N·m/rad (Table 17) an error of
///   ~0.01 rad, consistent with section 4.3.1 ("the position controller is sufficient to
///   overcome most of the effects of friction"). Reading "27" literally would give ~30 N·m of
///   friction at 1 rad/s, contradicting that.
/// * **a3 in degrees**: a3 is "the joint 2 angle about which the friction profile is
///   symmetric", "a slightly negative angle of joint 2". "-2.1" kept its sign and point; as
///   radians it would be −120°, not slightly negative, so the table quotes degrees (Figures
///   86/87 plot against joint 2 position). "74" then lost its sign and point like the other
///   entries: −7.4°, also slightly negative and close to the positive branch's −2.1° (the same
///   mechanism should set both). Stored in radians.
/// * **|q̇1| in the viscous term, no restored minus signs on a4/a5**: (C.1) fits the
///   *magnitude* of the adaptive estimate. With the printed signed `q̇1` a positive viscous
///   coefficient would make the negative-branch friction *fall* with speed; Table 9's
///   negative-velocity viscous coefficient (240 N·s/m, legible with its units) is positive,
///   so the thesis's fits evidently use speed. Equivalently the signed form holds with
///   negated a4, a5 on the negative branch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdeptJoint1Friction {
    /// Branch for `q̇1 ≥ 0`. Default: Table 8 positive row (restored, see the type doc).
    pub positive: AdeptJoint1Branch,
    /// Branch for `q̇1 < 0`. Default: Table 8 negative row (restored, see the type doc).
    pub negative: AdeptJoint1Branch,
}

impl Default for AdeptJoint1Friction {
    /// Tables 8/19, restored.
    fn default() -> Self {
        Self::table8()
    }
}

impl AdeptJoint1Friction {
    /// Tables 8/19 as restored in the type doc.
    pub fn table8() -> Self {
        Self {
            positive: AdeptJoint1Branch {
                a1: 3.18,
                a2: 0.142,
                a3: (-2.1f64).to_radians(),
                a4: 0.28,
                a5: 0.27,
            },
            negative: AdeptJoint1Branch {
                a1: 4.12,
                a2: 0.42,
                a3: (-7.4f64).to_radians(),
                a4: 0.77,
                a5: 0.62,
            },
        }
    }

    /// Validate both branches.
    pub fn validate(&self) -> Result<(), FrictionParamError> {
        self.positive.validate()?;
        self.negative.validate()
    }

    /// The branch for velocity `qd1` (`qd1 ≥ 0` or NaN → positive).
    #[inline]
    pub fn branch(&self, qd1: f64) -> &AdeptJoint1Branch {
        if qd1 < 0.0 {
            &self.negative
        } else {
            &self.positive
        }
    }

    /// Friction magnitude, N·m (≥ 0; non-finite inputs → 0).
    #[inline]
    pub fn magnitude(&self, qd1: f64, q2: f64) -> f64 {
        self.branch(qd1).magnitude(qd1, q2)
    }

    /// Friction torque, N·m: `−magnitude·sgn(qd1)`.
    #[inline]
    pub fn torque(&self, qd1: f64, q2: f64) -> f64 {
        -sgn(qd1) * self.magnitude(qd1, q2)
    }
}

/// Symmetric Coulomb friction, eq. (4.7): `τ = −a1·sgn(q̇)`.
/// (The thesis prints `sgn(q̇1)` in (4.7) for joint 2; that is a typo for the joint's own
/// velocity.) Units: N·m for a revolute joint, N for a prismatic one.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoulombFriction {
    /// Coulomb level `a1`, N·m (or N). Range ≥ 0. Default 3.34 N·m (AdeptOne joint 2, 4.3.4.2).
    pub a1: f64,
}

impl Default for CoulombFriction {
    /// AdeptOne joint 2: a1 = 3.34 N·m.
    fn default() -> Self {
        Self { a1: 3.34 }
    }
}

impl CoulombFriction {
    /// Validate: `a1 ≥ 0`.
    pub fn validate(&self) -> Result<(), FrictionParamError> {
        check_nonneg("a1", self.a1)
    }

    /// Magnitude (`a1`, independent of velocity).
    #[inline]
    pub fn magnitude(&self) -> f64 {
        finite_or_zero(self.a1).max(0.0)
    }

    /// Friction torque: `−a1·sgn(qd)`.
    #[inline]
    pub fn torque(&self, qd: f64) -> f64 {
        -sgn(qd) * self.magnitude()
    }
}

/// One branch of a Coulomb + viscous law: `magnitude = coulomb + viscous·|q̇|`.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CoulombViscous {
    /// Coulomb level, N (prismatic) or N·m (revolute). Range ≥ 0. Default 0.
    pub coulomb: f64,
    /// Viscous coefficient, N·s/m (prismatic) or N·m·s/rad (revolute). Range ≥ 0. Default 0.
    pub viscous: f64,
}

impl CoulombViscous {
    /// Validate: both fields finite and ≥ 0.
    pub fn validate(&self) -> Result<(), FrictionParamError> {
        check_nonneg("coulomb", self.coulomb)?;
        check_nonneg("viscous", self.viscous)
    }

    /// Magnitude `coulomb + viscous·|qd|` (≥ 0 for valid parameters; non-finite → 0).
    #[inline]
    pub fn magnitude(&self, qd: f64) -> f64 {
        finite_or_zero(self.coulomb + self.viscous * qd.abs()).max(0.0)
    }
}

/// Asymmetric Coulomb + viscous friction, eq. (4.8), one [`CoulombViscous`] branch per
/// velocity sign: `τ = −sgn(q̇)·(a1 + a2·|q̇|)` with the branch chosen by `sgn(q̇)`.
///
/// (4.8) prints `a2·q̇3`; with Table 9's positive negative-branch coefficient the signed form
/// would make the friction vanish at `q̇3 = −14.58/240 = −0.06 m/s` and reverse beyond, so
/// the speed `|q̇3|` is meant (it also prints `sgn(q̇1)` for `sgn(q̇3)`).
///
/// # Table 9 defaults (AdeptOne joint 3, prismatic) and the plausibility of 289 N·s/m
/// `+`: 6.01 N, 289 N·s/m; `−`: 14.58 N, 240 N·s/m, kept **as printed** (the cells carry their
/// units, so no OCR damage is suspected). Check against section 4.3.1 — "a joint error of
/// 6 cm is insufficient to break the joint free" with P = 160 N/m (Table 17): the PD force at
/// 6 cm is 9.6 N, above the positive Coulomb level (6.01 N) and below the negative one
/// (14.58 N). Sticking is a *static* (break-away) effect, which exceeds the Coulomb level and
/// is not part of (4.8), so the observation bounds the Coulomb terms and is consistent with
/// them; the viscous term does not act at rest. For the viscous term: at a joint-3 speed of a
/// few cm/s (20 cm travel, ≤ 1 Hz bandwidth) 289 N·s/m gives 10–20 N, comparable to or above
/// the whole PD force and 8× the D gain (36 N·s/m) — matching "the viscous components are
/// very pronounced" and "the force of friction in the joint is larger than the torque from the
/// PD joint controller". 28.9 or 2.89 N·s/m would give 1–2 N or less: not "very pronounced".
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsymmetricCoulombViscous {
    /// Branch for `q̇ ≥ 0`. Default: 6.01 N, 289 N·s/m (Table 9).
    pub positive: CoulombViscous,
    /// Branch for `q̇ < 0`. Default: 14.58 N, 240 N·s/m (Table 9).
    pub negative: CoulombViscous,
}

impl Default for AsymmetricCoulombViscous {
    /// Table 9 (AdeptOne joint 3).
    fn default() -> Self {
        Self::table9()
    }
}

impl AsymmetricCoulombViscous {
    /// Table 9: `+` 6.01 N / 289 N·s/m, `−` 14.58 N / 240 N·s/m.
    pub const fn table9() -> Self {
        Self {
            positive: CoulombViscous {
                coulomb: 6.01,
                viscous: 289.0,
            },
            negative: CoulombViscous {
                coulomb: 14.58,
                viscous: 240.0,
            },
        }
    }

    /// Validate both branches.
    pub fn validate(&self) -> Result<(), FrictionParamError> {
        self.positive.validate()?;
        self.negative.validate()
    }

    /// The branch for velocity `qd` (`qd ≥ 0` or NaN → positive).
    #[inline]
    pub fn branch(&self, qd: f64) -> &CoulombViscous {
        if qd < 0.0 {
            &self.negative
        } else {
            &self.positive
        }
    }

    /// Friction magnitude (≥ 0).
    #[inline]
    pub fn magnitude(&self, qd: f64) -> f64 {
        self.branch(qd).magnitude(qd)
    }

    /// Friction force/torque: `−magnitude·sgn(qd)`.
    #[inline]
    pub fn torque(&self, qd: f64) -> f64 {
        -sgn(qd) * self.magnitude(qd)
    }
}

// ---------------------------------------------------------------------------------------------
// The selectable law.
// ---------------------------------------------------------------------------------------------

/// Everything any friction law may depend on. Unused fields are ignored by a law.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct FrictionInput {
    /// Velocity in the law's own coordinate: joint velocity (rad/s revolute, m/s prismatic)
    /// for every law except [`LoadDependentFriction`], which takes the actuator motor-shaft
    /// speed, rad/s. Default 0.
    pub velocity: f64,
    /// Motor torque, N·m ([`MotorTorqueFriction`]). Default 0.
    pub motor_torque: f64,
    /// Actuator axial load force, N ([`LoadDependentFriction`]). Default 0.
    pub load_force: f64,
    /// AdeptOne joint 2 angle, rad ([`AdeptJoint1Friction`]). Default 0.
    pub q2: f64,
}

/// A friction law selected by name. Serialized with an internal tag `law`, e.g. in TOML:
///
/// ```toml
/// [friction]
/// law = "motor-torque"
/// alpha1 = 10.0
/// alpha2 = 500.0
/// alpha3 = 0.187
/// alpha4 = -1e-6
/// c = 8.8504
/// ```
///
/// Tags: `none`, `load-dependent`, `motor-torque`, `motor-torque-per-sign`, `adept-joint1`,
/// `coulomb`, `asymmetric-coulomb-viscous`. All fields of the chosen law are required and
/// unknown fields are rejected. Default: `none`.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "law", rename_all = "kebab-case")]
pub enum FrictionLaw {
    /// No friction (e.g. AdeptOne joint 4 in insertion mode, 4.3.4.4).
    #[default]
    None,
    /// Eq. (2.1)/(E.1), heavy-lift joints 1-3 (actuator coordinates).
    LoadDependent(LoadDependentFriction),
    /// Eq. (2.19), heavy-lift joints 4-6.
    MotorTorque(MotorTorqueFriction),
    /// Eq. (2.19) with per-velocity-sign parameters.
    MotorTorquePerSign(MotorTorqueFrictionPerSign),
    /// Eq. (4.6)/(C.1), AdeptOne joint 1.
    AdeptJoint1(AdeptJoint1Friction),
    /// Eq. (4.7), AdeptOne joint 2.
    Coulomb(CoulombFriction),
    /// Eq. (4.8), AdeptOne joint 3.
    AsymmetricCoulombViscous(AsymmetricCoulombViscous),
}

impl FrictionLaw {
    /// The serde tag of this law (`"motor-torque"`, ...).
    pub const fn name(&self) -> &'static str {
        match self {
            FrictionLaw::None => "none",
            FrictionLaw::LoadDependent(_) => "load-dependent",
            FrictionLaw::MotorTorque(_) => "motor-torque",
            FrictionLaw::MotorTorquePerSign(_) => "motor-torque-per-sign",
            FrictionLaw::AdeptJoint1(_) => "adept-joint1",
            FrictionLaw::Coulomb(_) => "coulomb",
            FrictionLaw::AsymmetricCoulombViscous(_) => "asymmetric-coulomb-viscous",
        }
    }

    /// Validate the wrapped law's parameters.
    pub fn validate(&self) -> Result<(), FrictionParamError> {
        match self {
            FrictionLaw::None => Ok(()),
            FrictionLaw::LoadDependent(l) => l.validate(),
            FrictionLaw::MotorTorque(l) => l.validate(),
            FrictionLaw::MotorTorquePerSign(l) => l.validate(),
            FrictionLaw::AdeptJoint1(l) => l.validate(),
            FrictionLaw::Coulomb(l) => l.validate(),
            FrictionLaw::AsymmetricCoulombViscous(l) => l.validate(),
        }
    }

    /// Friction magnitude (≥ 0) at `input`; for sign-dependent laws the branch of
    /// `sgn(input.velocity)` (the positive one at zero). Non-finite inputs → 0.
    #[inline]
    pub fn magnitude(&self, input: &FrictionInput) -> f64 {
        let v = input.velocity;
        match self {
            FrictionLaw::None => 0.0,
            FrictionLaw::LoadDependent(l) => l.magnitude(v, input.load_force),
            FrictionLaw::MotorTorque(l) => l.magnitude(v, input.motor_torque),
            FrictionLaw::MotorTorquePerSign(l) => l.magnitude(v, input.motor_torque),
            FrictionLaw::AdeptJoint1(l) => l.magnitude(v, input.q2),
            FrictionLaw::Coulomb(l) => {
                if v.is_finite() {
                    l.magnitude()
                } else {
                    0.0
                }
            }
            FrictionLaw::AsymmetricCoulombViscous(l) => l.magnitude(v),
        }
    }

    /// Friction torque (force for a prismatic joint) acting on the joint:
    /// `−magnitude(input)·sgn(input.velocity)`; 0 at zero velocity and for non-finite inputs.
    #[inline]
    pub fn torque(&self, input: &FrictionInput) -> f64 {
        -sgn(input.velocity) * self.magnitude(input)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(velocity: f64, motor_torque: f64, load_force: f64, q2: f64) -> FrictionInput {
        FrictionInput {
            velocity,
            motor_torque,
            load_force,
            q2,
        }
    }

    fn all_laws() -> Vec<FrictionLaw> {
        vec![
            FrictionLaw::None,
            FrictionLaw::LoadDependent(LoadDependentFriction::right_base()),
            FrictionLaw::LoadDependent(LoadDependentFriction::joint3()),
            FrictionLaw::MotorTorque(MotorTorqueFriction::joint4()),
            FrictionLaw::MotorTorque(MotorTorqueFriction::joint5()),
            FrictionLaw::MotorTorquePerSign(MotorTorqueFrictionPerSign {
                positive: MotorTorqueFriction::joint4(),
                negative: MotorTorqueFriction::joint6(),
            }),
            FrictionLaw::AdeptJoint1(AdeptJoint1Friction::table8()),
            FrictionLaw::Coulomb(CoulombFriction::default()),
            FrictionLaw::AsymmetricCoulombViscous(AsymmetricCoulombViscous::table9()),
        ]
    }

    #[test]
    fn sgn_convention() {
        assert_eq!(sgn(2.0), 1.0);
        assert_eq!(sgn(-1e-300), -1.0);
        assert_eq!(sgn(0.0), 0.0);
        assert_eq!(sgn(-0.0), 0.0);
        assert_eq!(sgn(f64::NAN), 0.0);
    }

    #[test]
    fn every_law_opposes_motion_and_vanishes_at_rest() {
        for law in all_laws() {
            law.validate().unwrap();
            for &v in &[1e-6, 0.01, 0.3, 2.0, 25.0] {
                for &tau in &[-800.0, 0.0, 350.0] {
                    for &q2 in &[-1.0, 0.0, 0.7] {
                        let f = law.torque(&input(v, tau, 2.0e4, q2));
                        let b = law.torque(&input(-v, tau, 2.0e4, q2));
                        assert!(f <= 0.0 && b >= 0.0, "{} at v={v}: {f} {b}", law.name());
                        // power dissipated is never negative
                        assert!(f * v <= 0.0 && -b * v <= 0.0);
                        if !matches!(law, FrictionLaw::None) {
                            assert!(f < 0.0 && b > 0.0, "{} must be nonzero", law.name());
                        }
                    }
                }
            }
            assert_eq!(
                law.torque(&input(0.0, 500.0, 1e4, 0.3)),
                0.0,
                "{}",
                law.name()
            );
        }
    }

    #[test]
    fn symmetric_laws_are_odd_in_velocity() {
        let laws = [
            FrictionLaw::LoadDependent(LoadDependentFriction::left_base()),
            FrictionLaw::MotorTorque(MotorTorqueFriction::joint6()),
            FrictionLaw::Coulomb(CoulombFriction { a1: 1.5 }),
        ];
        for law in laws {
            for &v in &[0.002, 0.1, 1.0, 40.0] {
                for &tau in &[-1000.0, -3.0, 0.0, 250.0] {
                    let a = law.torque(&input(v, tau, -1.5e4, 0.0));
                    let b = law.torque(&input(-v, tau, -1.5e4, 0.0));
                    assert_eq!(a, -b, "{}", law.name());
                    // and even in motor torque / load sign
                    let c = law.torque(&input(v, -tau, 1.5e4, 0.0));
                    assert!((a - c).abs() <= 1e-12 * a.abs(), "{}", law.name());
                }
            }
        }
    }

    #[test]
    fn asymmetric_laws_use_their_branches() {
        let l = AsymmetricCoulombViscous::table9();
        assert!((l.torque(0.1) + (6.01 + 28.9)).abs() < 1e-12);
        assert!((l.torque(-0.1) - (14.58 + 24.0)).abs() < 1e-12);
        let a = AdeptJoint1Friction::table8();
        let p = &a.positive;
        let q2 = 0.4;
        let expect = 3.18 + 0.142 * (q2 - p.a3).cos() + 0.5 * (0.28 + 0.27 * (q2 - p.a3).cos());
        assert!((a.torque(0.5, q2) + expect).abs() < 1e-12);
        let n = &a.negative;
        let expect = 4.12 + 0.42 * (q2 - n.a3).cos() + 0.5 * (0.77 + 0.62 * (q2 - n.a3).cos());
        assert!((a.torque(-0.5, q2) - expect).abs() < 1e-12);
    }

    #[test]
    fn adept_joint1_restoration_gives_a_few_newton_metres() {
        let a = AdeptJoint1Friction::table8();
        for i in 0..=100 {
            let q2 = -2.5 + 5.0 * i as f64 / 100.0;
            for &v in &[0.01, 0.5, 1.0] {
                for s in [1.0, -1.0] {
                    let m = a.magnitude(s * v, q2);
                    assert!((2.5..6.0).contains(&m), "{m} at v={} q2={q2}", s * v);
                }
            }
        }
        // symmetric about a3 in q2
        let p = a.positive;
        let d = 0.3;
        assert!((a.magnitude(0.4, p.a3 + d) - a.magnitude(0.4, p.a3 - d)).abs() < 1e-12);
        assert!(p.a3 < 0.0 && p.a3 > -0.2 && a.negative.a3 < 0.0 && a.negative.a3 > -0.2);
    }

    #[test]
    fn table_values_and_closed_forms() {
        // eq. 2.19 at qd = 0.1, tau = 100 N·m, joint 4
        let l = MotorTorqueFriction::joint4();
        let x: f64 = 8.8504 * 100.0;
        let expect = (1.0 + 10.0 * 0.1) * (500.0 + 0.187 * x - 1e-6 * x * x) / 8.8504;
        assert!((l.magnitude(0.1, 100.0) - expect).abs() < 1e-12 * expect);
        assert!((l.torque(-0.1, -100.0) - expect).abs() < 1e-12 * expect);
        // zero velocity zero load level: alpha2 / C
        assert!((l.magnitude(0.0, 0.0) - 500.0 / 8.8504).abs() < 1e-12);
        // eq. 2.1 at rest: (alpha2 + alpha1 F) beta1; saturated: (.)(beta1+beta2) + alpha3 w
        let r = LoadDependentFriction::right_base();
        let f = 2.0e4;
        assert!((r.magnitude(0.0, f) - (0.04 + 37.4e-6 * f) * 0.6).abs() < 1e-15);
        let w = 1.0e4;
        assert!((r.magnitude(w, f) - ((0.04 + 37.4e-6 * f) * 1.0 + 1e-4 * w)).abs() < 1e-12);
        assert_eq!(LoadDependentFriction::joint3().beta3, 0.05);
        assert_eq!(MotorTorqueFriction::joint5().alpha2, 150.0);
        assert_eq!(MotorTorqueFriction::joint6().alpha2, 350.0);
    }

    #[test]
    fn motor_torque_clamp_at_huge_torque() {
        let l = MotorTorqueFriction::joint4();
        // root of 500 + 0.187 x - 1e-6 x^2
        let root = (0.187 + (0.187f64.powi(2) + 4.0 * 500.0e-6).sqrt()) / 2.0e-6;
        let tau_root = root / l.c;
        assert!(l.magnitude(0.1, 0.99 * tau_root) > 0.0);
        assert!(l.magnitude_unclamped(0.1, 1.01 * tau_root) < 0.0);
        assert_eq!(l.magnitude(0.1, 1.01 * tau_root), 0.0);
        assert_eq!(l.torque(0.1, 1.01 * tau_root), 0.0);
        assert!(tau_root > 20_000.0);
    }

    #[test]
    fn motor_torque_gradients_match_finite_differences() {
        let base = MotorTorqueFriction::new(7.0, 300.0, 0.15, -2e-6);
        for &(qd, tau) in &[(0.2, 150.0), (-0.05, -900.0), (1.3, 3.0)] {
            let g = base.magnitude_gradient(qd, tau);
            let t = base.torque_gradient(qd, tau);
            let a = base.alphas();
            for k in 0..4 {
                // the law is linear in each single parameter, so a large central step is
                // exact up to rounding
                let h = 0.1 * a[k].abs();
                let mut ap = a;
                let mut am = a;
                ap[k] += h;
                am[k] -= h;
                let fd = (base.with_alphas(ap).magnitude_unclamped(qd, tau)
                    - base.with_alphas(am).magnitude_unclamped(qd, tau))
                    / (2.0 * h);
                assert!(
                    (fd - g[k]).abs() <= 1e-6 * g[k].abs().max(1e-12),
                    "k={k}: {fd} vs {}",
                    g[k]
                );
                assert_eq!(t[k], -sgn(qd) * g[k]);
            }
        }
        assert_eq!(base.torque_gradient(0.0, 10.0), [0.0; 4]);
    }

    #[test]
    fn adept_gradient_matches_finite_differences() {
        let b = AdeptJoint1Friction::table8().negative;
        let (qd, q2) = (-0.7, 0.9);
        let g = b.magnitude_gradient(qd, q2);
        let p = [b.a1, b.a2, b.a3, b.a4, b.a5];
        let make = |p: [f64; 5]| AdeptJoint1Branch {
            a1: p[0],
            a2: p[1],
            a3: p[2],
            a4: p[3],
            a5: p[4],
        };
        for k in 0..5 {
            let h = 1e-6;
            let mut pp = p;
            let mut pm = p;
            pp[k] += h;
            pm[k] -= h;
            let fd = (make(pp).magnitude_unclamped(qd, q2) - make(pm).magnitude_unclamped(qd, q2))
                / (2.0 * h);
            assert!((fd - g[k]).abs() < 1e-8, "k={k}: {fd} vs {}", g[k]);
        }
    }

    #[test]
    fn non_finite_inputs_give_zero() {
        for law in all_laws() {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let t = law.torque(&input(bad, 10.0, 1.0, 0.0));
                assert_eq!(t, 0.0, "{} velocity {bad}", law.name());
                let t = law.torque(&input(0.3, bad, bad, bad));
                assert!(t.is_finite(), "{}", law.name());
                let m = law.magnitude(&input(0.3, bad, bad, bad));
                assert!(m.is_finite() && m >= 0.0, "{}", law.name());
            }
        }
    }

    #[test]
    fn validate_rejects_bad_parameters() {
        let mut l = MotorTorqueFriction::joint4();
        l.c = 0.0;
        assert_eq!(l.validate().unwrap_err().name, "c");
        let mut l = MotorTorqueFriction::joint4();
        l.alpha1 = -1.0;
        assert_eq!(l.validate().unwrap_err().name, "alpha1");
        let mut l = MotorTorqueFriction::joint4();
        l.alpha4 = f64::NAN;
        assert!(FrictionLaw::MotorTorque(l).validate().is_err());
        let mut a = AsymmetricCoulombViscous::table9();
        a.negative.viscous = -3.0;
        assert_eq!(a.validate().unwrap_err().name, "viscous");
        let mut j = AdeptJoint1Friction::table8();
        j.negative.a1 = f64::INFINITY;
        assert!(j.validate().is_err());
        assert!(CoulombFriction { a1: -0.1 }.validate().is_err());
        let mut d = LoadDependentFriction::joint3();
        d.beta3 = -0.1;
        assert_eq!(d.validate().unwrap_err().name, "beta3");
    }

    #[test]
    fn serde_round_trip_by_name() {
        for law in all_laws() {
            let s = toml::to_string(&law).unwrap();
            assert!(s.contains(&format!("law = \"{}\"", law.name())), "{s}");
            let back: FrictionLaw = toml::from_str(&s).unwrap();
            assert_eq!(back, law);
        }
        let text = "law = \"motor-torque\"\nalpha1 = 10.0\nalpha2 = 150.0\nalpha3 = 0.187\n\
                    alpha4 = -1e-6\nc = 8.8504\n";
        let l: FrictionLaw = toml::from_str(text).unwrap();
        assert_eq!(l, FrictionLaw::MotorTorque(MotorTorqueFriction::joint5()));
        // unknown field and missing field are errors
        assert!(toml::from_str::<FrictionLaw>(&format!("{text}alpha5 = 1.0\n")).is_err());
        assert!(toml::from_str::<FrictionLaw>("law = \"coulomb\"\n").is_err());
        assert!(toml::from_str::<FrictionLaw>("law = \"stribeck\"\n").is_err());
        let none: FrictionLaw = toml::from_str("law = \"none\"\n").unwrap();
        assert_eq!(none, FrictionLaw::default());
    }
}
