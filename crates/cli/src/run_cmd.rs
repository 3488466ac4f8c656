//! `heavylift run`: one experiment.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use heavylift_experiments::{display, MetricValue};
use indicatif::{ProgressBar, ProgressStyle};

/// Arguments of `heavylift run`.
#[derive(Args, Debug)]
#[command(
    after_help = "Exit code: 0 when every check passed, 1 when a check failed, 2 on an error.

Examples:
  heavylift run plant-contact-press
  heavylift run plant-contact-press --json --set seed=3
  heavylift run plant-contact-press --set contact.stiffness_n_per_m=1e6 --out /tmp/press"
)]
pub struct RunArgs {
    /// Experiment name (see `heavylift list`).
    pub name: String,
    /// Override a parameter by its dotted path (see `heavylift show NAME`), e.g.
    /// `--set seed=3 --set contact.stiffness_n_per_m=1e6`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Write the recorded series (CSV), plots (SVG), result.json and config.toml to this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print exactly one JSON object on stdout (otherwise a table for people).
    #[arg(long)]
    pub json: bool,
}

/// Run `heavylift run`.
pub fn run(args: &RunArgs) -> Result<ExitCode, String> {
    // Find the experiment and check the folder before the run, not after it.
    heavylift_experiments::find(&args.name).map_err(|e| e.to_string())?;
    if let Some(dir) = &args.out {
        std::fs::create_dir_all(dir).map_err(|e| format!("--out {}: {e}", dir.display()))?;
        let probe = dir.join(format!(".heavylift-write-test-{}", std::process::id()));
        std::fs::write(&probe, b"").map_err(|e| format!("--out {}: {e}", dir.display()))?;
        let _ = std::fs::remove_file(&probe);
    }
    debug!("run: {} with overrides {:?}", args.name, args.set);
    let start = std::time::Instant::now();
    let bar = (std::io::stderr().is_terminal() && crate::log::info_enabled()).then(|| {
        let b = ProgressBar::new(1000);
        if let Ok(style) =
            ProgressStyle::with_template("{prefix} [{bar:30}] {percent:>3}% {elapsed} {msg}")
        {
            b.set_style(style.progress_chars("=> "));
        }
        b.set_prefix(args.name.clone());
        b
    });
    let sink = bar.clone();
    let result = heavylift_experiments::progress::with_sink(
        move |f| {
            if let Some(b) = &sink {
                b.set_position((f * 1000.0) as u64);
            }
        },
        || heavylift_experiments::run_experiment(&args.name, &args.set),
    );
    let (config, outcome) = match result {
        Ok(r) => r,
        Err(e) => {
            if let Some(b) = &bar {
                b.abandon_with_message("error");
            }
            return Err(e.to_string());
        }
    };
    let wall = start.elapsed().as_secs_f64();
    let verdict = if outcome.pass() {
        "passed"
    } else {
        "checks failed"
    };
    match &bar {
        Some(b) => {
            b.set_position(1000);
            b.finish_with_message(format!("{verdict} ({wall:.2} s)"));
        }
        None => info!("{}: {verdict}, finished in {wall:.2} s", args.name),
    }
    if let Some(dir) = &args.out {
        heavylift_experiments::output::write_outcome(dir, &outcome, &config)
            .map_err(|e| format!("writing {}: {e}", dir.display()))?;
        info!("wrote {}", dir.display());
    }
    let mut out = String::new();
    if args.json {
        out.push_str(&serde_json::to_string(&outcome.to_json()).map_err(|e| e.to_string())?);
        out.push('\n');
    } else {
        let width = outcome.metrics.keys().map(|k| k.len()).max().unwrap_or(0);
        for (k, v) in &outcome.metrics {
            let unit = outcome.unit(k).unwrap_or("");
            let shown = match v {
                MetricValue::Bool(_) => display::value(v, unit),
                MetricValue::Number(_) => display::with_unit(v, unit),
            };
            out.push_str(&format!("{k:<width$}  {shown}\n"));
        }
        for c in &outcome.checks {
            out.push_str(&format!(
                "[{}] {}\n",
                if c.pass { "pass" } else { "FAIL" },
                c.name
            ));
        }
        for n in &outcome.notes {
            out.push_str(&format!("note: {n}\n"));
        }
    }
    crate::print_stdout(&out)?;
    Ok(if outcome.pass() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
