//! Stage 5, **output**: the joint torques onto the actuators and out. Joints with load-cell
//! loops: `τ → F` by `J_base⁻ᵀ` (2.5) and the joint-3 force, PI force loops on the load
//! cells (Table 13), motor torque through the roller screw (2.7); direct-drive joints:
//! motor torque = joint torque. Motor torques are clipped to their limits; a non-finite
//! command brakes. Then the observer record (position mode, observers adapting:
//! `(t, q, q̇, â, τ_motor, q2)` per observed joint; â is the friction *magnitude*,
//! τ_fc = â·sgn q̇) and the desired kinematics at the new `q_des` (Jacobians, singularity
//! measure, desired endpoint pose) for the next sample and
//! [`Controller::desired_endpoint_pose`].

use heavylift_model::io::{Commands, Measurements};

use super::{actuator_fault, Braked, Controller, LawOutput, Sample};
use crate::config::GravityMode;
use crate::faults::{Fault, Signal};
use crate::mode::{Compensations, Mode, SafeAction, MAX_JOINTS};
use crate::recorder::FrictionSample;

impl Controller {
    /// The output stage: actuator commands into `cmd`, the record, the desired kinematics.
    pub(super) fn output(
        &mut self,
        time_s: f64,
        sample: &Sample,
        law: &LawOutput,
        m: &Measurements,
        cmd: &mut Commands,
    ) -> Result<(), Braked> {
        let (n, dt, hold) = (self.n, sample.dt, sample.hold);
        let (q, qd) = (m.q.as_slice(), m.qd.as_slice());
        let (tau, adapt) = (&law.tau, law.adapt);
        let q2 = q.get(1).copied().unwrap_or(0.0);
        if let Some(k) = tau[..n].iter().position(|v| !v.is_finite()) {
            return Err(self.brake_with(
                Fault::NonFinite {
                    signal: Signal::MotorCommand(k as u8),
                },
                cmd,
            ));
        }
        let mut motor = [0.0; MAX_JOINTS];
        let mut saturated = false;
        let loops_closed = self.config.compensation.torque_loops && !hold;
        if let Some(lin) = &mut self.linear {
            let f = match lin.base.forces_from_torques(q[0], q[1], [tau[0], tau[1]]) {
                Ok(f) => f,
                Err(e) => return Err(self.brake_with(actuator_fault(e), cmd)),
            };
            let f_des = [f[0], f[1], tau[2]];
            let reinit = core::mem::take(&mut self.reinit_loops);
            for k in 0..3 {
                let meas = m.load_cell_force[k];
                if reinit {
                    // After a brake: restart the loop from the desired force.
                    lin.loops[k].reset_bumpless(f_des[k], f_des[k], meas);
                }
                let lim = lin.loops[k].params().force_limit_n;
                let f_cmd = if loops_closed {
                    let o = lin.loops[k].update(dt, f_des[k], meas);
                    saturated |= o.saturated;
                    o.force_cmd_n
                } else {
                    let f = f_des[k].clamp(-lim, lim);
                    saturated |= f != f_des[k];
                    // Keep the loop's integrator tracking so closing it later is bumpless.
                    lin.loops[k].reset_bumpless(f, f_des[k], meas);
                    f
                };
                motor[k] = lin.screw.motor_torque_from_force(f_cmd);
                self.telemetry.actuator_force_des[k] = f_des[k];
                self.telemetry.actuator_force_cmd[k] = f_cmd;
            }
            for j in 3..n {
                let lim = self.effort[j];
                motor[j] = tau[j].clamp(-lim, lim);
                saturated |= motor[j] != tau[j];
            }
        } else {
            for j in 0..n {
                let lim = self.effort[j];
                motor[j] = tau[j].clamp(-lim, lim);
                saturated |= motor[j] != tau[j];
            }
        }
        if let Some(k) = motor[..n].iter().position(|v| !v.is_finite()) {
            return Err(self.brake_with(
                Fault::NonFinite {
                    signal: Signal::MotorCommand(k as u8),
                },
                cmd,
            ));
        }
        for k in 0..n {
            cmd.motor_torque[k] = motor[k];
        }
        cmd.brake = false;
        self.prev_motor = motor;
        self.telemetry.motor_torque = motor;
        self.status.torque_saturated = saturated;

        // 7. record
        if adapt && self.latch.fault().is_none() {
            for j in 0..n {
                if let Some(rec) = self.recorders.get_mut(j).and_then(|r| r.as_mut()) {
                    let o = &self.observer_out[j];
                    rec.push(FrictionSample {
                        t_s: time_s,
                        q: q[j],
                        qd: qd[j],
                        estimate_nm: o.estimate_nm,
                        tau_motor_nm: motor[j],
                        q_aux: q2,
                    });
                }
            }
        }

        // 8. desired kinematics for the next sample
        self.update_desired_kinematics();
        Ok(())
    }

    /// Commands zero motor torque with the brakes engaged; the force loops restart from
    /// the desired force afterwards.
    pub(super) fn write_brake(&mut self, cmd: &mut Commands) {
        cmd.motor_torque.fill(0.0);
        cmd.brake = true;
        self.prev_motor = [0.0; MAX_JOINTS];
        self.reinit_loops = true;
        // The brakes' torque is not measured: the joint side starts over after them.
        self.sup.momentum_reset();
    }

    /// The sample's status: lifecycle, mode, fault, safe action and the compensations
    /// acting (every path through `update` while active ends here).
    pub(super) fn finish_status(&mut self) {
        let hold = self.safe != SafeAction::None;
        let c = &self.config.compensation;
        let has_obs = self.observers.iter().any(|o| o.is_some());
        let has_ff = self.feedforward.iter().any(|f| f.is_some());
        self.status.lifecycle = self.lifecycle;
        self.status.mode = self.mode;
        self.status.fault = self.latch.fault();
        self.status.safe_action = self.safe;
        self.status.safety = self.sup.status;
        self.status.safety.state = self.sup.state;
        self.status.safety.event = self.sup.event;
        self.status.watchdog = self.watchdog.latched();
        self.status.singularity_measure = self.measure;
        self.status.singular = self.singular;
        self.status.compensations = Compensations {
            gravity: c.gravity != GravityMode::Off && self.safe != SafeAction::Brake,
            gravity_from_accelerometer: c.gravity == GravityMode::Accelerometer
                && !self.signal_invalid(Signal::Accelerometer),
            torque_loops: self.linear.is_some() && c.torque_loops && !hold,
            observers: has_obs && c.observers && !hold && self.blend < 1.0,
            observers_adapting: has_obs
                && c.observers
                && !hold
                && self.mode == Mode::Position
                && self.blend == 0.0,
            feedforward: has_ff && c.feedforward && !hold && self.blend > 0.0,
            integral: self.mode == Mode::Position,
        };
    }
}
