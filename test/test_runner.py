"""The in-process closed loop and `frictionga sim`."""
import json

import numpy as np
import pytest

from frictionga_ros.analysis import runner
from frictionga_ros.cli import main

from conftest import case

SUMMARY_KEYS = {"case", "seed", "mu", "sigma", "samples", "generations", "delta_mu",
                "delta_sigma", "position_error_max", "position_error_rms", "force_error_max",
                "force_error_rms", "wall_s", "params", "static_fit", "delta_mu_fit",
                "delta_sigma_fit", "versions", "tracking", "loop_delay", "estimate"}


def test_case1_runs_its_fifty_generations(tmp_path, capsys):
    assert main(["sim", "--case", "case1", "--seed", "0", "--out", str(tmp_path)]) == 0
    s = json.loads((tmp_path / "summary.json").read_text())
    assert set(s) == SUMMARY_KEYS
    import mujoco
    import numpy
    assert s["versions"]["numpy"] == numpy.__version__
    assert s["versions"]["mujoco"] == mujoco.__version__
    assert all(s["versions"][k] for k in ("numba", "llvmlite", "rclpy", "frictionga_ros"))
    assert [g["gen"] for g in s["generations"]] == list(range(1, 51))
    assert s["samples"] == 5000 and s["params"]["population"] == 100
    for g in s["generations"]:
        assert 0.0 <= g["mu"] <= 3.0 and 0.0 <= g["sigma"] <= 3.0 and 0.0 < g["fitness"] <= 1.0
    last = s["generations"][-10:]
    assert s["delta_mu"] == np.mean([abs(g["mu"] - 0.5) for g in last])
    trace = np.load(tmp_path / "trace.npz")
    for f in ("t", "x1", "x1d", "f_n", "f_t", "u", "mu_e", "sigma_e"):
        assert trace[f].shape == (5001,)
    assert np.allclose(np.diff(trace["t"]), 0.002)
    assert "delta_mu" in capsys.readouterr().out


def test_same_seed_same_run_bit_for_bit_and_seeds_differ():
    a, b = runner.run(case(seed=3)), runner.run(case(seed=3))
    assert a.history == b.history
    for f in a.trace:
        assert np.array_equal(a.trace[f], b.trace[f], equal_nan=True)
    assert runner.run(case(seed=4)).history != a.history


def test_no_compensation_applies_zero():
    r = runner.run(case("no_compensation"))
    assert np.all(r.trace["u"][:-1] == 0.0) and r.history == []


def test_the_static_fit_of_the_native_coulomb_viscous_plant_is_its_truth():
    """On the native plant with eq 12 the best static fit over the run is (mu, sigma) itself
    (rms residual at rounding level): the fit then measures nothing but the learner."""
    s = runner.run(case(mu=0.3, sigma=1.2, population=20, generations=20)).summary()
    fit = s["static_fit"]
    assert fit["mu"] == pytest.approx(0.3, abs=1e-9)
    assert fit["sigma"] == pytest.approx(1.2, abs=1e-9)
    assert fit["rms"] < 1e-9 and fit["samples"] > 100
    assert s["delta_mu_fit"] == pytest.approx(s["delta_mu"], abs=1e-9)
