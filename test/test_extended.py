"""rls_extended (core/regression.ExtendedRLS): the richer friction model finds what eq 12
lacks on the plants that have it, and through the graph equals the in-process run."""
import json

import pytest

from frictionga_ros.analysis import runner
from frictionga_ros.core import params

from conftest import case, differing, node_logs, run_case


def run20(name, **over):
    return runner.run(case(name, duration=20.0, learner="rls_extended",
                           compensation_law="desired", **over)).summary()


def test_position_dependent_friction_is_found_by_its_harmonics():
    # measured: hold rms 0.051 mm (the frictionless plant 0.046 mm; rls 0.260 mm), delta_sigma
    # 0.002 (rls 0.643); limits with a margin
    s = run20("case5")
    assert s["tracking"]["position_rms_hold"] < 0.075e-3
    assert s["delta_mu"] < 0.001 and s["delta_sigma"] < 0.01


def test_the_stribeck_term_takes_most_of_the_stribeck_effect():
    # measured: hold rms 0.064 mm (rls 0.148 mm; the plant's exponent c3 = 1, the model's 2)
    s = run20("case3")
    assert s["tracking"]["position_rms_hold"] < 0.09e-3
    t = s["tracking"]
    assert t["v_sign_changes_hold"] <= t["x1d_dot_sign_changes_hold"] + 2 * t["reversals_hold"]


@pytest.mark.parametrize("name,value", [("extended_stribeck_velocity", 0.0),
                                        ("extended_wavelength", -1.0)])
def test_bad_model_settings_are_refused_by_name(name, value):
    with pytest.raises(params.ParameterError, match=f"parameter '{name}' = "):
        case(learner="rls_extended", **{name: value})


@pytest.mark.graph
def test_rls_extended_through_the_graph_equals_the_in_process_run(tmp_path):
    out = tmp_path / "ext"
    proc = run_case(["case5", out, "0", "--", "-p", "learner:=rls_extended", "-p",
                     "compensation_law:=desired", "-p", "duration:=3.0"])
    assert proc.returncode == 0, proc.stdout + proc.stderr + node_logs(out)
    s = json.loads((out / "summary.json").read_text())
    lib = runner.run(case("case5", seed=0, duration=3.0, learner="rls_extended",
                          compensation_law="desired")).summary()
    assert differing(s, lib) == []
    # the learner's last line names the whole model
    assert "model: mu = " in (out / "logs" / "learner.log").read_text()
