//! The first structural mode of the manipulator (optional; off by default).
//!
//! **Source.** Thesis 2.2.1 and Appendix A: "the lowest resonant frequency of the manipulator
//! structure is anywhere from 5 Hz to 9 Hz, depending on the payload", found "by a separate
//! finite element analysis"; 3.1 models the arm as rigid. The default here is 7 Hz (the
//! middle of that range) with 2 % of critical damping (welded and bolted steel structures:
//! 1-3 %; the thesis gives no damping). Nothing else about the mode is printed, so its shape
//! is chosen as below and documented as a choice.
//!
//! **Model.** One modal coordinate `u` (m): the payload translates by `u·n` relative to the
//! rigid-body position the joints give it, `n` a unit direction fixed in the base frame
//! (default base z: the boom bending under the payload, which is also the wing's normal in
//! the contact experiments). The structure is massless and its compliance lumped between
//! link 6 and the payload, so the payload's mass `m_p` is the modal mass; the modal
//! stiffness and damping follow from the mode's frequency `f` and damping ratio `ζ` with the
//! arm held rigid (joints locked, as a finite-element model of the structure is analysed):
//!
//! ```text
//! k = m_p (2π f)²,   c = 2 ζ √(k m_p)
//! ```
//!
//! With the joint servos holding the arm, or with the payload pressed on an environment, the
//! modes of the closed loop differ from `f` (in contact the arm itself swings on `k`); that
//! is what `heavylift tune admittance` predicts and the `admittance-stability` experiment
//! measures. Encoders do not see `u` (they measure joint angles), the payload force sensor
//! does (it reads the force the payload exerts through the structure), and the environment
//! does (contact acts on the displaced payload). `u` is measured from the static deflection
//! under the apparent gravity at the plant's construction (the spring is preloaded by the
//! payload's weight), so a plant at rest starts at `u = 0`; a change of apparent gravity (a
//! ship's heave) excites the mode.
//!
//! **Coupling (exact for the linear mode).** With the payload merged into link 6 (the rigid
//! gripper), the generalized coordinates are `(q, u)`; the payload's kinetic energy adds
//! `m_p u̇ bᵀq̇ + ½ m_p u̇²` with `b = J_cᵀ n` (`J_c` the linear Jacobian of the payload's
//! centre of mass, base frame), its potential `−m_p g·n u`, the spring `½ k u²`. The
//! equations of motion are
//!
//! ```text
//! [ M      m_p b ] [q̈]   [ f                                      ]
//! [ m_p bᵀ  m_p  ] [ü] = [ f_u = n·(F_c + m_p g) − n·m_p g₀ − k u − c u̇ ]
//! ```
//!
//! (`F_c` the contact force on the payload, `g` the apparent gravity, `g₀` the one at
//! construction). Eliminating `ü = f_u/m_p − bᵀq̈` leaves the arm's equation with the Schur
//! complement `(M − m_p b bᵀ) q̈ = f − b f_u`: the plant factors this matrix instead of `M`,
//! so its implicit joint friction sees the mode too, and integrates `u` with the arm's
//! semi-implicit Euler step. Neglected (linearised mode): the velocity products `u̇·q̇` of
//! the coupling, the payload's centripetal acceleration along `n`, and the change of the
//! payload's moment arms by `u` (mm against metres). The stiff contact acts explicitly on
//! `u` (stable for `ω·dt < 2`; the wing's 5.4e6 N/m on the 156 kg payload gives ω·dt ≈ 0.05 at
//! the 0.25 ms contact step).
//!
//! Only with the rigid gripper: the compliant gripper already puts the payload on its own
//! spring (Table 15), and a mode in series with it would need a second body.
//!
//! Written by hand (a one-coordinate extension of the plant's own dynamics; no crate offers
//! it). Allocation-free after construction.

use heavylift_model::{Data, Model};
use nalgebra::{DMatrix, DVector, Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::ConfigError;

/// Parameters of the structural mode. `Default`: off, 7 Hz, 2 %, along base z.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlexibleModeParams {
    /// Model the mode at all. Default false (the rigid arm of 3.1: every existing result).
    pub enabled: bool,
    /// Natural frequency with the arm held rigid, Hz. Range [0.5, 100]. Default 7 (the middle
    /// of the 5-9 Hz of 2.2.1 and Appendix A; 9 Hz light payload, 5 Hz heavy).
    pub frequency_hz: f64,
    /// Damping ratio. Range [0, 1]. Default 0.02 (steel structures, 1-3 %; thesis silent).
    pub damping_ratio: f64,
    /// Direction of the payload's modal displacement, base frame (normalised; must not be
    /// zero). Default (0, 0, 1): vertical.
    pub direction_base: [f64; 3],
}

impl Default for FlexibleModeParams {
    fn default() -> Self {
        Self {
            enabled: false,
            frequency_hz: 7.0,
            damping_ratio: 0.02,
            direction_base: [0.0, 0.0, 1.0],
        }
    }
}

impl FlexibleModeParams {
    /// Checks every field (also when disabled, so a bad file fails at once).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad =
            |name: &'static str, reason: String| ConfigError::InvalidParameter { name, reason };
        if !(self.frequency_hz.is_finite() && (0.5..=100.0).contains(&self.frequency_hz)) {
            return Err(bad(
                "flexible_mode.frequency_hz",
                format!("must be in [0.5, 100] Hz, got {}", self.frequency_hz),
            ));
        }
        if !(self.damping_ratio.is_finite() && (0.0..=1.0).contains(&self.damping_ratio)) {
            return Err(bad(
                "flexible_mode.damping_ratio",
                format!("must be in [0, 1], got {}", self.damping_ratio),
            ));
        }
        let d = Vector3::from(self.direction_base);
        if !(d.iter().all(|v| v.is_finite()) && d.norm() > 1e-9) {
            return Err(bad(
                "flexible_mode.direction_base",
                "must be a finite, non-zero vector".into(),
            ));
        }
        Ok(())
    }

    /// Modal stiffness `m (2πf)²`, N/m, for a modal mass `mass_kg`.
    pub fn stiffness(&self, mass_kg: f64) -> f64 {
        let w = 2.0 * std::f64::consts::PI * self.frequency_hz;
        mass_kg * w * w
    }

    /// Modal damping `2ζ√(k m)`, N·s/m, for a modal mass `mass_kg`.
    pub fn damping(&self, mass_kg: f64) -> f64 {
        2.0 * self.damping_ratio * (self.stiffness(mass_kg) * mass_kg).sqrt()
    }
}

/// The mode's state and per-step scratch (see the module documentation).
#[derive(Clone, Debug)]
pub struct FlexibleMode {
    direction: Vector3<f64>,
    mass: f64,
    stiffness: f64,
    damping: f64,
    /// `n·m_p g₀`: the payload weight along `n` the preloaded structure carries at `u = 0`, N.
    preload: f64,
    u: f64,
    ud: f64,
    /// `b = J_cᵀ n` of the step, one entry per joint.
    b: DVector<f64>,
    /// `f_u` of the step, N.
    force: f64,
}

impl FlexibleMode {
    /// The mode of `model`'s payload (its mass is the modal mass) for the apparent gravity
    /// `gravity0_base` at construction. Refuses a massless payload.
    pub fn new(
        model: &Model,
        params: &FlexibleModeParams,
        gravity0_base: &Vector3<f64>,
    ) -> Result<Self, ConfigError> {
        params.validate()?;
        let mass = model.payload.mass;
        if !(mass.is_finite() && mass > 0.0) {
            return Err(ConfigError::InvalidParameter {
                name: "flexible_mode",
                reason: format!(
                    "the payload is the mode's modal mass: the robot's payload mass must be > 0, got {mass}"
                ),
            });
        }
        let direction = Vector3::from(params.direction_base).normalize();
        Ok(Self {
            direction,
            mass,
            stiffness: params.stiffness(mass),
            damping: params.damping(mass),
            preload: mass * direction.dot(gravity0_base),
            u: 0.0,
            ud: 0.0,
            b: DVector::zeros(model.dof()),
            force: 0.0,
        })
    }

    /// Modal displacement `u`, m, and velocity, m/s.
    pub fn state(&self) -> (f64, f64) {
        (self.u, self.ud)
    }

    /// Sets the modal state (e.g. to start a free vibration). Non-finite values are refused
    /// (`false`).
    pub fn set_state(&mut self, u: f64, ud: f64) -> bool {
        if !(u.is_finite() && ud.is_finite()) {
            return false;
        }
        self.u = u;
        self.ud = ud;
        true
    }

    /// The payload's displacement `u·n`, base frame, m.
    pub fn displacement_base(&self) -> Vector3<f64> {
        self.direction * self.u
    }

    /// The payload's extra velocity `u̇·n`, base frame, m/s.
    pub fn velocity_base(&self) -> Vector3<f64> {
        self.direction * self.ud
    }

    /// Modal stiffness, N/m, and damping, N·s/m.
    pub fn stiffness_damping(&self) -> (f64, f64) {
        (self.stiffness, self.damping)
    }

    /// Elastic force the structure carries beyond the preload, `k u + c u̇`, N (along `n`).
    pub fn elastic_force(&self) -> f64 {
        self.stiffness * self.u + self.damping * self.ud
    }

    /// Stage 4 of the plant step: with the kinematics of the step in `data` (frames and the
    /// base Jacobian at the endpoint), the contact force on the payload and the apparent
    /// gravity (base frame), turns `mass` (the arm's `M`, payload merged) into the Schur
    /// complement `M − m_p b bᵀ` and `force` (the arm's generalized force) into `f − b f_u`.
    pub fn couple(
        &mut self,
        model: &Model,
        data: &Data,
        contact_force_base: &Vector3<f64>,
        gravity_base: &Vector3<f64>,
        mass: &mut DMatrix<f64>,
        force: &mut DVector<f64>,
    ) {
        let n = model.dof();
        let last = data.frames[n];
        let com = last * Point3::from(model.payload.com);
        let r = com.coords - data.endpoint.translation.vector;
        let rn = r.cross(&self.direction);
        let j = &data.jacobian_base;
        for c in 0..n {
            let mut s = 0.0;
            for k in 0..3 {
                s += self.direction[k] * j[(k, c)] + rn[k] * j[(k + 3, c)];
            }
            self.b[c] = s;
        }
        self.force = self
            .direction
            .dot(&(contact_force_base + gravity_base * self.mass))
            - self.preload
            - self.stiffness * self.u
            - self.damping * self.ud;
        for r_ in 0..n {
            for c in 0..n {
                mass[(r_, c)] -= self.mass * self.b[r_] * self.b[c];
            }
            force[r_] -= self.b[r_] * self.force;
        }
    }

    /// Stage 6: integrates `u` with the arm's final accelerations `qdd` of the step
    /// (semi-implicit Euler, as the arm).
    pub fn integrate(&mut self, qdd: &DVector<f64>, dt: f64) {
        let udd = self.force / self.mass - self.b.dot(qdd);
        self.ud += dt * udd;
        self.u += dt * self.ud;
    }

    /// Kinetic and elastic energy the mode adds to the arm's, J, at the joint velocities `qd`
    /// (with `b` of the last step): `m_p u̇ bᵀq̇ + ½ m_p u̇² + ½ k u² + n·m_p g₀ u − n·m_p g u`.
    pub fn energy(&self, qd: &DVector<f64>, gravity_base: &Vector3<f64>) -> f64 {
        let m = self.mass;
        m * self.ud * self.b.dot(qd)
            + 0.5 * m * self.ud * self.ud
            + 0.5 * self.stiffness * self.u * self.u
            + (self.preload - m * self.direction.dot(gravity_base)) * self.u
    }

    /// `u` and `u̇` are finite.
    pub fn is_finite(&self) -> bool {
        self.u.is_finite() && self.ud.is_finite()
    }
}
