//! The list of experiments: name, thesis section, embedded TOML, and run function.

use crate::{ConfigError, ExperimentConfig, Outcome};

/// Error of a run.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// No experiment of that name.
    #[error("unknown experiment `{name}`{hint}; known: {known}")]
    Unknown {
        /// The name asked for.
        name: String,
        /// `; did you mean `x`?` when a known name is close, else empty.
        hint: String,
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
            hint: did_you_mean(name, registry().iter().map(|e| e.name))
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_default(),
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
    config.check_step_budget()?;
    let outcome = crate::plot::with_palette(|| (entry.run)(&config))?;
    Ok((config, outcome))
}

/// The candidate closest to `given` when it is close enough to be a likely typo
/// (normalised Damerau-Levenshtein similarity ≥ 0.7, or `given` a prefix or part of one
/// candidate only).
pub fn did_you_mean<'a>(
    given: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<&'a str> {
    let given_l = given.to_ascii_lowercase();
    let cands: Vec<&'a str> = candidates.into_iter().collect();
    let containing: Vec<&'a str> = cands
        .iter()
        .copied()
        .filter(|c| given_l.len() >= 3 && c.to_ascii_lowercase().contains(&given_l))
        .collect();
    if containing.len() == 1 {
        return Some(containing[0]);
    }
    cands
        .into_iter()
        .map(|c| {
            (
                strsim::normalized_damerau_levenshtein(&given_l, &c.to_ascii_lowercase()),
                c,
            )
        })
        .filter(|(s, _)| *s >= 0.7)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, c)| c)
}

/// The largest robot file [`load_robot`] reads (robot files are a few kB).
const MAX_ROBOT_FILE_BYTES: u64 = 1 << 20;

/// Load a robot by built-in name or path, refusing a path that is not a regular file of at
/// most 1 MiB (so `heavylift model /dev/zero` is an error, not a read until out of memory),
/// with "did you mean" for a mistyped built-in name.
pub fn load_robot(name_or_path: &str) -> Result<heavylift_model::Model, String> {
    let builtin = heavylift_model::BUILTIN_ROBOTS
        .iter()
        .any(|(n, _)| *n == name_or_path);
    let path = std::path::Path::new(name_or_path);
    if !builtin {
        if path.exists() {
            let meta = std::fs::metadata(path).map_err(|e| format!("{name_or_path}: {e}"))?;
            if !meta.is_file() {
                return Err(format!("{name_or_path}: not a regular file"));
            }
            if meta.len() > MAX_ROBOT_FILE_BYTES {
                return Err(format!(
                    "{name_or_path}: {} bytes is too large for a robot file (at most 1 MiB)",
                    meta.len()
                ));
            }
        } else {
            let names = heavylift_model::BUILTIN_ROBOTS.iter().map(|(n, _)| *n);
            if let Some(s) = did_you_mean(name_or_path, names) {
                return Err(format!(
                    "`{name_or_path}` is not a built-in robot nor an existing file; did you mean `{s}`?"
                ));
            }
        }
    }
    heavylift_model::load(name_or_path).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_typo_gets_the_close_name_and_nonsense_gets_none() {
        let names = ["force-impact", "endpoint-spiral", "ship-motion"];
        assert_eq!(did_you_mean("force-imapct", names), Some("force-impact"));
        assert_eq!(did_you_mean("spiral", names), Some("endpoint-spiral"));
        assert_eq!(did_you_mean("Ship-Motion", names), Some("ship-motion"));
        assert_eq!(did_you_mean("zzzz", names), None);
        let e = find("force-imapct").unwrap_err().to_string();
        assert!(e.contains("did you mean `force-impact`"), "{e}");
    }
}
