//! Stage 2, **estimate**: the measured-state dynamics on the controller model at the
//! measured `q` — gravity and base-motion torques by RNEA with the apparent gravity
//! `−base_specific_force` (2.2.2; with [`GravityMode::AccelerometerAndGyro`] also the
//! deck's rotation), the effective inertias of the observed joints (the diagonal of CRBA's
//! mass matrix, for the observers, 2.8), the measured endpoint pose — and the two
//! force-sensor estimates: the contact wrench (payload weight removed with that orientation
//! and the apparent gravity, tare) and the handle reading (tare). Later stages reuse these results; one forward kinematics serves them all.

use heavylift_model::io::{Commands, Measurements};
use heavylift_model::{
    effective_inertias_after_fk, forward_kinematics, gravity_torques_after_fk, rnea_moving_base,
    MovingBase,
};
use nalgebra::{Rotation3, Vector3};

use super::{Braked, Controller, Estimates, Sample};
use crate::config::GravityMode;
use crate::faults::{Fault, Signal};
use crate::mode::MAX_JOINTS;

impl Controller {
    /// The estimate stage. Brakes only when the dynamics cannot be evaluated (wrong
    /// buffer length).
    pub(super) fn estimate(
        &mut self,
        sample: &Sample,
        period_s: f64,
        m: &Measurements,
        cmd: &mut Commands,
    ) -> Result<Estimates, Braked> {
        let n = self.n;
        let q = m.q.as_slice();
        let accel_ok = self.config.compensation.gravity.uses_accelerometer()
            && !self.signal_invalid(Signal::Accelerometer);
        let g = if accel_ok {
            self.apparent_gravity(m)
        } else if self.config.compensation.gravity.uses_accelerometer() {
            // The accelerometer failed: gravity seen through the tilt sensors.
            self.tilt_gravity(m)
        } else {
            self.model.gravity
        };
        // One forward kinematics at the measured q for everything below.
        if forward_kinematics(&self.model, &mut self.data, q).is_err() {
            return Err(self.brake_with(
                Fault::WrongLength {
                    signal: Signal::JointPosition(0),
                    got: q.len() as u32,
                    expected: n as u32,
                },
                cmd,
            ));
        }
        // The observers' effective inertias: the mass-matrix diagonal of the observed joints
        // only (bit-equal to CRBA's), from the first observed joint out.
        let observers_on = self.config.compensation.observers && !sample.hold;
        let first_observed = self.observers.iter().position(|o| o.is_some());
        if let (true, Some(first)) = (observers_on, first_observed) {
            if effective_inertias_after_fk(&self.model, &mut self.data, first).is_ok() {
                self.telemetry.effective_inertia[first..n]
                    .copy_from_slice(&self.data.effective_inertia.as_slice()[first..n]);
            }
        }
        // Cannot fail: the kinematics above used this data.
        let _ = gravity_torques_after_fk(&self.model, &mut self.data, &g);
        if accel_ok && self.config.compensation.gravity == GravityMode::AccelerometerAndGyro {
            self.add_deck_rotation(q, &g, &m.base_angular_velocity, period_s);
        }
        self.measured_pose = self.data.endpoint;
        let rot_base_sensor: Rotation3<f64> = self.measured_pose.rotation;
        let p_meas = self.measured_pose.translation.vector;
        if sample.tare {
            self.contact.start_tare();
            self.handle.start_tare();
        }
        let zero = Vector3::zeros();
        let contact = self
            .contact
            .update(&m.contact_wrench, &rot_base_sensor, &g, &zero);
        let handle = self
            .handle
            .update(&m.handle_wrench, &rot_base_sensor, &g, &zero);
        self.status.taring = contact.taring || handle.taring;
        Ok(Estimates {
            rot_base_sensor,
            p_meas,
            contact,
            handle,
        })
    }

    /// Replaces `data.gravity_torque` by the moving-base RNEA at `q̇ = q̈ = 0`: apparent
    /// gravity `g` plus the deck's rotation measured by the rate gyro `w` (base frame) and
    /// its low-passed derivative. A non-finite gyro reading (or period) leaves the
    /// apparent-gravity torques in place and restarts the derivative. Allocation-free.
    pub(super) fn add_deck_rotation(
        &mut self,
        q: &[f64],
        g: &Vector3<f64>,
        w: &Vector3<f64>,
        dt: f64,
    ) {
        if !(w.iter().all(|x| x.is_finite()) && dt.is_finite() && dt > 0.0) {
            self.gyro_prev = None;
            return;
        }
        let dw = match self.gyro_prev {
            Some(prev) => {
                let raw = (w - prev) / dt;
                let a = dt / (self.config.compensation.gyro_rate_filter_s + dt);
                self.gyro_accel += (raw - self.gyro_accel) * a;
                self.gyro_accel
            }
            None => {
                self.gyro_accel = Vector3::zeros();
                self.gyro_accel
            }
        };
        self.gyro_prev = Some(*w);
        let base = MovingBase {
            apparent_gravity_base: *g,
            angular_velocity_base: *w,
            angular_acceleration_base: dw,
        };
        let n = self.n;
        let zeros = [0.0; MAX_JOINTS];
        let d = &mut self.data;
        if rnea_moving_base(&self.model, d, q, &zeros[..n], &zeros[..n], &base).is_ok() {
            for j in 0..n {
                d.gravity_torque[j] = d.tau[j];
            }
        }
    }

    /// The model's gravity in the base frame as the tilt sensors see the base
    /// (`Measurements::base_orientation`; the model's gravity when that is not finite).
    pub(super) fn tilt_gravity(&self, m: &Measurements) -> Vector3<f64> {
        let g = m.base_orientation.inverse() * self.model.gravity;
        if g.iter().all(|v| v.is_finite()) {
            g
        } else {
            self.model.gravity
        }
    }

    pub(super) fn apparent_gravity(&self, m: &Measurements) -> Vector3<f64> {
        match self.config.compensation.gravity {
            mode if mode.uses_accelerometer() => {
                let g = m.apparent_gravity_base();
                if g.iter().all(|v| v.is_finite())
                    && g.norm() <= self.config.faults.accelerometer_max_m_s2
                {
                    g
                } else {
                    self.model.gravity
                }
            }
            _ => self.model.gravity,
        }
    }

    /// Gravity torque of joint `j` from `data.gravity_torque` / the constant set.
    pub(super) fn gravity_term(&self, j: usize) -> f64 {
        let on = self
            .config
            .joints
            .get(j)
            .map(|c| c.gravity)
            .unwrap_or(false);
        if !on {
            return 0.0;
        }
        match self.config.compensation.gravity {
            GravityMode::Off => 0.0,
            GravityMode::Constant => self.const_gravity[j],
            _ => self.data.gravity_torque[j],
        }
    }
}
