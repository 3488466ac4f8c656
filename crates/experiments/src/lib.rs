//! # heavylift-experiments
//!
//! Every experiment of the thesis's chapters 3 and 4 (and the plant and tuning checks) as a
//! named, parameterised, deterministic run. An experiment is:
//!
//! - a TOML file in the repository's `experiments/` folder, embedded in the binary, holding
//!   every parameter of the run and the thesis's own values for comparison (`[thesis]`);
//! - a `run` function in this crate that reads the typed parameters, drives the controller
//!   against the plant, and returns an [`Outcome`]: metrics, checks, time series and plots.
//!
//! Every parameter can be overridden by its dotted path ([`config::apply_override`]); an
//! unknown key or a value of the wrong type is an error that names the key. Randomness only
//! comes from the `seed` parameter, so the same inputs give the same output bit for bit.
//!
//! The JSON form of an outcome ([`Outcome::to_json`]) is the convention of
//! `docs/conventions.md` section 1.

pub mod config;
pub mod display;
pub mod experiments;
pub mod headline;
pub mod metrics;
pub mod operator;
pub mod outcome;
pub mod output;
pub mod plot;
pub mod progress;
pub mod registry;
pub mod rig;
pub mod sweep;
pub mod thesis;

pub use config::{apply_override, ConfigError, ExperimentConfig};
pub use outcome::{Check, MetricValue, Outcome, Plot, Series};
pub use registry::{find, registry, run_experiment, ExperimentEntry, RunError};
