//! Friedland-Park adaptive friction observer and compensator (thesis 2.2.3.2, eq. 2.8-2.12;
//! variants of 4.2.3 and 4.4.2; gains of Tables 14 and 7).
//!
//! ## The algorithm and its sign convention
//! The joint model is (2.8) `I q̈ = τ_app + τ_fric` with `τ_fric = −a·sgn(q̇)` (friction
//! opposes motion, `a ≥ 0` its magnitude) and `τ_app = τ_PID + τ_fc` (2.9; gravity and its
//! compensation cancel). Friedland and Park's observer (IEEE TAC 37(10), 1992) for
//! `J v̇ = u − a·sgn(v)` is
//!
//! ```text
//! â = z − J·k·|v|^μ                                  (2.11)
//! ż = k·μ·|v|^(μ−1)·[u − â·sgn(v)]·sgn(v)            (2.12)
//! ```
//!
//! which gives `d(a − â)/dt = −k·μ·|v|^(μ−1)·(a − â)`: the error decays at the rate
//! `kμ|v|^(μ−1)` (1/s), independent of `J`, whenever the joint moves. Putting `J` in (2.11)
//! and not in (2.12) is exactly what the thesis writes ("z − J k|q̇|^μ"), so the formula is
//! kept as printed; `J` is the *effective* inertia of the joint, which varies with the
//! configuration and is therefore an input of every [`FrictionObserver::update`].
//!
//! The bracket of (2.12) is "applied torque less the estimated friction term", `u − â·sgn(v)`.
//! The thesis writes `τ_app − τ_fc` and notes it equals `τ_PID`; that holds for the standard
//! law without shaping (`τ_fc = â·sgn(q̇)`). This implementation uses the exact form
//! `τ_PID + τ_fc,applied − â·sgn(q̇)` so that the estimate still converges to the true
//! friction when the applied compensation differs from `â·sgn(q̇)` (composite law, gain < 1,
//! saturation, low pass): the *estimate* is what the fitter records; the shaping only acts on
//! what is applied.
//!
//! ## Discrete implementation
//! The state is the estimate `â` itself (per velocity sign for the two-sided form). Each
//! sample applies `Δâ = Δz − J_n·k·(|v_n|^μ − |v_{n−1}|^μ)`, which is (2.11) differenced;
//! it equals the `z` form exactly when `J` is constant and, when `J` changes with the
//! configuration, avoids the artificial jump `−ΔJ·k|v|^μ` the `z` form would produce.
//! The Euler step of (2.12) is limited to `dt·kμ|v|^(μ−1) ≤ 1` (dead-beat at most), which
//! keeps the discrete observer stable at high speed; for μ < 1, `|v|^(μ−1)` is evaluated at
//! `max(|v|, velocity_floor_rad_s)` so it stays finite near `v = 0`.
//!
//! ## Variants
//! * [`CompensationLaw::Standard`] (2.10)/(4.1): `τ_fc = â·sgn(q̇)`.
//! * [`CompensationLaw::Composite`] (4.4): `τ_fc = â·sat(s/Φ)`, `s = q̇ + λ(q_des − q)`:
//!   compensation at zero velocity in the direction of the joint error.
//! * `two_sided` (4.4.2, "discontinuous"): two estimates `â⁺`, `â⁻`, one per velocity sign;
//!   only the one of the current sign adapts, the other keeps its value, so an asymmetric
//!   friction does not drag one estimate across the discontinuity at `q̇ = 0`. The applied
//!   compensation uses `â⁺` for a positive direction (`sgn q̇`, or `sat(s/Φ) ≥ 0`) and `â⁻`
//!   otherwise.
//! * [`OutputShaping`]: gain, saturation and first-order low pass on the applied torque.
//! * Freeze ([`FrictionObserver::set_frozen`], insertion mode 2.3.2): the estimates stop
//!   changing (exactly), the compensation keeps using them; unfreezing is bumpless.

use serde::{Deserialize, Serialize};

use crate::util::{check_opt_pos, check_pos, dt_ok, lowpass_alpha, sat, sgn};
use crate::ParamError;

/// How the friction estimate becomes a compensation torque.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "type")]
pub enum CompensationLaw {
    /// `τ_fc = â·sgn(q̇)` (2.10), the "standard" Friedland-Park law.
    Standard,
    /// `τ_fc = â·sat(s/Φ)`, `s = q̇ + λ(q_des − q)` (4.3)-(4.4). `Φ/λ` is the joint error that
    /// yields the full compensation at zero velocity.
    Composite {
        /// λ, 1/s. Range > 0. Thesis: "sufficiently small"; value not given.
        lambda_per_s: f64,
        /// Φ, rad/s (m/s for a prismatic joint). Range > 0. Value not given.
        phi_rad_s: f64,
    },
}

impl CompensationLaw {
    /// The composite law with the plausible defaults used here (thesis silent): λ = 1 1/s,
    /// Φ = 0.005 rad/s, i.e. the full compensation from a 5 mrad error at rest, and less
    /// than 0.5 % of the velocity term's effect while moving at 0.1 rad/s with 0.5 mrad
    /// tracking error.
    pub const COMPOSITE_DEFAULT: CompensationLaw = CompensationLaw::Composite {
        lambda_per_s: 1.0,
        phi_rad_s: 0.005,
    };
}

/// Shaping of the applied compensation torque (2.2.3.2: "a saturation function, low pass
/// filter, or a gain … may be useful to reduce effects such as chatter").
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OutputShaping {
    /// Gain on the compensation. Range [0, 10]. Default 1 (no shaping).
    pub gain: f64,
    /// Saturation of |τ_fc|, N·m. Range > 0. Default `None` (no saturation).
    pub limit_nm: Option<f64>,
    /// Cut-off of a first-order low pass on τ_fc, Hz. Range > 0. Default `None` (no filter).
    pub lowpass_hz: Option<f64>,
}

impl Default for OutputShaping {
    fn default() -> Self {
        Self {
            gain: 1.0,
            limit_nm: None,
            lowpass_hz: None,
        }
    }
}

/// Parameters of one joint's observer. `Default` is joint 4 of Table 14 with the standard
/// law; see [`Self::HEAVY_LIFT`] and [`Self::ADEPT`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrictionObserverParams {
    /// Adaptive gain `k`, units s^(μ−2)·rad^(1−μ) (for μ = 2: 1/rad); the convergence rate
    /// is `kμ|q̇|^(μ−1)` (1/s). Range > 0. Default 80 (Table 14, joint 4).
    pub k: f64,
    /// Exponent `μ`. Range (0, 10]. Default 2 (Table 14).
    pub mu: f64,
    /// Compensation law. Default [`CompensationLaw::Standard`] (2.10).
    pub law: CompensationLaw,
    /// Two estimators switched on the sign of q̇ (4.4.2). Default false.
    pub two_sided: bool,
    /// Shaping of the applied torque. Default: none.
    pub shaping: OutputShaping,
    /// Floor on |q̇| when evaluating `|q̇|^(μ−1)` for μ < 1, rad/s. Range > 0. Default 1e-3.
    pub velocity_floor_rad_s: f64,
    /// Optional bound on |â|, N·m (a safety net if a disturbance the observer cannot tell
    /// from friction, e.g. contact, persists). Range > 0. Default `None` (thesis has none).
    pub estimate_limit_nm: Option<f64>,
    /// The estimates `[â⁺, â⁻]` the observer starts from, N·m: when it is built and at every
    /// [`crate::Controller::activate`] (the one-sided form uses the first). Default `[0, 0]`:
    /// the thesis's observer learns from zero, with "learning transients at the beginning of
    /// motion" (3.2.1). A real controller can keep the estimates across power cycles: save
    /// them at shutdown ([`FrictionObserver::estimates`], or
    /// [`crate::Controller::observer_state`] for all joints) and start from them
    /// ([`crate::ControllerConfig::set_observer_initial_estimates`]). Range finite, ≥ 0, and
    /// within `estimate_limit_nm` if set.
    pub initial_estimate_nm: [f64; 2],
}

impl Default for FrictionObserverParams {
    fn default() -> Self {
        Self::HEAVY_LIFT[0]
    }
}

const fn fp(k: f64, mu: f64, law: CompensationLaw, two_sided: bool) -> FrictionObserverParams {
    FrictionObserverParams {
        k,
        mu,
        law,
        two_sided,
        shaping: OutputShaping {
            gain: 1.0,
            limit_nm: None,
            lowpass_hz: None,
        },
        velocity_floor_rad_s: 1e-3,
        estimate_limit_nm: None,
        initial_estimate_nm: [0.0; 2],
    }
}

impl FrictionObserverParams {
    /// Table 14: joints 4, 5, 6 of the heavy-lift manipulator (μ = 2; k = 80, 40, 100),
    /// standard law (2.10).
    pub const HEAVY_LIFT: [FrictionObserverParams; 3] = [
        fp(80.0, 2.0, CompensationLaw::Standard, false),
        fp(40.0, 2.0, CompensationLaw::Standard, false),
        fp(100.0, 2.0, CompensationLaw::Standard, false),
    ];

    /// Table 7: AdeptOne joints 1-4 (k = 1, 1, 50, 10; μ = 1.5, 1.5, 1.1, 1.5). Per 4.3.2
    /// joints 1-3 use the composite law and joint 4 the standard one; joints 1 and 3 use the
    /// two-sided form (4.4.2 / Appendix C: asymmetric friction, Tables 8 and 9). λ and Φ are
    /// not given: [`CompensationLaw::COMPOSITE_DEFAULT`].
    pub const ADEPT: [FrictionObserverParams; 4] = [
        fp(1.0, 1.5, CompensationLaw::COMPOSITE_DEFAULT, true),
        fp(1.0, 1.5, CompensationLaw::COMPOSITE_DEFAULT, false),
        fp(50.0, 1.1, CompensationLaw::COMPOSITE_DEFAULT, true),
        fp(10.0, 1.5, CompensationLaw::Standard, false),
    ];

    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_pos("k", self.k)?;
        crate::util::check_range("mu", self.mu, f64::MIN_POSITIVE, 10.0)?;
        if let CompensationLaw::Composite {
            lambda_per_s,
            phi_rad_s,
        } = self.law
        {
            check_pos("law.lambda_per_s", lambda_per_s)?;
            check_pos("law.phi_rad_s", phi_rad_s)?;
        }
        crate::util::check_range("shaping.gain", self.shaping.gain, 0.0, 10.0)?;
        check_opt_pos("shaping.limit_nm", self.shaping.limit_nm)?;
        check_opt_pos("shaping.lowpass_hz", self.shaping.lowpass_hz)?;
        check_pos("velocity_floor_rad_s", self.velocity_floor_rad_s)?;
        check_opt_pos("estimate_limit_nm", self.estimate_limit_nm)?;
        for (i, a) in self.initial_estimate_nm.iter().enumerate() {
            let within = self.estimate_limit_nm.is_none_or(|l| *a <= l);
            if !(a.is_finite() && *a >= 0.0 && within) {
                return Err(ParamError::new(
                    format!("initial_estimate_nm[{i}]"),
                    format!("{a} must be finite, ≥ 0 and within estimate_limit_nm"),
                ));
            }
        }
        Ok(())
    }
}

/// Inputs of one observer step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrictionObserverInput {
    /// Measured joint velocity q̇, rad/s.
    pub qd: f64,
    /// Joint position error `q_des − q`, rad (used by the composite law only).
    pub position_error: f64,
    /// Applied torque other than the friction compensation and the gravity compensation,
    /// i.e. τ_PID of (2.9), N·m, for this sample.
    pub tau_other_nm: f64,
    /// Effective inertia of the joint in the current configuration, kg·m² (> 0).
    pub inertia: f64,
}

/// Output of one observer step (everything the recorder and the plots need).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrictionObserverOutput {
    /// Compensation torque to apply τ_fc (after shaping), N·m. 0 when `!valid`.
    pub torque_nm: f64,
    /// Compensation before shaping, N·m.
    pub raw_torque_nm: f64,
    /// Friction magnitude estimate for the current direction of motion (`â⁺` if q̇ ≥ 0,
    /// else `â⁻`; equal for the one-sided form), N·m. This is what the fitter records.
    pub estimate_nm: f64,
    /// Estimate for positive velocity â⁺, N·m.
    pub estimate_positive_nm: f64,
    /// Estimate for negative velocity â⁻, N·m.
    pub estimate_negative_nm: f64,
    /// The velocity used, rad/s (echoed for recording).
    pub qd: f64,
    /// The estimate adapted at this sample (moving and not frozen).
    pub adapting: bool,
    /// False when an input was not finite or the inertia not positive: torque 0, state
    /// unchanged.
    pub valid: bool,
}

/// One joint's Friedland-Park observer with its compensation law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrictionObserver {
    params: FrictionObserverParams,
    /// `[â⁺, â⁻]`; equal for the one-sided form.
    estimate: [f64; 2],
    /// `dt·ż` computed at the previous sample, applied at this one.
    pending: f64,
    /// Which side `pending` belongs to (0 = +, 1 = −).
    pending_side: usize,
    /// The previous sample's velocity and its `|q̇|^μ` (`None` after a reset or resume).
    qd_prev: Option<(f64, f64)>,
    frozen: bool,
    filtered: f64,
}

impl FrictionObserver {
    /// Builds an observer starting from `params.initial_estimate_nm` (default zero).
    pub fn new(params: FrictionObserverParams) -> Result<Self, ParamError> {
        params
            .validate()
            .map_err(|e| e.within("friction_observer"))?;
        let [ep, en] = params.initial_estimate_nm;
        Ok(Self {
            params,
            estimate: if params.two_sided { [ep, en] } else { [ep; 2] },
            pending: 0.0,
            pending_side: 0,
            qd_prev: None,
            frozen: false,
            filtered: 0.0,
        })
    }

    /// The parameters in use.
    pub fn params(&self) -> &FrictionObserverParams {
        &self.params
    }

    /// Changes the parameters live; the estimates are kept (so the compensation does not
    /// jump when only `k`, `μ` or the shaping change).
    pub fn set_params(&mut self, params: FrictionObserverParams) -> Result<(), ParamError> {
        params
            .validate()
            .map_err(|e| e.within("friction_observer"))?;
        if params.two_sided && !self.params.two_sided {
            self.estimate[1] = self.estimate[0];
        }
        self.params = params;
        Ok(())
    }

    /// Stops (`true`) or resumes (`false`) adaptation. While frozen the estimates do not
    /// change at all and the compensation keeps using them. Resuming is bumpless.
    pub fn set_frozen(&mut self, frozen: bool) {
        if frozen {
            self.pending = 0.0;
        } else if self.frozen {
            // Resume without applying a Δ(|v|^μ) term that has no matching adaptation step:
            // the first estimate after unfreezing equals the held one exactly.
            self.qd_prev = None;
        }
        self.frozen = frozen;
    }

    /// Whether adaptation is stopped.
    pub fn frozen(&self) -> bool {
        self.frozen
    }

    /// `[â⁺, â⁻]`, N·m.
    pub fn estimates(&self) -> [f64; 2] {
        self.estimate
    }

    /// Bumpless reset: sets the estimates (`[â⁺, â⁻]`, N·m; for the one-sided form the
    /// first is used; non-finite → 0), clears the pending adaptation, and sets the low-pass
    /// state to 0 (the compensation then rises smoothly if a low pass is configured).
    pub fn reset(&mut self, estimates: [f64; 2]) {
        let f = |x: f64| if x.is_finite() { x } else { 0.0 };
        self.estimate = if self.params.two_sided {
            [f(estimates[0]), f(estimates[1])]
        } else {
            [f(estimates[0]); 2]
        };
        if let Some(l) = self.params.estimate_limit_nm {
            self.estimate = self.estimate.map(|e| e.clamp(-l, l));
        }
        self.pending = 0.0;
        self.qd_prev = None;
        self.filtered = 0.0;
    }

    #[inline]
    fn side(v: f64) -> usize {
        usize::from(v < 0.0)
    }

    /// Index of the estimate that adapts for velocity `v`: its side for the two-sided form,
    /// always 0 for the one-sided form (entry 1 mirrors entry 0).
    #[inline]
    fn index(&self, v: f64) -> usize {
        if self.params.two_sided {
            Self::side(v)
        } else {
            0
        }
    }

    /// One observer step of period `dt` (s). Allocation-free, panic-free.
    pub fn update(&mut self, dt: f64, input: &FrictionObserverInput) -> FrictionObserverOutput {
        let p = self.params;
        let v = input.qd;
        if !(dt_ok(dt)
            && v.is_finite()
            && input.position_error.is_finite()
            && input.tau_other_nm.is_finite()
            && input.inertia.is_finite()
            && input.inertia > 0.0)
        {
            return FrictionObserverOutput {
                estimate_nm: self.estimate[0],
                estimate_positive_nm: self.estimate[0],
                estimate_negative_nm: self.estimate[1],
                qd: v,
                ..FrictionObserverOutput::default()
            };
        }
        let jk = input.inertia * p.k;
        // |v|^μ, kept for the next sample's Δ(|v|^μ).
        let pow_v = v.abs().powf(p.mu);

        // 1. Advance the estimate: Δâ = Δz − J·k·Δ(|v|^μ) (see the module doc).
        if !self.frozen {
            if let Some((v_prev, pow_prev)) = self.qd_prev {
                let (sp, sn) = (self.index(v_prev), self.index(v));
                if sp != sn {
                    // Two-sided, sign change: the previous side's |v|^μ went to 0, the new
                    // side's rose from 0.
                    self.estimate[sp] += jk * pow_prev;
                    self.estimate[sn] -= jk * pow_v;
                } else {
                    self.estimate[sn] -= jk * (pow_v - pow_prev);
                }
            }
            self.estimate[self.pending_side] += self.pending;
            if !p.two_sided {
                self.estimate[1] = self.estimate[0];
            }
            if let Some(l) = p.estimate_limit_nm {
                self.estimate = self.estimate.map(|e| e.clamp(-l, l));
            }
        }
        self.pending = 0.0;
        self.qd_prev = Some((v, pow_v));

        // 2. Compensation from the current estimates.
        let raw = match p.law {
            CompensationLaw::Standard => {
                let s = sgn(v);
                s * self.estimate[Self::side(v)]
            }
            CompensationLaw::Composite {
                lambda_per_s,
                phi_rad_s,
            } => {
                let s = v + lambda_per_s * input.position_error;
                let w = sat(s / phi_rad_s);
                w * self.estimate[usize::from(w < 0.0)]
            }
        };
        let mut tau = p.shaping.gain * raw;
        if let Some(l) = p.shaping.limit_nm {
            tau = tau.clamp(-l, l);
        }
        if let Some(hz) = p.shaping.lowpass_hz {
            self.filtered += lowpass_alpha(hz, dt) * (tau - self.filtered);
            tau = self.filtered;
        } else {
            self.filtered = tau;
        }

        // 3. Adaptation (2.12) with the exact bracket u − â·sgn(v), applied next sample.
        let adapting = !self.frozen && v != 0.0;
        if adapting {
            let s = sgn(v);
            let side = Self::side(v);
            let speed = if p.mu < 1.0 {
                v.abs().max(p.velocity_floor_rad_s)
            } else {
                v.abs()
            };
            // `speed^(μ−1)`; μ = 2 (Table 14) needs no power (x¹ is x exactly).
            let power = if p.mu == 2.0 {
                speed
            } else {
                speed.powf(p.mu - 1.0)
            };
            let rate = p.k * p.mu * power;
            let gain = (dt * rate).min(1.0);
            let bracket = input.tau_other_nm + tau - self.estimate[side] * s;
            let step = gain * s * bracket;
            if step.is_finite() {
                self.pending = step;
                self.pending_side = self.index(v);
            }
        }

        let [ep, en] = self.estimate;
        FrictionObserverOutput {
            torque_nm: tau,
            raw_torque_nm: raw,
            estimate_nm: if v < 0.0 { en } else { ep },
            estimate_positive_nm: ep,
            estimate_negative_nm: en,
            qd: v,
            adapting,
            valid: true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pid::{Pid, PidInput, PidParams};

    const DT: f64 = 1e-3;

    /// A single joint `I q̈ = τ + τ_fric` with Coulomb friction of magnitude `fc_pos` when
    /// moving forward and `fc_neg` backward, sticking when the friction would reverse the
    /// motion within a step (static = kinetic level). Semi-implicit Euler.
    struct Joint {
        q: f64,
        qd: f64,
        inertia: f64,
        fc_pos: f64,
        fc_neg: f64,
    }

    impl Joint {
        fn friction(&self, tau: f64) -> f64 {
            if self.qd > 0.0 {
                -self.fc_pos
            } else if self.qd < 0.0 {
                self.fc_neg
            } else if tau > self.fc_pos {
                -self.fc_pos
            } else if tau < -self.fc_neg {
                self.fc_neg
            } else {
                -tau // stuck
            }
        }
        fn step(&mut self, dt: f64, tau: f64) {
            let f = self.friction(tau);
            let qd_new = self.qd + dt * (tau + f) / self.inertia;
            self.qd = if self.qd != 0.0 && qd_new * self.qd < 0.0 {
                0.0
            } else {
                qd_new
            };
            self.q += dt * self.qd;
        }
        fn true_friction(&self) -> f64 {
            if self.qd < 0.0 {
                self.fc_neg
            } else {
                self.fc_pos
            }
        }
    }

    /// Joint 6 of the light payload: Table 11 gains; the inertia at which they give
    /// ζ = 0.707 (≈ 62.9 kg·m²); Coulomb friction ≈ α2/C of Table 24 (350/8.85 ≈ 40 N·m).
    fn joint6(fc_pos: f64, fc_neg: f64) -> (Joint, Pid) {
        let p = PidParams::LIGHT_PAYLOAD[5];
        let inertia = p.knd * p.knd / (2.0 * p.kp);
        (
            Joint {
                q: 0.0,
                qd: 0.0,
                inertia,
                fc_pos,
                fc_neg,
            },
            Pid::new(p).unwrap(),
        )
    }

    /// Runs PID + observer on the joint for `t_end` s following `reference(t) -> (q, qd)`,
    /// calling `check(t, joint, output)` after every step.
    fn run(
        joint: &mut Joint,
        pid: &mut Pid,
        obs: &mut FrictionObserver,
        t_end: f64,
        reference: impl Fn(f64) -> (f64, f64),
        mut check: impl FnMut(f64, &Joint, &FrictionObserverOutput),
    ) {
        let n = (t_end / DT).round() as usize;
        for i in 0..n {
            let t = i as f64 * DT;
            let (q_des, qd_des) = reference(t);
            let pid_out = pid.update(
                DT,
                &PidInput {
                    q_des,
                    qd_des,
                    q: joint.q,
                    qd: joint.qd,
                },
            );
            let out = obs.update(
                DT,
                &FrictionObserverInput {
                    qd: joint.qd,
                    position_error: q_des - joint.q,
                    tau_other_nm: pid_out.torque,
                    inertia: joint.inertia,
                },
            );
            assert!(out.valid);
            joint.step(DT, pid_out.torque + out.torque_nm);
            check(t + DT, joint, &out);
        }
    }

    fn ramp(t: f64) -> (f64, f64) {
        // Accelerate to 0.2 rad/s over 0.5 s, then constant velocity.
        let v = 0.2;
        if t < 0.5 {
            (0.5 * v / 0.5 * t * t, v * t / 0.5)
        } else {
            (0.5 * v * 0.5 + v * (t - 0.5), v)
        }
    }

    fn sine(t: f64) -> (f64, f64) {
        let w = 2.0 * core::f64::consts::PI * 0.25;
        (0.3 * (w * t).sin(), 0.3 * w * (w * t).cos())
    }

    #[test]
    fn converges_to_coulomb_friction_at_constant_velocity() {
        let (mut j, mut pid) = joint6(40.0, 40.0);
        let mut obs = FrictionObserver::new(FrictionObserverParams::HEAVY_LIFT[2]).unwrap();
        let mut worst: f64 = 0.0;
        run(&mut j, &mut pid, &mut obs, 3.0, ramp, |t, j, o| {
            if t > 1.0 {
                worst = worst.max((o.estimate_nm - j.true_friction()).abs() / 40.0);
                // The compensation opposes the friction: same sign as the motion.
                assert!(o.torque_nm > 0.0);
            }
        });
        eprintln!("constant velocity: worst relative estimate error {worst:.5}");
        assert!(worst < 0.02, "relative error {worst}");
    }

    #[test]
    fn converges_while_moving_on_a_sinusoid() {
        for (k, law) in [
            (0usize, CompensationLaw::Standard),
            (1usize, CompensationLaw::COMPOSITE_DEFAULT),
        ] {
            let (mut j, mut pid) = joint6(40.0, 40.0);
            let params = FrictionObserverParams {
                law,
                ..FrictionObserverParams::HEAVY_LIFT[2]
            };
            let mut obs = FrictionObserver::new(params).unwrap();
            let mut worst: f64 = 0.0;
            let mut samples = 0;
            run(&mut j, &mut pid, &mut obs, 12.0, sine, |t, j, o| {
                if t > 4.0 && j.qd.abs() > 0.1 {
                    samples += 1;
                    worst = worst.max((o.estimate_nm - j.true_friction()).abs() / 40.0);
                }
            });
            eprintln!("sinusoid law {k}: worst relative error {worst:.5} over {samples} samples");
            assert!(samples > 3000, "law {k}: {samples}");
            assert!(worst < 0.02, "law {k}: relative error {worst}");
        }
    }

    #[test]
    fn two_sided_observer_learns_asymmetric_friction() {
        let run_case = |two_sided: bool| {
            let (mut j, mut pid) = joint6(40.0, 25.0);
            let params = FrictionObserverParams {
                two_sided,
                ..FrictionObserverParams::HEAVY_LIFT[2]
            };
            let mut obs = FrictionObserver::new(params).unwrap();
            let mut worst: f64 = 0.0;
            run(&mut j, &mut pid, &mut obs, 12.0, sine, |t, j, o| {
                if t > 4.0 && j.qd.abs() > 0.1 {
                    let truth = j.true_friction();
                    worst = worst.max((o.estimate_nm - truth).abs() / truth);
                }
            });
            (worst, obs.estimates())
        };
        let (worst2, est) = run_case(true);
        eprintln!("two-sided: worst {worst2:.5}, estimates {est:?}");
        assert!(worst2 < 0.02, "two-sided error {worst2}");
        assert!(
            (est[0] - 40.0).abs() < 0.8 && (est[1] - 25.0).abs() < 0.5,
            "{est:?}"
        );
        // The one-sided estimate must cross from 40 to 25 after every reversal.
        let (worst1, _) = run_case(false);
        eprintln!("one-sided on asymmetric friction: worst {worst1:.4}");
        assert!(worst1 > 0.1, "one-sided error {worst1}");
    }

    #[test]
    fn shaping_does_not_bias_the_estimate() {
        // With the applied compensation halved the estimate still converges to the true
        // friction (exact bracket u − â·sgn(q̇)); the applied torque is half of it.
        let (mut j, mut pid) = joint6(40.0, 40.0);
        let params = FrictionObserverParams {
            shaping: OutputShaping {
                gain: 0.5,
                limit_nm: Some(100.0),
                lowpass_hz: Some(20.0),
            },
            ..FrictionObserverParams::HEAVY_LIFT[2]
        };
        let mut obs = FrictionObserver::new(params).unwrap();
        let mut last = FrictionObserverOutput::default();
        run(&mut j, &mut pid, &mut obs, 3.0, ramp, |_, _, o| last = *o);
        assert!(
            (last.estimate_nm - 40.0).abs() < 0.8,
            "{}",
            last.estimate_nm
        );
        assert!((last.torque_nm - 0.5 * last.estimate_nm).abs() < 0.1);
    }

    #[test]
    fn output_saturation_and_lowpass() {
        let params = FrictionObserverParams {
            shaping: OutputShaping {
                gain: 1.0,
                limit_nm: Some(10.0),
                lowpass_hz: Some(5.0),
            },
            ..FrictionObserverParams::HEAVY_LIFT[0]
        };
        let mut obs = FrictionObserver::new(params).unwrap();
        obs.reset([30.0, 30.0]);
        obs.set_frozen(true);
        let inp = FrictionObserverInput {
            qd: 0.1,
            position_error: 0.0,
            tau_other_nm: 0.0,
            inertia: 10.0,
        };
        // Step of the (saturated) target 10 N·m through a 5 Hz first-order low pass:
        // after one time constant 1/(2π·5) s the output is 10·(1 − 1/e).
        let tau_c = 1.0 / (2.0 * core::f64::consts::PI * 5.0);
        let n = (tau_c / DT).round() as usize;
        let mut out = FrictionObserverOutput::default();
        for _ in 0..n {
            out = obs.update(DT, &inp);
        }
        let expect = 10.0 * (1.0 - (-(n as f64) * DT / tau_c).exp());
        assert!(
            (out.torque_nm - expect).abs() < 1e-9,
            "{} {}",
            out.torque_nm,
            expect
        );
        assert_eq!(out.raw_torque_nm, 30.0);
    }

    #[test]
    fn frozen_estimate_does_not_change_and_unfreezing_is_bumpless() {
        let (mut j, mut pid) = joint6(40.0, 40.0);
        let mut obs = FrictionObserver::new(FrictionObserverParams::HEAVY_LIFT[2]).unwrap();
        run(&mut j, &mut pid, &mut obs, 6.0, sine, |_, _, _| {});
        obs.set_frozen(true);
        let held = obs.estimates();
        // Keep moving, with a different friction and a varying inertia: nothing adapts.
        j.fc_pos = 60.0;
        j.fc_neg = 60.0;
        run(&mut j, &mut pid, &mut obs, 4.0, sine, |_, _, o| {
            assert_eq!(o.estimate_positive_nm, held[0]);
            assert_eq!(o.estimate_negative_nm, held[1]);
            assert!(!o.adapting);
            // `o.qd` is the velocity the observer saw.
            assert_eq!(o.torque_nm, held[0] * sgn(o.qd));
        });
        assert_eq!(obs.estimates(), held);
        obs.set_frozen(false);
        let mut first = None;
        run(&mut j, &mut pid, &mut obs, 0.002, sine, |_, _, o| {
            first.get_or_insert(o.estimate_nm);
        });
        assert_eq!(first.unwrap(), held[0]);
        // …and it then adapts toward the new friction level.
        run(&mut j, &mut pid, &mut obs, 4.0, sine, |_, _, _| {});
        assert!(
            (obs.estimates()[0] - 60.0).abs() < 1.2,
            "{:?}",
            obs.estimates()
        );
    }

    #[test]
    fn inertia_changes_do_not_make_the_estimate_jump() {
        let mut obs = FrictionObserver::new(FrictionObserverParams::HEAVY_LIFT[2]).unwrap();
        obs.reset([40.0, 40.0]);
        let mut inp = FrictionObserverInput {
            qd: 0.5,
            position_error: 0.0,
            tau_other_nm: 0.0,
            inertia: 60.0,
        };
        // Bracket u − â·sgn(v) = 0 + 40 − 40 = 0 → no adaptation; an inertia step must not
        // move the estimate either (the z form would jump by −ΔJ·k·v² = −20·100·0.25).
        obs.update(DT, &inp);
        inp.inertia = 80.0;
        let o = obs.update(DT, &inp);
        assert!((o.estimate_nm - 40.0).abs() < 1e-9, "{}", o.estimate_nm);
    }

    #[test]
    fn composite_law_compensates_at_rest_in_the_error_direction() {
        let mut obs = FrictionObserver::new(FrictionObserverParams {
            law: CompensationLaw::COMPOSITE_DEFAULT,
            two_sided: true,
            ..FrictionObserverParams::HEAVY_LIFT[0]
        })
        .unwrap();
        obs.reset([30.0, 20.0]);
        let at = |e: f64, obs: &mut FrictionObserver| {
            obs.update(
                DT,
                &FrictionObserverInput {
                    qd: 0.0,
                    position_error: e,
                    tau_other_nm: 0.0,
                    inertia: 10.0,
                },
            )
            .torque_nm
        };
        // Full compensation beyond Φ/λ = 5 mrad, linear inside, signed by the error, using
        // the estimate of the direction the joint is about to move in.
        assert_eq!(at(0.01, &mut obs), 30.0);
        assert_eq!(at(-0.01, &mut obs), -20.0);
        assert!((at(0.0025, &mut obs) - 15.0).abs() < 1e-12);
        assert_eq!(at(0.0, &mut obs), 0.0);
        // The standard law gives nothing at rest (the lag of Figure 50B).
        let mut std_obs = FrictionObserver::new(FrictionObserverParams::HEAVY_LIFT[0]).unwrap();
        std_obs.reset([30.0, 30.0]);
        assert_eq!(at(0.01, &mut std_obs), 0.0);
    }

    #[test]
    fn small_mu_is_guarded_at_zero_velocity() {
        let mut obs = FrictionObserver::new(FrictionObserverParams {
            mu: 0.5,
            ..FrictionObserverParams::HEAVY_LIFT[0]
        })
        .unwrap();
        for qd in [0.0, 1e-300, -1e-12, 1e-6, 0.0] {
            let o = obs.update(
                DT,
                &FrictionObserverInput {
                    qd,
                    position_error: 0.0,
                    tau_other_nm: 5.0,
                    inertia: 10.0,
                },
            );
            assert!(o.valid && o.torque_nm.is_finite() && o.estimate_nm.is_finite());
        }
        // The adaptation step is bounded by dt·rate ≤ 1 → |Δâ| ≤ |bracket| = 5.
        assert!(obs.estimates()[0].abs() <= 5.0 * 5.0);
    }

    #[test]
    fn estimate_limit_bounds_the_estimate() {
        let mut obs = FrictionObserver::new(FrictionObserverParams {
            estimate_limit_nm: Some(50.0),
            ..FrictionObserverParams::HEAVY_LIFT[2]
        })
        .unwrap();
        // A persistent unexplained disturbance (contact) drives â up; the limit holds it.
        for _ in 0..5000 {
            obs.update(
                DT,
                &FrictionObserverInput {
                    qd: 0.3,
                    position_error: 0.0,
                    tau_other_nm: 500.0,
                    inertia: 60.0,
                },
            );
        }
        assert_eq!(obs.estimates()[0], 50.0);
    }

    /// The joint-6 model with `friction` N·m of Coulomb friction on a 3 s ramp, the observer
    /// (`law`) starting from `initial`: the joint positions of every step, the time of the
    /// first motion, and the largest |â − true friction| while moving.
    fn ramp_from(friction: f64, law: CompensationLaw, initial: [f64; 2]) -> (Vec<f64>, f64, f64) {
        let (mut j, mut pid) = joint6(friction, friction);
        let mut obs = FrictionObserver::new(FrictionObserverParams {
            law,
            initial_estimate_nm: initial,
            ..FrictionObserverParams::HEAVY_LIFT[2]
        })
        .unwrap();
        assert_eq!(
            obs.estimates(),
            [initial[0]; 2],
            "one-sided: the first is used"
        );
        let (mut q, mut first_motion, mut est) = (Vec::new(), f64::NAN, 0.0_f64);
        run(&mut j, &mut pid, &mut obs, 3.0, ramp, |t, j, o| {
            q.push(j.q);
            if j.qd != 0.0 {
                if first_motion.is_nan() {
                    first_motion = t;
                }
                est = est.max((o.estimate_nm - j.true_friction()).abs());
            }
        });
        (q, first_motion, est)
    }

    #[test]
    fn a_saved_estimate_removes_the_learning_transient() {
        use CompensationLaw::Standard;
        // The friction's effect: the largest deviation from the frictionless joint's motion
        // under the same PID (which lags the ramp by itself).
        let (free, _, _) = ramp_from(0.0, Standard, [0.0, 0.0]);
        let deviation = |q: &[f64]| {
            q.iter()
                .zip(&free)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max)
        };
        let (q_zero, t_zero, est_zero) = ramp_from(40.0, Standard, [0.0, 0.0]);
        let (q_saved, t_saved, est_saved) = ramp_from(40.0, Standard, [40.0, 40.0]);
        let composite = CompensationLaw::COMPOSITE_DEFAULT;
        let (q_comp, t_comp, _) = ramp_from(40.0, composite, [40.0, 40.0]);
        let (dev_zero, dev_saved, dev_comp) =
            (deviation(&q_zero), deviation(&q_saved), deviation(&q_comp));
        eprintln!(
            "standard law from zero: breakaway at {t_zero:.3} s, deviation {dev_zero:.2e} rad, \
             estimate off by up to {est_zero:.1} N·m; from the saved 40 N·m: {t_saved:.3} s, \
             {dev_saved:.2e} rad, {est_saved:.2} N·m; composite law from the saved 40 N·m: \
             {t_comp:.3} s, {dev_comp:.2e} rad"
        );
        // From zero the estimate starts a whole friction level off.
        assert!(est_zero > 39.0);
        // The standard law applies â·sgn(0) = 0 at rest: the saved estimate does not help the
        // joint break away (same instant, the PID alone) ...
        assert_eq!(t_saved, t_zero);
        // ... but from then on the estimate is right and the friction's effect smaller.
        assert!(est_saved < 2.0, "estimate off by {est_saved}");
        assert!(dev_saved < dev_zero, "{dev_saved} vs {dev_zero}");
        // The composite law uses the saved estimate at rest too: earlier breakaway.
        assert!(t_comp < t_saved && dev_comp < dev_saved, "{dev_comp}");
    }

    #[test]
    fn initial_estimates_are_validated_and_two_sided_keeps_both() {
        let obs = FrictionObserver::new(FrictionObserverParams {
            initial_estimate_nm: [14.58, 6.01],
            ..FrictionObserverParams::ADEPT[2]
        })
        .unwrap();
        assert_eq!(obs.estimates(), [14.58, 6.01]);
        for (bad, limit) in [
            ([-1.0, 0.0], None),
            ([0.0, f64::NAN], None),
            ([f64::INFINITY, 0.0], None),
            ([0.0, 60.0], Some(50.0)),
        ] {
            let p = FrictionObserverParams {
                initial_estimate_nm: bad,
                estimate_limit_nm: limit,
                ..Default::default()
            };
            assert!(
                p.validate()
                    .unwrap_err()
                    .param
                    .starts_with("initial_estimate_nm"),
                "{bad:?}"
            );
            assert!(FrictionObserver::new(p).is_err());
        }
    }

    #[test]
    fn invalid_inputs_give_zero_torque_and_keep_state() {
        let mut obs = FrictionObserver::new(FrictionObserverParams::HEAVY_LIFT[1]).unwrap();
        obs.reset([12.0, 12.0]);
        let good = FrictionObserverInput {
            qd: 0.2,
            position_error: 0.0,
            tau_other_nm: 0.0,
            inertia: 30.0,
        };
        for bad in [
            FrictionObserverInput {
                qd: f64::NAN,
                ..good
            },
            FrictionObserverInput {
                inertia: 0.0,
                ..good
            },
            FrictionObserverInput {
                inertia: -1.0,
                ..good
            },
            FrictionObserverInput {
                tau_other_nm: f64::INFINITY,
                ..good
            },
            FrictionObserverInput {
                position_error: f64::NAN,
                ..good
            },
        ] {
            let o = obs.update(DT, &bad);
            assert!(!o.valid);
            assert_eq!(o.torque_nm, 0.0);
            assert_eq!(obs.estimates(), [12.0, 12.0]);
        }
        assert!(!obs.update(f64::NAN, &good).valid);
        assert!(obs.update(DT, &good).valid);
    }

    #[test]
    fn thesis_tables_validate() {
        for p in FrictionObserverParams::HEAVY_LIFT
            .iter()
            .chain(FrictionObserverParams::ADEPT.iter())
        {
            p.validate().unwrap();
        }
        assert_eq!(
            FrictionObserverParams::HEAVY_LIFT.map(|p| p.k),
            [80.0, 40.0, 100.0]
        );
        assert_eq!(
            FrictionObserverParams::ADEPT.map(|p| p.mu),
            [1.5, 1.5, 1.1, 1.5]
        );
        let bad = FrictionObserverParams {
            mu: 0.0,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().param, "mu");
        let bad = FrictionObserverParams {
            law: CompensationLaw::Composite {
                lambda_per_s: 1.0,
                phi_rad_s: 0.0,
            },
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().param, "law.phi_rad_s");
        let json = serde_json::to_string(&FrictionObserverParams::ADEPT[0]).unwrap();
        let back: FrictionObserverParams = serde_json::from_str(&json).unwrap();
        assert_eq!(back, FrictionObserverParams::ADEPT[0]);
    }
}
