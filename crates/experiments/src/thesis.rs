//! The thesis's own values that an experiment is compared with, read from the experiment's
//! `[thesis]` section:
//!
//! ```toml
//! [thesis]
//! figures = "Figures 19-21"
//! [[thesis.values]]
//! metric = "max_tracking_error_m.compensated"
//! value = 0.016
//! unit = "m"
//! source = "3.2.1, Figure 20"
//! ```

use serde::{Deserialize, Serialize};

use crate::ExperimentConfig;

/// One thesis value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThesisValue {
    /// The metric name it compares with.
    pub metric: String,
    /// The thesis's number (absent where the thesis states only a qualitative result).
    #[serde(default)]
    pub value: Option<f64>,
    /// A qualitative statement, when there is no number.
    #[serde(default)]
    pub text: Option<String>,
    /// Unit.
    #[serde(default)]
    pub unit: String,
    /// Where in the thesis.
    pub source: String,
}

/// The `[thesis]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ThesisSection {
    /// Figures the experiment mirrors.
    #[serde(default)]
    pub figures: String,
    /// Values.
    #[serde(default)]
    pub values: Vec<ThesisValue>,
}

/// Read the `[thesis]` section of a configuration (empty when absent or malformed; a test
/// checks every embedded file parses).
pub fn thesis_section(config: &ExperimentConfig) -> Result<ThesisSection, String> {
    match config.table.get("thesis") {
        None => Ok(ThesisSection::default()),
        Some(v) => ThesisSection::deserialize(v.clone()).map_err(|e| e.to_string()),
    }
}
