"""The estimate's covariance (core/uncertainty.py) on hand-made regressions with a known
noise, and its way into summary.json and /learner/best."""
import math

import numpy as np
import pytest

from frictionga_ros.analysis import summary
from frictionga_ros.core import params, uncertainty
from frictionga_ros.core.ga import Best
from frictionga_ros.nodes import messages


def _regression(rng, k=3000, s_d=2.0, s_eta=0.2, gap=(1400, 1600)):
    """y = phi . (0.5, 2) + d(k+1) - d(k) + eta(k): eq 14's residual, a differenced noise and
    a white one, over a motion with one reversal, the samples of ``gap`` not taken."""
    t = np.arange(k) * 0.002
    v = 0.17 * np.sin(0.5 * t + 0.3)
    phi = np.column_stack([10.0 * np.sign(v), v])
    d = rng.normal(0.0, s_d, k + 1)
    y = phi @ np.array([0.5, 2.0]) + d[1:] - d[:-1] + rng.normal(0.0, s_eta, k)
    taken = np.ones(k, bool)
    taken[gap[0]:gap[1]] = False
    return phi, y, taken


def _fit(phi, y, taken):
    s = uncertainty.Sandwich(2)
    for i in range(len(y)):
        if taken[i]:
            s.add((phi[i, 0], phi[i, 1]), (phi[i, 0], phi[i, 1]), y[i])
        else:
            s.skip()
    a = phi[taken].T @ phi[taken]
    theta = np.linalg.solve(a, phi[taken].T @ y[taken])
    return s, theta


def test_the_stated_intervals_cover_at_their_rate_where_the_textbook_s_do_not():
    rng = np.random.default_rng(7)
    cover, textbook, errors, ses = [0, 0], [0, 0], [], []
    runs = 300
    for _ in range(runs):
        phi, y, taken = _regression(rng)
        s, theta = _fit(phi, y, taken)
        se = s.standard_errors(theta)
        err = theta - (0.5, 2.0)
        errors.append(err)
        ses.append(se)
        for i in range(2):
            cover[i] += abs(err[i]) <= 1.96 * se[i]
        # least squares' textbook covariance: sigma^2 (phi' phi)^-1
        p, t = phi[taken], y[taken]
        res = t - p @ theta
        tb = np.sqrt(np.diag(res @ res / (len(t) - 2) * np.linalg.inv(p.T @ p)))
        for i in range(2):
            textbook[i] += abs(err[i]) <= 1.96 * tb[i]
    spread = np.std(errors, axis=0)
    stated = np.median(ses, axis=0)
    print("coverage", cover, "of", runs, "textbook", textbook, "spread", spread, "se", stated)
    for i in range(2):
        assert 0.90 * runs <= cover[i] <= 0.99 * runs, (i, cover[i])
        assert 0.8 < stated[i] / spread[i] < 1.25, (i, stated[i], spread[i])
        # the textbook interval is wider by far (it sees d's variance, not its cancellation)
        assert textbook[i] == runs


def test_noise_parts_are_measured_from_the_residual():
    rng = np.random.default_rng(3)
    phi, y, taken = _regression(rng, k=20000, s_d=1.0, s_eta=0.5, gap=(0, 0))
    s, theta = _fit(phi, y, taken)
    s_d, s_eta = s.noise(theta)
    assert s_d == pytest.approx(1.0, rel=0.05) and s_eta == pytest.approx(0.25, rel=0.15)


def test_no_covariance_before_enough_samples_and_none_of_a_singular_record():
    s = uncertainty.Sandwich(2)
    for _ in range(uncertainty.MIN_SAMPLES - 1):
        s.add((1.0, 1.0), (1.0, 1.0), 1.0)
    assert s.covariance((0.0, 0.0)) is None
    s.add((1.0, 1.0), (1.0, 1.0), 1.0)  # phi always (1, 1): A singular
    assert s.standard_errors((0.0, 0.0)) == pytest.approx((math.nan, math.nan), nan_ok=True)
    assert uncertainty.interval(1.0, math.nan, 0.95) == pytest.approx((math.nan, math.nan),
                                                                      nan_ok=True)
    assert uncertainty.interval(1.0, 0.5, 0.95) == pytest.approx((1.0 - 0.98, 1.0 + 0.98),
                                                                 abs=1e-3)


def test_summary_states_the_estimate_and_its_interval():
    p = params.load_case("recommended").as_dict()
    gens = [Best(50, 0.51, 1.9, math.nan, 0.004, 0.2).as_dict()]
    e = summary.estimate(p, gens)
    assert e["mu_interval"] == pytest.approx([0.51 - 1.959964 * 0.004, 0.51 + 1.959964 * 0.004])
    assert e["covers"] == {"mu": False, "sigma": True}
    # a learner without standard errors (the GA): the estimate alone, and its keys as before
    ga = Best(50, 0.5, 2.0, 0.9).as_dict()
    assert set(ga) == {"gen", "mu", "sigma", "fitness"}
    assert summary.estimate(p, [ga]) == {"window": 50, "mu": 0.5, "sigma": 2.0}
    assert summary.estimate(p, []) == {}


def test_best_message_carries_the_standard_errors():
    m = messages.best(3, 0.5, 2.0, -1.0, 0.01, 0.1)
    assert list(m.data) == [3.0, 0.5, 2.0, -1.0, 0.01, 0.1]
    assert m.layout.dim[0].label == "gen,mu_e,sigma_e,fitness,se_mu,se_sigma"
    plain = messages.best(3, 0.5, 2.0, 0.9)  # the GA: no standard errors, the four as before
    assert list(plain.data) == [3.0, 0.5, 2.0, 0.9]
    assert plain.layout.dim[0].label == "gen,mu_e,sigma_e,fitness"


def test_interval_level_out_of_range_is_refused_by_name():
    for bad in (0.2, 1.0, "x"):
        with pytest.raises(params.ParameterError, match="interval_level"):
            params.load_case("recommended", {"interval_level": bad})


def test_compare_noise_makes_its_runs_and_refuses_what_it_does_not_know(tmp_path):
    from frictionga_ros.analysis import noise_compare
    from frictionga_ros.cli import main
    todo = noise_compare.tasks(("10x", "sensors"), {}, seeds=2)
    assert len(todo) == 2 * 10 * 2 * (1 + len(noise_compare.LEARNERS))
    first = next(t for t in todo if t[4] == "10x" and t[3] == "rls")
    assert first[1] == "recommended" and first[5]["noise_x1dot"] == 0.05
    assert first[5]["regression_instruments"] == "none"
    assert {t[1] for t in todo if t[4] == "sensors"} == {"sensors"}
    with pytest.raises(params.ParameterError, match="--noise 'loud'"):
        noise_compare.levels_of(["10x,loud"])
    assert main(["compare", "--noise", "paper", "--law", "desired", "--out",
                 str(tmp_path / "x")]) == 2


def test_compare_noise_tables_count_what_the_rows_say():
    from frictionga_ros.analysis import noise_compare
    base = {"variant": "10x", "mu": 0.5, "sigma": 1.0, "seed": 1}
    rows = [{**base, "method": "frictionless", "pos_rms_hold": 1e-4},
            {**base, "method": "rls+iv", "delta_mu": 0.001, "delta_sigma": 0.05,
             "covers_mu": True, "covers_sigma": False, "pos_rms_hold": 1.1e-4},
            {**base, "seed": 2, "method": "rls+iv", "delta_mu": 0.01, "delta_sigma": 0.5,
             "covers_mu": None, "covers_sigma": None, "pos_rms_hold": 1e-4}]
    c = noise_compare.cells(rows)[("rls+iv", "10x")]
    assert (c["runs"], c["within_mu"], c["within_sigma"], c["stated"]) == (2, 1, 1, 1)
    assert c["ratio"] == [pytest.approx(1.1)]  # seed 2 has no frictionless run
    md = noise_compare.markdown(rows)
    assert "| rls+iv | 1, 1 of 2" in md and "μ 100 %, σ 0 %" in md


def test_sim_writes_the_estimate_and_its_interval(tmp_path):
    """The issue's command: case 2 at 10x its noise, rls by instruments, the desired law."""
    import json

    from frictionga_ros.cli import main
    out = tmp_path / "sim"
    assert main(["sim", "--case", "case2", "--set", "learner=rls", "--set",
                 "regression_instruments=reference", "--set", "noise_x1=0.01", "--set",
                 "noise_x1dot=0.05", "--set", "noise_f_n=0.01", "--set",
                 "compensation_law=desired", "--set", "duration=20", "--out", str(out)]) == 0
    e = json.loads((out / "summary.json").read_text())["estimate"]
    assert e["window"] == 50 and e["level"] == 0.95
    assert e["mu_interval"][0] < e["mu"] < e["mu_interval"][1]
    assert e["sigma_interval"][1] - e["sigma_interval"][0] == pytest.approx(
        2 * 1.959964 * e["se_sigma"])
    assert set(e["covers"]) == {"mu", "sigma"}
