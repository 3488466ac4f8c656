//! `heavylift`: the command-line interface of the heavylift toolkit.
//!
//! Subcommands: `model` (kinematics and dynamics of a robot file, JSON or URDF), `list`,
//! `show` and `run` (the thesis experiments), `tune` (Appendix A/B analyses) and `report`
//! (every experiment side by side with the thesis). Logs go to stderr; `--json` prints exactly
//! one JSON object on stdout.

#[macro_use]
mod log;
mod bench_cmd;
mod model_cmd;
mod report;
mod run_cmd;
mod sweep_cmd;
mod tune_cmd;
mod tune_sampled;

use std::process::ExitCode;

use clap::{CommandFactory, Parser, Subcommand};

/// heavylift: control architecture, simulator and experiments of a shipboard heavy-lift
/// precision manipulator (and the AdeptOne lab robot), after the MIT thesis "The Design of
/// a Control Architecture for a Heavy-Lift Precision Manipulator for Use in Contact with the
/// Environment".
#[derive(Parser, Debug)]
#[command(name = "heavylift", version, about, long_about = None)]
struct Cli {
    /// Print only errors on stderr (no progress, no timings).
    #[arg(short, long, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Print more detail on stderr.
    #[arg(short, long, global = true)]
    verbose: bool,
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
    /// Print a shell completion script (bash, zsh, fish, elvish, powershell) on stdout.
    #[command(
        after_help = "Example:\n  heavylift completions bash > ~/.local/share/bash-completion/completions/heavylift"
    )]
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Print the man page (roff) on stdout.
    #[command(after_help = "Example:\n  heavylift manpage > heavylift.1 && man ./heavylift.1")]
    Manpage,
}

/// Load a robot by built-in name or path ([`heavylift_experiments::registry::load_robot`]:
/// a bounded read, "did you mean" for a mistyped built-in name).
pub fn load_robot(name_or_path: &str) -> Result<heavylift_model::Model, String> {
    heavylift_experiments::registry::load_robot(name_or_path)
}

/// Write `text` to stdout. A closed pipe (`heavylift model ... | head`) ends the program
/// quietly with exit code 0 instead of a panic.
pub fn print_stdout(text: &str) -> Result<(), String> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        Err(e) => Err(format!("writing to stdout: {e}")),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    log::set_level(if cli.quiet {
        0
    } else if cli.verbose {
        2
    } else {
        1
    });
    let result = match cli.command {
        Command::Model(args) => model_cmd::run(&args),
        Command::List => {
            let mut s = String::new();
            for e in heavylift_experiments::registry() {
                s.push_str(&format!("{:<28} {:<8} {}\n", e.name, e.section, e.title));
            }
            print_stdout(&s).map(|_| ExitCode::SUCCESS)
        }
        Command::Show { name } => match heavylift_experiments::find(&name) {
            Ok(e) => print_stdout(e.toml).map(|_| ExitCode::SUCCESS),
            Err(e) => Err(e.to_string()),
        },
        Command::Run(args) => run_cmd::run(&args),
        Command::Report(args) => report::run(&args),
        Command::Tune(args) => tune_cmd::run(&args),
        Command::Bench(args) => bench_cmd::run(&args),
        Command::Station(args) => heavylift_station::cli::run_station(&args),
        Command::Replay(args) => heavylift_station::cli::run_replay(&args),
        Command::Sweep(args) => sweep_cmd::run(&args),
        Command::Completions { shell } => {
            let mut cmd = Cli::command();
            let mut buf = Vec::new();
            clap_complete::generate(shell, &mut cmd, "heavylift", &mut buf);
            print_stdout(&String::from_utf8_lossy(&buf)).map(|_| ExitCode::SUCCESS)
        }
        Command::Manpage => {
            let man = clap_mangen::Man::new(Cli::command());
            let mut out = Vec::new();
            match man.render(&mut out) {
                Ok(()) => print_stdout(&String::from_utf8_lossy(&out)).map(|_| ExitCode::SUCCESS),
                Err(e) => Err(e.to_string()),
            }
        }
    };
    match result {
        Ok(code) => code,
        Err(msg) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}
