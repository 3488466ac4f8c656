//! `heavylift sweep`: randomised trials of an experiment over its `[envelope]`
//! (`heavylift_experiments::sweep`), and `heavylift sweep merge` of shard outputs.
//!
//! The shard comes from `--shard I/K`, or else from `SLURM_ARRAY_TASK_ID` (with
//! `SLURM_ARRAY_TASK_COUNT`, or `--shards K`) or `JOB_COMPLETION_INDEX` (a Kubernetes
//! Indexed Job; with `--shards K`), so an array job spreads a study over machines with
//! no extra code.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};

use clap::{Args, Subcommand};
use heavylift_experiments::sweep::{self, parse_shard, SweepOptions, SweepResult};

/// Arguments of `heavylift sweep`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    /// `merge DIR...`: join shard outputs.
    #[command(subcommand)]
    pub merge: Option<SweepSub>,
    /// The experiment (see `heavylift sweep --list`).
    pub name: Option<String>,
    /// Trials of the whole sweep.
    #[arg(long, default_value_t = 200)]
    pub trials: usize,
    /// The sweep's seed: trial i depends only on (seed, i).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Threads (default: the number of cores).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run only shard I of K (the trials i with i mod K = I). Default: from
    /// SLURM_ARRAY_TASK_ID / JOB_COMPLETION_INDEX when set, else the whole sweep.
    #[arg(long, value_name = "I/K")]
    pub shard: Option<String>,
    /// The shard count K when the index comes from the environment (default:
    /// SLURM_ARRAY_TASK_COUNT).
    #[arg(long, value_name = "K")]
    pub shards: Option<usize>,
    /// Override a parameter of the experiment by its dotted path (as `heavylift run`).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Write the result (sweep.json, or shard-I-of-K.json) and the start-plane picture here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// List the experiments that can be swept.
    #[arg(long)]
    pub list: bool,
    /// Run only trial I of the sweep, in full: its metrics, recorded series and plots (to
    /// `--out`, as `heavylift run --out` writes them). For looking into a failed trial.
    #[arg(long, value_name = "I")]
    pub trial: Option<usize>,
}

/// `heavylift sweep merge`.
#[derive(Subcommand, Debug)]
pub enum SweepSub {
    /// Join shard outputs (folders holding `shard-*.json`, or the files) into the object an
    /// unsharded run prints (wall_s: the sum of the shards').
    Merge {
        /// Folders or files.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// Write the merged sweep.json and picture here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print exactly one JSON object on stdout.
        #[arg(long)]
        json: bool,
    },
}

/// The shard of this process: `--shard`, else the array-job environment.
fn shard_of(args: &SweepArgs) -> Result<Option<(usize, usize)>, String> {
    if let Some(s) = &args.shard {
        return parse_shard(s).map(Some);
    }
    let env = |k: &str| std::env::var(k).ok().filter(|v| !v.trim().is_empty());
    let index = env("SLURM_ARRAY_TASK_ID")
        .map(|v| ("SLURM_ARRAY_TASK_ID", v))
        .or_else(|| env("JOB_COMPLETION_INDEX").map(|v| ("JOB_COMPLETION_INDEX", v)));
    let Some((var, v)) = index else {
        return Ok(None);
    };
    let i: usize = v
        .trim()
        .parse()
        .map_err(|_| format!("{var}={v} is not a whole number"))?;
    let k = match args.shards {
        Some(k) => k,
        None => env("SLURM_ARRAY_TASK_COUNT")
            .ok_or_else(|| format!("{var} is set: give the shard count with --shards K"))?
            .trim()
            .parse()
            .map_err(|_| "SLURM_ARRAY_TASK_COUNT is not a whole number".to_string())?,
    };
    parse_shard(&format!("{i}/{k}")).map(Some)
}

fn write(dir: &Path, result: &SweepResult) -> Result<PathBuf, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    let stem = match result.shard {
        Some((i, k)) => format!("shard-{i}-of-{k}"),
        None => "sweep".to_string(),
    };
    let json = dir.join(format!("{stem}.json"));
    let text = serde_json::to_string_pretty(&result.to_json()).map_err(|e| e.to_string())?;
    std::fs::write(&json, text).map_err(|e| format!("writing {}: {e}", json.display()))?;
    let svg = dir.join(format!("{stem}_start_plane.svg"));
    std::fs::write(&svg, result.start_plane_svg())
        .map_err(|e| format!("writing {}: {e}", svg.display()))?;
    Ok(json)
}

fn print(result: &SweepResult, json: bool) -> Result<(), String> {
    if json {
        println!(
            "{}",
            serde_json::to_string(&result.to_json()).map_err(|e| e.to_string())?
        );
        return Ok(());
    }
    let n = result.trials.len();
    let [lo, hi] = sweep::wilson_95(result.successes(), n);
    println!(
        "{}: {} of {n} succeeded ({:.1} %, Wilson 95 % {:.1}-{:.1} %)",
        result.experiment,
        result.successes(),
        100.0 * result.success_rate(),
        100.0 * lo,
        100.0 * hi
    );
    for (k, c) in result.failures() {
        println!("  failed: {k:<28} {c}");
    }
    let times = result.insertion_times();
    if let (Some(p50), Some(p95), Some(max)) = (
        sweep::quantile(&times, 0.5),
        sweep::quantile(&times, 0.95),
        sweep::quantile(&times, 1.0),
    ) {
        println!("  insertion time p50 / p95 / max: {p50:.2} / {p95:.2} / {max:.2} s");
    }
    let peak: Vec<f64> = result
        .trials
        .iter()
        .map(|t| t.outcome.peak_contact_force_n)
        .collect();
    if let Some(max) = sweep::quantile(&peak, 1.0) {
        println!("  peak contact force max: {max:.0} N");
    }
    println!("  wall {:.1} s", result.wall_s);
    Ok(())
}

fn read_parts(paths: &[PathBuf]) -> Result<Vec<SweepResult>, String> {
    let mut files = Vec::new();
    for p in paths {
        if p.is_dir() {
            let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| format!("reading {}: {e}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| {
                    f.file_name()
                        .and_then(|n| n.to_str())
                        .is_some_and(|n| n.starts_with("shard-") && n.ends_with(".json"))
                })
                .collect();
            found.sort();
            if found.is_empty() {
                return Err(format!("no shard-*.json in {}", p.display()));
            }
            files.extend(found);
        } else {
            files.push(p.clone());
        }
    }
    files
        .iter()
        .map(|f| {
            let text =
                std::fs::read_to_string(f).map_err(|e| format!("reading {}: {e}", f.display()))?;
            let v: serde_json::Value =
                serde_json::from_str(&text).map_err(|e| format!("{}: {e}", f.display()))?;
            SweepResult::from_json(&v).map_err(|e| format!("{}: {e}", f.display()))
        })
        .collect()
}

/// Runs `heavylift sweep`.
pub fn run(args: &SweepArgs) -> Result<ExitCode, String> {
    if let Some(SweepSub::Merge { paths, out, json }) = &args.merge {
        let merged = SweepResult::merge(read_parts(paths)?)?;
        if let Some(dir) = out {
            let f = write(dir, &merged)?;
            eprintln!("wrote {}", f.display());
        }
        print(&merged, *json)?;
        return Ok(ExitCode::SUCCESS);
    }
    if args.list {
        for e in sweep::entries() {
            println!("{}", e.name);
        }
        return Ok(ExitCode::SUCCESS);
    }
    let name = args
        .name
        .clone()
        .ok_or("name the experiment to sweep (see `heavylift sweep --list`)")?;
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let shard = shard_of(args)?;
    if let Some(index) = args.trial {
        let opts = SweepOptions {
            experiment: name,
            trials: args.trials.max(index + 1),
            seed: args.seed,
            jobs: 1,
            shard: None,
            set: args.set.clone(),
        };
        let (config, outcome) = sweep::trial_detail(&opts, index).map_err(|e| e.to_string())?;
        if let Some(dir) = &args.out {
            heavylift_experiments::output::write_outcome(dir, &outcome, &config)
                .map_err(|e| format!("writing {}: {e}", dir.display()))?;
            eprintln!("wrote {}", dir.display());
        }
        if args.json {
            println!(
                "{}",
                serde_json::to_string(&outcome.to_json()).map_err(|e| e.to_string())?
            );
        } else {
            for (k, v) in &outcome.metrics {
                println!("{k:<40} {v:?}");
            }
            for n in &outcome.notes {
                println!("note: {n}");
            }
        }
        return Ok(ExitCode::SUCCESS);
    }
    let opts = SweepOptions {
        experiment: name,
        trials: args.trials,
        seed: args.seed,
        jobs,
        shard,
        set: args.set.clone(),
    };
    let total = match shard {
        Some((i, k)) => (0..args.trials).filter(|t| t % k == i).count(),
        None => args.trials,
    };
    let done = AtomicUsize::new(0);
    let bar = indicatif::ProgressBar::new(total as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} trials {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let result = sweep::run_sweep(&opts, &|t| {
        done.fetch_add(1, Ordering::Relaxed);
        bar.inc(1);
        if !t.outcome.success {
            bar.set_message(format!(
                "trial {}: {}",
                t.index,
                t.outcome.failure.as_deref().unwrap_or("failed")
            ));
        }
    })
    .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    if let Some(dir) = &args.out {
        let f = write(dir, &result)?;
        eprintln!("wrote {}", f.display());
    }
    print(&result, args.json)?;
    Ok(ExitCode::SUCCESS)
}
