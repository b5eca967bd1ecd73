"""The learners beside the paper's GA (issue 10): accuracy on case 1 and 2 within what was
measured (with a margin), their parameters, the stick fix, and graph == in-process."""
import json
import math

import numpy as np
import pytest

from frictionga_ros.core import params
from frictionga_ros.analysis import runner
from frictionga_ros.cli import main
from frictionga_ros.core.registry import make_learner
from frictionga_ros.core.plant import Plant

from conftest import case, node_logs, run_case

# measured with `frictionga sim --case case1 --set learner=L` (seed 0), see docs/results.md:
# ga 0.0055 / 0.268, ga_regression 0.0004 / 0.027, rls 0.0000 / 0.003, adaptive 0.0032 / 0.249
BOUNDS = {"ga": (0.02, 0.6), "ga_regression": (0.002, 0.1), "rls": (0.001, 0.02),
          "adaptive": (0.01, 0.5)}


@pytest.mark.parametrize("learner", sorted(BOUNDS))
def test_each_learner_on_case1_within_what_was_measured(learner):
    run = runner.run(case(learner=learner))
    s = run.summary()
    assert [g["gen"] for g in s["generations"]] == list(range(1, 51))
    d_mu, d_sigma = BOUNDS[learner]
    assert s["delta_mu"] < d_mu and s["delta_sigma"] < d_sigma, (s["delta_mu"], s["delta_sigma"])
    # the estimate it applies stays in the search box and u is built from it (eq 6)
    assert np.all((run.trace["mu_e"][:-1] >= 0.0) & (run.trace["mu_e"][:-1] <= 3.0))
    assert np.all((run.trace["sigma_e"][:-1] >= 0.0) & (run.trace["sigma_e"][:-1] <= 3.0))


def test_rls_learns_under_case2_noise():
    s = runner.run(case("case2", learner="rls")).summary()  # measured 0.0001 / 0.004
    assert s["delta_mu"] < 0.001 and s["delta_sigma"] < 0.02


def test_learners_hold_their_last_window_estimate_after_learning():
    for learner in ("ga", "rls", "adaptive", "ga_regression"):
        r = runner.run(case(learner=learner, duration=10.4))
        last = r.history[-1]
        assert np.all(r.trace["mu_e"][5000:5200] == last["mu"]), learner
        assert np.all(r.trace["sigma_e"][5000:5200] == last["sigma"]), learner


@pytest.mark.parametrize("name,value", [("learner", "nn"), ("rls_forgetting", 1.5),
                                        ("rls_p0", 0.0), ("adaptive_lambda", 0.0),
                                        ("adaptive_gamma_mu", -1.0), ("rga_selection", "rank"),
                                        ("regression_v_min", -0.1),
                                        ("rga_mutation_probability", 2.0)])
def test_bad_learner_parameters_are_rejected_by_name(name, value, tmp_path, capsys):
    with pytest.raises(params.ParameterError, match=f"parameter '{name}'"):
        case(**{name: value})
    assert main(["sim", "--set", f"{name}={value}", "--out", str(tmp_path / "o")]) == 2
    assert f"'{name}'" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_old_spelling_compensation_ga_is_the_learner():
    assert case(compensation="ga").compensation == "learner"


def test_stuck_plant_has_zero_velocity_and_the_compensation_does_not_push():
    """Case 2's noise, rls: while the end effector sticks at the velocity reversal the true
    velocity is exactly 0, so is the measured one (relative noise), and so is u."""
    p = case("case2", learner="rls")
    r = runner.run(p)
    v, u, t = r.trace["v"][:-1], r.trace["u"][:-1], r.trace["t"][:-1]
    stuck = (v == 0.0) & (t > 5.0)
    assert stuck.sum() > 50  # measured: about 0.45 s at the reversal near t = 2 pi
    assert np.all(u[stuck] == 0.0)
    plant = Plant(p)
    plant.v = 0.0
    m = plant.measure()
    assert (m.qd1, m.qd2) == (0.0, 0.0)


def test_stick_holds_v_at_zero_until_the_force_exceeds_f_max():
    """From inside the stick band (not from rest) a force below f_max leaves v = 0 exactly;
    before the fix v stayed at its small value and sgn(v) kept the compensation pushing."""
    from frictionga_ros.core import model as M
    from frictionga_ros.core.plant import initial_x1, integrate_sample, plant_record
    p = case()
    robot, x1, arm = M.robot_record(p), initial_x1(p), plant_record(p)
    q1, q2, qd1, qd2 = M.surface_joint_state(x1, 0.0, robot)
    _, _, h_t, h_n, *j = M.constrained_terms(q1, q2, qd1, qd2, robot)
    for along, stays in ((2.0, True), (-4.0, True), (6.0, False), (-6.0, False)):
        tau = M.joint_torque(h_t + along, h_n + 10.0, *j)
        x, v, _, _ = integrate_sample(x1, 5e-5, tau[0], tau[1], 0.002, 4, arm)
        if stays:
            assert v == 0.0 and abs(x - x1) < 1e-7
        else:
            assert np.sign(v) == np.sign(along) and v != 0.0


def test_every_learner_has_the_one_interface():
    for name in params.LEARNERS:
        learner = make_learner(case(learner=name))
        learner.warm_up()
        out = learner.step(0, 0.0, 0.0, -1.0, 0.0, 0.0, -10.0)
        assert out.k == 0 and math.isfinite(out.u) and out.learning
        with pytest.raises(ValueError, match="non-finite"):
            learner.step(1, 0.002, float("nan"), -1.0, 0.0, 0.0, -10.0)


def _same(a, b):
    return all(x["gen"] == y["gen"] and x["mu"] == y["mu"] and x["sigma"] == y["sigma"]
               and (x["fitness"] == y["fitness"] or (math.isnan(x["fitness"] or math.nan)
                                                     and math.isnan(y["fitness"] or math.nan)))
               for x, y in zip(a, b)) and len(a) == len(b)


@pytest.mark.graph
@pytest.mark.parametrize("learner", ["ga_regression", "rls", "adaptive"])
def test_graph_equals_in_process_bit_for_bit_for_each_learner(learner, tmp_path):
    """scripts/run_case.sh with the learner (a short run: 20 x 10 samples), against runner."""
    short = {"population": 20, "generations": 10}
    out = tmp_path / learner
    args = [a for k, v in {"learner": learner, **short}.items() for a in ("-p", f"{k}:={v}")]
    proc = run_case(["case1", out, "0", "--", *args])
    assert proc.returncode == 0, proc.stdout + proc.stderr + node_logs(out)
    s = json.loads((out / "summary.json").read_text())
    lib = runner.run(case(learner=learner, seed=0, **short))
    assert len(s["generations"]) == 10
    assert _same(s["generations"], lib.history)
    assert s["delta_sigma"] == lib.summary()["delta_sigma"]
