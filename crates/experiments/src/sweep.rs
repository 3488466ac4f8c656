//! Randomised sweeps: many trials of one experiment over its `[envelope]`, summarised as
//! insertion benchmarks report them (success rate with its Wilson 95 % interval, failures by
//! kind, p50 / p95 / max of time and force).
//!
//! An experiment that can be randomised registers a [`SweepEntry`] ([`entries`]): a trial
//! function that draws one start, plant, sensor and operator from the experiment's
//! `[envelope]` with a given seed, runs it with the perceiving operator and classifies the
//! result ([`TrialOutcome`]). Trial `i` of a sweep with seed `S` uses the seed
//! [`trial_seed`]`(S, i)` and nothing else, so a trial is the same whichever shard, job or
//! machine runs it; a sweep can be cut into shards (`--shard I/K`: the trials `i ≡ I mod K`)
//! and the shards' outputs merged ([`SweepResult::merge`]) into exactly the object of the
//! whole sweep (but for `wall_s`, the sum of the shards').
//!
//! Threads: [`run_sweep`] runs the trials on `jobs` scoped threads (std only: a work counter
//! and a result list; no pool crate is needed for a few hundred independent runs).

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

use crate::plot::{render, Chart, PlotSeries};
use crate::registry::RunError;
use crate::ExperimentConfig;

/// How one trial ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialOutcome {
    /// Inserted, seated at the end, within the force limit and without a fault.
    pub success: bool,
    /// The failure kind when not (`None` on success), e.g. `one_lug_entered`.
    pub failure: Option<String>,
    /// Insertion time (from the operator's start to the start of the held insertion), s;
    /// `None` when not inserted.
    pub insertion_time_s: Option<f64>,
    /// Largest true contact force of the run (control rate, impacts included), N.
    pub peak_contact_force_n: f64,
    /// Largest contact force averaged over the experiment's force window, N.
    pub sustained_contact_force_n: f64,
    /// The trial's position on the start plane (see [`SweepEntry::start_plane_axes`]).
    pub start_plane: [f64; 2],
    /// Simulated time of the trial, s (trials stop once decided).
    pub simulated_s: f64,
    /// One line on what happened (operator phases, retries).
    pub note: String,
}

/// One trial of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Index in the sweep.
    pub index: usize,
    /// Its seed ([`trial_seed`]).
    pub seed: u64,
    /// The values drawn from the envelope, by name.
    pub sampled: BTreeMap<String, f64>,
    /// The outcome.
    pub outcome: TrialOutcome,
}

/// A trial function: the experiment's configuration (after `--set`) and the trial's seed
/// in, the drawn values and the outcome out.
pub type TrialFn =
    fn(&ExperimentConfig, u64) -> Result<(BTreeMap<String, f64>, TrialOutcome), RunError>;

/// The full outcome of one trial (metrics, recorded series, plots), for looking into it.
pub type DetailFn = fn(&ExperimentConfig, u64) -> Result<crate::Outcome, RunError>;

/// A randomisable experiment.
#[derive(Clone, Copy)]
pub struct SweepEntry {
    /// The experiment's name.
    pub name: &'static str,
    /// Axis labels of the start-plane picture (the trial's `start_plane` coordinates).
    pub start_plane_axes: [&'static str; 2],
    /// The trial function.
    pub trial: TrialFn,
    /// One trial in full (`heavylift sweep NAME --trial I --out DIR`).
    pub detail: DetailFn,
}

impl std::fmt::Debug for SweepEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SweepEntry")
            .field("name", &self.name)
            .finish()
    }
}

/// Every randomisable experiment.
pub fn entries() -> &'static [SweepEntry] {
    crate::experiments::SWEEPABLE
}

/// The sweep entry of `name`.
pub fn entry(name: &str) -> Result<&'static SweepEntry, RunError> {
    entries().iter().find(|e| e.name == name).ok_or_else(|| {
        RunError::Failed(format!(
            "`{name}` cannot be swept; these can: {}",
            entries()
                .iter()
                .map(|e| e.name)
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
}

/// The seed of trial `index` of a sweep with seed `seed` (SplitMix64 of both).
pub fn trial_seed(seed: u64, index: usize) -> u64 {
    let mut z = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(
        (index as u64)
            .wrapping_add(1)
            .wrapping_mul(0xD1B5_4A32_D192_ED03),
    );
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// What to sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepOptions {
    /// The experiment.
    pub experiment: String,
    /// Trials of the whole sweep.
    pub trials: usize,
    /// The sweep's seed.
    pub seed: u64,
    /// Threads. At least 1.
    pub jobs: usize,
    /// This process's shard `(index, count)`: the trials `i ≡ index (mod count)`.
    pub shard: Option<(usize, usize)>,
    /// `--set key=value` overrides applied to the experiment's TOML before every trial.
    pub set: Vec<String>,
}

/// A sweep's trials and what they sum to.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepResult {
    /// The experiment.
    pub experiment: String,
    /// The sweep's seed.
    pub seed: u64,
    /// The overrides.
    pub set: Vec<String>,
    /// Trials of the whole sweep (all shards).
    pub sweep_trials: usize,
    /// The shard, if this is one.
    pub shard: Option<(usize, usize)>,
    /// Axis labels of the start plane.
    pub start_plane_axes: [String; 2],
    /// The trials run, by index.
    pub trials: Vec<TrialRecord>,
    /// Wall time, s.
    pub wall_s: f64,
}

/// Wilson score interval of `k` successes in `n` trials at 95 % (z = 1.96); `[0, 1]` for
/// `n = 0`.
pub fn wilson_95(k: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054_f64;
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    [(c - h).max(0.0), (c + h).min(1.0)]
}

/// The `q`-quantile (0..=1) of `v` by linear interpolation between order statistics
/// (Hyndman-Fan type 7, the default of R and NumPy); `None` for an empty list.
pub fn quantile(v: &[f64], q: f64) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let h = (s.len() - 1) as f64 * q.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    Some(s[lo] + (h - lo as f64) * (s[hi] - s[lo]))
}

fn summary(v: &[f64]) -> Value {
    json!({
        "p50": quantile(v, 0.5),
        "p95": quantile(v, 0.95),
        "max": quantile(v, 1.0),
        "count": v.len(),
    })
}

impl SweepResult {
    /// Successful trials.
    pub fn successes(&self) -> usize {
        self.trials.iter().filter(|t| t.outcome.success).count()
    }

    /// Success rate (0 for no trials).
    pub fn success_rate(&self) -> f64 {
        if self.trials.is_empty() {
            0.0
        } else {
            self.successes() as f64 / self.trials.len() as f64
        }
    }

    /// Failures by kind.
    pub fn failures(&self) -> BTreeMap<String, usize> {
        let mut m = BTreeMap::new();
        for t in &self.trials {
            if let Some(k) = &t.outcome.failure {
                *m.entry(k.clone()).or_insert(0) += 1;
            }
        }
        m
    }

    /// Insertion times of the successful trials, s.
    pub fn insertion_times(&self) -> Vec<f64> {
        self.trials
            .iter()
            .filter(|t| t.outcome.success)
            .filter_map(|t| t.outcome.insertion_time_s)
            .collect()
    }

    /// The JSON object of `heavylift sweep --json` (see the README): `experiment`, `trials`,
    /// `successes`, `success_rate`, `wilson_95`, `failures`, `metrics` (p50 / p95 / max of
    /// `insertion_time_s` over the successes, and of `peak_contact_force_n` and
    /// `sustained_contact_force_n` over all trials), `wall_s`, `trial` (each trial's index,
    /// seed, sampled values and outcome), and what is needed to merge shards: `seed`, `set`,
    /// `sweep_trials`, `shard` (`"I/K"` or null), `start_plane_axes`.
    pub fn to_json(&self) -> Value {
        let peak: Vec<f64> = self
            .trials
            .iter()
            .map(|t| t.outcome.peak_contact_force_n)
            .collect();
        let sustained: Vec<f64> = self
            .trials
            .iter()
            .map(|t| t.outcome.sustained_contact_force_n)
            .collect();
        json!({
            "experiment": self.experiment,
            "trials": self.trials.len(),
            "successes": self.successes(),
            "success_rate": self.success_rate(),
            "wilson_95": wilson_95(self.successes(), self.trials.len()),
            "failures": self.failures(),
            "metrics": {
                "insertion_time_s": summary(&self.insertion_times()),
                "peak_contact_force_n": summary(&peak),
                "sustained_contact_force_n": summary(&sustained),
            },
            "wall_s": self.wall_s,
            "seed": self.seed,
            "set": self.set,
            "sweep_trials": self.sweep_trials,
            "shard": self.shard.map(|(i, k)| format!("{i}/{k}")),
            "start_plane_axes": self.start_plane_axes,
            "trial": self.trials,
        })
    }

    /// Reads the object of [`Self::to_json`] back (the summary fields are recomputed from
    /// the trials, not trusted).
    pub fn from_json(v: &Value) -> Result<Self, String> {
        let s = |k: &str| -> Result<&Value, String> {
            v.get(k).ok_or_else(|| format!("missing field `{k}`"))
        };
        let experiment = s("experiment")?
            .as_str()
            .ok_or("`experiment` is not a string")?
            .to_string();
        let seed = s("seed")?.as_u64().ok_or("`seed` is not an integer")?;
        let sweep_trials = s("sweep_trials")?
            .as_u64()
            .ok_or("`sweep_trials` is not an integer")? as usize;
        let set: Vec<String> =
            serde_json::from_value(s("set")?.clone()).map_err(|e| format!("`set`: {e}"))?;
        let axes: [String; 2] = serde_json::from_value(s("start_plane_axes")?.clone())
            .map_err(|e| format!("`start_plane_axes`: {e}"))?;
        let shard = match s("shard")? {
            Value::Null => None,
            Value::String(t) => Some(parse_shard(t)?),
            _ => return Err("`shard` is neither null nor \"I/K\"".into()),
        };
        let trials: Vec<TrialRecord> =
            serde_json::from_value(s("trial")?.clone()).map_err(|e| format!("`trial`: {e}"))?;
        let wall_s = s("wall_s")?.as_f64().ok_or("`wall_s` is not a number")?;
        Ok(Self {
            experiment,
            seed,
            set,
            sweep_trials,
            shard,
            start_plane_axes: axes,
            trials,
            wall_s,
        })
    }

    /// Joins shards into the whole sweep: the same experiment, seed, overrides and size, and
    /// every trial index of the sweep exactly once. `wall_s` is the sum of the parts'.
    pub fn merge(parts: Vec<SweepResult>) -> Result<SweepResult, String> {
        let first = parts.first().ok_or("nothing to merge")?.clone();
        let mut trials = Vec::new();
        let mut wall = 0.0;
        for p in &parts {
            if p.experiment != first.experiment
                || p.seed != first.seed
                || p.set != first.set
                || p.sweep_trials != first.sweep_trials
            {
                return Err(format!(
                    "the parts are of different sweeps: {} seed {} {:?} ({} trials) and {} seed {} {:?} ({} trials)",
                    first.experiment, first.seed, first.set, first.sweep_trials,
                    p.experiment, p.seed, p.set, p.sweep_trials
                ));
            }
            trials.extend(p.trials.iter().cloned());
            wall += p.wall_s;
        }
        trials.sort_by_key(|t| t.index);
        for (i, t) in trials.iter().enumerate() {
            if t.index != i {
                return Err(if t.index < i {
                    format!("trial {} appears twice", t.index)
                } else {
                    format!("trial {i} is missing")
                });
            }
        }
        if trials.len() != first.sweep_trials {
            return Err(format!(
                "{} of the sweep's {} trials present",
                trials.len(),
                first.sweep_trials
            ));
        }
        Ok(SweepResult {
            shard: None,
            trials,
            wall_s: wall,
            ..first
        })
    }

    /// The trials on the start plane, coloured by outcome (one series per outcome kind), as
    /// SVG.
    pub fn start_plane_svg(&self) -> String {
        let mut kinds: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
        for t in &self.trials {
            let k = match &t.outcome.failure {
                None if t.outcome.success => "inserted".to_string(),
                None => "failed".to_string(),
                Some(f) => f.replace('_', " "),
            };
            let [x, y] = t.outcome.start_plane;
            kinds.entry(k).or_default().push((x, y));
        }
        // Successes first, so that the failures are drawn over them.
        let mut series = Vec::new();
        if let Some(ok) = kinds.remove("inserted") {
            series.push(PlotSeries::points(&format!("inserted ({})", ok.len()), ok));
        }
        for (k, pts) in kinds {
            series.push(PlotSeries::points(&format!("{k} ({})", pts.len()), pts));
        }
        let n = self.trials.len();
        let [lo, hi] = wilson_95(self.successes(), n);
        render(&Chart {
            title: format!(
                "{}: {} of {n} inserted ({:.1} %, 95 % CI {:.1}-{:.1} %)",
                self.experiment,
                self.successes(),
                100.0 * self.success_rate(),
                100.0 * lo,
                100.0 * hi
            ),
            x_label: self.start_plane_axes[0].clone(),
            y_label: self.start_plane_axes[1].clone(),
            series,
            ..Chart::default()
        })
    }
}

/// Parses `I/K` with `I < K` and `K ≥ 1`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, k) = s
        .split_once('/')
        .ok_or_else(|| format!("shard `{s}` is not of the form I/K"))?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| format!("shard index `{i}` is not a whole number"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("shard count `{k}` is not a whole number"))?;
    if k == 0 || i >= k {
        return Err(format!("shard {i}/{k}: need 0 <= I < K"));
    }
    Ok((i, k))
}

/// The configuration of a sweep of `experiment` with `set` applied.
pub fn sweep_config(experiment: &str, set: &[String]) -> Result<ExperimentConfig, RunError> {
    let registered = crate::find(experiment)?;
    let mut config = ExperimentConfig::parse(registered.name, registered.toml)?;
    for o in set {
        config.set(o)?;
    }
    Ok(config)
}

/// Trial `index` of the sweep `opts` in full (its outcome with series and plots) and the
/// configuration it ran with.
pub fn trial_detail(
    opts: &SweepOptions,
    index: usize,
) -> Result<(ExperimentConfig, crate::Outcome), RunError> {
    let e = entry(&opts.experiment)?;
    let config = sweep_config(&opts.experiment, &opts.set)?;
    let out = (e.detail)(&config, trial_seed(opts.seed, index))?;
    Ok((config, out))
}

/// Runs a sweep (or one shard of it) on `opts.jobs` threads; `on_trial` is called after each
/// trial (from the worker threads, in completion order).
pub fn run_sweep(
    opts: &SweepOptions,
    on_trial: &(dyn Fn(&TrialRecord) + Sync),
) -> Result<SweepResult, RunError> {
    let start = std::time::Instant::now();
    let e = entry(&opts.experiment)?;
    let config = sweep_config(&opts.experiment, &opts.set)?;
    let indices: Vec<usize> = match opts.shard {
        None => (0..opts.trials).collect(),
        Some((i, k)) => (0..opts.trials).filter(|t| t % k == i).collect(),
    };
    let next = AtomicUsize::new(0);
    let out: Mutex<Vec<Result<TrialRecord, RunError>>> = Mutex::new(Vec::new());
    let jobs = opts.jobs.max(1).min(indices.len().max(1));
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(&index) = indices.get(k) else {
                    break;
                };
                let seed = trial_seed(opts.seed, index);
                let r = (e.trial)(&config, seed).map(|(sampled, outcome)| TrialRecord {
                    index,
                    seed,
                    sampled,
                    outcome,
                });
                if let Ok(t) = &r {
                    on_trial(t);
                }
                let failed = r.is_err();
                out.lock().unwrap_or_else(|p| p.into_inner()).push(r);
                if failed {
                    // Let the other workers finish their trial; no new ones.
                    next.store(indices.len(), Ordering::Relaxed);
                    break;
                }
            });
        }
    });
    let mut trials = Vec::with_capacity(indices.len());
    for r in out.into_inner().unwrap_or_else(|p| p.into_inner()) {
        trials.push(r?);
    }
    trials.sort_by_key(|t| t.index);
    Ok(SweepResult {
        experiment: opts.experiment.clone(),
        seed: opts.seed,
        set: opts.set.clone(),
        sweep_trials: opts.trials,
        shard: opts.shard,
        start_plane_axes: e.start_plane_axes.map(String::from),
        trials,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// One sweep trial as an [`Outcome`](crate::outcome::Outcome): the drawn values as
/// `sampled.NAME` (unit from the name's unit token; `redraws` counts; the rest are ratios,
/// coefficients or a side's sign), then `success`, `insertion_time_s`, `peak_contact_force_n`,
/// `sustained_contact_force_n` and a note naming the seed and the failure. Shared by the
/// operated insertions (full scale and AdeptOne), which add their own series and plots.
pub fn trial_outcome(
    name: &str,
    seed: u64,
    sampled: &BTreeMap<String, f64>,
    o: &TrialOutcome,
) -> crate::outcome::Outcome {
    let mut out = crate::outcome::Outcome::new(name);
    for (k, v) in sampled {
        let unit = match crate::outcome::unit_implied_by_name(k) {
            Some(u) => u,
            None if k == "redraws" => "count",
            None => "1",
        };
        out.metric(format!("sampled.{k}"), *v, unit);
    }
    out.flag("success", o.success);
    out.metric(
        "insertion_time_s",
        o.insertion_time_s.unwrap_or(f64::NAN),
        "s",
    );
    out.metric("peak_contact_force_n", o.peak_contact_force_n, "N");
    out.metric(
        "sustained_contact_force_n",
        o.sustained_contact_force_n,
        "N",
    );
    out.notes.push(format!(
        "trial seed {seed}: {}; {}",
        o.failure.as_deref().unwrap_or("inserted and seated"),
        o.note
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_matches_known_values() {
        // 198/200: 0.9642-0.9973 (Wilson, z = 1.96).
        let [lo, hi] = wilson_95(198, 200);
        assert!(
            (lo - 0.96427).abs() < 1e-4 && (hi - 0.99725).abs() < 1e-4,
            "{lo} {hi}"
        );
        let [lo, hi] = wilson_95(0, 10);
        assert!(lo == 0.0 && (hi - 0.27753).abs() < 1e-4, "{hi}");
        assert_eq!(wilson_95(0, 0), [0.0, 1.0]);
    }

    #[test]
    fn quantiles_interpolate() {
        let v = [3.0, 1.0, 2.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.5), Some(3.0));
        assert_eq!(quantile(&v, 1.0), Some(5.0));
        assert!((quantile(&v, 0.95).unwrap() - 4.8).abs() < 1e-12);
        assert_eq!(quantile(&[], 0.5), None);
    }

    #[test]
    fn shards_parse_and_seeds_depend_only_on_seed_and_index() {
        assert_eq!(parse_shard("2/3"), Ok((2, 3)));
        assert!(parse_shard("3/3").is_err());
        assert!(parse_shard("a/3").is_err());
        assert_eq!(trial_seed(11, 5), trial_seed(11, 5));
        assert_ne!(trial_seed(11, 5), trial_seed(11, 6));
        assert_ne!(trial_seed(11, 5), trial_seed(12, 5));
    }

    fn record(index: usize, success: bool) -> TrialRecord {
        TrialRecord {
            index,
            seed: trial_seed(1, index),
            sampled: BTreeMap::from([("x".to_string(), index as f64)]),
            outcome: TrialOutcome {
                success,
                failure: (!success).then(|| "one_lug_entered".to_string()),
                insertion_time_s: success.then_some(5.0 + index as f64),
                peak_contact_force_n: 100.0,
                sustained_contact_force_n: 50.0,
                start_plane: [0.0, 0.0],
                simulated_s: 10.0,
                note: String::new(),
            },
        }
    }

    #[test]
    fn merge_needs_every_trial_once_and_round_trips_through_json() {
        let whole = SweepResult {
            experiment: "x".into(),
            seed: 1,
            set: vec![],
            sweep_trials: 5,
            shard: None,
            start_plane_axes: ["a".into(), "b".into()],
            trials: (0..5).map(|i| record(i, i != 3)).collect(),
            wall_s: 3.0,
        };
        let part = |i: usize| SweepResult {
            shard: Some((i, 2)),
            trials: whole
                .trials
                .iter()
                .filter(|t| t.index % 2 == i)
                .cloned()
                .collect(),
            wall_s: 1.5,
            ..whole.clone()
        };
        let back: Vec<SweepResult> = [part(0), part(1)]
            .iter()
            .map(|p| SweepResult::from_json(&p.to_json()).unwrap())
            .collect();
        let merged = SweepResult::merge(back).unwrap();
        assert_eq!(merged.to_json(), whole.to_json());
        assert_eq!(merged.failures()["one_lug_entered"], 1);
        assert!(SweepResult::merge(vec![part(0)])
            .unwrap_err()
            .contains("missing"));
        assert!(SweepResult::merge(vec![part(0), part(0), part(1)])
            .unwrap_err()
            .contains("twice"));
        assert!(merged.start_plane_svg().contains("<svg"));
    }
}
