//! `heavylift bench [--json] [--quick]`: how fast heavylift runs on this machine, like MuJoCo's
//! `testspeed`.
//!
//! Times, in one process on the calling thread:
//! - **model**: forward kinematics, both endpoint Jacobians, RNEA, gravity torques, CRBA and
//!   forward dynamics on heavy-lift-light and adept-one (median per call over batches);
//! - **plant_step**: one physics step of each [`Scene`] (median per step over a simulated
//!   second);
//! - **controller**: `Controller::update` in closed loop with the plant, position mode
//!   (Cartesian joystick, free arm) and insertion mode (a handle push with the lugs in the
//!   slot): median, p99, p99.9 and max of every update, each timed alone;
//! - **simulated_second**: one simulated second of each [`Scene`] (defined in
//!   [`heavylift_sim::bench_scenes`]: the plant alone with a trivial PD + gravity at 1 kHz),
//!   median wall time over repeats and the real-time factor.
//!
//! - **simulated_second_large_step**: the same at a 2 ms physics step (the PD then runs every
//!   step, 500 Hz), with the largest joint deviation from the default step's second, or the
//!   error when a scene does not hold at that step (the rigid gripper's explicit penalty
//!   contact).
//!
//! `--json` prints one object: `{"model": {NAME: {"median_ns"}}, "plant_step": {SCENE:
//! {"median_ns"}}, "controller": {MODE: {"median_ns", "p99_ns", "p999_ns", "max_ns",
//! "faulted_updates"}}, "simulated_second": {SCENE: {"median_ms", "real_time_factor"}},
//! "simulated_second_large_step": {SCENE: {"median_ms", "real_time_factor", "physics_dt_s",
//! "max_joint_deviation_rad"} or {"physics_dt_s", "error"}}, "machine": {...}}`.
//! `--quick` runs fewer repeats (seconds instead of tens of seconds; noisier).
//!
//! The timer is `std::time::Instant` (a monotonic clock; ~20-30 ns per read on Linux, which the
//! per-call model figures amortise over batches and the per-update controller figures include).

use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

use clap::Args;
use heavylift_control::{Controller, ControllerConfig, Joystick, Mode, OperatorInput};
use heavylift_model::{
    builtin, crba, forward_dynamics, forward_kinematics, gravity_torques, jacobians, rnea,
    Commands, Data, Hardware, Measurements, Model, Wrench,
};
use heavylift_sim::bench_scenes::{Scene, SimulatedSecond};
use nalgebra::Vector3;
use serde_json::{json, Map, Value};

/// Arguments of `heavylift bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Print one JSON object on stdout (the human table goes to stderr otherwise).
    #[arg(long)]
    pub json: bool,
    /// Fewer repeats: a rough figure in a few seconds.
    #[arg(long)]
    pub quick: bool,
    /// Only these sections (comma separated: model, plant_step, simulated_second, large_step,
    /// controller).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
}

/// Repeat counts.
#[derive(Clone, Copy)]
struct Budget {
    /// Samples per model algorithm.
    model_samples: usize,
    /// Calls per sample.
    model_batch: usize,
    /// Simulated seconds per scene.
    seconds: usize,
    /// Closed-loop controller updates per mode.
    updates: usize,
}

impl Budget {
    fn new(quick: bool) -> Self {
        if quick {
            Self {
                model_samples: 31,
                model_batch: 200,
                seconds: 3,
                updates: 2000,
            }
        } else {
            Self {
                model_samples: 201,
                model_batch: 500,
                seconds: 15,
                updates: 20_000,
            }
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    v[v.len() / 2]
}

/// Quantile `p` (0..1) of sorted `v` (nearest rank).
fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

/// Median time per call of `f`, ns.
fn time_per_call(budget: Budget, mut f: impl FnMut()) -> f64 {
    for _ in 0..budget.model_batch {
        f();
    }
    let mut samples = Vec::with_capacity(budget.model_samples);
    for _ in 0..budget.model_samples {
        let t = Instant::now();
        for _ in 0..budget.model_batch {
            f();
        }
        samples.push(t.elapsed().as_nanos() as f64 / budget.model_batch as f64);
    }
    median(&mut samples)
}

/// A configuration inside the limits with every joint away from zero, and a moving state.
fn state(model: &Model) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = model.dof();
    let q = model
        .joints
        .iter()
        .enumerate()
        .map(|(i, j)| j.lower + (j.upper - j.lower) * (0.35 + 0.05 * i as f64))
        .collect();
    let qd = (0..n).map(|i| 0.1 - 0.05 * i as f64).collect();
    let qdd = (0..n).map(|i| 0.3 * (i as f64 - 1.5)).collect();
    let tau = (0..n).map(|i| 10.0 * (i as f64 - 2.0)).collect();
    (q, qd, qdd, tau)
}

fn bench_model(budget: Budget, out: &mut Map<String, Value>, rows: &mut Vec<(String, String)>) {
    let g = Vector3::new(0.0, 0.0, -9.81);
    for robot in ["heavy-lift-light", "adept-one"] {
        let Ok(model) = builtin(robot) else { continue };
        let mut data = Data::new(&model);
        let (q, qd, qdd, tau) = state(&model);
        let mut record = |name: &str, ns: f64| {
            let key = format!("{robot}.{name}");
            rows.push((key.clone(), format!("{ns:9.1} ns")));
            out.insert(key, json!({ "median_ns": ns }));
        };
        let d = &mut data;
        let ns = time_per_call(budget, || {
            let _ = forward_kinematics(&model, d, black_box(&q));
        });
        record("forward_kinematics", ns);
        let ns = time_per_call(budget, || {
            let _ = jacobians(&model, d, black_box(&q));
        });
        record("jacobians", ns);
        let ns = time_per_call(budget, || {
            let _ = rnea(&model, d, black_box(&q), &qd, &qdd, &g);
        });
        record("rnea", ns);
        let ns = time_per_call(budget, || {
            let _ = gravity_torques(&model, d, black_box(&q), &g);
        });
        record("gravity_torques", ns);
        let ns = time_per_call(budget, || {
            let _ = crba(&model, d, black_box(&q));
        });
        record("crba", ns);
        let ns = time_per_call(budget, || {
            let _ = forward_dynamics(&model, d, black_box(&q), &qd, &tau, &g);
        });
        record("forward_dynamics", ns);
    }
}

/// Per-step times of one simulated second of `scene`, and the wall times of whole seconds.
fn bench_scene(scene: Scene, budget: Budget) -> Result<(f64, f64), String> {
    let warm = SimulatedSecond::new(scene)?;
    // Whole simulated seconds, each from the same start state.
    let mut seconds = Vec::with_capacity(budget.seconds);
    for _ in 0..budget.seconds + 1 {
        let mut s = warm.clone();
        let t = Instant::now();
        s.run().map_err(|e| format!("{}: {e}", scene.name()))?;
        seconds.push(t.elapsed().as_secs_f64() * 1e3);
        black_box(s.plant.q()[0]);
    }
    seconds.remove(0); // the first warms caches
    let second_ms = median(&mut seconds);
    // Single steps (PD held), each timed alone over one simulated second.
    let mut s = warm.clone();
    let steps = s.steps_per_second();
    let mut per_step = Vec::with_capacity(steps);
    for _ in 0..steps {
        let t = Instant::now();
        s.plant
            .step()
            .map_err(|e| format!("{}: {e}", scene.name()))?;
        per_step.push(t.elapsed().as_nanos() as f64);
    }
    Ok((median(&mut per_step), second_ms))
}

/// The physics step of the large-step variant, s.
const LARGE_STEP_S: f64 = 2e-3;

/// One simulated second of `scene` at [`LARGE_STEP_S`] (the PD then updates every step, at
/// 500 Hz): the median wall time, ms, and the largest joint deviation from the default step's
/// run after the second, rad. `Err` when the scene does not hold at that step.
fn bench_large_step(scene: Scene, budget: Budget) -> Result<(f64, f64), String> {
    let model = builtin("heavy-lift-light").map_err(|e| e.to_string())?;
    let params = heavylift_sim::PlantParams {
        physics_dt_s: LARGE_STEP_S,
        ..heavylift_sim::PlantParams::for_model(&model)
    };
    let warm = SimulatedSecond::with_params(scene, params)?;
    let mut reference = SimulatedSecond::new(scene)?;
    reference.run().map_err(|e| e.to_string())?;
    let mut seconds = Vec::with_capacity(budget.seconds);
    let mut deviation = 0.0f64;
    for _ in 0..budget.seconds + 1 {
        let mut s = warm.clone();
        let t = Instant::now();
        s.run().map_err(|e| format!("{}: {e}", scene.name()))?;
        seconds.push(t.elapsed().as_secs_f64() * 1e3);
        deviation = s
            .plant
            .q()
            .iter()
            .zip(reference.plant.q())
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
    }
    seconds.remove(0);
    Ok((median(&mut seconds), deviation))
}

/// Closed-loop controller updates, each timed alone: (median, p99, p99.9, max) in ns, and the
/// number of updates that ended with a fault.
fn bench_controller(mode: Mode, budget: Budget) -> Result<([f64; 4], usize), String> {
    let scene = match mode {
        Mode::Position => Scene::FreeArm,
        _ => Scene::SlotRigid,
    };
    let mut s = SimulatedSecond::new(scene)?;
    let model: Model = s.plant.model().clone();
    let config = ControllerConfig::heavy_lift_light();
    let mut c = Controller::configure(model.clone(), config).map_err(|e| e.to_string())?;
    let mut m = Measurements::new(&model, 3);
    let mut cmd = Commands::new(&model);
    s.plant.read(&mut m);
    c.activate(&m).map_err(|e| e.to_string())?;
    let cartesian = |sign: f64| OperatorInput {
        joystick: Joystick::Cartesian([0.0, 0.02 * sign, 0.03 * sign, 0.0, 0.0, 0.01 * sign]),
        ..OperatorInput::default()
    };
    // The joystick reverses every second, so a long run stays in the workspace.
    let (forward, back) = (cartesian(1.0), cartesian(-1.0));
    let input = match mode {
        Mode::Position => forward,
        _ => {
            s.plant.set_handle_wrench(Wrench {
                force: Vector3::new(5.0, 0.0, 40.0),
                torque: Vector3::zeros(),
            });
            OperatorInput {
                mode: Mode::Insertion,
                ..OperatorInput::default()
            }
        }
    };
    let dt = 1e-3;
    let per_period = ((dt / s.plant.params().physics_dt_s).round() as usize).max(1);
    let mut times = Vec::with_capacity(budget.updates);
    let mut faults = 0;
    let mut t = 0.0;
    for k in 0..budget.updates + 200 {
        t += dt;
        s.plant.read(&mut m);
        let start = Instant::now();
        let input = if mode == Mode::Position && (k / 1000) % 2 == 1 {
            &back
        } else {
            &input
        };
        let status = c.update(black_box(t), dt, &m, input, &mut cmd);
        let ns = start.elapsed().as_nanos() as f64;
        if status.fault.is_some() {
            faults += 1;
        }
        if k >= 200 {
            times.push(ns); // the first 200 (mode change, bumpless start) are warm-up
        }
        s.plant.write(&cmd);
        for _ in 0..per_period {
            s.plant.step().map_err(|e| e.to_string())?;
        }
    }
    bench_controller_tail(times, faults)
}

fn bench_controller_tail(mut times: Vec<f64>, faults: usize) -> Result<([f64; 4], usize), String> {
    times.sort_by(f64::total_cmp);
    let q = [
        quantile(&times, 0.5),
        quantile(&times, 0.99),
        quantile(&times, 0.999),
        times.last().copied().unwrap_or(f64::NAN),
    ];
    Ok((q, faults))
}

fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into());
    let load = std::fs::read_to_string("/proc/loadavg").ok().and_then(|s| {
        s.split_whitespace()
            .next()
            .and_then(|v| v.parse::<f64>().ok())
    });
    json!({
        "cpu": cpu,
        "cores": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
        "load_average_1min": load,
        "heavylift_version": env!("CARGO_PKG_VERSION"),
        "optimized": !cfg!(debug_assertions),
    })
}

/// Run `heavylift bench`.
pub fn run(args: &BenchArgs) -> Result<ExitCode, String> {
    let budget = Budget::new(args.quick);
    let want = |s: &str| args.only.is_empty() || args.only.iter().any(|o| o == s);
    if cfg!(debug_assertions) {
        eprintln!("warning: an unoptimized build; time `cargo run --release -- bench`");
    }
    let mut rows: Vec<(String, String)> = Vec::new();
    let mut out = Map::new();
    if want("model") {
        let mut model = Map::new();
        bench_model(budget, &mut model, &mut rows);
        out.insert("model".into(), Value::Object(model));
    }
    if want("plant_step") || want("simulated_second") {
        let mut steps = Map::new();
        let mut seconds = Map::new();
        for scene in Scene::ALL {
            let (step_ns, second_ms) = bench_scene(scene, budget)?;
            steps.insert(scene.name().into(), json!({ "median_ns": step_ns }));
            seconds.insert(
                scene.name().into(),
                json!({ "median_ms": second_ms, "real_time_factor": 1e3 / second_ms }),
            );
            if want("plant_step") {
                rows.push((
                    format!("plant step, {}", scene.name()),
                    format!("{step_ns:9.1} ns"),
                ));
            }
            if want("simulated_second") {
                rows.push((
                    format!("simulated second, {}", scene.name()),
                    format!("{second_ms:9.3} ms ({:.0}× real time)", 1e3 / second_ms),
                ));
            }
        }
        if want("plant_step") {
            out.insert("plant_step".into(), Value::Object(steps));
        }
        if want("simulated_second") {
            out.insert("simulated_second".into(), Value::Object(seconds));
        }
    }
    if want("large_step") {
        let mut large = Map::new();
        for scene in Scene::ALL {
            let entry = match bench_large_step(scene, budget) {
                Ok((ms, dev)) => {
                    rows.push((
                        format!("simulated second, {}, 2 ms step", scene.name()),
                        format!(
                            "{ms:9.3} ms ({:.0}× real time; |Δq| ≤ {dev:.1e} rad vs 0.5 ms)",
                            1e3 / ms
                        ),
                    ));
                    json!({
                        "median_ms": ms, "real_time_factor": 1e3 / ms,
                        "physics_dt_s": LARGE_STEP_S, "max_joint_deviation_rad": dev,
                    })
                }
                Err(e) => {
                    rows.push((
                        format!("simulated second, {}, 2 ms step", scene.name()),
                        format!("does not hold: {e}"),
                    ));
                    json!({ "physics_dt_s": LARGE_STEP_S, "error": e })
                }
            };
            large.insert(scene.name().into(), entry);
        }
        out.insert("simulated_second_large_step".into(), Value::Object(large));
    }
    if want("controller") {
        let mut ctl = Map::new();
        for (name, mode) in [("position", Mode::Position), ("insertion", Mode::Insertion)] {
            let ([med, p99, p999, max], faults) = bench_controller(mode, budget)?;
            ctl.insert(
                name.into(),
                json!({
                    "median_ns": med, "p99_ns": p99, "p999_ns": p999, "max_ns": max,
                    "faulted_updates": faults,
                }),
            );
            rows.push((
                format!("controller update, {name}"),
                format!(
                    "median {med:.0} ns, p99 {p99:.0}, p99.9 {p999:.0}, max {max:.0}{}",
                    if faults > 0 {
                        format!(" ({faults} faulted)")
                    } else {
                        String::new()
                    }
                ),
            ));
        }
        out.insert("controller".into(), Value::Object(ctl));
    }
    out.insert("machine".into(), machine());
    if args.json {
        println!(
            "{}",
            serde_json::to_string(&Value::Object(out)).map_err(|e| e.to_string())?
        );
    } else {
        for (k, v) in &rows {
            println!("{k:<40} {v}");
        }
    }
    Ok(ExitCode::SUCCESS)
}
