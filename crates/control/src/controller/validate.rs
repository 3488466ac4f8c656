//! Stage 1, **validate**: the period, buffer lengths, joint positions and velocities
//! (finite, in range, no encoder jump), the sequence counter and timestamp, load cells,
//! accelerometer, joystick and — in insertion mode — both force sensors. A fault latches
//! and selects a [`SafeAction`]; an acknowledge (rising edge) with valid measurements
//! clears it. A [`SafeAction::Brake`] ends the sample here.

use heavylift_model::io::{Commands, Measurements};

use super::{Braked, Controller, Sample};
use crate::faults::{Fault, RangeLimits, Signal};
use crate::mode::{Joystick, Mode, OperatorInput, SafeAction};

fn wrench_in_range(w: &crate::Wrench, f_range: f64, t_range: f64, signal: Signal) -> Option<Fault> {
    if !w.is_finite() {
        return Some(Fault::NonFinite { signal });
    }
    for v in w.force.iter() {
        if v.abs() >= f_range {
            return Some(Fault::Saturated { signal, value: *v });
        }
    }
    for v in w.torque.iter() {
        if v.abs() >= t_range {
            return Some(Fault::Saturated { signal, value: *v });
        }
    }
    None
}

impl Controller {
    /// The validate stage: latches what it finds (or clears the latch on acknowledge),
    /// brakes when the joint state cannot be trusted, and returns the checked period and
    /// the sample's flags.
    pub(super) fn validate(
        &mut self,
        time_s: f64,
        period_s: f64,
        m: &Measurements,
        input: &OperatorInput,
        cmd: &mut Commands,
    ) -> Result<Sample, Braked> {
        let n = self.n;
        self.status.samples += 1;
        if cmd.motor_torque.len() != n {
            self.latch_fault(Fault::WrongLength {
                signal: Signal::MotorCommand(0),
                got: cmd.motor_torque.len() as u32,
                expected: n as u32,
            });
        }
        let dt = if period_s.is_finite() && period_s > 0.0 {
            period_s
        } else {
            self.latch_fault(Fault::NonFinite {
                signal: Signal::Period,
            });
            self.nominal_dt
        };
        let (found, warning) = self.check(time_s, m, input);
        self.status.sensor_warning = warning;
        let ack = input.acknowledge && !self.prev_ack;
        self.prev_ack = input.acknowledge;
        let tare = input.tare && !self.prev_tare;
        self.prev_tare = input.tare;
        match found {
            Some(f) => self.latch_fault(f),
            None => {
                if ack && (self.latch.is_faulted() || self.watchdog.latched().is_some()) {
                    let was = self.latch.is_faulted();
                    self.latch.clear();
                    self.safe = SafeAction::None;
                    self.watchdog.acknowledge();
                    if was && cmd.motor_torque.len() == n {
                        self.reseed(m);
                    }
                }
            }
        }
        if self.safe == SafeAction::Brake || cmd.motor_torque.len() != n {
            self.write_brake(cmd);
            return Err(Braked);
        }
        Ok(Sample {
            dt,
            hold: self.safe == SafeAction::Hold,
            warning,
            tare,
        })
    }

    /// Validation without latching (activation).
    pub(super) fn probe(&mut self, m: &Measurements) -> Option<Fault> {
        let n = self.n;
        if m.q.len() != n {
            return Some(Fault::WrongLength {
                signal: Signal::JointPosition(0),
                got: m.q.len() as u32,
                expected: n as u32,
            });
        }
        if m.qd.len() != n {
            return Some(Fault::WrongLength {
                signal: Signal::JointVelocity(0),
                got: m.qd.len() as u32,
                expected: n as u32,
            });
        }
        let cells = self.config.actuation.load_cells();
        if m.load_cell_force.len() < cells {
            return Some(Fault::WrongLength {
                signal: Signal::LoadCell(0),
                got: m.load_cell_force.len() as u32,
                expected: cells as u32,
            });
        }
        let fc = &self.config.faults;
        for (j, mj) in self.model.joints.iter().enumerate() {
            let r = RangeLimits {
                min: mj.lower - fc.joint_range_margin,
                max: mj.upper + fc.joint_range_margin,
            };
            if let Err(f) = r.check(Signal::JointPosition(j as u8), m.q[j]) {
                return Some(f);
            }
            let v = mj.velocity_limit * fc.velocity_limit_factor;
            let rv = RangeLimits { min: -v, max: v };
            if let Err(f) = rv.check(Signal::JointVelocity(j as u8), m.qd[j]) {
                return Some(f);
            }
        }
        for k in 0..cells {
            if let Err(f) = RangeLimits::check_saturation(
                Signal::LoadCell(k as u8),
                m.load_cell_force[k],
                fc.load_cell_range_n,
            ) {
                return Some(f);
            }
        }
        None
    }

    /// Full per-sample validation: returns (first fault found, warning).
    fn check(
        &mut self,
        time_s: f64,
        m: &Measurements,
        input: &OperatorInput,
    ) -> (Option<Fault>, Option<Fault>) {
        let mut found = self.probe(m);
        if let Some(f @ Fault::WrongLength { .. }) = found {
            return (Some(f), None);
        }
        // Encoder jumps (every detector sees every sample so their history stays current).
        for (j, e) in self.encoders.iter_mut().enumerate() {
            if let Err(f) = e.check(m.q[j]) {
                found = found.or(Some(f));
            }
        }
        if let Err(f) = self.stale.check_sequence(m.seq) {
            found = found.or(Some(f));
        }
        if self.config.faults.check_timestamp {
            if let Err(f) = self.stale.check_timestamp(time_s, m.time_s) {
                found = found.or(Some(f));
            }
        }
        let fc = self.config.faults;
        if self.config.compensation.gravity.uses_accelerometer() {
            let a = m.base_specific_force;
            if !a.iter().all(|v| v.is_finite()) {
                found = found.or(Some(Fault::NonFinite {
                    signal: Signal::Accelerometer,
                }));
            } else if a.norm() > fc.accelerometer_max_m_s2 {
                found = found.or(Some(Fault::OutOfRange {
                    signal: Signal::Accelerometer,
                    value: a.norm(),
                }));
            }
        }
        if self.mode == Mode::Position {
            let finite = match input.joystick {
                Joystick::None => true,
                Joystick::Cartesian(x) => x.iter().all(|v| v.is_finite()),
                Joystick::Joint(v) => v.iter().all(|v| v.is_finite()),
            };
            if !finite {
                found = found.or(Some(Fault::NonFinite {
                    signal: Signal::Joystick,
                }));
            }
        }
        let wd = &self.config.watchdog;
        let sensor = wrench_in_range(
            &m.handle_wrench,
            fc.handle_force_range_n,
            fc.handle_torque_range_nm,
            Signal::HandleWrench,
        )
        .or_else(|| {
            wrench_in_range(
                &m.contact_wrench,
                wd.sensor_force_range_n,
                wd.sensor_torque_range_nm,
                Signal::ContactWrench,
            )
        });
        let mut warning = None;
        if sensor.is_some() {
            if self.mode == Mode::Insertion {
                found = found.or(sensor);
            } else {
                warning = sensor;
            }
        }
        (found, warning)
    }
}
