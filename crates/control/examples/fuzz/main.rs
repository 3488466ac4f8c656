//! Fuzzes `Controller::update` (and the robot-file loader) with adversarial frames and
//! prints what must never happen (see `engine.rs`):
//!
//! ```text
//! cargo run --release -p heavylift-control --example fuzz -- --frames 10000000 --seed 1 --robot heavy-lift-light [--json]
//! ```
//!
//! Exit code 0 when every count is 0, 1 when one is not, 2 on a usage error.

mod engine;

use clap::Parser;

/// Command line.
#[derive(Parser, Debug)]
#[command(about = "Fuzz the heavylift controller's real-time update")]
struct Args {
    /// Frames (controller updates) to drive.
    #[arg(long, default_value_t = 100_000)]
    frames: u64,
    /// Seed of the generator (a run is reproducible from it).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Built-in robot: heavy-lift-light, heavy-lift-heavy or adept-one.
    #[arg(long, default_value = "heavy-lift-light")]
    robot: String,
    /// Share of the frames driven against the plant (the rest open loop), in [0, 1].
    #[arg(long, default_value_t = 0.5)]
    plant_share: f64,
    /// Mutated robot files to load.
    #[arg(long, default_value_t = 1_000)]
    toml_mutations: u64,
    /// Print one JSON object of counts instead of a table.
    #[arg(long)]
    json: bool,
}

fn main() {
    let args = Args::parse();
    if !(0.0..=1.0).contains(&args.plant_share) {
        eprintln!("fuzz: --plant-share must be in [0, 1]");
        std::process::exit(2);
    }
    // The engine catches panics of `update` and counts them; keep their messages short.
    std::panic::set_hook(Box::new(|info| eprintln!("fuzz: panic: {info}")));
    let settings = engine::Settings {
        frames: args.frames,
        seed: args.seed,
        robot: args.robot.clone(),
        plant_share: args.plant_share,
        toml_mutations: args.toml_mutations,
    };
    let start = std::time::Instant::now();
    let counts = match engine::run(&settings) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("fuzz: {e}");
            std::process::exit(2);
        }
    };
    let wall = start.elapsed().as_secs_f64();
    if args.json {
        let mut v = serde_json::to_value(counts).unwrap_or_default();
        if let Some(o) = v.as_object_mut() {
            o.insert("robot".into(), args.robot.clone().into());
            o.insert("seed".into(), args.seed.into());
            o.insert("wall_s".into(), wall.into());
        }
        println!("{v}");
    } else {
        println!(
            "fuzz {} (seed {}): {} frames ({} against the plant) in {wall:.1} s",
            args.robot, args.seed, counts.frames, counts.plant_frames
        );
        for (name, v) in [
            ("panics", counts.panics),
            ("non-finite commands", counts.nonfinite_commands),
            ("commands over the ratings", counts.over_rating),
            ("non-finite q_des while unfaulted", counts.nonfinite_q_des),
            ("steps beyond the speed limits", counts.speed_violations),
            (
                "faults cleared without acknowledge",
                counts.cleared_without_ack,
            ),
            ("robot-file loader panics", counts.toml_panics),
        ] {
            println!("  {name:<36} {v}");
        }
        println!(
            "  (frames with a latched fault or event: {}; mutated robot files: {}; plant resets: {})",
            counts.faulted_frames, counts.toml_mutations, counts.plant_resets
        );
    }
    std::process::exit(if counts.failures() == 0 { 0 } else { 1 });
}
