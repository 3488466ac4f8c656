//! Stage 4, **supervise**: the safety supervisor, apart from the control law. It sees the
//! sample's validated measurements, the estimates and the law's joint torques before
//! anything reaches the actuators, and may override them (today: a pass-through).

use heavylift_model::io::{Commands, Measurements};

use super::{Braked, Controller, Estimates, LawOutput, Sample};

impl Controller {
    /// The supervise stage: returns the joint torques to send on (or brakes).
    pub(super) fn supervise(
        &mut self,
        _sample: &Sample,
        _est: &Estimates,
        law: LawOutput,
        _m: &Measurements,
        _cmd: &mut Commands,
    ) -> Result<LawOutput, Braked> {
        Ok(law)
    }
}
