#!/usr/bin/env python3
"""Pinocchio beside `heavylift bench`: the model algorithms timed paired, same machine, same run.

Compiles tools/pinocchio_bench.cpp (C++, -O3, no -march: the same instruction set as heavylift's
default release build) against the headers and libraries that the PyPI package `pin` installs
(its cmeel prefix) and the system Eigen 3.4 (Debian `libeigen3-dev`), then alternates rounds of
it and `heavylift bench --json --only model` on the URDFs `heavylift model ROBOT --urdf` exports,
and prints each algorithm's medians and the ratio heavylift / Pinocchio (median of the paired
per-round ratios).

Usage (from the repository root):
    pip install pin && apt-get install libeigen3-dev
    cargo build --release -p heavylift
    python3 tools/pinocchio_bench.py [--rounds 5] [--quick]

The AdeptOne's screw joint is revolute in the URDF (URDF has no screw joint): Pinocchio times
a revolute joint there.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import sysconfig
import tempfile

EXE = "target/release/heavylift"
ROBOTS = ["heavy-lift-light", "adept-one"]
ALGORITHMS = ["forward_kinematics", "jacobians", "rnea", "gravity_torques", "crba", "forward_dynamics"]


def build():
    """Compile tools/pinocchio_bench.cpp to target/pinocchio_bench (kept while up to date)."""
    prefix = os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix")
    out = os.path.join("target", "pinocchio_bench")
    src = "tools/pinocchio_bench.cpp"
    if os.path.exists(out) and os.path.getmtime(out) > os.path.getmtime(src):
        return out
    # The compile definitions Pinocchio's CMake config exports (its joint variant has > 20 types).
    defs = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
            "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12"]
    cmd = ["g++", "-O3", "-DNDEBUG", "-std=c++17", *defs, src, "-o", out,
           f"-I{prefix}/include", "-I/usr/include/eigen3", f"-L{prefix}/lib",
           f"-Wl,-rpath,{prefix}/lib", "-lpinocchio_default"]
    print(f"compiling {src} (a minute or more) ...", file=sys.stderr)
    subprocess.run(cmd, check=True)
    return out


def chain_file(urdf, path):
    """The chain Pinocchio's URDF parser builds, joint by joint, for pinocchio_bench.cpp."""
    import pinocchio as pin
    model = pin.buildModelFromXML(urdf)
    lines = [str(model.njoints - 1)]
    for j in range(1, model.njoints):
        kind = model.joints[j].shortname()
        code = {"JointModelRZ": "RZ", "JointModelPZ": "PZ"}.get(kind)
        if code is None:
            raise SystemExit(f"joint {j}: {kind} is not handled")
        m = model.jointPlacements[j]
        inertia = model.inertias[j]
        i3 = inertia.inertia
        vals = [*m.rotation.flatten(), *m.translation, inertia.mass, *inertia.lever,
                i3[0, 0], i3[0, 1], i3[1, 1], i3[0, 2], i3[1, 2], i3[2, 2],
                model.lowerPositionLimit[j - 1], model.upperPositionLimit[j - 1]]
        lines.append(f"{code} {model.parents[j]} " + " ".join(f"{v:.17g}" for v in vals))
    f = model.frames[model.getFrameId("endpoint")]
    p = f.placement
    lines.append(f"{f.parentJoint} " + " ".join(f"{v:.17g}" for v in [*p.rotation.flatten(), *p.translation]))
    with open(path, "w") as out:
        out.write("\n".join(lines) + "\n")


def check(robot, res):
    """The C++ chain against heavylift at the bench configuration (gravity, mass diagonal)."""
    q = ",".join(f"{v:.17g}" for v in res["check_q"])
    ref = json.loads(subprocess.run([EXE, "model", robot, "--json", "--q", q], check=True,
                                    capture_output=True, text=True).stdout)
    dg = max(abs(a - b) for a, b in zip(res["check_gravity"], ref["gravity_torque"]))
    dm = max(abs(a - b) for a, b in zip(res["check_mass_diagonal"], ref["effective_inertia"]))
    scale = max(1.0, max(abs(x) for x in ref["gravity_torque"]))
    ok = dg <= 1e-9 * scale and dm <= 1e-9 * max(1.0, max(ref["effective_inertia"]))
    print(f"{robot}: Pinocchio chain vs heavylift: gravity {dg:.1e}, mass diagonal {dm:.1e}"
          f"{'' if ok else '  MISMATCH'}", file=sys.stderr)
    return ok


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        exe = build()
        urdfs = {}
        for robot in ROBOTS:
            path = os.path.join(tmp, f"{robot}.chain")
            chain_file(subprocess.run([EXE, "model", robot, "--urdf"], check=True,
                                      capture_output=True, text=True).stdout, path)
            urdfs[robot] = path
        samples, batch = ("31", "200") if args.quick else ("201", "500")
        pin_t = {(r, a): [] for r in ROBOTS for a in ALGORITHMS}
        hl_t = {(r, a): [] for r in ROBOTS for a in ALGORITHMS}
        load = None
        checked = {}
        for _ in range(args.rounds):
            for robot in ROBOTS:
                res = json.loads(subprocess.run([exe, urdfs[robot], samples, batch], check=True,
                                                capture_output=True, text=True).stdout)
                for a in ALGORITHMS:
                    pin_t[(robot, a)].append(res[a])
                if robot not in checked and robot != "adept-one":  # its screw is revolute here
                    checked[robot] = check(robot, res)
            hl = json.loads(subprocess.run([EXE, "bench", "--json", "--only", "model"]
                                           + (["--quick"] if args.quick else []), check=True,
                                           capture_output=True, text=True).stdout)
            load = hl["machine"].get("load_average_1min")
            for robot in ROBOTS:
                for a in ALGORITHMS:
                    hl_t[(robot, a)].append(hl["model"][f"{robot}.{a}"]["median_ns"])
    print(f"{args.rounds} paired rounds (load {load}); medians, ns:")
    print(f"{'robot.algorithm':<36} {'heavylift':>10} {'Pinocchio':>10} {'ratio':>7}")
    for robot in ROBOTS:
        for a in ALGORITHMS:
            h, p = hl_t[(robot, a)], pin_t[(robot, a)]
            ratio = statistics.median([x / y for x, y in zip(h, p)])
            print(f"{robot + '.' + a:<36} {statistics.median(h):10.1f} {statistics.median(p):10.1f} {ratio:7.2f}")
    return 0 if all(checked.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
