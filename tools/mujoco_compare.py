#!/usr/bin/env python3
"""MuJoCo beside heavylift: the same arm, payload and scenes, checked and timed in one run.

1. Loads `heavylift model heavy-lift-light --mjcf` into MuJoCo (PyPI package `mujoco`) and
   compares its gravity torques (`qfrc_bias` at rest) and mass matrix (`mj_fullM`) with
   `heavylift model heavy-lift-light --json` at a few configurations.
2. Times one simulated second of each bench scene in MuJoCo (`mujoco.rollout`, a C loop of
   `mj_step`; the scene's MJCF carries the timestep, the PD as position actuators with the
   bench gains, gravcomp, joint frictionloss and the start keyframe) and, paired in the same run,
   `heavylift bench --json --only simulated_second`, alternating the two; prints the medians and
   the ratio heavylift / MuJoCo.

What the two simulators compute differently is listed in the README ("MuJoCo beside it") and in
`crates/sim/src/mjcf.rs`: MuJoCo's joint friction is constant dry friction per joint (heavylift:
load- and torque-dependent per actuator, Tables 23-24, through the base-actuator transmission);
MuJoCo's contact is a soft constraint between box/cylinder geoms (heavylift: penalty springs
with elasto-plastic Coulomb friction at sampled points); MuJoCo applies the PD every step (the
bench: at 1 kHz, held); the compliant gripper is a hinge chain in MuJoCo (heavylift: an exact
6-DOF spring-damper solved implicitly with the arm).

Usage (from the repository root):
    pip install mujoco
    cargo build --release -p heavylift
    python3 tools/mujoco_compare.py [--rounds 5] [--quick]
"""
import argparse
import json
import statistics
import subprocess
import sys
import time

import numpy as np
import mujoco
from mujoco import rollout

EXE = "target/release/heavylift"
ROBOT = "heavy-lift-light"
# bench scene -> (MJCF scene, gripper)
SCENES = {
    "free-arm": ("arm", "rigid"),
    "slot-rigid": ("slotted-wing", "rigid"),
    "slot-compliant": ("slotted-wing", "compliant"),
}


def heavylift(*args):
    return subprocess.run([EXE, *args], check=True, capture_output=True, text=True).stdout


def check_model():
    """Gravity torques and mass matrix, MuJoCo vs heavylift, at a few configurations."""
    m = mujoco.MjModel.from_xml_string(heavylift("model", ROBOT, "--mjcf"))
    d = mujoco.MjData(m)
    lo, hi = m.jnt_range[:, 0], m.jnt_range[:, 1]
    rng = np.random.default_rng(15)
    worst_g, worst_m = 0.0, 0.0
    for _ in range(5):
        q = lo + (hi - lo) * rng.uniform(0.1, 0.9, m.nq)
        ref = json.loads(heavylift("model", ROBOT, "--json", "--q", ",".join(f"{v:.17g}" for v in q)))
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        g = d.qfrc_bias.copy()
        full = np.zeros((m.nv, m.nv))
        try:
            mujoco.mj_fullM(m, d, full)  # MuJoCo >= 3.4
        except TypeError:
            mujoco.mj_fullM(m, full, d.qM)
        g_ref = np.array(ref["gravity_torque"])
        m_ref = np.array(ref["mass_matrix"])
        worst_g = max(worst_g, np.max(np.abs(g - g_ref)) / max(1.0, np.max(np.abs(g_ref))))
        worst_m = max(worst_m, np.max(np.abs(full - m_ref)) / max(1.0, np.max(np.abs(m_ref))))
    print(f"model check ({ROBOT}, 5 configurations): gravity torques rel. diff {worst_g:.2e}, "
          f"mass matrix rel. diff {worst_m:.2e}")
    return worst_g < 1e-9 and worst_m < 1e-9


def load_scene(bench_scene):
    scene, gripper = SCENES[bench_scene]
    xml = heavylift("model", ROBOT, "--mjcf", "--scene", scene, "--gripper", gripper)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "start")
    mujoco.mj_resetDataKeyframe(m, d, key)
    mujoco.mj_forward(m, d)
    nstep = int(round(1.0 / m.opt.timestep))
    sin = m.numeric("reference_sinusoid").data
    q0 = m.numeric("reference_q0").data
    t = np.arange(nstep) * m.opt.timestep
    if sin[0] > 0.5:
        amp, freq = sin[1], sin[2]
        ctrl = q0[None, :] + amp * np.sin(2 * np.pi * freq * t[:, None] + np.arange(m.nu)[None, :])
    else:
        ctrl = np.tile(d.ctrl.copy(), (nstep, 1))
    state = np.zeros(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    return m, d, state, ctrl[None, :, :], d.ncon


def time_mujoco(m, d, state, ctrl, repeats):
    out = []
    rollout.rollout(m, d, state, ctrl)  # warm-up
    for _ in range(repeats):
        t0 = time.perf_counter()
        rollout.rollout(m, d, state, ctrl)
        out.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(out)


def time_heavylift(quick):
    args = ["bench", "--json", "--only", "simulated_second"] + (["--quick"] if quick else [])
    res = json.loads(heavylift(*args))
    return {k: v["median_ms"] for k, v in res["simulated_second"].items()}, res["machine"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5, help="paired rounds (default 5)")
    ap.add_argument("--quick", action="store_true", help="fewer repeats per round")
    args = ap.parse_args()
    ok = check_model()
    scenes = {name: load_scene(name) for name in SCENES}
    for name, (m, d, _, _, ncon) in scenes.items():
        print(f"{name}: MuJoCo nv={m.nv}, timestep {m.opt.timestep * 1e3:.2f} ms, "
              f"{ncon} contacts at the start")
    mj = {name: [] for name in SCENES}
    hl = {name: [] for name in SCENES}
    machine = None
    repeats = 3 if args.quick else 10
    for r in range(args.rounds):
        for name, (m, d, state, ctrl, _) in scenes.items():
            mj[name].append(time_mujoco(m, d, state, ctrl, repeats))
        times, machine = time_heavylift(args.quick)
        for name in SCENES:
            hl[name].append(times[name])
    print(f"\none simulated second, {args.rounds} paired rounds, medians "
          f"(load {machine.get('load_average_1min')}, {machine.get('cpu')}):")
    print(f"{'scene':<16} {'heavylift ms':>13} {'MuJoCo ms':>10} {'ratio':>7}  (paired ratios)")
    for name in SCENES:
        ratios = [h / m for h, m in zip(hl[name], mj[name])]
        print(f"{name:<16} {statistics.median(hl[name]):13.3f} {statistics.median(mj[name]):10.3f} "
              f"{statistics.median(ratios):7.3f}  {' '.join(f'{x:.2f}' for x in ratios)}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
