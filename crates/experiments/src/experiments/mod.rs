//! The experiment implementations, one module per experiment family.

use crate::registry::ExperimentEntry;

pub mod adept_insertion;
pub mod adept_position;
pub mod admittance_stability;
pub mod common;
pub mod environment_step;
pub mod fault_campaign;
pub mod field;
pub mod friction_extraction;
pub mod insertion;
pub mod plant;
pub mod representative_task;
pub mod ship_motion;

/// All registered experiments in thesis order.
pub static ALL: &[ExperimentEntry] = &[
    ship_motion::ENTRY,
    plant::BREAKAWAY_ENTRY,
    plant::PRESS_ENTRY,
    representative_task::ENTRY,
    friction_extraction::ENTRY,
    environment_step::ENTRY,
    insertion::FORCE_IMPACT,
    insertion::ENDPOINT_SPIRAL,
    insertion::ALIGNED_INSERTION,
    insertion::MISALIGNED_INSERTION,
    adept_position::JOINT_SINUSOIDS,
    adept_position::CARTESIAN_SQUARE,
    adept_position::FRICTION_EXTRACTION,
    adept_insertion::HORIZONTAL_IMPACT,
    adept_insertion::VERTICAL_IMPACT,
    adept_insertion::CHAMFER_INSERTION,
    adept_insertion::CORNER_SETTLING,
    adept_insertion::SLOT_SLIDING,
    adept_insertion::TWO_LUG_INSERTION,
    field::payload_identification::ENTRY,
    field::disturbance_study::ENTRY,
    field::autonomous_transport::ENTRY,
    field::slot_localisation::ENTRY,
    fault_campaign::ENTRY,
    admittance_stability::ENTRY,
];

/// The experiments that can be swept over their `[envelope]` (`heavylift sweep`).
pub static SWEEPABLE: &[crate::sweep::SweepEntry] = &[
    insertion::ALIGNED_SWEEP,
    insertion::MISALIGNED_SWEEP,
    adept_insertion::TWO_LUG_SWEEP,
];
