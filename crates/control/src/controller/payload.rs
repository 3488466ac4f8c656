//! A live change of the controller's payload model (e.g. after the payload was identified,
//! `heavylift_identify::payload`, thesis 5.1): gravity and base-motion compensation and the
//! contact estimator's weight removal use the new payload from the next sample, bumplessly.

use heavylift_model::io::Measurements;
use heavylift_model::{gravity_torques, Inertia};

use super::Controller;
use crate::config::GravityMode;
use crate::contact_estimate::PayloadParams;
use crate::mode::{Lifecycle, MAX_JOINTS};
use crate::ParamError;

impl Controller {
    /// Replaces the controller's payload model by `payload` (mass properties in the last
    /// link's frame, as `Model::payload`): the gravity and base-motion compensation and —
    /// with `config.payload_from_model` — the contact estimator's weight removal use it from
    /// the next `update`. The bias of the contact estimator is kept.
    ///
    /// Bumpless: `m` are the measurements of the current sample; each joint PID's integral is
    /// shifted by the change of the compensation torque at the measured pose (the integral
    /// had been holding the old model's error), so the commanded torque does not jump; what
    /// the integral's saturation (Table 12) cannot take is carried by the decaying transfer
    /// torque of the mode switches (`mode_switch.transfer_decay_s`). With
    /// `GravityMode::Constant` the held torques are recomputed at the next activation.
    ///
    /// A payload with a negative or non-finite mass, or a non-finite centre of mass or
    /// inertia, is refused and changes nothing. Allocation-free and panic-free: it may be
    /// called between any two updates (e.g. every second from an online estimator).
    pub fn set_payload(&mut self, payload: Inertia, m: &Measurements) -> Result<(), ParamError> {
        let finite = payload.com.iter().all(|v| v.is_finite())
            && payload.inertia_com.iter().all(|v| v.is_finite());
        if !(payload.mass.is_finite() && payload.mass >= 0.0) {
            return Err(ParamError::new("payload.mass", "must be finite and >= 0"));
        }
        if !finite {
            return Err(ParamError::new(
                "payload",
                "centre of mass and inertia must be finite",
            ));
        }
        let n = self.n;
        let active = self.lifecycle == Lifecycle::Active;
        let q_ok = m.q.len() == n && m.q.iter().all(|v| v.is_finite());
        let g = self.apparent_gravity(m);
        let mut before = [0.0; MAX_JOINTS];
        let bumpless = active
            && q_ok
            && gravity_torques(&self.model, &mut self.data, m.q.as_slice(), &g).is_ok();
        if bumpless {
            before[..n].copy_from_slice(&self.data.gravity_torque.as_slice()[..n]);
        }
        self.model.set_payload(payload);
        let mode = self.config.compensation.gravity;
        let from_model = !matches!(mode, GravityMode::Off | GravityMode::Constant);
        if bumpless
            && from_model
            && gravity_torques(&self.model, &mut self.data, m.q.as_slice(), &g).is_ok()
        {
            for (j, pid) in self.pids.iter_mut().enumerate().take(n) {
                let on = self
                    .config
                    .joints
                    .get(j)
                    .map(|c| c.gravity)
                    .unwrap_or(false);
                if on {
                    let change = self.data.gravity_torque[j] - before[j];
                    let wanted = pid.integral() - change;
                    pid.reset(wanted);
                    // What the integral's saturation cannot take is carried by the decaying
                    // transfer torque of the mode switches.
                    let rest = wanted - pid.integral();
                    if rest.is_finite() {
                        self.transfer[j] += rest;
                    }
                }
            }
        }
        if self.config.payload_from_model {
            let e = self.model.endpoint.pose_in_last_link;
            let com = e.inverse() * nalgebra::Point3::from(payload.com);
            self.contact.set_payload(PayloadParams {
                mass_kg: payload.mass,
                com_in_sensor_m: [com.x, com.y, com.z],
            })?;
        }
        Ok(())
    }
}
