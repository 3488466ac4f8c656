#!/usr/bin/env python3
"""Regenerate crates/model/tests/fixtures/pinocchio_reference.json.

An independent cross-check of heavylift's model algorithms: the URDF that
`heavylift model ROBOT --urdf` exports is loaded into Pinocchio (PyPI package `pin`), and its
mass matrix, gravity torques, inverse dynamics and endpoint Jacobians at 50 random
configurations per robot are written to a JSON fixture that `crates/model/tests/pinocchio.rs`
compares with heavylift at 1e-9. The Rust test does not need Python.

Usage (from the repository root):
    pip install pin
    cargo build -p heavylift
    python3 tools/pinocchio_reference.py

The AdeptOne's joint 4 is a screw joint, which URDF cannot express (it is exported as
revolute); the Rust test compares that robot with the screw pitch set to zero.
"""
import json
import subprocess
import sys

import numpy as np
import pinocchio as pin

ROBOTS = ["heavy-lift-light", "heavy-lift-heavy", "adept-one"]
N_CONFIGS = 50
OUT = "crates/model/tests/fixtures/pinocchio_reference.json"


def urdf_of(robot):
    exe = "target/debug/heavylift"
    return subprocess.run([exe, "model", robot, "--urdf"], check=True, capture_output=True, text=True).stdout


def main():
    rng = np.random.default_rng(20061)
    out = {"generator": f"pinocchio {pin.__version__}", "robots": {}}
    for robot in ROBOTS:
        model = pin.buildModelFromXML(urdf_of(robot))
        data = model.createData()
        fid = model.getFrameId("endpoint")
        lo, hi = model.lowerPositionLimit, model.upperPositionLimit
        cases = []
        for _ in range(N_CONFIGS):
            q = lo + (hi - lo) * rng.random(model.nq)
            v = rng.uniform(-0.5, 0.5, model.nv)
            a = rng.uniform(-1.0, 1.0, model.nv)
            M = pin.crba(model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            g = pin.computeGeneralizedGravity(model, data, q)
            tau = pin.rnea(model, data, q, v, a)
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            jb = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            je = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL)
            cases.append({
                "q": q.tolist(), "qd": v.tolist(), "qdd": a.tolist(),
                "mass_matrix": M.tolist(), "gravity_torque": g.tolist(),
                "inverse_dynamics": tau.tolist(),
                "jacobian_base": jb.tolist(), "jacobian_endpoint": je.tolist(),
            })
        out["robots"][robot] = cases
    with open(OUT, "w") as f:
        json.dump(out, f, separators=(",", ":"))
    print(f"wrote {OUT}", file=sys.stderr)


if __name__ == "__main__":
    main()
