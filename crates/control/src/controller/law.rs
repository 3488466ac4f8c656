//! Stage 3, **law**: the control law of the mode in effect.
//! * *Mode switch* on request: refused near a singularity (insertion), while faulted or
//!   with an invalid force sensor; otherwise `q_des` is re-seeded from `q` and the
//!   proportional torque it produced carried over as a decaying transfer torque, integral
//!   on/off, observers frozen or unfrozen, friction compensation cross-faded: nothing
//!   jumps. Entering insertion mode raises a feed-forward refit request
//!   ([`Controller::refit_pending`], with `config.refit.on_insertion`).
//! * *Desired motion*: position mode — joystick joint rates, or a base-frame twist through
//!   `J_task⁻¹` (2.3); insertion mode — the admittance twist of the dead-banded handle and
//!   contact wrenches through the endpoint Jacobian (2.13, 2.15-2.18), stopped by the jam
//!   watchdog (the resolved-rate helpers are in `motion.rs`). `q_des += q̇_des·dt`.
//! * *Joint torques*: PID + gravity + friction compensation (observer in position mode,
//!   feed-forward model in insertion, cross-faded) + transfer torque + the contact-load
//!   feed-forward (opt-in).
//!
//! The law produces joint torques only; mapping them onto actuators is the output stage's.

use heavylift_model::friction::FrictionInput;
use heavylift_model::io::Measurements;
use heavylift_model::jacobians_after_fk;

use super::supervise::Directive;
use super::{Controller, Estimates, LawOutput, Sample};
use crate::friction_observer::FrictionObserverInput;
use crate::mode::{Joystick, Mode, OperatorInput, Refusal, MAX_JOINTS};
use crate::pid::PidInput;
use crate::supervisor::SafeState;

impl Controller {
    /// The law stage: mode switch, desired motion (`q_des`, `q̇_des`), joint torques.
    pub(super) fn law(
        &mut self,
        sample: &Sample,
        est: &Estimates,
        m: &Measurements,
        input: &OperatorInput,
    ) -> LawOutput {
        self.mode_switch(sample, m, input);
        self.desired_motion(sample, est, m, input);
        self.joint_torques(sample, est, m)
    }

    /// A requested mode change: refused (with the reason in the status) or made bumpless.
    fn mode_switch(&mut self, sample: &Sample, m: &Measurements, input: &OperatorInput) {
        self.status.mode_refused = None;
        if input.mode != self.mode {
            if self.latch.is_faulted() {
                self.status.mode_refused = Some(Refusal::Faulted);
            } else if self.sup.state != SafeState::Normal || self.sup.event.is_some() {
                self.status.mode_refused = Some(Refusal::Stopped);
            } else if input.mode == Mode::Insertion && self.watchdog.latched().is_some() {
                // A latched watchdog event clears only on acknowledge, never by a switch.
                self.status.mode_refused = Some(Refusal::Watchdog);
            } else if input.mode == Mode::Insertion && self.singular {
                self.status.mode_refused = Some(Refusal::NearSingularity {
                    measure: self.measure,
                });
            } else if input.mode == Mode::Insertion && sample.warning.is_some() {
                self.status.mode_refused = Some(Refusal::SensorInvalid);
            } else {
                self.switch_mode(input.mode, m);
                if input.mode == Mode::Insertion && self.config.refit.on_insertion {
                    // Only a flag: the refit itself is the non-real-time side's
                    // (`service_refit`, crate::refit).
                    let target = self
                        .recorders
                        .iter()
                        .zip(&self.feedforward)
                        .any(|(r, f)| r.is_some() && f.is_some());
                    self.refit_pending |= target;
                }
            }
        }
    }

    /// Desired joint rates of the mode in effect, integrated into `q_des` (none while
    /// holding).
    fn desired_motion(
        &mut self,
        sample: &Sample,
        est: &Estimates,
        m: &Measurements,
        input: &OperatorInput,
    ) {
        let dt = sample.dt;
        let (contact, handle) = (&est.contact, &est.handle);
        let mut qdv = [0.0; MAX_JOINTS];
        // the structural filter runs every sample (primed, no transient on a mode switch);
        // only the admittance law uses its output
        let contact_filtered = self.structural_filter.apply(&contact.contact_sensor);
        match self.directive() {
            Directive::Law => {}
            Directive::Hold => return self.integrate(&qdv, dt),
            Directive::Ramp(v) => {
                if !sample.hold {
                    let ramp = OperatorInput {
                        joystick: Joystick::Joint(v),
                        ..OperatorInput::default()
                    };
                    self.position_motion(&ramp, dt, &mut qdv);
                }
                return self.integrate(&qdv, dt);
            }
            Directive::Relief(x) => {
                // The relief moves even while a fault holds (it lowers the force).
                if !self.singular {
                    self.status.desired_twist = x;
                    self.cartesian_step(true, &x, dt, &mut qdv, true);
                }
                return self.integrate(&qdv, dt);
            }
        }
        if !sample.hold {
            match self.mode {
                Mode::Position => self.position_motion(input, dt, &mut qdv),
                Mode::Insertion => {
                    let user = self.config.handle_deadband.apply(&handle.contact_sensor);
                    let env = self.config.contact_deadband.apply(&contact_filtered);
                    let adm = self.admittance.update(dt, &user, &env);
                    self.status.speed_limited |= adm.speed_scale < 1.0;
                    let wd = self.watchdog.update(
                        dt,
                        &m.contact_wrench,
                        &contact.contact_sensor,
                        &est.p_meas,
                        &est.rot_base_sensor,
                    );
                    let t = adm.twist_endpoint;
                    let x = [
                        t.linear.x,
                        t.linear.y,
                        t.linear.z,
                        t.angular.x,
                        t.angular.y,
                        t.angular.z,
                    ];
                    if wd.stop_motion {
                        self.status.cartesian_refused = Some(Refusal::Watchdog);
                    } else if self.singular {
                        self.status.cartesian_refused = Some(Refusal::NearSingularity {
                            measure: self.measure,
                        });
                    } else if x.iter().any(|v| *v != 0.0) {
                        self.status.desired_twist = x;
                        self.cartesian_step(true, &x, dt, &mut qdv, true);
                    }
                }
            }
        }
        self.integrate(&qdv, dt);
    }

    /// `q_des += q̇_des·dt`, `q̇_des` kept for the next sample.
    fn integrate(&mut self, qdv: &[f64; MAX_JOINTS], dt: f64) {
        for j in 0..self.n {
            let v = qdv[j];
            self.q_des[j] += v * dt;
            self.qd_des[j] = v;
        }
    }

    /// Joint torques `τ_PID + τ_g + τ_fc + τ_transfer (+ τ_contact_ff)` at the new `q_des`;
    /// the observers adapt in position mode once the friction cross-fade has finished.
    fn joint_torques(&mut self, sample: &Sample, est: &Estimates, m: &Measurements) -> LawOutput {
        let (n, dt, hold) = (self.n, sample.dt, sample.hold);
        let (q, qd) = (m.q.as_slice(), m.qd.as_slice());
        let contact = &est.contact;
        let observers_on = self.config.compensation.observers && !hold;
        let decay = (-dt / self.config.mode_switch.transfer_decay_s).exp();
        let blend_target = if self.mode == Mode::Insertion {
            1.0
        } else {
            0.0
        };
        let blend_s = self.config.mode_switch.friction_blend_s;
        self.blend = if blend_s > 0.0 {
            crate::util::slew(self.blend, blend_target, dt / blend_s)
        } else {
            blend_target
        };
        let ff_on = self.config.compensation.feedforward && !hold;
        let adapt = observers_on && self.mode == Mode::Position && self.blend == 0.0;
        let q2 = q.get(1).copied().unwrap_or(0.0);
        if self.contact_ff.params().enabled {
            // The contact load carried by the wrist motors (crate::contact_feedforward), at
            // the measured joints (the estimate stage's kinematics); cross-faded in with the
            // friction blend (bumpless).
            let on = self.mode == Mode::Insertion
                && !hold
                && contact.valid
                && jacobians_after_fk(&self.model, &mut self.data).is_ok();
            self.contact_ff.update(
                dt,
                on,
                &self.data.jacobian_endpoint,
                &self.admittance.params().contact_sensor,
                &contact.contact_sensor,
            );
        }
        let contact_ff = *self.contact_ff.torque();
        let mut tau = [0.0; MAX_JOINTS];
        for j in 0..n {
            let out = self.pids[j].update(
                dt,
                &PidInput {
                    q_des: self.q_des[j],
                    qd_des: self.qd_des[j],
                    q: q[j],
                    qd: qd[j],
                },
            );
            self.transfer[j] *= decay;
            let tau_g = self.gravity_term(j);
            let mut tau_fc = 0.0;
            if let Some(obs) = self.observers.get_mut(j).and_then(|o| o.as_mut()) {
                if observers_on {
                    if obs.frozen() == adapt {
                        obs.set_frozen(!adapt);
                    }
                    let o = obs.update(
                        dt,
                        &FrictionObserverInput {
                            qd: qd[j],
                            position_error: self.q_des[j] - q[j],
                            tau_other_nm: out.torque + self.transfer[j],
                            inertia: self.telemetry.effective_inertia[j].max(1e-9),
                        },
                    );
                    self.observer_out[j] = o;
                    tau_fc += (1.0 - self.blend) * o.torque_nm;
                } else if !obs.frozen() {
                    obs.set_frozen(true);
                }
                self.telemetry.observer_estimate[j] = self.observer_out[j].estimate_nm;
            }
            if ff_on && self.blend > 0.0 {
                if let Some(ff) = self.feedforward.get(j).and_then(|f| f.as_ref()) {
                    let t = ff.torque(&FrictionInput {
                        velocity: qd[j],
                        motor_torque: self.prev_motor[j],
                        load_force: 0.0,
                        q2,
                    });
                    tau_fc += self.blend * t;
                }
            }
            tau[j] = out.torque + tau_g + tau_fc + self.transfer[j] + self.blend * contact_ff[j];
            self.telemetry.tau_pid[j] = out.torque;
            self.telemetry.tau_gravity[j] = tau_g;
            self.telemetry.tau_friction[j] = tau_fc;
            self.telemetry.tau_transfer[j] = self.transfer[j];
            self.telemetry.tau_joint[j] = tau[j];
        }
        LawOutput { tau, adapt }
    }

    fn switch_mode(&mut self, to: Mode, m: &Measurements) {
        self.reseed(m);
        let position = to == Mode::Position;
        for p in &mut self.pids {
            p.set_integral_enabled(position);
        }
        self.admittance.reset();
        self.contact_ff.reset();
        self.mode = to;
    }
}
