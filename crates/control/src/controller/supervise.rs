//! Stage 4, **supervise**: the safety supervisor, apart from the control law
//! ([`crate::supervisor`] documents the rules and holds the blocks). It has two entry
//! points, both here:
//! * `stops_and_acknowledge`, right after validate: the stop inputs (e-stop category 0/1,
//!   protective stop), the acknowledge rules, and the brake decision (a brake-class fault,
//!   a category 0 stop, a category 1 stop that has finished its ramp). A brake ends the
//!   sample before the law runs.
//! * `supervise`, after the law and before the output: the two force channels (contact
//!   sensor; momentum observer on the joint side), their cross-check and plausibility,
//!   the force limit in every mode and the relief, the progress of a category 1/2 stop.
//!
//! The supervisor commands the law through [`Directive`] (read by `law.rs` at the next
//! sample: one period, 1 ms, after the decision): the law's own motion, a ramp of the
//! desired joint rates to zero, a hold, or the relief twist. Brakes act at once.

use heavylift_model::io::{Commands, Measurements};
use heavylift_model::{jacobians, rnea};
use nalgebra::Vector3;

use super::{Braked, Controller, Estimates, LawOutput, Sample};
use crate::faults::{Fault, Implausibility, Signal};
use crate::mode::{OperatorInput, SafeAction, MAX_JOINTS};
use crate::supervisor::{
    AckRefusal, EStop, ForceChannel, FrozenDetector, MomentumObserver, Persistence, SafeState,
    SafetyEvent, SafetyStatus, StopCategory,
};

/// What the supervisor asks of the law's desired motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Directive {
    /// The law's own motion (operator, admittance).
    Law,
    /// These desired joint rates (a stop ramp), rad/s (m/s).
    Ramp([f64; MAX_JOINTS]),
    /// No motion: `q_des` held.
    Hold,
    /// The relief twist, endpoint frame `[v; ω]` (m/s, rad/s).
    Relief([f64; 6]),
}

/// The supervisor's state inside the controller.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct SupervisorState {
    pub state: SafeState,
    pub event: Option<SafetyEvent>,
    /// Time since the stop began, s, and the desired joint rates it ramps down from.
    stop_elapsed_s: f64,
    stop_v0: [f64; MAX_JOINTS],
    /// The joint side.
    momentum: MomentumObserver,
    frozen_contact: FrozenDetector,
    frozen_handle: FrozenDetector,
    over: Persistence,
    zero: Persistence,
    person: Persistence,
    accel: Persistence,
    disagree: [Persistence; MAX_JOINTS],
    /// Relief: elapsed time, start position (base frame), whether the last one gave up.
    relief_elapsed_s: f64,
    relief_start: Vector3<f64>,
    relief_failed: bool,
    /// The larger valid channel's force this sample, endpoint axes, N (the relief
    /// direction), and its magnitude.
    force_endpoint: Vector3<f64>,
    force_n: f64,
    force_channel: ForceChannel,
    /// The joint-side force of this sample, base frame, N (zero when unavailable).
    joint_force_base: Vector3<f64>,
    /// The contact sensor, the handle sensor, the accelerometer found implausible since
    /// the last acknowledge (not used meanwhile).
    invalid: [bool; 3],
    /// The joint and its last reading before an encoder jump (the acknowledge rule).
    pub encoder_jump: Option<(u8, f64)>,
    /// The previous `time_s` (clock rule).
    pub prev_time_s: Option<f64>,
    pub status: SafetyStatus,
}

impl SupervisorState {
    /// Back to normal with fresh detectors (activation).
    pub(super) fn reset(&mut self) {
        *self = Self::default();
    }

    fn set_force(&mut self, f_endpoint: Vector3<f64>, n: f64, channel: ForceChannel) {
        self.force_endpoint = f_endpoint;
        self.force_n = n;
        self.force_channel = channel;
    }

    /// Restarts the momentum observer (after a brake).
    pub(super) fn momentum_reset(&mut self) {
        self.momentum.reset();
    }

    fn start_stop(&mut self, category: StopCategory, qd_des: &[f64; MAX_JOINTS]) {
        self.state = SafeState::Stopping { category };
        self.stop_elapsed_s = 0.0;
        self.stop_v0 = *qd_des;
    }

    fn latch(&mut self, e: SafetyEvent) {
        self.event.get_or_insert(e);
    }
}

impl Controller {
    /// The directive for this sample's desired motion (see the module doc).
    pub(super) fn directive(&self) -> Directive {
        let sup = &self.sup;
        match sup.state {
            SafeState::Normal => Directive::Law,
            SafeState::Stopping { .. } => {
                let ramp = self.config.supervisor.stops.ramp_s;
                let s = (1.0 - sup.stop_elapsed_s / ramp).max(0.0);
                Directive::Ramp(sup.stop_v0.map(|v| v * s))
            }
            SafeState::Braked | SafeState::Holding => Directive::Hold,
            SafeState::Relieving => {
                let v = self.config.supervisor.force.relief_speed_m_s;
                let f = sup.force_endpoint;
                let norm = f.norm();
                if norm > 0.0 && norm.is_finite() {
                    let d = f * (v / norm);
                    Directive::Relief([d.x, d.y, d.z, 0.0, 0.0, 0.0])
                } else {
                    Directive::Hold
                }
            }
        }
    }

    /// Right after validate: the stop inputs, the acknowledge rules and the brakes. Sets
    /// `sample.hold`.
    pub(super) fn stops_and_acknowledge(
        &mut self,
        sample: &mut Sample,
        m: &Measurements,
        input: &OperatorInput,
        cmd: &mut Commands,
    ) -> Result<(), Braked> {
        let n = self.n;
        // Stop inputs (maintained): an e-stop overrides everything, a protective stop
        // anything but a relief or a stop already under way.
        match input.emergency_stop {
            Some(EStop::Category0) => {
                self.sup.latch(SafetyEvent::EmergencyStop {
                    category: StopCategory::Zero,
                });
                self.sup.state = SafeState::Braked;
            }
            Some(EStop::Category1) => {
                self.sup.latch(SafetyEvent::EmergencyStop {
                    category: StopCategory::One,
                });
                if !matches!(
                    self.sup.state,
                    SafeState::Braked
                        | SafeState::Stopping {
                            category: StopCategory::One
                        }
                ) {
                    self.begin_stop(StopCategory::One, sample, m);
                }
            }
            None => {}
        }
        if input.protective_stop {
            self.sup.latch(SafetyEvent::ProtectiveStop);
            if matches!(self.sup.state, SafeState::Normal) {
                self.begin_stop(StopCategory::Two, sample, m);
            }
        }
        if sample.ack {
            self.acknowledge(sample, m, input, cmd.motor_torque.len() == n);
        }
        let braked = self.sup.state == SafeState::Braked;
        if self.safe == SafeAction::Brake || cmd.motor_torque.len() != n || braked {
            self.write_brake(cmd);
            return Err(Braked);
        }
        sample.hold = self.safe == SafeAction::Hold;
        Ok(())
    }

    /// A category 1 or 2 stop begins: the desired rates ramp down from their present value
    /// (`directive`), and the ramp starts from where the arm is (`q_des := q`, valid
    /// measurements only). The joint servos trail `q_des` while moving (the natural damping
    /// `K_nd`: a lag of about `K_nd/K_p × q̇`, 0.2 s of travel on the heavy-lift arm);
    /// without the reset the arm would travel that lag after `q_des` stopped, nearly
    /// doubling the stopping distance (0.11 m instead of the ramp's 0.06 m from 0.25 m/s).
    fn begin_stop(&mut self, category: StopCategory, sample: &Sample, m: &Measurements) {
        let v = self.qd_des;
        self.sup.start_stop(category, &v);
        if sample.valid {
            for (d, q) in self.q_des.iter_mut().zip(&m.q).take(self.n) {
                *d = *q;
            }
        }
    }

    /// The acknowledge rules (module doc of [`crate::supervisor`]).
    fn acknowledge(&mut self, sample: &Sample, m: &Measurements, input: &OperatorInput, ok: bool) {
        let latched = self.latch.is_faulted()
            || self.watchdog.latched().is_some()
            || self.sup.event.is_some()
            || self.sup.state != SafeState::Normal;
        if !latched {
            return;
        }
        let relief_level =
            self.config.supervisor.force.relief_fraction * self.config.supervisor.force.limit_n;
        let refusal = if input.emergency_stop.is_some() || input.protective_stop {
            Some(AckRefusal::StopInputActive)
        } else if !sample.valid {
            Some(AckRefusal::MeasurementsInvalid)
        } else if matches!(self.sup.event, Some(SafetyEvent::OverForce { .. }))
            && self.sup.force_n >= relief_level
        {
            Some(AckRefusal::ForceAboveRelief {
                force_n: self.sup.force_n,
            })
        } else if let Some((joint, before)) = self.sup.encoder_jump {
            let max_step = self.config.faults.encoder_jump.max_step;
            let back =
                m.q.get(joint as usize)
                    .is_some_and(|q| (q - before).abs() <= max_step);
            (!back && !input.confirm_encoders).then_some(AckRefusal::EncoderUnconfirmed { joint })
        } else {
            None
        };
        self.sup.status.ack_refused = refusal;
        if refusal.is_some() {
            return;
        }
        let reseed = self.latch.is_faulted() || self.sup.state != SafeState::Normal;
        self.latch.clear();
        self.safe = SafeAction::None;
        self.watchdog.acknowledge();
        let (prev_time, momentum) = (self.sup.prev_time_s, self.sup.momentum);
        let status = self.sup.status;
        self.sup.reset();
        self.sup.prev_time_s = prev_time;
        self.sup.momentum = momentum;
        self.sup.status = status;
        if reseed && ok {
            self.reseed(m);
        }
    }

    /// The supervise stage, after the law (see the module doc).
    pub(super) fn supervise(
        &mut self,
        sample: &Sample,
        est: &Estimates,
        law: LawOutput,
        m: &Measurements,
        cmd: &mut Commands,
    ) -> Result<LawOutput, Braked> {
        let dt = sample.dt;
        let stops = self.config.supervisor.stops;
        if let SafeState::Stopping { category } = self.sup.state {
            self.sup.stop_elapsed_s += dt;
            if self.sup.stop_elapsed_s >= stops.ramp_s {
                if category == StopCategory::Two {
                    self.sup.state = SafeState::Holding;
                } else {
                    let still = m.qd.iter().all(|v| v.abs() < stops.stopped_speed);
                    if still || self.sup.stop_elapsed_s >= stops.max_stop_s {
                        self.sup.state = SafeState::Braked;
                        self.write_brake(cmd);
                        return Err(Braked);
                    }
                }
            }
        }
        let params = &self.config.supervisor;
        self.sup.status.force_limit_n = params.force.limit_n;
        if !params.enabled {
            return Ok(law);
        }
        self.force_channels(sample, est, m);
        self.plausibility(sample, est, m);
        self.force_limit(dt, est, m);
        Ok(law)
    }

    /// Both force channels and their cross-check; fills the status and the relief
    /// direction (the larger valid channel's force, endpoint axes).
    fn force_channels(&mut self, sample: &Sample, est: &Estimates, m: &Measurements) {
        let n = self.n;
        let dt = sample.dt;
        let jc = &self.config.supervisor.joint_channel;
        let contact_ok =
            est.contact.valid && !est.contact.taring && !self.signal_invalid(Signal::ContactWrench);
        let f_contact = est.contact.contact_sensor.force;
        let contact_n = if contact_ok { f_contact.norm() } else { 0.0 };
        self.sup.status.contact_force_n = contact_n;
        let best = if contact_ok {
            f_contact
        } else {
            Vector3::zeros()
        };
        self.sup
            .set_force(best, contact_n, ForceChannel::ContactSensor);
        self.sup.status.joint_channel_valid = false;
        self.sup.status.joint_force_n = 0.0;
        self.sup.status.joint_force_bound_n = 0.0;
        self.sup.status.cross_check_ratio = 0.0;
        self.sup.joint_force_base = Vector3::zeros();
        if !jc.enabled {
            return;
        }
        let q = m.q.as_slice();
        let qd = m.qd.as_slice();
        // The torques the joints received over the last period: the load cells through
        // the actuator geometry on heavy-lift joints 1-3, the motor torque on direct drives.
        let mut tau = [0.0; MAX_JOINTS];
        tau[..n].copy_from_slice(&self.prev_motor[..n]);
        if let Some(lin) = &self.linear {
            let lc = &m.load_cell_force;
            let t = lin.base.torques_from_forces(q[0], q[1], [lc[0], lc[1]]);
            tau[0] = t[0];
            tau[1] = t[1];
            tau[2] = lc[2];
        }
        // Momentum p = M(q)·q̇ (inverse dynamics at zero velocity and gravity with q̈ = q̇),
        // then the Jacobians at the measured q.
        let zeros = [0.0; MAX_JOINTS];
        if rnea(
            &self.model,
            &mut self.data,
            q,
            &zeros[..n],
            qd,
            &Vector3::zeros(),
        )
        .is_err()
        {
            return;
        }
        let ok = self.sup.momentum.update(
            n,
            jc.observer_gain_per_s,
            dt,
            self.data.tau.as_slice(),
            &tau,
            self.data.gravity_torque.as_slice(),
        );
        if !ok || jacobians(&self.model, &mut self.data, q).is_err() {
            return;
        }
        let r = *self.sup.momentum.residual();
        let jac = &self.data.jacobian_base;
        // The sensors' wrenches on the arm, base frame about the endpoint.
        let rot = est.rot_base_sensor;
        let mut w_s = [0.0; 6];
        if contact_ok {
            let f = rot * f_contact;
            let t = rot * est.contact.contact_sensor.torque;
            w_s = [f.x, f.y, f.z, t.x, t.y, t.z];
        }
        let mut w_h = [0.0; 6];
        if jc.handle_on_arm && est.handle.valid {
            let h = &self.data.handle;
            let f = h.rotation * est.handle.contact_sensor.force;
            let arm = h.translation.vector - self.data.endpoint.translation.vector;
            let t = h.rotation * est.handle.contact_sensor.torque + arm.cross(&f);
            w_h = [f.x, f.y, f.z, t.x, t.y, t.z];
        }
        // Per joint: the external torque not explained by the handle, the one the contact
        // sensor explains, and the bound of what the joint side cannot see.
        let mut r_ext = [0.0; MAX_JOINTS];
        let mut r_sensor = [0.0; MAX_JOINTS];
        let mut friction = [0.0; MAX_JOINTS];
        let mut bound = [0.0; MAX_JOINTS];
        for c in 0..n {
            let (mut h, mut ts, mut lv, mut la) = (0.0, 0.0, 0.0, 0.0);
            for row in 0..3 {
                let (jv, jw) = (jac[(row, c)], jac[(row + 3, c)]);
                h += jv * w_h[row] + jw * w_h[row + 3];
                ts += jv * w_s[row] + jw * w_s[row + 3];
                lv += jv * jv;
                la += jw * jw;
            }
            r_ext[c] = r[c] - h;
            r_sensor[c] = ts;
            friction[c] = jc.friction.get(c).map_or(0.0, |f| f.at(tau[c], qd[c]));
            bound[c] =
                friction[c] + lv.sqrt() * jc.force_margin_n + la.sqrt() * jc.torque_margin_nm;
        }
        // Joint-side wrench W = (J_taskᵀ)⁻¹·r_ext; the part of its force the friction can
        // explain, B_F = Σ_j ‖(J_taskᵀ)⁻¹ force rows, column j‖·friction_j + force margin.
        let rows = self.model.task_rows();
        for (i, &row) in rows.iter().enumerate().take(n) {
            for c in 0..n {
                self.sys.a[c][i] = jac[(row, c)];
            }
        }
        let mut inv = [[0.0; MAX_JOINTS]; MAX_JOINTS];
        if self.sys.invert(n, self.config.solve_tolerance, &mut inv) {
            let mut f_joint = Vector3::zeros();
            let mut col_norm = [0.0; MAX_JOINTS];
            for (i, &row) in rows.iter().enumerate().take(n) {
                if row < 3 {
                    let mut w = 0.0;
                    for c in 0..n {
                        w += inv[i][c] * r_ext[c];
                        col_norm[c] += inv[i][c] * inv[i][c];
                    }
                    f_joint[row] = w;
                }
            }
            let mut b_f = jc.force_margin_n;
            for c in 0..n {
                b_f += col_norm[c].sqrt() * friction[c];
            }
            let joint_n = f_joint.norm();
            self.sup.joint_force_base = f_joint;
            self.sup.status.joint_channel_valid = true;
            self.sup.status.joint_force_n = joint_n;
            self.sup.status.joint_force_bound_n = b_f;
            // The limit acts on what the joint side proves: its force less what friction
            // and the model can explain.
            let proven = joint_n - b_f;
            if proven > contact_n && joint_n > 0.0 {
                let f = rot.inverse() * f_joint;
                self.sup.set_force(f, proven, ForceChannel::JointSide);
            }
        }
        // Cross-check per joint: r_ext_j against J_jᵀ·W_contact, within bound_j.
        if contact_ok {
            let mut worst = 0.0f64;
            let mut disagreement = None;
            for c in 0..n {
                let residual = r_ext[c] - r_sensor[c];
                let ratio = if bound[c] > 0.0 {
                    residual.abs() / bound[c]
                } else if residual == 0.0 {
                    0.0
                } else {
                    f64::INFINITY
                };
                worst = worst.max(ratio);
                if self.sup.disagree[c].update(ratio > 1.0, dt, jc.persistence_s) {
                    disagreement = disagreement.or(Some(Fault::ChannelDisagreement {
                        joint: c as u8,
                        residual,
                        bound: bound[c],
                    }));
                }
            }
            self.sup.status.cross_check_ratio = worst;
            if let Some(f) = disagreement {
                self.latch_fault(f);
            }
        } else {
            for p in &mut self.sup.disagree {
                p.reset();
            }
        }
    }

    /// Whether `signal` is not to be used: the latched fault is about it, or one of the
    /// supervisor's plausibility rules found it implausible since the last acknowledge.
    pub(super) fn signal_invalid(&self, signal: Signal) -> bool {
        let latched = match self.latch.fault() {
            Some(
                Fault::NonFinite { signal: s }
                | Fault::OutOfRange { signal: s, .. }
                | Fault::Saturated { signal: s, .. }
                | Fault::Stale { signal: s, .. }
                | Fault::Frozen { signal: s, .. }
                | Fault::Implausible { signal: s, .. },
            ) => s == signal,
            _ => false,
        };
        latched
            || match signal {
                Signal::ContactWrench => self.sup.invalid[0],
                Signal::HandleWrench => self.sup.invalid[1],
                Signal::Accelerometer => self.sup.invalid[2],
                _ => false,
            }
    }

    /// The plausibility rules of each channel.
    fn plausibility(&mut self, sample: &Sample, est: &Estimates, m: &Measurements) {
        let dt = sample.dt;
        let pp = self.config.supervisor.plausibility;
        let moving = m.qd.iter().any(|v| v.abs() > pp.moving_speed);
        let raw = |w: &crate::Wrench| {
            [
                w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
            ]
        };
        let mut found = None;
        if pp.frozen_contact
            && self
                .sup
                .frozen_contact
                .update(raw(&m.contact_wrench), moving, dt, pp.frozen_s)
        {
            found = Some((Signal::ContactWrench, Implausibility::Frozen));
        }
        if pp.frozen_handle
            && self
                .sup
                .frozen_handle
                .update(raw(&m.handle_wrench), moving, dt, pp.frozen_s)
        {
            found = found.or(Some((Signal::HandleWrench, Implausibility::Frozen)));
        }
        // A dead contact sensor: (almost) zero while the joint side says it carries the
        // payload load plus the joint-side contact force.
        if self.sup.status.joint_channel_valid {
            let f = m.contact_wrench.force;
            let zero = f.iter().all(|v| v.abs() <= pp.zero_band_n);
            let joint_contact = est.rot_base_sensor.inverse() * self.sup.joint_force_base;
            let load = (est.contact.payload_load_sensor.force + joint_contact).norm();
            if self
                .sup
                .zero
                .update(zero && load > pp.zero_load_n, dt, pp.zero_s)
            {
                found = found.or(Some((Signal::ContactWrench, Implausibility::ZeroUnderLoad)));
            }
        }
        let person = est.handle.valid && est.handle.contact_sensor.force.norm() > pp.person_force_n;
        if self.sup.person.update(person, dt, pp.person_time_s) {
            found = found.or(Some((Signal::HandleWrench, Implausibility::BeyondPerson)));
        }
        if self.config.compensation.gravity.uses_accelerometer() {
            let expected = m.base_orientation.inverse() * (-self.model.gravity);
            let off = (m.base_specific_force - expected).norm();
            // NaN (a non-finite reading) counts as bad.
            let bad = off.is_nan() || off > pp.accel_bound_m_s2;
            if self.sup.accel.update(bad, dt, pp.accel_time_s) {
                found = found.or(Some((Signal::Accelerometer, Implausibility::Gravity)));
            }
        }
        if let Some((signal, reason)) = found {
            let slot = match signal {
                Signal::ContactWrench => 0,
                Signal::HandleWrench => 1,
                _ => 2,
            };
            self.sup.invalid[slot] = true;
            self.latch_fault(Fault::Implausible { signal, reason });
        }
    }

    /// The force limit and the relief.
    fn force_limit(&mut self, dt: f64, est: &Estimates, m: &Measurements) {
        let fp = self.config.supervisor.force;
        let force = self.sup.force_n;
        let over = self
            .sup
            .over
            .update(force > fp.limit_n, dt, fp.persistence_s);
        let relief_level = fp.relief_fraction * fp.limit_n;
        let relieved = matches!(self.sup.event, Some(SafetyEvent::OverForce { .. }));
        match self.sup.state {
            SafeState::Relieving => {
                self.sup.relief_elapsed_s += dt;
                let moved = (est.p_meas - self.sup.relief_start).norm();
                // Back off to half the relief level, so that the hold that follows (its
                // servo settling, the sensor's noise) stays below it.
                if force < 0.5 * relief_level {
                    self.sup.state = SafeState::Holding;
                } else if self.sup.relief_elapsed_s >= fp.relief_timeout_s
                    || moved >= fp.relief_max_distance_m
                {
                    self.sup.state = SafeState::Holding;
                    self.sup.relief_failed = true;
                }
            }
            SafeState::Braked => {}
            SafeState::Holding if self.sup.relief_failed => {}
            // After a relief the hold keeps the force below the relief level: it backs off
            // again when the force rises over it (within the same distance and time).
            SafeState::Holding if relieved && force > relief_level => {
                self.sup.state = SafeState::Relieving;
            }
            _ if over => {
                self.sup.latch(SafetyEvent::OverForce {
                    channel: self.sup.force_channel,
                    force_n: force,
                });
                self.sup.state = SafeState::Relieving;
                self.sup.relief_elapsed_s = 0.0;
                self.sup.relief_start = est.p_meas;
                self.begin_relief(m);
            }
            _ => {}
        }
    }

    /// Drops the servo push for the relief: `q_des := q` without a transfer torque,
    /// integrators reset, the admittance restarted (the law starts from it at the next
    /// sample).
    fn begin_relief(&mut self, m: &Measurements) {
        for j in 0..self.n {
            self.transfer[j] = 0.0;
            self.qd_des[j] = 0.0;
            if let Some(&q) = m.q.get(j) {
                self.q_des[j] = q;
            }
        }
        for p in &mut self.pids {
            p.reset(0.0);
        }
        self.admittance.reset();
    }
}
