"""``frictionga compare --out DIR``: every learner over the same runs, with the same metrics.

Runs (each 20 s by default: the 10 s learning period of eq 20, then 10 s holding the final
estimate), every one for each learner of :data:`frictionga_ros.core.params.LEARNERS`, for the ideal
compensation u = -f_t (the test oracle) and for no compensation:

- ``table_iv``: Table IV's 50 (mu = 0.1 ... 1.0, sigma = 2 mu, seeds 1-5, case 1's settings);
- ``cases``: the paper's cases 1-5, seed 0;
- ``noise_f_n``: case 2's noise with 0.1 % and 1 % on f_n, seeds 1-5 each;
- ``ratio``: mu = 0.2 and 0.5 with sigma / mu = 0.5, 1, 2, 5, seed 1;
- ``ablation``: Table IV's 50 for ga_regression with one design choice at a time undone
  (roulette selection, no elitism, the paper's mutation probability 0.002).

Metrics of a run: delta_mu, delta_sigma (Table IV's: windows 41-50), the time at which the
window estimates come within 1 % of mu and 5 % of sigma and stay there for the rest of the
learning period (window ends, 0.2 s resolution; nan: never), and the position error
|x1 - x1d| and force error ||f_n| - |f_n^d|| (true values) while learning (samples
0..N*N_gen) and while holding (the samples after), with summary.tracking's measures.

With ``--law`` (one or more compensation laws, core/compensation.py) the comparison is of
learners x laws instead: every learner and ``true`` (the true mu, sigma applied from sample 0:
what any learner under that law can reach at best) under each law, beside the references
``frictionless`` (the same plant with friction_model none and no compensation: the physical
limit of tracking), ``ideal`` (u = -f_t, the test oracle) and ``none`` (u = 0).
"""
from __future__ import annotations

import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from ..core import params
from . import plants_compare

HOLD_DURATION = 20.0  # s: 10 s learning, 10 s holding
METHODS = params.LEARNERS + ("ideal", "none")
REFERENCES = ("frictionless", "ideal", "none")
UNDER_LAWS = params.LEARNERS + ("true",)  # what runs under each law of --law
#: the goals of the compensation issue (22): hold rms within this factor of the frictionless
#: plant's, the largest error while learning, the spare sign changes of v per reversal
HOLD_GOAL, LEARN_MAX_GOAL, SPARE_SIGN_CHANGES = 1.2, 0.001, 2
ABLATION = {"roulette selection": {"rga_selection": "roulette"},
            "no elitism": {"rga_elitism": False},
            "mutation 0.002": {"rga_mutation_probability": 0.002}}
GOAL = {"delta_mu": 0.005, "delta_sigma": 0.1}


def scenarios() -> list[tuple[str, str, dict]]:
    """(group, case, overrides) of every run of the comparison, without the method."""
    out = []
    for i in range(1, 11):
        mu = round(0.1 * i, 1)
        for seed in range(1, 6):
            out.append(("table_iv", "case1", {"mu": mu, "sigma": round(2 * mu, 10), "seed": seed}))
    for c in ("case1", "case2", "case3", "case4", "case5"):
        out.append(("cases", c, {"seed": 0}))
    for fn in (0.001, 0.01):
        for seed in range(1, 6):
            out.append(("noise_f_n", "case2", {"noise_f_n": fn, "seed": seed}))
    for mu in (0.2, 0.5):
        for ratio in (0.5, 1.0, 2.0, 5.0):
            out.append(("ratio", "case1", {"mu": mu, "sigma": round(ratio * mu, 10), "seed": 1}))
    return out


def method_overrides(method: str) -> tuple[dict, bool]:
    """(parameter overrides, oracle) of a method."""
    if method == "ideal":
        return {"compensation": "none"}, True
    if method == "none":
        return {"compensation": "none"}, False
    if method == "frictionless":
        return {"compensation": "none", "friction_model": "none"}, False
    if method == "true":
        return {"compensation": "learner"}, False
    return {"compensation": "learner", "learner": method}, False


def settles(times: np.ndarray, values: np.ndarray, target: float, tol: float) -> float:
    """The first window end from which every later value is within tol * |target|; nan if none."""
    ok = np.abs(values - target) <= tol * abs(target)
    if not ok.size or not ok[-1]:
        return math.nan
    bad = np.nonzero(~ok)[0]
    return float(times[0] if not bad.size else times[bad[-1] + 1])


def metrics(run, p) -> dict:
    """The metrics of the module docstring for one runner.Run."""
    tr = run.trace
    n_learn = p.learning_samples
    pos = np.abs(tr["x1"] - tr["x1d"])
    force = np.abs(np.abs(tr["f_n"]) - p.f_n_desired)
    learn, hold = slice(0, n_learn + 1), slice(n_learn + 1, None)
    h = run.history
    s = run.summary()
    times = np.array([g["gen"] * p.population * p.dt for g in h])
    rms = (lambda a: float(np.sqrt(np.mean(a ** 2))) if a.size else math.nan)
    return {**s["tracking"],
        "delta_mu": s["delta_mu"], "delta_sigma": s["delta_sigma"],
        "mu_final": h[-1]["mu"] if h else math.nan, "sigma_final": h[-1]["sigma"] if h else math.nan,
        "t_mu_1pct": settles(times, np.array([g["mu"] for g in h]), p.mu, 0.01) if h else math.nan,
        "t_sigma_5pct": settles(times, np.array([g["sigma"] for g in h]), p.sigma, 0.05)
        if h else math.nan,
        "pos_rms_learn": rms(pos[learn]), "pos_max_learn": float(pos[learn].max()),
        "pos_rms_hold": rms(pos[hold]), "pos_max_hold": float(pos[hold].max()) if pos[hold].size
        else math.nan,
        "force_rms_learn": rms(force[1:n_learn + 1]), "force_rms_hold": rms(force[hold]),
        "windows": [[g["gen"], g["mu"], g["sigma"]] for g in h],
    }


def _one(task: tuple) -> dict:
    from ..core.plant import SafetyStop
    from . import runner
    group, case, over, method, variant, extra = task
    m_over, oracle = method_overrides(method)
    given = {k: v for k, v in over.items() if k != "plant"}  # "plant": plants_compare's label
    p = params.load_case(case, {**given, **extra, **m_over, "duration": HOLD_DURATION})
    law = p.compensation_law if method in UNDER_LAWS else "-"
    row = {"group": group, "case": case, "method": method, "variant": variant, "law": law,
           "engine": p.engine, "friction_model": p.friction_model,
           "mu": p.mu, "sigma": p.sigma, "seed": p.seed, "overrides": {**over, **extra}}
    try:
        run = runner.run(p, oracle=oracle, fixed=(p.mu, p.sigma) if method == "true" else None)
    except SafetyStop as exc:  # counted by the tables, not aggregated
        return {**row, "stopped": str(exc)}
    row.update(metrics(run, p))
    if not (group == "cases" and case == "case1"):
        row.pop("windows")
    return row


def law_tasks(groups: tuple[str, ...] | None, laws: tuple[str, ...], extra: dict) -> list[tuple]:
    """The runs of a learners x laws comparison (module docstring), each with ``extra``; the
    group ``plants`` (plants_compare) only when asked for."""
    out = []
    more = plants_compare.scenarios() if groups and "plants" in groups else []
    for group, case, over in scenarios() + more:
        if groups and group not in groups:
            continue
        for method in REFERENCES:
            out.append((group, case, over, method, "", dict(extra)))
        for method in UNDER_LAWS:
            for law in laws:
                out.append((group, case, over, method, "", {**extra, "compensation_law": law}))
    return out


def tasks(groups: tuple[str, ...] | None = None) -> list[tuple]:
    out = []
    for group, case, over in scenarios():
        if groups and group not in groups:
            continue
        for method in METHODS:
            out.append((group, case, over, method, "", {}))
    if not groups or "ablation" in groups:
        for group, case, over in scenarios():
            if group == "table_iv":
                for name, extra in ABLATION.items():
                    out.append(("ablation", case, over, "ga_regression", name, extra))
    return out


def run_compare(todo: list[tuple], workers: int = 0, progress: bool = True) -> list[dict]:
    workers = workers or os.cpu_count() or 1
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(todo), unit="run", desc="compare")
    rows: list = []
    if workers == 1:
        for t in todo:
            rows.append(_one(t))
            bar and bar.update()
    else:
        _one(todo[0])  # compile the kernels once, before the workers fork
        with ProcessPoolExecutor(workers, mp_context=get_context("fork")) as pool:
            for row in pool.map(_one, todo, chunksize=4):
                rows.append(row)
                bar and bar.update()
    if bar:
        bar.close()
    return rows


def _med(rows, key):
    vals = [r[key] for r in rows if not math.isnan(r[key])]
    return float(np.median(vals)) if vals else math.nan


def _f(x, nd=3, scale=1.0):
    if x is None or math.isnan(x):
        return "-"
    return "never (some runs)" if math.isinf(x) else f"{x * scale:.{nd}f}"


def goal_rows(rows: list[dict]) -> list[dict]:
    """For each learner, how it stands against the goals set for the learners."""
    out = []
    ideal = {(r["group"], r["case"], json.dumps(r["overrides"], sort_keys=True)): r
             for r in rows if r["method"] == "ideal"}
    for method in params.LEARNERS:
        mine = [r for r in rows if r["method"] == method and not r["variant"]]
        tab = [r for r in mine if r["group"] == "table_iv"]
        ok = (lambda r: r["delta_mu"] <= GOAL["delta_mu"] and r["delta_sigma"] <= GOAL["delta_sigma"])
        cases = {r["case"]: r for r in mine if r["group"] == "cases"}
        hold = [r["pos_rms_hold"] / ideal[(r["group"], r["case"], json.dumps(
            r["overrides"], sort_keys=True))]["pos_rms_hold"] for r in tab]
        out.append({"method": method, "table_iv_ok": sum(map(ok, tab)), "table_iv_n": len(tab),
                    "cases_ok": [c for c in ("case1", "case2", "case4") if c in cases
                                 and ok(cases[c])],
                    "hold_ratio_median": float(np.median(hold)) if hold else math.nan,
                    "hold_ratio_max": float(np.max(hold)) if hold else math.nan,
                    "t_mu_1pct_median": _med(tab, "t_mu_1pct"),
                    "t_mu_1pct_max": max((r["t_mu_1pct"] for r in tab), default=math.nan)
                    if not any(math.isnan(r["t_mu_1pct"]) for r in tab) else math.inf})
    return out


def markdown(rows: list[dict], wall: float | None = None) -> str:
    """The comparison tables (docs/results.md and DIR/compare.md)."""
    rows = [r for r in rows if "stopped" not in r]  # a safety limit ended them
    lines = ["Every learner on the same runs, 20 s each (10 s learning, then 10 s holding the "
             "last estimate); generated by `frictionga compare`"
             + (f" ({len(rows)} runs in {wall:.0f} s on {os.cpu_count()} cores)" if wall else "")
             + ". Δ: Table IV's mean |estimate - true| over windows 41-50; t(1 % μ), t(5 % σ): "
             "the time from which every later window estimate stays within 1 % of μ (5 % of σ), "
             "median over the runs (in brackets: how many runs never get there); position and "
             "force errors are rms of the true values, in mm and N, while learning and while "
             "holding; in brackets the largest.", ""]
    groups = [("table_iv", "Table IV (50 runs)"), ("cases", "the paper's cases 1-5, seed 0"),
              ("noise_f_n", "case 2 with 0.1 % and 1 % noise on f_n (10 runs)"),
              ("ratio", "σ/μ from 0.5 to 5 at μ = 0.2, 0.5 (8 runs)")]
    for group, title in groups:
        g = [r for r in rows if r["group"] == group and not r["variant"]]
        if not g:
            continue
        lines += [f"### {title}", "",
                  "| method | median Δμ (max) | median Δσ (max) | Δμ ≤ 0.005 and Δσ ≤ 0.1 | "
                  "t(1 % μ) s | t(5 % σ) s | position learning | position holding | "
                  "force learning | force holding |", "|---|---|---|---|---|---|---|---|---|---|"]
        for method in METHODS:
            m = [r for r in g if r["method"] == method]
            if not m:
                continue
            learned = method in params.LEARNERS
            dm = [r["delta_mu"] for r in m]
            ds = [r["delta_sigma"] for r in m]
            ok = sum(r["delta_mu"] <= GOAL["delta_mu"] and r["delta_sigma"] <= GOAL["delta_sigma"]
                     for r in m)
            never = (lambda key: sum(math.isnan(r[key]) for r in m))
            cell = (lambda key, scale=1.0, nd=2: f"{_f(_med(m, key), nd, scale)} "
                    f"({_f(max(r[key] for r in m), nd, scale)})")
            lines.append(
                f"| {method} | "
                + (f"{_f(float(np.median(dm)), 4)} ({_f(max(dm), 4)}) | "
                   f"{_f(float(np.median(ds)), 3)} ({_f(max(ds), 3)}) | {ok} of {len(m)} | "
                   f"{_f(_med(m, 't_mu_1pct'), 1)} [{never('t_mu_1pct')}] | "
                   f"{_f(_med(m, 't_sigma_5pct'), 1)} [{never('t_sigma_5pct')}] | "
                   if learned else "- | - | - | - | - | ")
                + f"{cell('pos_rms_learn', 1e3)} | {cell('pos_rms_hold', 1e3)} | "
                  f"{cell('force_rms_learn')} | {cell('force_rms_hold')} |")
        lines.append("")
        if group == "cases":
            lines += ["Per case, Δμ / Δσ:", "", "| case | " + " | ".join(params.LEARNERS) + " |",
                      "|---|" + "---|" * len(params.LEARNERS)]
            for c in ("case1", "case2", "case3", "case4", "case5"):
                cells = []
                for method in params.LEARNERS:
                    r = next((r for r in g if r["case"] == c and r["method"] == method), None)
                    cells.append(f"{_f(r['delta_mu'], 4)} / {_f(r['delta_sigma'], 3)}" if r else "-")
                lines.append(f"| {c} | " + " | ".join(cells) + " |")
            lines.append("")
    abl = [r for r in rows if r["group"] == "ablation"]
    if abl:
        base = [r for r in rows if r["group"] == "table_iv" and r["method"] == "ga_regression"
                and not r["variant"]]
        lines += ["### What each choice of ga_regression contributes (Table IV, 50 runs)", "",
                  "| variant | median Δμ | median Δσ (max) | Δμ ≤ 0.005 and Δσ ≤ 0.1 |",
                  "|---|---|---|---|"]
        for name, m in [("ga_regression as built", base)] + [
                (f"... with {v}", [r for r in abl if r["variant"] == v]) for v in ABLATION]:
            if not m:
                continue
            ok = sum(r["delta_mu"] <= GOAL["delta_mu"] and r["delta_sigma"] <= GOAL["delta_sigma"]
                     for r in m)
            lines.append(f"| {name} | {_f(_med(m, 'delta_mu'), 4)} | {_f(_med(m, 'delta_sigma'))} "
                         f"({_f(max(r['delta_sigma'] for r in m))}) | {ok} of {len(m)} |")
        lines.append("")
    goals = goal_rows(rows) if any(r["group"] == "table_iv" for r in rows) else []
    if goals:
        lines += ["### Against the goals", "",
                  "Goal: Δμ ≤ 0.005 and Δσ ≤ 0.1 in 50 of 50 Table IV runs and in cases 1, 2 "
                  "and 4; position rms while holding within 10 % of the ideal compensation's; "
                  "within 1 % of μ in under 1 s.", "",
                  "| learner | Table IV runs meeting Δ | cases 1, 2, 4 meeting Δ | holding rms / "
                  "ideal's, median (max) | t(1 % μ) median (max), s |", "|---|---|---|---|---|"]
        for gr in goals:
            lines.append(f"| {gr['method']} | {gr['table_iv_ok']} of {gr['table_iv_n']} | "
                         f"{', '.join(gr['cases_ok']) or 'none'} | "
                         f"{_f(gr['hold_ratio_median'], 2)} ({_f(gr['hold_ratio_max'], 2)}) | "
                         f"{_f(gr['t_mu_1pct_median'], 1)} ({_f(gr['t_mu_1pct_max'], 1)}) |")
        lines.append("")
    return "\n".join(lines)


def _key(r: dict) -> str:
    o = r["overrides"]
    return json.dumps([r["group"], r["case"], o.get("mu"), o.get("sigma"), o.get("seed"),
                       o.get("noise_f_n"), o.get("plant")])


def law_goals(rows: list[dict]) -> list[dict]:
    """Each (method, law) against the compensation issue's goals: hold rms within HOLD_GOAL x
    the frictionless run's, learning max within LEARN_MAX_GOAL, no limit cycle."""
    rows = [r for r in rows if r["group"] != "plants" and "stopped" not in r]
    ref = {_key(r): r for r in rows if r["method"] == "frictionless"}
    out = []
    for method in UNDER_LAWS:
        for law in dict.fromkeys(r["law"] for r in rows if r["method"] == method):
            mine = [r for r in rows if r["method"] == method and r["law"] == law]
            ratio = {_key(r): r["pos_rms_hold"] / ref[_key(r)]["pos_rms_hold"] for r in mine
                     if _key(r) in ref}
            tab = [r for r in mine if r["group"] == "table_iv"]
            cases = {r["case"]: r for r in mine if r["group"] == "cases"}
            rat = [r for r in mine if r["group"] == "ratio"]
            within = (lambda r: ratio.get(_key(r), math.inf) <= HOLD_GOAL)
            cycles = [r for r in mine if r["v_sign_changes_hold"] > r["x1d_dot_sign_changes_hold"]
                      + SPARE_SIGN_CHANGES * r["reversals_hold"]]
            out.append({
                "method": method, "law": law, "runs": len(mine),
                "ratio_median": float(np.median(list(ratio.values()))) if ratio else math.nan,
                "ratio_max": max(ratio.values(), default=math.nan),
                "table_iv_within": sum(map(within, tab)), "table_iv_n": len(tab),
                "cases_within": [c for c in ("case1", "case2", "case4") if c in cases
                                 and within(cases[c])],
                "ratio_within": sum(map(within, rat)), "ratio_n": len(rat),
                "learn_max_ok": sum(r["pos_max_learn"] <= LEARN_MAX_GOAL for r in tab
                                    + [cases[c] for c in ("case1",) if c in cases]),
                "learn_max_n": len(tab) + ("case1" in cases),
                "limit_cycles": len(cycles)})
    return out


def law_markdown(rows: list[dict], wall: float | None = None) -> str:
    """The learners x laws tables (docs/compensation.md and DIR/compare.md)."""
    every = rows
    rows = [r for r in rows if "stopped" not in r]
    ref = {_key(r): r for r in rows if r["method"] == "frictionless"}
    ideal = {_key(r): r for r in rows if r["method"] == "ideal"}
    lines = ["Every learner under every compensation law, and `true` (the true μ, σ applied "
             "from sample 0 under the law), on the same runs, 20 s each (10 s learning, then "
             "10 s holding); generated by `frictionga compare --law ...`"
             + (f" ({len(rows)} runs in {wall:.0f} s on {os.cpu_count()} cores)" if wall else "")
             + ". Position errors |x1 - x1d| of the true state in mm, median over the runs "
             "(largest in brackets); `/ frictionless`: each run's hold rms divided by the "
             "frictionless run's (the same plant with friction_model none and no "
             "compensation: the physical limit); reversal peak: the largest error within 0.3 s "
             "after a reversal of x1d_dot while holding; stuck: time with |v| < 1e-4 m/s per "
             "reversal while holding; spare sign changes: the largest, over the runs, of the "
             "sign changes of v while holding beyond those of x1d_dot; u variation: total "
             "variation of u while holding over the ideal compensation's.", ""]
    groups = [("table_iv", "Table IV (50 runs)"), ("cases", "the paper's cases 1-5, seed 0"),
              ("noise_f_n", "case 2 with 0.1 % and 1 % noise on f_n (10 runs)"),
              ("ratio", "σ/μ from 0.5 to 5 at μ = 0.2, 0.5 (8 runs)")]
    med = (lambda vals, scale=1.0, nd=3: f"{_f(float(np.median(vals)), nd, scale)} "
           f"({_f(float(np.max(vals)), nd, scale)})" if len(vals) else "-")
    for group, title in groups:
        g = [r for r in rows if r["group"] == group]
        if not g:
            continue
        lines += [f"### {title}", "",
                  "| method | law | hold rms | hold rms / frictionless | learning max | "
                  "reversal peak (hold) | stuck per reversal, ms | spare sign changes of v | "
                  "u variation / ideal's |", "|---|---|---|---|---|---|---|---|---|"]
        combos = [(m, "-") for m in REFERENCES] + [
            (m, law) for m in UNDER_LAWS for law in dict.fromkeys(
                r["law"] for r in g if r["method"] == m)]
        for method, law in combos:
            m = [r for r in g if r["method"] == method and r["law"] == law]
            if not m:
                continue
            ratio = [r["pos_rms_hold"] / ref[_key(r)]["pos_rms_hold"] for r in m
                     if _key(r) in ref]
            tv = [r["u_variation_hold"] / ideal[_key(r)]["u_variation_hold"] for r in m
                  if _key(r) in ideal and ideal[_key(r)]["u_variation_hold"] > 0]
            spare = max(r["v_sign_changes_hold"] - r["x1d_dot_sign_changes_hold"] for r in m)
            lines.append(
                f"| {method} | {law} | {med([r['pos_rms_hold'] for r in m], 1e3)} | "
                f"{med(ratio, 1.0, 2)} | {med([r['pos_max_learn'] for r in m], 1e3, 2)} | "
                f"{med([r['reversal_peak_hold'] for r in m], 1e3, 2)} | "
                f"{med([r['stick_per_reversal_hold'] for r in m], 1e3, 0)} | {spare} | "
                f"{med(tv, 1.0, 2) if method not in ('frictionless', 'none') else '-'} |")
        lines.append("")
    lines += plants_compare.markdown(every, plants_compare.combos(every, REFERENCES, UNDER_LAWS),
                                     SPARE_SIGN_CHANGES)
    goals = law_goals(rows)
    if goals and any(r["group"] == "table_iv" for r in rows):
        lines += ["### Against the goals of the compensation issue", "",
                  f"Hold rms within {HOLD_GOAL} x the frictionless run's in 50 of 50 Table IV "
                  f"runs, in cases 1, 2 and 4 and for σ/μ from 0.5 to 5; the largest error "
                  f"while learning at most {LEARN_MAX_GOAL * 1e3:g} mm in case 1 and the 50 "
                  f"Table IV runs; no limit cycle (v changes sign while holding at most "
                  f"{SPARE_SIGN_CHANGES} times per reversal more than x1d_dot).", "",
                  "| method | law | hold / frictionless, median (max) | Table IV within | "
                  "cases within | σ/μ runs within | learning max ≤ 1 mm | limit cycles |",
                  "|---|---|---|---|---|---|---|---|"]
        for gr in goals:
            lines.append(f"| {gr['method']} | {gr['law']} | {_f(gr['ratio_median'], 2)} "
                         f"({_f(gr['ratio_max'], 2)}) | {gr['table_iv_within']} of "
                         f"{gr['table_iv_n']} | {', '.join(gr['cases_within']) or 'none'} | "
                         f"{gr['ratio_within']} of {gr['ratio_n']} | {gr['learn_max_ok']} of "
                         f"{gr['learn_max_n']} | {gr['limit_cycles']} of {gr['runs']} |")
        lines.append("")
    return "\n".join(lines)


def reversal_figure(path: Path, laws: tuple[str, ...], learner: str = "rls",
                    extra: dict | None = None) -> Path:
    """A zoom on the hold phase's first reversal of x1d_dot (t = 4 pi s) in case 1, seed 0:
    x1 - x1d, v and u for ``learner`` under each law, rls_dob under the desired law, the
    frictionless run and the ideal."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import runner
    extra = extra or {}
    runs = [(f"{learner}, {law}", {**extra, "learner": learner, "compensation_law": law}, False)
            for law in laws]
    runs.append(("rls_dob, desired (recommended)", {**extra, "learner": "rls_dob",
                                                    "compensation_law": "desired"}, False))
    runs += [("frictionless", {**extra, "compensation": "none", "friction_model": "none"}, False),
             ("ideal (u = -f_t)", {**extra, "compensation": "none"}, True)]
    fig, ax = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    t_r = 4 * math.pi / 0.5 / 2  # x1d_dot = A omega sin(omega t) changes sign at t = k pi / omega
    for name, over, oracle in runs:
        p = params.load_case("case1", {"seed": 0, "duration": HOLD_DURATION, **over})
        tr = runner.run(p, oracle=oracle).trace
        w = (tr["t"] > t_r - 0.2) & (tr["t"] < t_r + 0.8)
        ax[0].plot(tr["t"][w], (tr["x1"] - tr["x1d"])[w] * 1e3, label=name)
        ax[1].plot(tr["t"][w], tr["v"][w] * 1e3, label=name)
        ax[2].plot(tr["t"][w], tr["u"][w], label=name)
    ax[1].plot(tr["t"][w], tr["x1d_dot"][w] * 1e3, "k--", lw=0.8, label="x1d_dot")
    ax[0].set_ylabel("x1 - x1d [mm]")
    ax[1].set_ylabel("v [mm/s]")
    ax[2].set_ylabel("u [N]")
    ax[2].set_xlabel("t [s]")
    ax[0].legend(fontsize=7, loc="upper right")
    ax[0].set_title(f"Case 1, seed 0: the reversal of x1d_dot at t = {t_r:.2f} s while holding")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def figures(rows: list[dict], out: Path) -> list[Path]:
    """compare_table_iv.png (delta_sigma per learner over Table IV) and compare_case1.png
    (window estimates of each learner in case 1)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    tab = [r for r in rows if r["group"] == "table_iv" and not r["variant"]]
    if tab:
        fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
        for i, method in enumerate(params.LEARNERS):
            m = [r for r in tab if r["method"] == method]
            for j, key in enumerate(("delta_mu", "delta_sigma")):
                ax[j].scatter([r["mu"] + 0.015 * (i - 1.5) for r in m],
                              [max(r[key], 1e-5) for r in m], s=10, label=method)
        for j, (key, goal) in enumerate((("delta_mu", 0.005), ("delta_sigma", 0.1))):
            ax[j].axhline(goal, color="k", lw=0.8, ls="--", label="goal")
            ax[j].set_yscale("log")
            ax[j].set_xlabel("true μ (σ = 2 μ)")
            ax[j].set_ylabel(key.replace("delta_", "Δ"))
        ax[0].legend(fontsize=7)
        fig.suptitle("Table IV's 50 runs: Δ over windows 41-50 per learner")
        fig.tight_layout()
        paths.append(out / "compare_table_iv.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    c1 = [r for r in rows if r["group"] == "cases" and r["case"] == "case1" and "windows" in r
          and r["method"] in params.LEARNERS]
    if c1:
        fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
        for r in c1:
            w = np.array(r["windows"])
            t = w[:, 0] * 0.2
            ax[0].plot(t, w[:, 1], "o-", ms=2, label=r["method"])
            ax[1].plot(t, w[:, 2], "o-", ms=2, label=r["method"])
        ax[0].axhline(c1[0]["mu"], color="k", lw=0.8, ls="--", label="true")
        ax[1].axhline(c1[0]["sigma"], color="k", lw=0.8, ls="--", label="true")
        ax[0].set_ylabel("μ estimate")
        ax[1].set_ylabel("σ estimate [N s/m]")
        for a in ax:
            a.set_xlabel("t [s] (end of window)")
        ax[0].legend(fontsize=7)
        fig.suptitle("Case 1, seed 0: each learner's estimate per 0.2 s window")
        fig.tight_layout()
        paths.append(out / "compare_case1.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    return paths


def main(args) -> int:
    groups = tuple(args.group) if args.group else None
    known = ("table_iv", "cases", "noise_f_n", "ratio", "ablation", "plants")
    for g in groups or ():
        if g not in known:
            raise params.ParameterError(f"--group {g!r}: known groups are {', '.join(known)}")
    laws = tuple(l for arg in (getattr(args, "law", None) or ()) for l in arg.split(","))
    if "plants" in (groups or ()) and not laws:
        raise params.ParameterError("--group plants compares learners x laws: give --law")
    for law in laws:
        if law not in params.LAWS:
            raise params.ParameterError(f"--law {law!r}: the laws are {', '.join(params.LAWS)}")
    extra = {}
    for item in getattr(args, "set", None) or ():
        name, value = params.parse_assignment(item)
        extra[name] = value
    params.load_case("case1", extra)  # every --set checked before anything runs
    out = Path(args.out)
    if out.exists() and any(out.iterdir()):
        raise params.ParameterError(f"--out {out} exists and is not empty; nothing is overwritten")
    todo = law_tasks(groups, laws, extra) if laws else [
        (g, c, o, m, v, {**e, **extra}) for g, c, o, m, v, e in tasks(groups)]
    t0 = time.perf_counter()
    rows = run_compare(todo, args.workers, progress=not getattr(args, "no_progress", False))
    wall = time.perf_counter() - t0
    out.mkdir(parents=True, exist_ok=True)
    (out / "compare.json").write_text(json.dumps({"wall_s": wall, "cores": os.cpu_count(),
                                                  "laws": list(laws), "set": extra,
                                                  "rows": rows}, indent=1) + "\n")
    md = law_markdown(rows, wall) if laws else markdown(rows, wall)
    (out / "compare.md").write_text(("# Compensation laws compared\n\n" if laws
                                     else "# Learners compared\n\n") + md)
    if laws:
        reversal_figure(out / "figures" / "reversal.png", laws, extra=extra)
    else:
        figures(rows, out / "figures")
    print(md)
    print(f"{len(rows)} runs in {wall:.1f} s; wrote {out / 'compare.json'}, {out / 'compare.md'} "
          f"and {out / 'figures'}")
    return 0
