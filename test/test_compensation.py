"""The compensation law (core/compensation.py): each law's u on hand-made inputs, the
safeguards, bad values refused by name, and each law through the graph equal to the
in-process run."""
import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frictionga_ros.analysis import runner
from frictionga_ros.cli import main
from frictionga_ros.core import params
from frictionga_ros.core.compensation import CompensationLaw, law_force, regressor
from frictionga_ros.core.friction import compensation
from frictionga_ros.core.task import desired_motion

from conftest import case, differing, node_logs, run_case

LAW = {name: i for i, name in enumerate(params.LAWS)}
NAN = float("nan")
finite = st.floats(-50.0, 50.0, allow_nan=False)
speeds = st.floats(-1.0, 1.0, allow_nan=False)


def u_of(law, mu_e, sigma_e, f_n, v, vd, beta=0.5, v_eps=0.005, cap=0.0, slew=0.0, prev=NAN):
    return law_force(LAW[law], mu_e, sigma_e, f_n, v, vd, beta, v_eps, cap, slew, prev)


def test_each_law_at_rest_and_while_sliding():
    # at v = 0 the paper's law gives nothing; the desired law pushes along x1d_dot
    assert u_of("measured", 0.5, 2.0, -10.0, 0.0, 0.1) == 0.0
    assert u_of("desired", 0.5, 2.0, -10.0, 0.0, 0.1) == pytest.approx(5.0 + 0.2)
    assert u_of("desired", 0.5, 2.0, -10.0, 0.1, 0.0) == 0.0
    assert u_of("desired", 0.5, 2.0, -10.0, 0.3, -0.1) == pytest.approx(-5.0 - 0.2)
    # blend: v_c = v + beta (vd - v)
    assert u_of("blend", 0.5, 2.0, -10.0, -0.1, 0.3, beta=0.5) == pytest.approx(5.0 + 0.2)
    assert u_of("blend", 0.5, 2.0, -10.0, -0.3, 0.1, beta=0.25) == pytest.approx(-5.0 - 0.4)
    # smooth: tanh(v_c / v_eps) for sgn, zero at v_c = 0
    assert u_of("smooth", 0.5, 2.0, -10.0, 0.0, 0.0, beta=1.0) == 0.0
    assert u_of("smooth", 0.5, 0.0, -10.0, 0.0, 0.005, beta=1.0, v_eps=0.005) == \
        pytest.approx(5.0 * np.tanh(1.0))


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 3.0), st.floats(0.0, 3.0), finite, speeds, speeds)
def test_blend_endpoints_are_measured_and_desired(mu_e, sigma_e, f_n, v, vd):
    measured = compensation(mu_e, sigma_e, f_n, v)
    assert u_of("measured", mu_e, sigma_e, f_n, v, vd) == measured
    assert u_of("blend", mu_e, sigma_e, f_n, v, vd, beta=0.0) == pytest.approx(measured, abs=1e-12)
    assert u_of("blend", mu_e, sigma_e, f_n, v, vd, beta=1.0) == \
        pytest.approx(u_of("desired", mu_e, sigma_e, f_n, v, vd), abs=1e-12)


@settings(max_examples=300, deadline=None)
@given(st.floats(0.0, 3.0), st.floats(0.0, 3.0), finite,
       speeds.filter(lambda x: x == 0.0 or abs(x) > 1e-200))
def test_smoothing_tends_to_the_sign(mu_e, sigma_e, f_n, vd):
    sharp = u_of("smooth", mu_e, sigma_e, f_n, 0.0, vd, beta=1.0, v_eps=1e-300)
    assert sharp == pytest.approx(u_of("desired", mu_e, sigma_e, f_n, 0.0, vd), abs=1e-9)
    wide = u_of("smooth", mu_e, sigma_e, f_n, 0.0, vd, beta=1.0, v_eps=1e6)
    assert wide == pytest.approx(sigma_e * vd + mu_e * abs(f_n) * vd / 1e6, abs=1e-9)
    phi1, phi2 = regressor(LAW["smooth"], f_n, 0.0, vd, 1.0, 0.01)
    assert abs(phi1) <= abs(f_n) and phi2 == vd


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(params.LAWS), st.floats(0.0, 3.0), st.floats(0.0, 3.0), finite, speeds, speeds,
       st.floats(0.1, 10.0), st.floats(-20.0, 20.0))
def test_the_cap_and_the_slew_limit_bound_u(law, mu_e, sigma_e, f_n, v, vd, cap, prev):
    free = u_of(law, mu_e, sigma_e, f_n, v, vd)
    capped = u_of(law, mu_e, sigma_e, f_n, v, vd, cap=cap)
    assert abs(capped) <= cap and (capped == free or abs(capped) == cap)
    step = 0.05
    slewed = u_of(law, mu_e, sigma_e, f_n, v, vd, slew=step, prev=prev)
    assert abs(slewed - prev) <= step + 1e-12
    assert slewed == free or abs(abs(slewed - prev) - step) < 1e-12


def test_the_law_object_feeds_x1d_dot_at_t_and_keeps_the_last_u_for_the_slew():
    p = case(compensation_law="desired", compensation_slew=100.0)
    law = CompensationLaw(p)
    t = 1.234
    vd = desired_motion(t, p.x1d_amplitude, p.x1d_omega)[1]
    first = law(0.5, 2.0, -10.0, 0.0, t)
    assert first == pytest.approx(0.5 * 10.0 + 2.0 * vd)  # no previous u: no limit
    second = law(0.5, 2.0, -10.0, 0.0, -t)  # x1d_dot reversed: u may move 0.2 N only
    assert second == pytest.approx(first - 100.0 * p.dt)
    assert not CompensationLaw(p).plain and CompensationLaw(case()).plain


@pytest.mark.parametrize("name,value,accepts", [
    ("compensation_law", "observed", "one of measured, desired, blend, smooth"),
    ("compensation_blend", 1.5, r"a number in \[0.0, 1.0\]"),
    ("compensation_smoothing", 0.0, r"a number in \(0.0, 10.0\]"),
    ("compensation_cap", -1.0, r"a number in \[0.0, 10000.0\]"),
    ("compensation_slew", "fast", "a number")])
def test_bad_law_values_are_refused_by_name(name, value, accepts):
    with pytest.raises(params.ParameterError, match=f"parameter '{name}' = .* it takes {accepts}"):
        params.load_case("case1", {name: value})


def test_the_papers_learner_under_the_papers_law_is_unchanged_by_the_law_parameters():
    """measured without safeguards is friction.compensation itself: the batch engine (which
    only has that law) equals the object loop, and the blend and smoothing values change
    nothing under it."""
    from frictionga_ros.analysis import batch
    p = case(seed=3)
    (fast,) = batch.run_batch([p])
    other = runner.run(case(seed=3, compensation_blend=0.9, compensation_smoothing=0.5)).summary()
    assert differing(fast, other, keys=[k for k in fast if k != "params"]) == []
    assert not batch.batchable(case(compensation_law="desired"))
    assert not batch.batchable(case(compensation_cap=20.0))


@pytest.mark.parametrize("over", [
    {"learner": "ga", "compensation_law": "desired"},
    {"learner": "rls", "compensation_law": "smooth", "compensation_blend": 0.8,
     "compensation_cap": 8.0, "compensation_slew": 2000.0},
    {"learner": "adaptive", "compensation_law": "blend", "compensation_blend": 0.3}])
@pytest.mark.graph
def test_each_law_through_the_graph_equals_the_in_process_run(tmp_path, over):
    out = tmp_path / "run"
    sets = [a for k, v in over.items() for a in ("-p", f"{k}:={v}")]
    proc = run_case(["case1", out, "0", "--", *sets, "-p", "duration:=3.0"])
    assert proc.returncode == 0, proc.stdout + proc.stderr + node_logs(out)
    s = json.loads((out / "summary.json").read_text())
    lib = runner.run(case(seed=0, duration=3.0, **over)).summary()
    assert s["params"]["compensation_law"] == over["compensation_law"]
    assert differing(s, lib) == []
    assert s["tracking"]["reversals_learn"] == 0 and s["tracking"]["position_max_learn"] > 0.0


def test_sim_writes_the_tracking_measures(tmp_path):
    out = tmp_path / "sim"
    assert main(["sim", "--case", "case1", "--set", "learner=rls", "--set",
                 "compensation_law=desired", "--set", "duration=20", "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    tr = s["tracking"]
    assert tr["reversals_learn"] == 1 and tr["reversals_hold"] == 2
    assert tr["x1d_dot_sign_changes_hold"] == 2
    for key in ("position_rms_hold", "position_max_hold", "reversal_peak_hold",
                "stick_per_reversal_hold", "u_variation_hold"):
        assert np.isfinite(tr[key]), key
    trace = np.load(out / "trace.npz")
    assert {"x1d_dot", "u", "q1"} <= set(trace.files)


def test_the_plants_comparison_sets_each_plant_beside_its_own_frictionless_run():
    """frictionga compare --group plants: every plant and seed has its frictionless run, and
    the table divides each run by the frictionless run of its own plant and seed (rows made
    up here: no run), counting the runs a safety limit stopped."""
    from frictionga_ros.analysis import compare, plants_compare
    todo = compare.law_tasks(("plants",), ("desired",), {})
    runs = {(t[2]["plant"], t[2]["seed"], t[3]) for t in todo}
    for plant in plants_compare.PLANTS:
        for seed in plants_compare.SEEDS:
            assert {(plant, seed, "frictionless"), (plant, seed, "rls")} <= runs
    assert len(todo) == len(plants_compare.PLANTS) * len(plants_compare.SEEDS) * (
        len(compare.REFERENCES) + len(compare.UNDER_LAWS))

    def row(plant, seed, method, rms, law="-", **more):
        return {"group": "plants", "case": "case1", "method": method, "law": law,
                "seed": seed, "overrides": {"plant": plant, "seed": seed},
                "pos_rms_hold": rms, **more}
    rows = [row("case 1", 0, "frictionless", 1e-4), row("case 1", 1, "frictionless", 2e-4),
            row("MuJoCo", 0, "frictionless", 1e-4),
            row("case 1", 0, "rls", 1.1e-4, "desired"), row("case 1", 1, "rls", 3e-4, "desired"),
            row("MuJoCo", 0, "rls", 1.5e-4, "desired"),
            row("MuJoCo", 1, "rls", 0.0, "desired", stopped="max_torque")]
    md = "\n".join(plants_compare.markdown(rows, plants_compare.combos(
        rows, compare.REFERENCES, compare.UNDER_LAWS)))
    assert "| method | law | case 1 | MuJoCo | stopped | limit cycles |" in md
    assert "| frictionless, hold rms in mm | - | 0.150 | 0.100 | 0 | - |" in md
    # case 1: 1.1 and 1.5 (goal 1.2: not every seed within); MuJoCo: 1.5 (goal 2) and 1 stopped
    assert "| rls | desired | 1.30 (1.50) | 1.50 (1.50) ✓ | 1 | 0 |" in md
