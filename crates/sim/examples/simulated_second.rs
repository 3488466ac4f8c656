//! One simulated second of a benchmark scene, for profilers that count instructions
//! (`valgrind --tool=callgrind --toggle-collect='*SimulatedSecond*run*'`): the count is the
//! same on a loaded machine, so before/after comparisons of the plant need no quiet machine.
//!
//! Run: `cargo run --release -p heavylift-sim --example simulated_second -- [SCENE] [DT_S]`
//! (SCENE: free-arm, slot-rigid, slot-compliant; DT_S: the physics step, default 5e-4).

use heavylift_sim::bench_scenes::{Scene, SimulatedSecond};
use heavylift_sim::PlantParams;

fn main() -> Result<(), String> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "free-arm".into());
    let scene = Scene::from_name(&name).ok_or_else(|| format!("unknown scene `{name}`"))?;
    let model = heavylift_model::builtin("heavy-lift-light").map_err(|e| e.to_string())?;
    let mut params = PlantParams::for_model(&model);
    if let Some(dt) = args.next() {
        params.physics_dt_s = dt.parse().map_err(|_| format!("bad step `{dt}`"))?;
    }
    let mut s = SimulatedSecond::with_params(scene, params)?;
    let t = std::time::Instant::now();
    s.run().map_err(|e| e.to_string())?;
    let elapsed_ms = t.elapsed().as_secs_f64() * 1e3;
    // A fingerprint of the final state's bits: equal before and after a change that keeps the
    // plant bit for bit.
    let state = s.plant.true_state();
    let mut hash = 0xcbf2_9ce4_8422_2325u64;
    for v in state.q.iter().chain(state.qd).chain(state.friction) {
        hash = (hash ^ v.to_bits()).wrapping_mul(0x0100_0000_01b3);
    }
    let q: Vec<String> = state.q.iter().map(|v| format!("{v:.9}")).collect();
    eprintln!(
        "{} in {elapsed_ms:.3} ms; q = [{}]; state bits {hash:016x}",
        scene.name(),
        q.join(", ")
    );
    Ok(())
}
