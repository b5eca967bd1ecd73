"""The MuJoCo plant (issue 15): the same controller and learners in front of a plant that is
not their own model. Bounds are what was measured (docs/mujoco.md), with a margin."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from frictionga_ros.analysis import runner
from frictionga_ros.cli import main
from frictionga_ros.core import params
from frictionga_ros.core.mujoco_plant import MujocoPlant
from frictionga_ros.core.plant import Plant

from conftest import case, differing, node_logs, run_case, truth_differs


def _run(**over):
    return runner.run(case(engine="mujoco", **over))


def test_without_friction_the_computed_torque_law_tracks_x1d_on_mujoco():
    """No friction, no compensation: the controller's model against MuJoCo's arm."""
    r = _run(friction_model="none", compensation="none", duration=4.0)
    err = np.abs(r.trace["x1"] - r.trace["x1d"])
    assert err.max() < 2e-3  # m
    f = np.abs(np.abs(r.trace["f_n"][1:]) - 10.0)
    assert np.median(f) < 0.5  # N, once pressing


def test_with_friction_and_no_compensation_the_error_grows_as_in_the_native_plant():
    over = dict(compensation="none", duration=10.0)
    mj = runner.run(case(engine="mujoco", **over)).summary()["position_error_max"]
    native = runner.run(case(**over)).summary()["position_error_max"]
    assert native / 3 < mj < native * 3, (mj, native)


def test_the_end_effector_stays_on_the_plane():
    """Penetration and lift-off over a learning run of case 1 (the paper's GA acting)."""
    p = case(engine="mujoco", population=20, generations=20)
    plant = MujocoPlant(p)
    from frictionga_ros.core.controller import Controller
    from frictionga_ros.core.registry import make_learner
    ctl, learner = Controller(p), make_learner(p)
    x2 = []
    for k in range(p.samples):
        m = plant.measure()
        out = learner.step(m.k, m.t, m.q1, m.q2, m.qd1, m.qd2, m.f_n)
        cmd = ctl.command(m.k, m.t, m.q1, m.q2, m.qd1, m.qd2, out.u)
        plant.step(cmd.tau1, cmd.tau2)
        x2.append(plant.x2 - p.surface_x2)
    x2 = np.array(x2)
    assert x2.max() < 1e-3 and x2.min() > -1e-3, (x2.min(), x2.max())


def test_the_mujoco_run_is_deterministic_and_the_papers_ga_finds_mu():
    """Case 1 on MuJoCo with the paper's GA: seed 0 twice gives the same generations; over
    seeds 0-4 the median delta_mu is within 20 % of mu (measured with one MuJoCo step a
    sample: 0.130, 0.031, 0.051, 0.013, 0.010; median 0.031. With 4: 0.063, a safety stop,
    0.012, 0.016, 0.011)."""
    a = _run().summary()
    b = _run().summary()
    assert a["generations"] == b["generations"]
    found = [a["delta_mu"]] + [_run(seed=s).summary()["delta_mu"] for s in range(1, 5)]
    assert np.median(found) < 0.1, found


@pytest.mark.graph
def test_the_graph_on_mujoco_equals_the_in_process_run_bit_for_bit(tmp_path):
    """scripts/run_case.sh with -p engine:=mujoco (the plant node's only change) against
    runner.run: every number of the summary from the bag equal (static_fit included), and
    the report's per-sample t, x1, v and x1d equal the runner's (core.truth)."""
    out = tmp_path / "mujoco"
    proc = run_case(["case1", out, "0", "--", "-p", "engine:=mujoco", "-p", "duration:=2.0"])
    assert proc.returncode == 0, proc.stdout + proc.stderr + node_logs(out)
    s = json.loads((out / "summary.json").read_text())
    run = runner.run(case(engine="mujoco", duration=2.0, seed=0))
    lib = run.summary()
    assert s["params"]["engine"] == "mujoco"
    assert differing(s, lib) == []
    assert truth_differs(out / "bag", run.trace) == []


def test_friction_models_the_mujoco_plant_cannot_apply_are_refused(tmp_path, capsys):
    with pytest.raises(params.ParameterError, match="not available with engine mujoco"):
        MujocoPlant(case(engine="mujoco", friction_model="stribeck"))
    assert main(["sim", "--case", "case3", "--set", "engine=mujoco", "--out",
                 str(tmp_path / "x")]) == 2
    assert "friction_model" in capsys.readouterr().err


def test_the_native_plant_reports_its_true_joint_state_as_the_mujoco_one_does():
    p = case()
    for plant in (Plant(p), MujocoPlant(case(engine="mujoco"))):
        q = plant.true_joint_state()
        assert len(q) == 4 and all(np.isfinite(q))


def test_the_compiled_sample_measures_the_contact_as_mujocos_own_functions_do():
    """The plant's sample is one compiled call into libmujoco (_mjc.py): its state is MuJoCo's
    qpos and qvel, and its f_n and friction are mj_contactForce's, in the world frame."""
    import mujoco
    from frictionga_ros.core.controller import Controller
    p = case(engine="mujoco")
    plant, ctl = MujocoPlant(p), Controller(p)
    force = np.zeros(6)
    contacts = 0
    for _ in range(1500):
        m = plant.measure()
        cmd = ctl.command(m.k, m.t, m.q1, m.q2, m.qd1, m.qd2, 0.0)
        plant.step(cmd.tau1, cmd.tau2)
        d = plant.data
        assert plant.true_joint_state() == (*d.qpos.tolist(), *d.qvel.tolist())
        if d.ncon == 0:
            assert plant.f_n == 0.0 and plant.f_t == 0.0
            continue
        contacts += 1
        mujoco.mj_contactForce(plant.model, d, 0, force)
        # the contact frame's rows: normal, then tangents (world); the force on the tip
        world = -d.contact.frame[0].reshape(3, 3).T @ force[:3]
        if d.contact.geom1[0] != mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_GEOM,
                                                   "tip"):
            world = -world
        assert plant.f_n == pytest.approx(world[2], rel=1e-12, abs=1e-12)
        assert plant.f_t == pytest.approx(world[0] - p.sigma * plant.v, rel=1e-12, abs=1e-12)
    assert contacts > 1400


@pytest.mark.graph
@pytest.mark.parametrize("engine", ["native", "mujoco"])
def test_the_kernels_run_as_python_with_numba_disabled_and_give_the_same_numbers(engine):
    """NUMBA_DISABLE_JIT=1 (for a debugger, _jit.py): every kernel, and the MuJoCo plant's C
    calls (through ctypes then), run as Python with the numbers of the compiled run."""
    over = {"engine": engine, "duration": 1.0}
    code = ("import json; from frictionga_ros.analysis import runner; "
            "from frictionga_ros.core import params; "
            f"r = runner.run(params.load_case('case2', {over!r})); "
            "print(json.dumps([float(r.trace['x1'][-1]), float(r.trace['f_n'][-1]), "
            "r.summary()['delta_mu'], r.summary()['position_error_rms']]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, env={**os.environ, "NUMBA_DISABLE_JIT": "1"})
    assert out.returncode == 0, out.stderr[-2000:]
    r = runner.run(params.load_case("case2", over))
    compiled = [float(r.trace["x1"][-1]), float(r.trace["f_n"][-1]), r.summary()["delta_mu"],
                r.summary()["position_error_rms"]]
    assert json.loads(out.stdout.strip().splitlines()[-1]) == pytest.approx(compiled, rel=1e-9)


def _case1_run(p, samples=1500):
    from frictionga_ros.core.controller import Controller
    plant, ctl = MujocoPlant(p), Controller(p)
    out = []
    for _ in range(samples):
        m = plant.measure()
        cmd = ctl.command(m.k, m.t, m.q1, m.q2, m.qd1, m.qd2, 0.3)
        plant.step(cmd.tau1, cmd.tau2)
        out.append((plant.x1, plant.v, plant.f_n, plant.f_t) + plant.true_joint_state())
    return plant, np.array(out)


def test_mujoco_releases_the_compiled_calls_were_not_tested_for_get_the_bindings(monkeypatch):
    """_mjc calls libmujoco by address only for the releases in _mjc.TESTED; another release
    is named in one warning and the plant calls the bindings instead: the same numbers."""
    import mujoco
    from frictionga_ros.core import _mjc
    p = case(engine="mujoco", mu=0.4, sigma=1.5)
    loaded = mujoco.mj_versionString()
    assert loaded in _mjc.TESTED, f"the lock's MuJoCo {loaded} is not among _mjc.TESTED"
    compiled, fast = _case1_run(p)
    assert compiled.calls == "compiled"
    monkeypatch.setattr(_mjc, "TESTED", ("0.0.1",))
    with pytest.warns(RuntimeWarning, match=f"MuJoCo {loaded} is loaded.*tested for MuJoCo "
                                            r"0\.0\.1.*bindings"):
        plant, slow = _case1_run(p)
    assert plant.calls == "bindings"
    assert np.array_equal(fast, slow)
