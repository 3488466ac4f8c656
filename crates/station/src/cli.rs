//! The `heavylift station` and `heavylift replay` subcommands (their arguments and what
//! they run; the `heavylift` binary only dispatches to them).

use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use crate::record::{Recorder, Recording};
use crate::scenario::{ScenarioName, ScenarioSpec, Start};
use crate::server::{self, Backend};
use crate::session::Session;

/// `heavylift station`.
#[derive(Args, Debug, Clone)]
pub struct StationArgs {
    /// Scenario: free-transport, force-impact, aligned-insertion, misaligned-insertion,
    /// adept-two-lug (the page switches between them too).
    #[arg(long, default_value = "force-impact")]
    pub scenario: String,
    /// Robot (built-in name or path to a robot TOML); default: the scenario's experiment's.
    #[arg(long)]
    pub robot: Option<String>,
    /// Seed of the sensor noise and of a random start; default: the experiment's.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Start pose: `nominal` (the experiment's) or `random` (drawn with the seed from the
    /// experiment's randomised-start envelope).
    #[arg(long, default_value = "nominal", value_parser = ["nominal", "random"])]
    pub start: String,
    /// Override an experiment parameter, as `heavylift run --set` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Address to listen on. Default 127.0.0.1 (this machine only); any other address is
    /// accepted with a warning (there is no authentication).
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// Port (0: any free port).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
    /// Folder of the recordings (one sub-folder per session: signals.csv + summary.json).
    #[arg(long, default_value = "heavylift-sessions")]
    pub record: PathBuf,
    /// Simulated seconds per wall second (0.1 = ten times slower than real time). Range
    /// (0, 100].
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
}

/// `heavylift replay`.
#[derive(Args, Debug, Clone)]
pub struct ReplayArgs {
    /// A recording: its folder, its summary.json or its signals.csv.
    pub file: PathBuf,
    /// Address to listen on (see `heavylift station --bind`).
    #[arg(long, default_value_t = IpAddr::V4(Ipv4Addr::LOCALHOST))]
    pub bind: IpAddr,
    /// Port (0: any free port).
    #[arg(long, default_value_t = 8080)]
    pub port: u16,
}

fn warn_bind(ip: &IpAddr) {
    if !server::is_loopback(ip) {
        eprintln!(
            "warning: listening on {ip}, not on this machine only: anyone who can reach it can \
             drive the simulated arm and change its controller (there is no authentication)"
        );
    }
}

/// The scenario of the arguments.
pub fn spec_of(a: &StationArgs) -> Result<ScenarioSpec, String> {
    Ok(ScenarioSpec {
        name: ScenarioName::parse(&a.scenario).map_err(|e| e.to_string())?,
        robot: a.robot.clone(),
        seed: a.seed,
        start: if a.start == "random" {
            Start::Random
        } else {
            Start::Nominal
        },
        set: a.set.clone(),
    })
}

/// Runs `heavylift station` until Ctrl-C.
pub fn run_station(a: &StationArgs) -> Result<ExitCode, String> {
    let spec = spec_of(a)?;
    let session = Session::new(spec.clone()).map_err(|e| e.to_string())?;
    let recorder = Recorder::new(&a.record).map_err(|e| e.to_string())?;
    let scene = session.scene().clone();
    let handle =
        crate::realtime::spawn(session, a.speed, Some(recorder)).map_err(|e| e.to_string())?;
    warn_bind(&a.bind);
    let running = server::start_with(
        Backend::Live(handle),
        SocketAddr::new(a.bind, a.port),
        Some(spec),
        true,
    )
    .map_err(|e| e.to_string())?;
    eprintln!(
        "heavylift station: http://{}/  —  {} ({}, seed {}), {}× real time; recording under {}; \
         Ctrl-C stops",
        running.addr,
        scene.scenario.name(),
        scene.robot,
        scene.seed,
        a.speed,
        a.record.display()
    );
    running.wait_for_ctrl_c().map_err(|e| e.to_string())?;
    eprintln!(
        "heavylift station: stopped; recordings under {}",
        a.record.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Runs `heavylift replay` until Ctrl-C.
pub fn run_replay(a: &ReplayArgs) -> Result<ExitCode, String> {
    let rec = Recording::load(&a.file).map_err(|e| e.to_string())?;
    let what = format!(
        "{} ({} rows, {:.1} s, {})",
        rec.dir.display(),
        rec.rows.len(),
        rec.rows.last().map(|r| r[0]).unwrap_or(0.0),
        rec.summary.scene.scenario.name()
    );
    let handle = crate::replay::spawn(rec).map_err(|e| e.to_string())?;
    warn_bind(&a.bind);
    let running = server::start_with(
        Backend::Replay(handle),
        SocketAddr::new(a.bind, a.port),
        None,
        true,
    )
    .map_err(|e| e.to_string())?;
    eprintln!(
        "heavylift replay: http://{}/  —  {what}; Ctrl-C stops",
        running.addr
    );
    running.wait_for_ctrl_c().map_err(|e| e.to_string())?;
    Ok(ExitCode::SUCCESS)
}
