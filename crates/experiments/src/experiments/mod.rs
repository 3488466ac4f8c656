//! The experiment implementations, one module per experiment family.

use crate::registry::ExperimentEntry;

/// All registered experiments in thesis order.
pub static ALL: &[ExperimentEntry] = &[];
