//! Purely viscous two-sensor admittance law of insertion mode (thesis 2.3.1, eq. 2.15-2.18;
//! defaults of 3.3).
//!
//! Frames (stated once, used everywhere):
//! * **E**, the endpoint frame: the frame whose twist the endpoint Jacobian (2.13) maps to
//!   joint rates. The output twist is the velocity of E's origin and the angular velocity,
//!   both in E's axes.
//! * **I**, the user-handle sensor frame; **C**, the payload contact sensor frame. Each
//!   sensor reports its wrench in its own axes, torque about its own origin. Their mounting
//!   ([`SensorMount`]) gives the sensor origin in E and the rotation `R_E/S` (sensor axes →
//!   endpoint axes). The thesis assumes aligned axes; this implementation does not.
//!
//! For each sensor S the wrench is first rotated into E's axes, the per-axis admittances
//! are applied there, and the rigid-body velocity transfer (2.16)-(2.17) moves the result
//! from the sensor to the endpoint:
//!
//! ```text
//! F_E = R_E/S·F_S,   τ_E = R_E/S·τ_S
//! V_S = K_At ∘ F_E,  Ω_S = K_Ar ∘ τ_E               (∘ = per-axis product)
//! V_dE = V_S + Ω_S × r_E/S,   Ω_dE = Ω_S             (2.16), (2.17)
//! twist = k_U·(transfer of user sensor) + (transfer of contact sensor)     (2.15), (2.18)
//! ```
//!
//! `r_E/S` is the position of the endpoint relative to the sensor, in E (= −origin).
//!
//! **Why these choices (PEERS).** The law is written directly as a viscous admittance
//! (velocity per force), so a pure damper needs no stiffness and there is no mass/damping
//! ratio to explain. The law has no state, so the desired twist is zero the instant both
//! wrenches are zero (let-go stop). Speed limits scale the *whole* twist by one factor, so
//! the direction of motion is kept and nothing overshoots when a limit is reached. Live
//! parameter changes of a stateless viscous law cannot move the payload by a jump, only
//! change its velocity; they are still rate-limited (k_U by `user_gain_rate_per_s`, the
//! admittances by `admittance_rate_per_s` relative to their target) so that the velocity
//! itself changes smoothly.

use nalgebra::{Rotation3, Vector3};
use serde::{Deserialize, Serialize};

use crate::util::{
    check_nonneg, check_pos, check_vec_finite, check_vec_nonneg, check_vec_pos, dt_ok, slew,
};
#[cfg(test)]
use crate::wrench;
use crate::{ParamError, Twist, Wrench};

/// Where a force sensor sits relative to the endpoint frame E.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorMount {
    /// Sensor origin in the endpoint frame, m. Finite. Default (0, 0, 0).
    pub origin_in_endpoint_m: [f64; 3],
    /// Orientation of the sensor axes in the endpoint frame as roll, pitch, yaw (rad), i.e.
    /// `R_E/S = Rz(yaw)·Ry(pitch)·Rx(roll)`. Finite. Default (0, 0, 0) (aligned, as 2.3.1
    /// assumes).
    pub rpy_rad: [f64; 3],
}

impl SensorMount {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec_finite("origin_in_endpoint_m", &self.origin_in_endpoint_m)?;
        check_vec_finite("rpy_rad", &self.rpy_rad)?;
        Ok(())
    }

    /// `R_E/S`: maps sensor-frame vectors to endpoint-frame vectors.
    pub fn rotation_endpoint_sensor(&self) -> Rotation3<f64> {
        let [r, p, y] = self.rpy_rad;
        Rotation3::from_euler_angles(r, p, y)
    }

    /// `r_E/S`: position of the endpoint relative to the sensor origin, endpoint frame, m.
    pub fn endpoint_from_sensor_m(&self) -> Vector3<f64> {
        -Vector3::from(self.origin_in_endpoint_m)
    }
}

/// Parameters of the admittance law. Defaults are those of the 3.3 simulations.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdmittanceParams {
    /// Translational admittance `K_At` per endpoint axis (x, y, z), m/(s·N). Range ≥ 0.
    /// Default 7.0e-5 each (3.3; Appendix A: ≤ 7.2e-5 is stable against the wing).
    pub translational: [f64; 3],
    /// Rotational admittance `K_Ar` per endpoint axis, rad/(s·N·m). Range ≥ 0. Default
    /// 7.0e-5 each (3.3; Appendix A: ≤ 30e-5 is stable).
    pub rotational: [f64; 3],
    /// User amplification gain `k_U` (dimensionless). Range [0, 100]. Default 5 (3.3).
    pub user_gain: f64,
    /// A separate amplification of the handle *torque*, `k_U,r` (dimensionless), or `None`
    /// for `k_U` (the thesis's single gain, 2.15). Range [0, 100]. Default `None`. The handle
    /// torque's share of the twist is then `K_Ar·k_U,r·τ_user`: a person's torque is small
    /// against the payload's inertia and the contact torques (60 N·m at full scale turns the
    /// thesis's law 1.2°/s), and a larger `k_U,r` makes the turn quicker without touching the
    /// contact admittance `K_Ar`, whose stability bound is Appendix A's.
    pub user_torque_gain: Option<f64>,
    /// Mounting of the user-handle sensor I. Default: at the endpoint, aligned (3.3: "the
    /// user input … is a 6-axis force and torque in the coordinate frame of the endpoint").
    pub user_sensor: SensorMount,
    /// Mounting of the payload contact sensor C. Default: at the endpoint, aligned (3.3: the
    /// sensor "is placed at the endpoint of the robot (the end of link 6)").
    pub contact_sensor: SensorMount,
    /// Largest |linear speed| per endpoint axis, m/s. Range > 0. Default 0.1 each (thesis
    /// silent; 3× the 0.035 m/s a 100 N push gives with the defaults).
    pub max_linear_speed_m_s: [f64; 3],
    /// Largest |angular speed| per endpoint axis, rad/s. Range > 0. Default 0.1 each.
    pub max_angular_speed_rad_s: [f64; 3],
    /// Largest rate of change of the effective k_U, 1/s. Range > 0. Default 5 (k_U from 0
    /// to 5 in 1 s; thesis silent).
    pub user_gain_rate_per_s: f64,
    /// Largest rate of change of each effective admittance component, as a fraction of
    /// its target per second. Range > 0. Default 2 (a change completes in ≥ 0.5 s).
    pub admittance_rate_per_s: f64,
}

impl Default for AdmittanceParams {
    fn default() -> Self {
        Self {
            translational: [7.0e-5; 3],
            rotational: [7.0e-5; 3],
            user_gain: 5.0,
            user_torque_gain: None,
            user_sensor: SensorMount::default(),
            contact_sensor: SensorMount::default(),
            max_linear_speed_m_s: [0.1; 3],
            max_angular_speed_rad_s: [0.1; 3],
            user_gain_rate_per_s: 5.0,
            admittance_rate_per_s: 2.0,
        }
    }
}

impl AdmittanceParams {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        check_vec_nonneg("translational", &self.translational)?;
        check_vec_nonneg("rotational", &self.rotational)?;
        crate::util::check_range("user_gain", self.user_gain, 0.0, 100.0)?;
        if let Some(g) = self.user_torque_gain {
            crate::util::check_range("user_torque_gain", g, 0.0, 100.0)?;
        }
        self.user_sensor
            .validate()
            .map_err(|e| e.within("user_sensor"))?;
        self.contact_sensor
            .validate()
            .map_err(|e| e.within("contact_sensor"))?;
        check_vec_pos("max_linear_speed_m_s", &self.max_linear_speed_m_s)?;
        check_vec_pos("max_angular_speed_rad_s", &self.max_angular_speed_rad_s)?;
        check_pos("user_gain_rate_per_s", self.user_gain_rate_per_s)?;
        check_pos("admittance_rate_per_s", self.admittance_rate_per_s)?;
        check_nonneg("user_gain", self.user_gain)?;
        Ok(())
    }
}

/// Output of one admittance step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AdmittanceOutput {
    /// Desired endpoint twist after the speed limit (endpoint frame, endpoint origin).
    pub twist_endpoint: Twist,
    /// The user sensor's contribution `k_U·(…)` before limiting (endpoint frame).
    pub twist_user: Twist,
    /// The contact sensor's contribution before limiting (endpoint frame).
    pub twist_contact: Twist,
    /// Factor (0, 1] applied to the whole twist by the speed limits; 1 = not limited.
    pub speed_scale: f64,
    /// The effective k_U used at this step.
    pub user_gain: f64,
    /// False when a wrench was not finite or `dt` invalid: the twist is zero.
    pub valid: bool,
}

/// The admittance law with its (rate-limited) effective gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Admittance {
    target: AdmittanceParams,
    k_u: f64,
    k_ur: f64,
    k_at: Vector3<f64>,
    k_ar: Vector3<f64>,
    rot_user: Rotation3<f64>,
    rot_contact: Rotation3<f64>,
    r_user: Vector3<f64>,
    r_contact: Vector3<f64>,
}

/// Transfers one sensor's admittance velocity to the endpoint, (2.15)-(2.17).
fn transfer(
    w: &Wrench,
    rot: &Rotation3<f64>,
    r_e_s: &Vector3<f64>,
    k_at: &Vector3<f64>,
    k_ar: &Vector3<f64>,
) -> Twist {
    let f_e = rot * w.force;
    let t_e = rot * w.torque;
    let v_s = k_at.component_mul(&f_e);
    let w_s = k_ar.component_mul(&t_e);
    Twist {
        linear: v_s + w_s.cross(r_e_s),
        angular: w_s,
    }
}

impl Admittance {
    /// Builds the law with the effective gains equal to the parameters.
    pub fn new(params: AdmittanceParams) -> Result<Self, ParamError> {
        params.validate().map_err(|e| e.within("admittance"))?;
        let mut a = Self {
            target: params,
            k_u: params.user_gain,
            k_ur: params.user_torque_gain.unwrap_or(params.user_gain),
            k_at: Vector3::from(params.translational),
            k_ar: Vector3::from(params.rotational),
            rot_user: Rotation3::identity(),
            rot_contact: Rotation3::identity(),
            r_user: Vector3::zeros(),
            r_contact: Vector3::zeros(),
        };
        a.apply_mounts();
        Ok(a)
    }

    fn apply_mounts(&mut self) {
        self.rot_user = self.target.user_sensor.rotation_endpoint_sensor();
        self.rot_contact = self.target.contact_sensor.rotation_endpoint_sensor();
        self.r_user = self.target.user_sensor.endpoint_from_sensor_m();
        self.r_contact = self.target.contact_sensor.endpoint_from_sensor_m();
    }

    /// The target parameters.
    pub fn params(&self) -> &AdmittanceParams {
        &self.target
    }

    /// Changes the parameters live. Mountings and speed limits act at once; k_U and the
    /// admittances move toward the new values at their rate limits (see the module doc).
    pub fn set_params(&mut self, params: AdmittanceParams) -> Result<(), ParamError> {
        params.validate().map_err(|e| e.within("admittance"))?;
        self.target = params;
        self.apply_mounts();
        Ok(())
    }

    /// Bumpless reset (e.g. on entering insertion mode): the effective gains snap to the
    /// targets. The law has no other state.
    pub fn reset(&mut self) {
        self.k_u = self.target.user_gain;
        self.k_ur = self
            .target
            .user_torque_gain
            .unwrap_or(self.target.user_gain);
        self.k_at = Vector3::from(self.target.translational);
        self.k_ar = Vector3::from(self.target.rotational);
    }

    /// The effective (rate-limited) user gain.
    pub fn effective_user_gain(&self) -> f64 {
        self.k_u
    }

    /// The effective (rate-limited) gain on the handle torque.
    pub fn effective_user_torque_gain(&self) -> f64 {
        self.k_ur
    }

    /// The effective admittances `(K_At, K_Ar)`.
    pub fn effective_admittances(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.k_at, self.k_ar)
    }

    fn slew_gains(&mut self, dt: f64) {
        let t = &self.target;
        self.k_u = slew(self.k_u, t.user_gain, t.user_gain_rate_per_s * dt);
        let kur = t.user_torque_gain.unwrap_or(t.user_gain);
        self.k_ur = slew(self.k_ur, kur, t.user_gain_rate_per_s * dt);
        for i in 0..3 {
            let (ta, tr) = (t.translational[i], t.rotational[i]);
            let sa = t.admittance_rate_per_s * dt * ta.abs().max(self.k_at[i].abs());
            let sr = t.admittance_rate_per_s * dt * tr.abs().max(self.k_ar[i].abs());
            self.k_at[i] = slew(self.k_at[i], ta, sa);
            self.k_ar[i] = slew(self.k_ar[i], tr, sr);
        }
    }

    /// One step of period `dt` (s): the desired endpoint twist from the user-handle wrench
    /// (sensor I axes, torque about I) and the contact wrench (sensor C axes, torque about
    /// C; weight already removed, see [`crate::contact_estimate`]). Allocation-free.
    pub fn update(
        &mut self,
        dt: f64,
        user_wrench_sensor: &Wrench,
        contact_wrench_sensor: &Wrench,
    ) -> AdmittanceOutput {
        if !(dt_ok(dt) && user_wrench_sensor.is_finite() && contact_wrench_sensor.is_finite()) {
            return AdmittanceOutput {
                speed_scale: 1.0,
                user_gain: self.k_u,
                ..AdmittanceOutput::default()
            };
        }
        self.slew_gains(dt);
        let mut user = transfer(
            user_wrench_sensor,
            &self.rot_user,
            &self.r_user,
            &self.k_at,
            &self.k_ar,
        );
        if self.k_ur == self.k_u {
            user.linear *= self.k_u;
            user.angular *= self.k_u;
        } else {
            // (2.16): the transfer's ω × r term belongs to the torque's share: it takes k_U,r.
            let w_r = user.angular.cross(&self.r_user);
            user.linear = (user.linear - w_r) * self.k_u + w_r * self.k_ur;
            user.angular *= self.k_ur;
        }
        let contact = transfer(
            contact_wrench_sensor,
            &self.rot_contact,
            &self.r_contact,
            &self.k_at,
            &self.k_ar,
        );
        let total = Twist {
            linear: user.linear + contact.linear,
            angular: user.angular + contact.angular,
        };
        let scale = speed_scale(
            &total,
            &self.target.max_linear_speed_m_s,
            &self.target.max_angular_speed_rad_s,
        );
        AdmittanceOutput {
            twist_endpoint: Twist {
                linear: total.linear * scale,
                angular: total.angular * scale,
            },
            twist_user: user,
            twist_contact: contact,
            speed_scale: scale,
            user_gain: self.k_u,
            valid: true,
        }
    }
}

/// The largest factor in (0, 1] that brings every component of `t` within its limit.
pub fn speed_scale(t: &Twist, max_linear: &[f64; 3], max_angular: &[f64; 3]) -> f64 {
    let mut s: f64 = 1.0;
    for i in 0..3 {
        let (v, w) = (t.linear[i].abs(), t.angular[i].abs());
        if v > max_linear[i] {
            s = s.min(max_linear[i] / v);
        }
        if w > max_angular[i] {
            s = s.min(max_angular[i] / w);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::FRAC_PI_2;

    const DT: f64 = 1e-3;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    fn distinct_gains() -> AdmittanceParams {
        AdmittanceParams {
            translational: [1e-3, 2e-3, 3e-3],
            rotational: [1e-2, 2e-2, 3e-2],
            user_gain: 2.0,
            max_linear_speed_m_s: [10.0; 3],
            max_angular_speed_rad_s: [10.0; 3],
            ..AdmittanceParams::default()
        }
    }

    #[test]
    fn let_go_gives_zero_twist() {
        let mut a = Admittance::new(AdmittanceParams::default()).unwrap();
        // Pushing, then letting go: the very next desired twist is exactly zero.
        let push = wrench(v(100.0, 0.0, 50.0), v(0.0, 10.0, 0.0));
        let o = a.update(DT, &push, &Wrench::zero());
        assert!(o.twist_endpoint.linear.norm() > 0.0);
        let o = a.update(DT, &Wrench::zero(), &Wrench::zero());
        assert_eq!(o.twist_endpoint, Twist::zero());
        assert!(o.valid);
    }

    #[test]
    fn defaults_of_section_3_3() {
        let mut a = Admittance::new(AdmittanceParams::default()).unwrap();
        // 100 N up on the handle with k_U = 5: 5·7e-5·100 = 0.035 m/s up.
        let o = a.update(
            DT,
            &wrench(v(0.0, 0.0, 100.0), Vector3::zeros()),
            &Wrench::zero(),
        );
        assert!((o.twist_endpoint.linear.z - 0.035).abs() < 1e-15);
        // In contact the motion stops when F_C = −k_U·F_I (force amplification by k_U).
        let o = a.update(
            DT,
            &wrench(v(0.0, 0.0, 100.0), Vector3::zeros()),
            &wrench(v(0.0, 0.0, -500.0), Vector3::zeros()),
        );
        assert!(o.twist_endpoint.linear.norm() < 1e-15);
    }

    #[test]
    fn frame_transfer_matches_hand_calculation() {
        // Contact sensor yawed +90° relative to E, origin 0.5 m below the endpoint along
        // E's −z, so r_E/C = (0, 0, 0.5).
        let mut p = distinct_gains();
        p.contact_sensor = SensorMount {
            origin_in_endpoint_m: [0.0, 0.0, -0.5],
            rpy_rad: [0.0, 0.0, FRAC_PI_2],
        };
        let mut a = Admittance::new(p).unwrap();
        // F_C = (10, 0, 0) and τ_C = (1, 0, 0) in sensor axes → (0, 10, 0), (0, 1, 0) in E.
        // V_C = K_At∘F = (0, 0.02, 0); Ω_C = K_Ar∘τ = (0, 0.02, 0);
        // Ω × r = (0, 0.02, 0) × (0, 0, 0.5) = (0.01, 0, 0).
        let o = a.update(
            DT,
            &Wrench::zero(),
            &wrench(v(10.0, 0.0, 0.0), v(1.0, 0.0, 0.0)),
        );
        let t = o.twist_endpoint;
        assert!(
            (t.linear - v(0.01, 0.02, 0.0)).norm() < 1e-15,
            "{:?}",
            t.linear
        );
        assert!((t.angular - v(0.0, 0.02, 0.0)).norm() < 1e-15);

        // User sensor rolled +90° about x, at (0.2, 0, 0) in E, so r_E/I = (−0.2, 0, 0).
        // Rx(90°): y_s → z_e, z_s → −y_e. F_I = (0, 5, 0) → (0, 0, 5); τ_I = (0, 0, 1) →
        // (0, −1, 0). V = (0, 0, 3e-3·5) = (0, 0, 0.015); Ω = (0, −0.02, 0);
        // Ω × r = (0, −0.02, 0) × (−0.2, 0, 0) = (0, 0, −0.004). Sum (0, 0, 0.011), times k_U = 2.
        let mut p = distinct_gains();
        p.user_sensor = SensorMount {
            origin_in_endpoint_m: [0.2, 0.0, 0.0],
            rpy_rad: [FRAC_PI_2, 0.0, 0.0],
        };
        let mut a = Admittance::new(p).unwrap();
        let o = a.update(
            DT,
            &wrench(v(0.0, 5.0, 0.0), v(0.0, 0.0, 1.0)),
            &Wrench::zero(),
        );
        let t = o.twist_endpoint;
        assert!(
            (t.linear - v(0.0, 0.0, 0.022)).norm() < 1e-15,
            "{:?}",
            t.linear
        );
        assert!((t.angular - v(0.0, -0.04, 0.0)).norm() < 1e-15);
    }

    #[test]
    fn rotated_sensor_does_not_bend_the_motion() {
        // A sensor mounted 30° off about z: a push along E's x (as seen in sensor axes,
        // rotated by −30°) must still move along E's x.
        let mut p = AdmittanceParams::default();
        p.user_sensor.rpy_rad = [0.0, 0.0, 30f64.to_radians()];
        let mut a = Admittance::new(p).unwrap();
        let r = p.user_sensor.rotation_endpoint_sensor();
        let f_sensor = r.inverse() * v(80.0, 0.0, 0.0);
        let o = a.update(DT, &wrench(f_sensor, Vector3::zeros()), &Wrench::zero());
        let lin = o.twist_endpoint.linear;
        assert!(lin.y.abs() < 1e-15 && lin.z.abs() < 1e-15 && lin.x > 0.0);
    }

    #[test]
    fn speed_limit_scales_the_whole_twist() {
        let mut a = Admittance::new(AdmittanceParams::default()).unwrap();
        // 1000 N along x and 300 N along y → (0.35, 0.105, 0) m/s before limits; the x limit
        // of 0.1 m/s scales everything by 0.1/0.35, keeping the direction.
        let o = a.update(
            DT,
            &wrench(v(1000.0, 300.0, 0.0), Vector3::zeros()),
            &Wrench::zero(),
        );
        let t = o.twist_endpoint.linear;
        assert!((t.x - 0.1).abs() < 1e-12);
        assert!((t.y / t.x - 0.3).abs() < 1e-12, "direction kept");
        assert!((o.speed_scale - 0.1 / 0.35).abs() < 1e-12);
    }

    #[test]
    fn live_user_gain_change_is_rate_limited() {
        let mut a = Admittance::new(AdmittanceParams::default()).unwrap();
        let push = wrench(v(0.0, 0.0, 100.0), Vector3::zeros());
        let v0 = a.update(DT, &push, &Wrench::zero()).twist_endpoint.linear.z;
        a.set_params(AdmittanceParams {
            user_gain: 1.0,
            ..AdmittanceParams::default()
        })
        .unwrap();
        let mut prev = v0;
        let mut steps = 0;
        loop {
            let z = a.update(DT, &push, &Wrench::zero()).twist_endpoint.linear.z;
            // k_U changes by ≤ 5/s·1 ms = 0.005 per sample → |Δv| ≤ 0.005·7e-5·100.
            assert!((z - prev).abs() <= 0.005 * 7e-5 * 100.0 * (1.0 + 1e-9));
            prev = z;
            steps += 1;
            if (a.effective_user_gain() - 1.0).abs() < 1e-12 {
                break;
            }
            assert!(steps < 2000);
        }
        assert!((800..=801).contains(&steps), "{steps}");
        // Admittance changes are rate-limited too (relative rate 2/s → ≥ 0.5 s).
        a.set_params(AdmittanceParams {
            translational: [14.0e-5; 3],
            user_gain: 1.0,
            ..AdmittanceParams::default()
        })
        .unwrap();
        a.update(DT, &push, &Wrench::zero());
        let (kat, _) = a.effective_admittances();
        assert!((kat.z - (7.0e-5 + 2.0 * DT * 14.0e-5)).abs() < 1e-18);
        a.reset();
        assert_eq!(a.effective_admittances().0.z, 14.0e-5);
    }

    #[test]
    fn non_finite_wrench_gives_zero_twist() {
        let mut a = Admittance::new(AdmittanceParams::default()).unwrap();
        let bad = wrench(v(f64::NAN, 0.0, 0.0), Vector3::zeros());
        let good = wrench(v(10.0, 0.0, 0.0), Vector3::zeros());
        for o in [
            a.update(DT, &bad, &good),
            a.update(DT, &good, &bad),
            a.update(f64::INFINITY, &good, &good),
        ] {
            assert!(!o.valid);
            assert_eq!(o.twist_endpoint, Twist::zero());
        }
    }

    #[test]
    fn validate_names_fields() {
        let p = AdmittanceParams {
            translational: [1e-5, -1e-5, 1e-5],
            ..Default::default()
        };
        assert_eq!(p.validate().unwrap_err().param, "translational[1]");
        let mut p = AdmittanceParams::default();
        p.contact_sensor.rpy_rad[2] = f64::NAN;
        assert_eq!(p.validate().unwrap_err().param, "contact_sensor.rpy_rad[2]");
        let p = AdmittanceParams {
            max_angular_speed_rad_s: [0.1, 0.0, 0.1],
            ..Default::default()
        };
        assert_eq!(
            p.validate().unwrap_err().param,
            "max_angular_speed_rad_s[1]"
        );
    }

    #[test]
    fn a_separate_torque_gain_scales_only_the_handle_torque_share() {
        let mut p = distinct_gains();
        p.user_sensor.origin_in_endpoint_m = [0.1, -0.2, 0.3];
        let mut same = Admittance::new(p).unwrap();
        p.user_torque_gain = Some(6.0);
        let mut split = Admittance::new(p).unwrap();
        let force_only = wrench(v(3.0, -1.0, 2.0), v(0.0, 0.0, 0.0));
        let torque_only = wrench(v(0.0, 0.0, 0.0), v(0.5, 0.2, -0.4));
        let contact = wrench(v(1.0, 2.0, -3.0), v(0.1, -0.3, 0.2));
        let zero = wrench(v(0.0, 0.0, 0.0), v(0.0, 0.0, 0.0));
        // A handle force moves the payload as before; the contact term is untouched.
        let a = same.update(DT, &force_only, &contact);
        let b = split.update(DT, &force_only, &contact);
        assert!((a.twist_endpoint.linear - b.twist_endpoint.linear).norm() < 1e-15);
        assert!((a.twist_contact.angular - b.twist_contact.angular).norm() < 1e-15);
        // A handle torque's whole twist (its ω and its ω × r) scales by 6 / 2.
        let a = same.update(DT, &torque_only, &zero);
        let b = split.update(DT, &torque_only, &zero);
        assert!((a.twist_user.angular * 3.0 - b.twist_user.angular).norm() < 1e-12);
        assert!((a.twist_user.linear * 3.0 - b.twist_user.linear).norm() < 1e-12);
        assert_eq!(split.effective_user_torque_gain(), 6.0);
        p.user_torque_gain = Some(-1.0);
        assert!(Admittance::new(p).is_err());
    }
}
