//! The list of experiments: name, thesis section, embedded TOML, and run function.

use crate::{ConfigError, ExperimentConfig, Outcome};

/// Error of a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// No experiment of that name.
    #[error("unknown experiment `{name}`; known: {known}")]
    Unknown {
        /// The name asked for.
        name: String,
        /// The names available.
        known: String,
    },
    /// Bad configuration or override.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The run itself failed (e.g. the plant diverged): the message says why.
    #[error("run failed: {0}")]
    Failed(String),
}

/// A run function: configuration in, outcome out.
pub type RunFn = fn(&ExperimentConfig) -> Result<Outcome, RunError>;

/// One registered experiment.
#[derive(Clone, Copy)]
pub struct ExperimentEntry {
    /// Stable kebab-case name.
    pub name: &'static str,
    /// Thesis section (e.g. `3.2.1`).
    pub section: &'static str,
    /// One-line title.
    pub title: &'static str,
    /// The embedded TOML.
    pub toml: &'static str,
    /// The run function.
    pub run: RunFn,
}

impl std::fmt::Debug for ExperimentEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExperimentEntry")
            .field("name", &self.name)
            .field("section", &self.section)
            .finish()
    }
}

/// Every experiment, in thesis order.
pub fn registry() -> &'static [ExperimentEntry] {
    crate::experiments::ALL
}

/// An experiment by name.
pub fn find(name: &str) -> Result<&'static ExperimentEntry, RunError> {
    registry()
        .iter()
        .find(|e| e.name == name)
        .ok_or_else(|| RunError::Unknown {
            name: name.to_string(),
            known: registry()
                .iter()
                .map(|e| e.name)
                .collect::<Vec<_>>()
                .join(", "),
        })
}

/// Parse the experiment's TOML, apply `overrides` (`key=value`), and run it.
pub fn run_experiment(
    name: &str,
    overrides: &[String],
) -> Result<(ExperimentConfig, Outcome), RunError> {
    let entry = find(name)?;
    let mut config = ExperimentConfig::parse(entry.name, entry.toml)?;
    for o in overrides {
        config.set(o)?;
    }
    let outcome = (entry.run)(&config)?;
    Ok((config, outcome))
}
