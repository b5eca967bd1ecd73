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

This module defines the runs and their metrics; compare_pages.py writes their tables and
figures and is the command (``main``).
"""
from __future__ import annotations

import math
import os
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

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


def table_iv_runs(seeds: int = 5) -> list[dict]:
    """Table IV's runs: mu = 0.1 ... 1.0, sigma = 2 mu, seeds 1..``seeds`` (overrides)."""
    return [{"mu": round(0.1 * i, 1), "sigma": round(0.2 * i, 10), "seed": seed}
            for i in range(1, 11) for seed in range(1, seeds + 1)]


def scenarios() -> list[tuple[str, str, dict]]:
    """(group, case, overrides) of every run of the comparison, without the method."""
    out = [("table_iv", "case1", over) for over in table_iv_runs()]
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
    if method.endswith("+iv"):  # a regression learner with instruments (noise_compare.py)
        return {"compensation": "learner", "learner": method[:-3],
                "regression_instruments": "reference"}, False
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
        "se_mu": s["estimate"].get("se_mu", math.nan),
        "se_sigma": s["estimate"].get("se_sigma", math.nan),
        "covers_mu": s["estimate"].get("covers", {}).get("mu"),
        "covers_sigma": s["estimate"].get("covers", {}).get("sigma"),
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
