//! Live retuning while the controller runs (the operator station's sliders and switches):
//! the admittance law, both dead bands and the friction-compensation switches, changed
//! between two samples without a bump.
//!
//! * The admittance gains and k_U move toward their new values at the law's own rate limits
//!   ([`AdmittanceParams::user_gain_rate_per_s`], [`AdmittanceParams::admittance_rate_per_s`]):
//!   the desired twist changes smoothly and `q_des` is continuous.
//! * A dead band acts on the next sample (its output is continuous in the wrench; a change
//!   of width shifts the output by at most the change).
//! * Switching the feed-forward friction model or the observers' compensation on or off
//!   would step the joint torque by the compensation it adds or removes; that step is
//!   carried over as the same decaying transfer torque a mode switch uses
//!   (`mode_switch.transfer_decay_s`), so the commanded torque is continuous.
//!
//! Not real-time: call it between samples from the thread that owns the controller.

use heavylift_model::io::Measurements;

use super::Controller;
use crate::admittance::AdmittanceParams;
use crate::deadband::WrenchDeadbandParams;
use crate::ParamError;
use heavylift_model::friction::FrictionInput;

/// The parameters [`Controller::retune`] changes live.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiveTuning {
    /// The admittance law (gains, k_U, speed limits, sensor mounts).
    pub admittance: AdmittanceParams,
    /// Dead band of the user handle sensor.
    pub handle_deadband: WrenchDeadbandParams,
    /// Dead band of the payload contact sensor.
    pub contact_deadband: WrenchDeadbandParams,
    /// Apply the Friedland-Park observers' compensation (position mode).
    pub observers: bool,
    /// Apply the feed-forward friction model (insertion mode).
    pub feedforward: bool,
}

impl Controller {
    /// The live-tunable parameters in effect.
    pub fn live_tuning(&self) -> LiveTuning {
        LiveTuning {
            admittance: *self.admittance.params(),
            handle_deadband: self.config.handle_deadband,
            contact_deadband: self.config.contact_deadband,
            observers: self.config.compensation.observers,
            feedforward: self.config.compensation.feedforward,
        }
    }

    /// Changes the live-tunable parameters without a bump (see the module documentation).
    /// `m` is the latest measurement (used to evaluate the feed-forward being switched).
    /// Every value is validated first; on an error nothing changes and the error names the
    /// field (`admittance.user_gain`, `handle_deadband.force.width`, ...).
    pub fn retune(&mut self, t: &LiveTuning, m: &Measurements) -> Result<(), ParamError> {
        t.admittance
            .validate()
            .map_err(|e| e.within("admittance"))?;
        t.handle_deadband
            .validate()
            .map_err(|e| e.within("handle_deadband"))?;
        t.contact_deadband
            .validate()
            .map_err(|e| e.within("contact_deadband"))?;
        // Validates (naming `admittance.<field>`) before it changes anything.
        self.admittance.set_params(t.admittance)?;
        self.config.handle_deadband = t.handle_deadband;
        self.config.contact_deadband = t.contact_deadband;
        let c = self.config.compensation;
        if c.observers == t.observers && c.feedforward == t.feedforward {
            return Ok(());
        }
        // The friction compensation before and after the switch, per joint; the difference
        // becomes transfer torque (decaying), so the commanded torque does not step.
        let q2 = m.q.get(1).copied().unwrap_or(0.0);
        let hold = self.safe == super::SafeAction::Hold;
        for j in 0..self.n {
            let observer = self.observer_out[j].torque_nm * (1.0 - self.blend);
            let ff = match (
                self.feedforward.get(j).and_then(|f| f.as_ref()),
                m.qd.get(j),
            ) {
                (Some(f), Some(&qd)) => {
                    self.blend
                        * f.torque(&FrictionInput {
                            velocity: qd,
                            motor_torque: self.prev_motor[j],
                            load_force: 0.0,
                            q2,
                        })
                }
                _ => 0.0,
            };
            let has_observer = self.observers.get(j).is_some_and(|o| o.is_some());
            let applied = |obs_on: bool, ff_on: bool| {
                if hold {
                    return 0.0;
                }
                let mut s = 0.0;
                if obs_on && has_observer {
                    s += observer;
                }
                if ff_on && self.blend > 0.0 {
                    s += ff;
                }
                s
            };
            let before = applied(c.observers, c.feedforward);
            let after = applied(t.observers, t.feedforward);
            if (before - after).is_finite() {
                self.transfer[j] += before - after;
            }
        }
        self.config.compensation.observers = t.observers;
        self.config.compensation.feedforward = t.feedforward;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ControllerConfig;
    use heavylift_model::io::{Commands, Measurements};

    #[test]
    fn a_bad_value_is_refused_naming_the_field_and_changes_nothing() {
        let model = heavylift_model::builtin("heavy-lift-light").unwrap();
        let mut c =
            Controller::configure(model.clone(), ControllerConfig::heavy_lift_light()).unwrap();
        let mut m = Measurements::new(&model, 3);
        m.q.copy_from_slice(&[0.0, -1.0, 1.05, 1.0, 0.5, 0.0]);
        let mut cmd = Commands::new(&model);
        c.activate(&m).unwrap();
        c.update(0.0, 1e-3, &m, &Default::default(), &mut cmd);
        let before = c.live_tuning();
        let mut t = before;
        t.admittance.user_gain = 500.0;
        t.handle_deadband.force.width = 1.0;
        let e = c.retune(&t, &m).unwrap_err();
        assert!(e.to_string().contains("admittance.user_gain"), "{e}");
        assert_eq!(c.live_tuning(), before);
        let mut t = before;
        t.contact_deadband.force.width = -1.0;
        let e = c.retune(&t, &m).unwrap_err();
        assert!(e.to_string().contains("contact_deadband.force"), "{e}");
        // A valid change is taken.
        let mut t = before;
        t.admittance.user_gain = 2.0;
        t.feedforward = !before.feedforward;
        c.retune(&t, &m).unwrap();
        assert_eq!(c.live_tuning().admittance.user_gain, 2.0);
        assert_eq!(c.live_tuning().feedforward, !before.feedforward);
    }
}
