"""The disturbance observer on the friction residual (core/observer.py): on friction the
static model does not have it tracks as the frictionless plant does; through the graph it
equals the in-process run; its parameters are checked by name."""
import json

import pytest

from frictionga_ros.analysis import runner
from frictionga_ros.core import params

from conftest import case, differing, node_logs, run_case


def hold(name="case1", **over):
    p = case(name, duration=20.0, compensation_law="desired", **over)
    return runner.run(p).summary()["tracking"]


@pytest.mark.parametrize("name,over,limit_mm", [
    # measured here (observer_cutoff 50 Hz): hold rms 0.046 mm on Stribeck and 0.045 mm on
    # LuGre, as the frictionless plant (0.046 mm); the learning max 0.47 mm (the frictionless
    # plant's: 0.41 mm, the initial offset); limits with a margin of about 1.5 x
    ("case3", {}, 0.07), ("case1", {"friction_model": "lugre"}, 0.07), ("case5", {}, 0.07)])
def test_rls_dob_on_friction_it_cannot_model_tracks_as_the_frictionless_plant(name, over,
                                                                              limit_mm):
    t = hold(name, learner="rls_dob", **over)
    assert t["position_rms_hold"] < limit_mm * 1e-3
    assert t["position_max_learn"] < 0.75e-3
    assert t["v_sign_changes_hold"] <= t["x1d_dot_sign_changes_hold"] + 2 * t["reversals_hold"]


def test_the_model_free_observer_alone_compensates_within_its_lag():
    # measured: hold rms 0.112 mm on Stribeck at 50 Hz (0.214 mm at 20 Hz: the lag of
    # 1 / (2 pi f_c) at each reversal); no compensation: 26 mm
    fast, slow = hold("case3", learner="dob"), hold("case3", learner="dob", observer_cutoff=20.0)
    assert fast["position_rms_hold"] < 0.17e-3
    assert fast["position_rms_hold"] < slow["position_rms_hold"] < 0.33e-3
    assert fast["reversal_peak_hold"] < slow["reversal_peak_hold"]


@pytest.mark.parametrize("value", [0.0, -5.0, 251.0, "fast"])
def test_a_bad_observer_cutoff_is_refused_by_name(value):
    with pytest.raises(params.ParameterError, match="parameter 'observer_cutoff' = .* it takes a "
                                               r"number in \(0.0, 250.0\]"):
        case(learner="dob", observer_cutoff=value)


@pytest.mark.graph
@pytest.mark.parametrize("learner", ["dob", "rls_dob"])
def test_the_observer_through_the_graph_equals_the_in_process_run(tmp_path, learner):
    out = tmp_path / learner
    proc = run_case(["case3", out, "0", "--", "-p", f"learner:={learner}", "-p",
                     "compensation_law:=desired", "-p", "duration:=3.0"])
    assert proc.returncode == 0, proc.stdout + proc.stderr + node_logs(out)
    s = json.loads((out / "summary.json").read_text())
    lib = runner.run(case("case3", seed=0, duration=3.0, learner=learner,
                          compensation_law="desired")).summary()
    assert s["params"]["learner"] == learner
    assert differing(s, lib) == []
    assert len(s["generations"]) == 15
