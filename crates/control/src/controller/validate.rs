//! Stage 1, **validate**: the period, buffer lengths, joint positions and velocities
//! (finite, in range, no encoder jump), the sequence counter and timestamp, load cells,
//! accelerometer, joystick and — in insertion mode — both force sensors. A fault latches
//! and selects a [`crate::SafeAction`]; the supervisor's `stops_and_acknowledge` then
//! handles an acknowledge and brakes when needed. The period and the clock are checked
//! here too (timing supervision, issue 14 item 3).

use heavylift_model::io::{Commands, Measurements};

use super::{Controller, Sample};
use crate::faults::{Fault, RangeLimits, Signal};
use crate::mode::{Joystick, Mode, OperatorInput};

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
    /// The validate stage: latches what it finds and returns the checked period and the
    /// sample's flags (the acknowledge and the brake decision follow in the supervisor's
    /// `stops_and_acknowledge`). The timing rules (period, clock) are the supervisor's
    /// ([`crate::supervisor::TimingParams`]); an unusable period is replaced by the nominal
    /// one, so a long period cannot make a long position step.
    pub(super) fn validate(
        &mut self,
        time_s: f64,
        period_s: f64,
        m: &Measurements,
        input: &OperatorInput,
        cmd: &mut Commands,
    ) -> Sample {
        let n = self.n;
        self.status.samples += 1;
        if cmd.motor_torque.len() != n {
            self.latch_fault(Fault::WrongLength {
                signal: Signal::MotorCommand(0),
                got: cmd.motor_torque.len() as u32,
                expected: n as u32,
            });
        }
        let timing = self.config.supervisor.timing;
        let mut timing_fault = None;
        let dt = if !(period_s.is_finite() && period_s > 0.0) {
            timing_fault = Some(Fault::NonFinite {
                signal: Signal::Period,
            });
            self.nominal_dt
        } else if !timing.accepts(period_s, self.nominal_dt) {
            timing_fault = Some(Fault::OutOfRange {
                signal: Signal::Period,
                value: period_s,
            });
            self.nominal_dt
        } else {
            period_s
        };
        if timing.check_clock {
            let clock = self.check_clock(time_s);
            timing_fault = timing_fault.or(clock);
        }
        if let Some(f) = timing_fault {
            self.latch_fault(f);
        }
        let (found, warning) = self.check(time_s, m, input);
        self.status.sensor_warning = warning;
        let ack = input.acknowledge && !self.prev_ack;
        self.prev_ack = input.acknowledge;
        let tare = input.tare && !self.prev_tare;
        self.prev_tare = input.tare;
        if let Some(f) = found {
            if let Fault::EncoderJump { joint, step } = f {
                if self.sup.encoder_jump.is_none() {
                    let before = m.q.get(joint as usize).map_or(0.0, |q| q - step);
                    self.sup.encoder_jump = Some((joint, before));
                }
            }
            self.latch_fault(f);
        }
        Sample {
            dt,
            hold: false,
            warning,
            tare,
            ack,
            valid: found.is_none() && timing_fault.is_none() && cmd.motor_torque.len() == n,
        }
    }

    /// The clock rule: `time_s` must advance by `[min, max] × nominal` per sample (the
    /// first sample after activation only sets the reference).
    fn check_clock(&mut self, time_s: f64) -> Option<Fault> {
        if !time_s.is_finite() {
            return Some(Fault::NonFinite {
                signal: Signal::Clock,
            });
        }
        let prev = self.sup.prev_time_s.replace(time_s)?;
        let advance = time_s - prev;
        // The difference of two clock readings is rounded to a few ulps of the readings: a
        // clock exactly at the edge of the range is accepted.
        let tol = 4.0 * f64::EPSILON * time_s.abs().max(prev.abs());
        if advance < 0.0 {
            Some(Fault::OutOfOrder {
                signal: Signal::Clock,
            })
        } else if advance == 0.0 {
            Some(Fault::Frozen {
                signal: Signal::Clock,
                repeats: 1,
            })
        } else if !self
            .config
            .supervisor
            .timing
            .accepts_within(advance, self.nominal_dt, tol)
        {
            Some(Fault::OutOfRange {
                signal: Signal::Clock,
                value: advance,
            })
        } else {
            None
        }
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
        // The joystick of position mode, and of the mode being entered (a switch takes
        // effect in this sample).
        if self.mode == Mode::Position || input.mode == Mode::Position {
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
