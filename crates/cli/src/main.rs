//! `heavylift`: the command-line interface of the heavylift toolkit.
//!
//! Subcommands: `model` (kinematics and dynamics of a robot file, JSON or URDF), `list`,
//! `show` and `run` (the thesis experiments), `tune` (Appendix A/B analyses) and `report`
//! (every experiment side by side with the thesis). Logs go to stderr; `--json` prints exactly
//! one JSON object on stdout.

mod bench_cmd;
mod model_cmd;
mod report;
mod run_cmd;
mod sweep_cmd;
mod tune_cmd;
mod tune_sampled;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// heavylift: control architecture, simulator and experiments of a shipboard heavy-lift
/// precision manipulator (and the AdeptOne lab robot), after the MIT thesis "The Design of
/// a Control Architecture for a Heavy-Lift Precision Manipulator for Use in Contact with the
/// Environment".
#[derive(Parser, Debug)]
#[command(name = "heavylift", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Kinematics and dynamics of a robot at a configuration (JSON), or its URDF.
    Model(model_cmd::ModelArgs),
    /// List every experiment with its thesis section.
    List,
    /// Print an experiment's full TOML (every parameter `--set` accepts, and the thesis's values).
    Show {
        /// Experiment name (see `heavylift list`).
        name: String,
    },
    /// Run one experiment.
    Run(run_cmd::RunArgs),
    /// Run every experiment and write an HTML report beside the thesis's values.
    Report(report::ReportArgs),
    /// Time the model algorithms, the plant, the controller and one simulated second on this
    /// machine (`--json` for one object).
    Bench(bench_cmd::BenchArgs),
    /// Randomised trials of an experiment over its `[envelope]` (success rate with its
    /// Wilson interval, failures by kind, time and force percentiles); `sweep merge` joins
    /// shards.
    Sweep(sweep_cmd::SweepArgs),
    /// Tuning analyses of thesis Appendix A/B: joint gains, stable admittance, environment
    /// identification from a force step log.
    Tune(tune_cmd::TuneArgs),
    /// The operator station: drive the simulated arm in real time from a browser (gamepad,
    /// keyboard, mouse force handle), tune it live, record the session.
    Station(heavylift_station::cli::StationArgs),
    /// Replay a station recording in the browser, with a time slider.
    Replay(heavylift_station::cli::ReplayArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Model(args) => model_cmd::run(&args),
        Command::List => {
            for e in heavylift_experiments::registry() {
                println!("{:<28} {:<8} {}", e.name, e.section, e.title);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Show { name } => match heavylift_experiments::find(&name) {
            Ok(e) => {
                print!("{}", e.toml);
                Ok(ExitCode::SUCCESS)
            }
            Err(e) => Err(e.to_string()),
        },
        Command::Run(args) => run_cmd::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Tune(args) => tune_cmd::run(&args),
        Command::Bench(args) => bench_cmd::run(&args),
        Command::Station(args) => heavylift_station::cli::run_station(&args),
        Command::Replay(args) => heavylift_station::cli::run_replay(&args),
        Command::Sweep(args) => sweep_cmd::run(&args),
    };
    match result {
        Ok(code) => code,
        Err(msg) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}
