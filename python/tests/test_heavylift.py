"""The heavylift Python module: model algorithms against each other and against finite
differences, experiments and sweeps as the CLI's dicts, the series loader, bad input."""

import math

import numpy as np
import pytest

import heavylift as hl

Q_LIGHT = [0.0, -1.2, 1.1, 0.8, 0.5, 0.3]
Q_ADEPT = [0.3, 1.0, 0.1, 0.2]


@pytest.fixture(params=[("heavy-lift-light", Q_LIGHT), ("adept-one", Q_ADEPT)])
def robot(request):
    name, q = request.param
    return hl.Model(name), np.array(q)


def test_model_shapes_and_repr(robot):
    m, q = robot
    n = m.dof
    assert n == len(q)
    assert m.fk(q).shape == (4, 4)
    assert m.frames(q).shape == (n + 1, 4, 4)
    assert m.jacobian(q).shape == (6, n)
    assert m.jacobian(q, frame="endpoint").shape == (6, n)
    assert m.crba(q).shape == (n, n)
    assert m.rnea(q, np.zeros(n), np.zeros(n)).shape == (n,)
    assert m.gravity.shape == (3,)
    assert m.name in repr(m)


def test_fk_is_a_rigid_transform(robot):
    m, q = robot
    t = m.fk(q)
    r = t[:3, :3]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert math.isclose(np.linalg.det(r), 1.0, abs_tol=1e-12)
    np.testing.assert_array_equal(t[3], [0, 0, 0, 1])


def test_jacobian_matches_finite_differences_of_fk(robot):
    m, q = robot
    j = m.jacobian(q)
    h = 1e-6
    for i in range(m.dof):
        dq = np.zeros(m.dof)
        dq[i] = h
        dp = (m.fk(q + dq)[:3, 3] - m.fk(q - dq)[:3, 3]) / (2 * h)
        np.testing.assert_allclose(j[:3, i], dp, atol=1e-6)
        # Angular column: the skew part of dR R^T.
        dr = (m.fk(q + dq)[:3, :3] - m.fk(q - dq)[:3, :3]) / (2 * h)
        w = dr @ m.fk(q)[:3, :3].T
        np.testing.assert_allclose(j[3:, i], [w[2, 1], w[0, 2], w[1, 0]], atol=1e-6)


def test_dynamics_agree_with_each_other(robot):
    m, q = robot
    n = m.dof
    rng = np.random.default_rng(3)
    qd = rng.normal(0, 0.3, n)
    qdd = rng.normal(0, 0.5, n)
    mass = m.crba(q)
    np.testing.assert_allclose(mass, mass.T, atol=1e-9)
    assert np.all(np.linalg.eigvalsh(mass) > 0)
    # rnea(q, 0, qdd, g=0) = M qdd; rnea(q, 0, 0) = g(q); fd inverts rnea.
    no_g = [0.0, 0.0, 0.0]
    np.testing.assert_allclose(
        m.rnea(q, np.zeros(n), qdd, gravity=no_g), mass @ qdd, rtol=1e-9, atol=1e-9
    )
    np.testing.assert_allclose(
        m.rnea(q, np.zeros(n), np.zeros(n)), m.gravity_torques(q), rtol=1e-12, atol=1e-9
    )
    tau = m.rnea(q, qd, qdd)
    np.testing.assert_allclose(m.forward_dynamics(q, qd, tau), qdd, rtol=1e-7, atol=1e-7)
    # Holding torque against a tilted apparent gravity (a rolling deck) differs.
    tilted = m.gravity_torques(q, gravity=[0.0, 1.7, -9.66])
    assert not np.allclose(tilted, m.gravity_torques(q))


def test_singularity_measure_names_the_singular_configuration():
    m = hl.Model("heavy-lift-light")
    q = list(Q_LIGHT)
    assert m.singularity(q) > m.singularity_threshold
    q[4] = 0.0  # joint 5 straight: the wrist singularity
    assert m.singularity(q) < 1e-9


def test_bad_model_input_raises_value_error():
    m = hl.Model("heavy-lift-light")
    with pytest.raises(ValueError, match="6 joints"):
        m.fk([0.0, 1.0])
    with pytest.raises(ValueError, match="not finite"):
        m.crba([0.0, float("nan"), 0, 0, 0, 0])
    with pytest.raises(ValueError, match="frame"):
        m.fk(Q_LIGHT, frame="elbow")
    with pytest.raises(ValueError, match="did you mean `heavy-lift-light`"):
        hl.Model("heavy-lift-lihgt")
    with pytest.raises(ValueError, match="not a regular file"):
        hl.Model("/dev")


def test_experiments_lists_the_registry():
    names = [e[0] for e in hl.experiments()]
    assert "force-impact" in names and "adept-vertical-impact" in names
    assert len(names) >= 19
    assert "[thesis]" in hl.show("force-impact")


def test_run_returns_the_cli_dict_with_units_and_series(tmp_path):
    r = hl.run("plant-contact-press", set={"seed": 3}, out=tmp_path / "press")
    assert r["experiment"] == "plant-contact-press"
    assert isinstance(r["pass"], bool)
    assert set(r["metrics"]) == set(r["units"])
    assert all(isinstance(v, (float, int, bool)) for v in r["metrics"].values())
    assert r["checks"] and all("pass" in c for c in r["checks"])
    assert r["series"], "no series recorded"
    name, cols = next(iter(r["series"].items()))
    assert "t_s" in cols and cols["t_s"].dtype == np.float64
    assert np.all(np.diff(cols["t_s"]) > 0)
    # The folder written holds the same series and result.
    back = hl.load_run(tmp_path / "press")
    assert back["metrics"] == r["metrics"]
    for c, v in cols.items():
        np.testing.assert_allclose(back["series"][name][c], v, rtol=1e-12)


def test_run_set_changes_the_run():
    a = hl.run("adept-vertical-impact")
    b = hl.run("adept-vertical-impact", set={"contact_gain": 0.5})
    fa = a["metrics"]["steady_contact_force_n"]
    fb = b["metrics"]["steady_contact_force_n"]
    # 4.4.3: the steady force is the weight over the contact gain (5 N / k).
    assert abs(fa - 25.0) < 2.5 and abs(fb - 10.0) < 1.0


def test_run_refuses_bad_names_keys_and_values():
    with pytest.raises(ValueError, match="did you mean `force-impact`"):
        hl.run("force-imapct")
    with pytest.raises(ValueError, match="did you mean"):
        hl.run("plant-contact-press", set={"seeed": 3})
    with pytest.raises(ValueError):
        hl.run("plant-contact-press", set={"seed": "abc"})
    with pytest.raises(ValueError):
        hl.run("plant-contact-press", set=["seed=3"])


def test_sweep_returns_the_cli_dict():
    assert "aligned-insertion" in hl.sweepable()
    s = hl.sweep("aligned-insertion", trials=2, seed=1, jobs=2)
    assert s["experiment"] == "aligned-insertion"
    assert s["trials"] == 2 and len(s["trial"]) == 2
    lo, hi = s["wilson_95"]
    assert 0 <= lo <= s["success_rate"] <= hi <= 1
    assert s["successes"] == round(2 * s["success_rate"])
    with pytest.raises(ValueError):
        hl.sweep("force-impact", trials=2)
    with pytest.raises(ValueError):
        hl.sweep("aligned-insertion", trials=0)


def test_load_series_reads_real_log_dialects(tmp_path):
    p = tmp_path / "log.csv"
    p.write_text('\ufeff"t_s";"force_z_n"\n0;1.5\n0.1;2.5\n', encoding="utf-8")
    s = hl.load_series(p)
    np.testing.assert_array_equal(s["t_s"], [0.0, 0.1])
    np.testing.assert_array_equal(s["force_z_n"], [1.5, 2.5])
    p.write_text("t_s\tx_m\n0\t1\n1\tx\n", encoding="utf-8")
    with pytest.raises(ValueError, match="x_m"):
        hl.load_series(p)


def test_the_readme_example_runs():
    import pathlib
    import re

    readme = (pathlib.Path(__file__).resolve().parents[2] / "README.md").read_text("utf-8")
    section = readme[readme.index("## Python") :]
    block = re.search(r"```python\n(.*?)```", section, re.S)
    assert block, "README has no python example under ## Python"
    code = block.group(1)
    assert 10 <= len(code.strip().splitlines()) <= 25
    exec(compile(code, "README.md", "exec"), {})
