//! The experiment implementations, one module per experiment family.

use crate::registry::ExperimentEntry;

pub mod environment_step;
pub mod plant;

/// All registered experiments in thesis order.
pub static ALL: &[ExperimentEntry] = &[
    plant::BREAKAWAY_ENTRY,
    plant::PRESS_ENTRY,
    environment_step::ENTRY,
];
