//! `heavylift run`: one experiment.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

/// Arguments of `heavylift run`.
#[derive(Args, Debug)]
pub struct RunArgs {
    /// Experiment name (see `heavylift list`).
    pub name: String,
    /// Override a parameter by its dotted path, e.g. `--set seed=3 --set plant.contact.stiffness=1e6`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Write the recorded series (CSV), plots (SVG), result.json and config.toml to this folder.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Run `heavylift run`.
pub fn run(args: &RunArgs) -> Result<ExitCode, String> {
    let start = std::time::Instant::now();
    let (config, outcome) =
        heavylift_experiments::run_experiment(&args.name, &args.set).map_err(|e| e.to_string())?;
    eprintln!(
        "{}: finished in {:.2} s",
        args.name,
        start.elapsed().as_secs_f64()
    );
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
            let unit = outcome.unit(k).unwrap_or("");
            match v {
                heavylift_experiments::MetricValue::Number(x) => {
                    println!("{k:<45} {x:.6} {unit}")
                }
                heavylift_experiments::MetricValue::Bool(b) => println!("{k:<45} {b}"),
            }
        }
        for c in &outcome.checks {
            println!("[{}] {}", if c.pass { "pass" } else { "FAIL" }, c.name);
        }
        for n in &outcome.notes {
            println!("note: {n}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
