//! Decentralised joint PID on position error with natural damping (thesis 2.2.1, Appendix A).
//!
//! ```text
//! e   = q_des − q
//! τ   = K_P·e + I + D − K_ND·q̇            I = K_I ∫ e dt, |I| ≤ S_i   (Table 12)
//! D   = K_D·q̇_des            (DerivativeMode::OnReference, default — reproduces (A.1))
//!     = K_D·(q̇_des − q̇)      (DerivativeMode::OnError, the textbook PID)
//! ```
//!
//! **Which derivative.** The closed loop the thesis tunes with, (A.1), is
//! `(K_D s² + K_P s + K_I)/(I s³ + K_ND s² + K_P s + K_I)`: `K_D` appears in the numerator
//! only, which is what `K_D` acting on the desired velocity gives (with `K_D` on the error the
//! denominator would hold `(K_D + K_ND) s²`). Table 11 supports this reading: for every joint
//! the gains give ζ = 0.707 with `K_ND` alone at `I = K_ND²/(2 K_P)`, and then ω_n ≈ 4.3 rad/s
//! and the (A.1) bandwidth is 0.87 Hz for joint 1 — the "decade below 5-9 Hz" of 2.2.1. So
//! the default is [`DerivativeMode::OnReference`]; [`DerivativeMode::OnError`] is kept for
//! users who want the textbook form (more damping: ζ ≈ 1.06 with Table 11).
//!
//! **Integral.** The integrator state is stored as its *contribution* `I` (N·m), not as ∫e,
//! so a live change of `K_I` does not make the torque jump. Anti-windup is done on the state
//! itself: `I` is clamped to `±S_i` (Table 12) after every step, and, when an output limit is
//! configured, integration is skipped while the output is saturated in the direction the
//! error would push it (conditional integration), so the state never winds up behind a
//! saturated output.
//!
//! **Integral off (insertion mode, 2.2.1).** Switching the integral off must not make the
//! torque jump. Two choices were considered: transferring `I` into a `q_des` offset of
//! `I/K_P`, or freezing `I` and bleeding it to zero. With a constant `K_P` the transfer is
//! torque-for-torque identical to freezing `I` (`K_P·(e + I/K_P) = K_P·e + I`), so it would
//! keep a constant bias torque for the whole insertion; the thesis wants no integral action
//! in contact. The choice here is **freeze-and-bleed**: `I` stops integrating and decays as
//! `exp(−t/T_b)` (`integral_bleed_time_s`, default 1 s, ≈ 1 period of the 0.87 Hz joint loop
//! so the PD loop absorbs the slowly vanishing bias). `None` holds `I` frozen forever (the
//! offset-transfer behaviour). Re-enabling resumes from the current `I`, so both switches
//! are bumpless.

use serde::{Deserialize, Serialize};

use crate::util::{check_nonneg, check_opt_pos, dt_ok, sgn};
use crate::ParamError;

/// What the derivative gain `K_D` acts on. See the module documentation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DerivativeMode {
    /// `K_D·q̇_des`: reproduces the thesis's tuning model (A.1) exactly. Default.
    #[default]
    OnReference,
    /// `K_D·(q̇_des − q̇)`: the textbook PID derivative of the error.
    OnError,
}

/// Gains and limits of one joint PID. Units are for a revolute joint (rad, N·m); for a
/// prismatic joint read m for rad and N for N·m.
///
/// `Default` is joint 1 of Table 11 / Table 12 (light payload); use
/// [`PidParams::LIGHT_PAYLOAD`] for all six joints.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PidParams {
    /// Proportional gain `K_P`, N·m/rad. Range ≥ 0. Default 62600 (Table 11, joint 1).
    pub kp: f64,
    /// Integral gain `K_I`, N·m/(rad·s). Range ≥ 0. Default 2590 (Table 11, joint 1).
    pub ki: f64,
    /// Derivative gain `K_D`, N·m·s/rad. Range ≥ 0. Default 10350 (Table 11, joint 1).
    pub kd: f64,
    /// Natural damping gain `K_ND` on −q̇, N·m·s/rad. Range ≥ 0. Default 20700 (Table 11).
    pub knd: f64,
    /// Integral saturation `S_i`: the largest |integral contribution|, N·m. Range ≥ 0.
    /// Default 3000 (Table 12, joint 1).
    pub integral_limit: f64,
    /// Optional limit on |τ| of this block, N·m (`None` = unlimited). Range > 0. Default
    /// `None` (the thesis gives no PID output limit; actuator limits live downstream).
    pub output_limit: Option<f64>,
    /// What `K_D` acts on. Default [`DerivativeMode::OnReference`] (A.1).
    pub derivative_mode: DerivativeMode,
    /// Time constant with which the integral contribution decays after the integral is
    /// switched off, s (`None` = hold it frozen). Range > 0. Default `Some(1.0)` (thesis
    /// silent; see the module documentation).
    pub integral_bleed_time_s: Option<f64>,
}

impl Default for PidParams {
    fn default() -> Self {
        Self::LIGHT_PAYLOAD[0]
    }
}

const fn table11(kp: f64, ki: f64, kd: f64, knd: f64, si: f64) -> PidParams {
    PidParams {
        kp,
        ki,
        kd,
        knd,
        integral_limit: si,
        output_limit: None,
        derivative_mode: DerivativeMode::OnReference,
        integral_bleed_time_s: Some(1.0),
    }
}

impl PidParams {
    /// Table 11 gains and Table 12 integral limits for joints 1-6 with the light payload
    /// (joint 3 is prismatic: N/m, N/(m·s), N·s/m and N). The table is self-consistent
    /// (`K_I = K_D/4` and `K_D ≈ K_ND/2` as Appendix A prescribes), so no OCR repair was
    /// needed.
    pub const LIGHT_PAYLOAD: [PidParams; 6] = [
        table11(62600.0, 2590.0, 10350.0, 20700.0, 3000.0),
        table11(54500.0, 2240.0, 8950.0, 17900.0, 3000.0),
        table11(17300.0, 712.0, 2850.0, 5700.0, 1000.0),
        table11(6500.0, 265.0, 1060.0, 2120.0, 500.0),
        table11(5000.0, 192.0, 770.0, 1630.0, 500.0),
        table11(1470.0, 43.0, 171.0, 430.0, 100.0),
    ];

    /// Joints 1-6 with the **heavy payload** (1360.78 kg, `heavy-lift-heavy`). The thesis
    /// says these gains were computed (2.2.1, Appendix A) but prints only Table 11, so they
    /// are derived here by the Appendix A method:
    ///
    /// 1. effective inertia `I` of each joint at its worst configuration: the largest
    ///    diagonal entry `M_ii` of the CRBA mass matrix ([`heavylift_model::crba()`]) over the
    ///    joint limits (a 5⁶ grid then coordinate ascent, `heavylift_tune::joints::
    ///    worst_case_inertias`): 8191, 9190, 2023 (kg, prismatic), 1944, 1106, 208 kg·m²;
    /// 2. (A.1) tuned to dominant damping ζ = 0.707 and a 0.9 Hz bandwidth (a decade below
    ///    the 9 Hz upper end of the 5-9 Hz resonance range — the bandwidth Table 11 has;
    ///    with a 5 Hz resonance for the heavy payload it would be 0.5 Hz), with
    ///    `K_D = K_ND/2` and `K_I = K_D/4` (`heavylift_tune::joints::tune_joint`);
    /// 3. rounded to four significant digits, as Table 11 is.
    ///
    /// `tests/heavy_gains.rs` recomputes them with `heavylift-tune`. The integral limits
    /// are Table 12's (the thesis gives one table).
    pub const HEAVY_PAYLOAD: [PidParams; 6] = [
        table11(161_900.0, 6436.0, 25_740.0, 51_490.0, 3000.0),
        table11(181_600.0, 7220.0, 28_880.0, 57_760.0, 3000.0),
        table11(39_980.0, 1590.0, 6359.0, 12_720.0, 1000.0),
        table11(38_410.0, 1527.0, 6108.0, 12_220.0, 500.0),
        table11(21_850.0, 868.9, 3476.0, 6951.0, 500.0),
        table11(4104.0, 163.2, 652.7, 1305.0, 100.0),
    ];

    /// Table 17 (AdeptOne, payload 2, 1 Hz, ζ = 0.707): a PD with plant damping and no
    /// integral (4.2.2). The table's "D gain" is the damping on the measured velocity
    /// (`K_ND`): with it alone ζ = 0.64-0.80 at the table's inertias, as tuned; `K_D = 0`.
    /// The integral limit is irrelevant (`K_I = 0`) and set to 0.
    pub const ADEPT_PAYLOAD2: [PidParams; 4] = [
        table11(400.0, 0.0, 0.0, 90.0, 0.0),
        table11(50.0, 0.0, 0.0, 11.0, 0.0),
        table11(160.0, 0.0, 0.0, 36.0, 0.0),
        table11(5.0, 0.0, 0.0, 1.2, 0.0),
    ];

    /// Table 11/12 parameters of joint `joint` (0-based, 0..6), light payload.
    pub fn light_payload(joint: usize) -> Option<Self> {
        Self::LIGHT_PAYLOAD.get(joint).copied()
    }

    /// Checks every field; the error names the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_nonneg("kp", self.kp)?;
        check_nonneg("ki", self.ki)?;
        check_nonneg("kd", self.kd)?;
        check_nonneg("knd", self.knd)?;
        check_nonneg("integral_limit", self.integral_limit)?;
        check_opt_pos("output_limit", self.output_limit)?;
        check_opt_pos("integral_bleed_time_s", self.integral_bleed_time_s)?;
        Ok(())
    }
}

/// The measurements and references of one joint for one sample.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PidInput {
    /// Desired position `q_des`, rad.
    pub q_des: f64,
    /// Desired velocity `q̇_des`, rad/s (from resolved rate; 0 when holding).
    pub qd_des: f64,
    /// Measured position `q`, rad.
    pub q: f64,
    /// Measured velocity `q̇`, rad/s.
    pub qd: f64,
}

/// Output of one PID step, with the terms for recording.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PidOutput {
    /// Torque command τ_PID, N·m (after the optional output limit). 0 when `!valid`.
    pub torque: f64,
    /// Proportional term `K_P·e`, N·m.
    pub proportional: f64,
    /// Integral contribution `I` after this step, N·m.
    pub integral: f64,
    /// Derivative term (see [`DerivativeMode`]), N·m.
    pub derivative: f64,
    /// Natural damping term `−K_ND·q̇`, N·m.
    pub natural_damping: f64,
    /// The output limit clipped the torque.
    pub saturated: bool,
    /// False when an input (or `dt`) was not finite: the torque is 0 and the state is
    /// unchanged.
    pub valid: bool,
}

/// One joint PID controller with its integrator state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pid {
    params: PidParams,
    integral: f64,
    integral_enabled: bool,
}

impl Pid {
    /// Builds a controller with a zero integrator and the integral enabled.
    pub fn new(params: PidParams) -> Result<Self, ParamError> {
        params.validate().map_err(|e| e.within("pid"))?;
        Ok(Self {
            params,
            integral: 0.0,
            integral_enabled: true,
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &PidParams {
        &self.params
    }

    /// Changes the parameters live. The integral contribution is kept (clamped to the new
    /// limit), so a change of `K_I` alone does not move the torque; changes of `K_P`, `K_D`
    /// or `K_ND` act at once on the current error (ramping them is the caller's choice).
    pub fn set_params(&mut self, params: PidParams) -> Result<(), ParamError> {
        params.validate().map_err(|e| e.within("pid"))?;
        self.params = params;
        self.integral = self
            .integral
            .clamp(-params.integral_limit, params.integral_limit);
        Ok(())
    }

    /// Integral contribution `I`, N·m.
    pub fn integral(&self) -> f64 {
        self.integral
    }

    /// Whether the integral is integrating (position mode) or frozen/bleeding (insertion).
    pub fn integral_enabled(&self) -> bool {
        self.integral_enabled
    }

    /// Switches the integral on or off without a torque jump (see the module doc).
    pub fn set_integral_enabled(&mut self, enabled: bool) {
        self.integral_enabled = enabled;
    }

    /// Bumpless reset: sets the integral contribution to `integral` (N·m, clamped to the
    /// limit; non-finite → 0). Call with 0 at activation when `q_des` is seeded from the
    /// measured `q`, or with the previous mode's value to carry it over.
    pub fn reset(&mut self, integral: f64) {
        let i = if integral.is_finite() { integral } else { 0.0 };
        self.integral = i.clamp(-self.params.integral_limit, self.params.integral_limit);
    }

    /// One control step of period `dt` (s). Allocation-free, panic-free.
    pub fn update(&mut self, dt: f64, input: &PidInput) -> PidOutput {
        let p = &self.params;
        if !(dt_ok(dt)
            && input.q_des.is_finite()
            && input.qd_des.is_finite()
            && input.q.is_finite()
            && input.qd.is_finite())
        {
            return PidOutput {
                integral: self.integral,
                ..PidOutput::default()
            };
        }
        let e = input.q_des - input.q;
        let proportional = p.kp * e;
        let derivative = match p.derivative_mode {
            DerivativeMode::OnReference => p.kd * input.qd_des,
            DerivativeMode::OnError => p.kd * (input.qd_des - input.qd),
        };
        let natural_damping = -p.knd * input.qd;
        let others = proportional + derivative + natural_damping;

        if self.integral_enabled {
            // Conditional integration: skip while the output is saturated and the error
            // would push it further into saturation.
            let pushing_into_limit = match p.output_limit {
                Some(lim) => {
                    let u = others + self.integral;
                    u.abs() >= lim && sgn(u) == sgn(e)
                }
                None => false,
            };
            if !pushing_into_limit {
                self.integral += p.ki * e * dt;
            }
            self.integral = self.integral.clamp(-p.integral_limit, p.integral_limit);
        } else if let Some(tb) = p.integral_bleed_time_s {
            self.integral *= (-dt / tb).exp();
        }

        let raw = others + self.integral;
        let (torque, saturated) = match p.output_limit {
            Some(lim) if raw.abs() > lim => (raw.clamp(-lim, lim), true),
            _ => (raw, false),
        };
        PidOutput {
            torque,
            proportional,
            integral: self.integral,
            derivative,
            natural_damping,
            saturated,
            valid: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1e-3;

    fn input(q_des: f64, q: f64, qd: f64) -> PidInput {
        PidInput {
            q_des,
            qd_des: 0.0,
            q,
            qd,
        }
    }

    #[test]
    fn table11_is_self_consistent_and_tuned_for_zeta_0707() {
        for (j, p) in PidParams::LIGHT_PAYLOAD.iter().enumerate() {
            p.validate().unwrap();
            // Appendix A: K_I = K_D/4 (rounded in the table).
            assert!((p.ki - p.kd / 4.0).abs() / p.ki < 0.02, "joint {}", j + 1);
            // The inertia at which K_ND alone gives ζ = 0.707 puts ω_n near 4.3 rad/s for
            // all joints (joint 6: 4.8).
            let i = p.knd * p.knd / (2.0 * p.kp);
            let wn = (p.kp / i).sqrt();
            assert!((4.2..4.9).contains(&wn), "joint {} wn {wn}", j + 1);
        }
    }

    #[test]
    fn natural_damping_opposes_velocity() {
        for mode in [DerivativeMode::OnReference, DerivativeMode::OnError] {
            let params = PidParams {
                derivative_mode: mode,
                ..PidParams::default()
            };
            let mut pid = Pid::new(params).unwrap();
            let out = pid.update(DT, &input(0.3, 0.3, 0.2));
            assert!(out.valid);
            assert!(out.torque < 0.0, "moving +, no error → braking torque");
            let expect = match mode {
                DerivativeMode::OnReference => -params.knd * 0.2,
                DerivativeMode::OnError => -(params.knd + params.kd) * 0.2,
            };
            assert!((out.torque - expect).abs() < 1e-9);
            assert_eq!(out.natural_damping, -params.knd * 0.2);
            let out = pid.update(DT, &input(0.3, 0.3, -0.2));
            assert!(out.torque > 0.0);
        }
    }

    #[test]
    fn proportional_and_reference_derivative_signs() {
        let p = PidParams {
            ki: 0.0,
            ..PidParams::default()
        };
        let mut pid = Pid::new(p).unwrap();
        let out = pid.update(
            DT,
            &PidInput {
                q_des: 0.01,
                qd_des: 0.1,
                q: 0.0,
                qd: 0.0,
            },
        );
        assert!((out.torque - (p.kp * 0.01 + p.kd * 0.1)).abs() < 1e-9);
    }

    #[test]
    fn integral_state_is_clamped_and_unwinds_at_once() {
        let p = PidParams::default();
        let mut pid = Pid::new(p).unwrap();
        // A large persistent error for 10 s: without the clamp the integral would be
        // 2590·0.5·10 = 12950 N·m.
        for _ in 0..10_000 {
            pid.update(DT, &input(0.5, 0.0, 0.0));
        }
        assert_eq!(pid.integral(), p.integral_limit);
        // The error reverses: the integral starts decreasing on the very next step — the
        // state, not just the output, was clamped.
        let before = pid.integral();
        pid.update(DT, &input(-0.5, 0.0, 0.0));
        assert!(pid.integral() < before);
        assert!((before - pid.integral() - p.ki * 0.5 * DT).abs() < 1e-9);
    }

    #[test]
    fn conditional_integration_under_output_limit() {
        let p = PidParams {
            output_limit: Some(1000.0),
            ..PidParams::default()
        };
        let mut pid = Pid::new(p).unwrap();
        // K_P·e = 31300 ≫ limit: the output saturates, the integral must not wind up.
        for _ in 0..5000 {
            let o = pid.update(DT, &input(0.5, 0.0, 0.0));
            assert!(o.saturated);
            assert_eq!(o.torque, 1000.0);
        }
        assert_eq!(pid.integral(), 0.0);
        // Small error inside the limit: integration resumes.
        pid.update(DT, &input(0.001, 0.0, 0.0));
        assert!(pid.integral() > 0.0);
    }

    #[test]
    fn integral_off_is_bumpless_and_bleeds_to_zero() {
        let p = PidParams::default();
        let mut pid = Pid::new(p).unwrap();
        for _ in 0..2000 {
            pid.update(DT, &input(0.05, 0.0, 0.0));
        }
        let inp = input(0.05, 0.0, 0.0);
        let last_on = pid.update(DT, &inp).torque;
        pid.set_integral_enabled(false);
        let first_off = pid.update(DT, &inp).torque;
        // The step after switching off differs by one step of bleed only (≈ I·dt/T_b),
        // far less than one integration step would add.
        let i0 = pid.integral();
        assert!((last_on - first_off).abs() <= i0 * DT / 1.0 * 1.01 + 1e-9);
        // After 5 time constants, < 1 % of the integral remains; it never integrated.
        for _ in 0..5000 {
            pid.update(DT, &inp);
        }
        assert!(pid.integral().abs() < 0.01 * i0);
        assert!(pid.integral() > 0.0);
        // Switching back on resumes from the current value (no jump).
        let before = pid.integral();
        pid.set_integral_enabled(true);
        let out = pid.update(DT, &inp);
        assert!((out.integral - before - p.ki * 0.05 * DT).abs() < 1e-9);
    }

    #[test]
    fn integral_off_with_hold_keeps_the_contribution() {
        let p = PidParams {
            integral_bleed_time_s: None,
            ..PidParams::default()
        };
        let mut pid = Pid::new(p).unwrap();
        for _ in 0..1000 {
            pid.update(DT, &input(0.05, 0.0, 0.0));
        }
        let i0 = pid.integral();
        pid.set_integral_enabled(false);
        for _ in 0..3000 {
            pid.update(DT, &input(-0.2, 0.0, 0.0));
        }
        assert_eq!(pid.integral(), i0);
    }

    #[test]
    fn live_ki_change_does_not_jump() {
        let mut pid = Pid::new(PidParams::default()).unwrap();
        for _ in 0..500 {
            pid.update(DT, &input(0.05, 0.0, 0.0));
        }
        let before = pid.update(DT, &input(0.05, 0.0, 0.0)).torque;
        let mut p = PidParams::default();
        p.ki *= 4.0;
        pid.set_params(p).unwrap();
        let after = pid.update(DT, &input(0.05, 0.0, 0.0)).torque;
        // Only one integration step with the new gain separates the two.
        assert!((after - before - p.ki * 0.05 * DT).abs() < 1e-6);
    }

    #[test]
    fn non_finite_inputs_give_zero_and_keep_state() {
        let mut pid = Pid::new(PidParams::default()).unwrap();
        for _ in 0..100 {
            pid.update(DT, &input(0.05, 0.0, 0.0));
        }
        let i0 = pid.integral();
        for bad in [f64::NAN, f64::INFINITY] {
            let o = pid.update(DT, &input(bad, 0.0, 0.0));
            assert!(!o.valid);
            assert_eq!(o.torque, 0.0);
            let o = pid.update(DT, &input(0.0, 0.0, bad));
            assert!(!o.valid);
            let o = pid.update(bad, &input(0.0, 0.0, 0.0));
            assert!(!o.valid);
            assert_eq!(pid.integral(), i0);
        }
        assert!(!pid.update(0.0, &input(0.0, 0.0, 0.0)).valid);
        assert!(!pid.update(-DT, &input(0.0, 0.0, 0.0)).valid);
    }

    #[test]
    fn validate_rejects_bad_fields() {
        let bad = PidParams {
            kp: -1.0,
            ..PidParams::default()
        };
        assert_eq!(bad.validate().unwrap_err().param, "kp");
        let bad = PidParams {
            integral_bleed_time_s: Some(0.0),
            ..PidParams::default()
        };
        assert_eq!(bad.validate().unwrap_err().param, "integral_bleed_time_s");
        let err = Pid::new(PidParams {
            ki: f64::NAN,
            ..PidParams::default()
        })
        .unwrap_err();
        assert_eq!(err.param, "pid.ki");
        assert!(PidParams::light_payload(6).is_none());
        for p in PidParams::ADEPT_PAYLOAD2 {
            p.validate().unwrap();
        }
    }

    #[test]
    fn params_roundtrip_through_serde() {
        let p = PidParams::LIGHT_PAYLOAD[3];
        let s = toml_like(&p);
        let back: PidParams = serde_json::from_str(&s).unwrap();
        assert_eq!(back, p);
        // Missing fields take the default; unknown fields are rejected.
        let partial: PidParams = serde_json::from_str(r#"{"kp": 5.0}"#).unwrap();
        assert_eq!(partial.kp, 5.0);
        assert_eq!(partial.ki, PidParams::default().ki);
        assert!(serde_json::from_str::<PidParams>(r#"{"kpp": 5.0}"#).is_err());
    }

    fn toml_like(p: &PidParams) -> String {
        serde_json::to_string(p).unwrap()
    }
}
