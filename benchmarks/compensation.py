"""python -m benchmarks compensation: the compensation goals on every plant, printed.

For each plant (native cases 1-5, native LuGre friction, MuJoCo case 1) and seeds 0-4, 20 s
runs (10 s learning, 10 s holding) of the frictionless plant (the limit), the ideal
compensation and a few learner x law pairs; prints, per pair, the hold-phase position rms
over the frictionless run's (median and largest over the seeds), the largest error while
learning, and the runs with a limit cycle (v changing sign while holding more than x1d_dot
plus two per reversal) or a safety stop. Nothing is asserted: the goals of the compensation
issues (1.2 x on the paper's cases, 1.5 x on Stribeck, position-dependent and LuGre, 2 x on
MuJoCo; 1 mm while learning) are printed beside the figures.
"""
from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np

# the plants, their goals and seeds: those of frictionga compare --group plants
from frictionga_ros.analysis.plants_compare import GOAL, PLANTS, SEEDS

PAIRS = (("rls", "measured"), ("rls", "desired"), ("adaptive", "desired"),
         ("rls_extended", "desired"), ("dob", "desired"),
         ("rls_dob", "desired"), ("rls_dob", "measured"))


def _one(task):
    from frictionga_ros.analysis import runner
    from frictionga_ros.core import params
    from frictionga_ros.core.plant import SafetyStop
    plant, method, law, seed = task
    case, over = PLANTS[plant]
    extra = {"friction_model": "none", "compensation": "none"} if method == "frictionless" else (
        {"compensation": "none"} if method == "ideal" else
        {"learner": method, "compensation_law": law})
    p = params.load_case(case, {**over, **extra, "seed": seed, "duration": 20.0})
    try:
        t = runner.run(p, oracle=method == "ideal").summary()["tracking"]
    except SafetyStop as exc:
        return plant, method, law, seed, None, str(exc)
    return plant, method, law, seed, t, ""


def main(args) -> int:
    tasks = [(plant, m, law, s) for plant in PLANTS for m, law in
             (("frictionless", "-"), ("ideal", "-")) + PAIRS for s in SEEDS]
    t0 = time.perf_counter()
    _one(tasks[0])
    with ProcessPoolExecutor(os.cpu_count() or 1, mp_context=get_context("fork")) as pool:
        done = list(pool.map(_one, tasks, chunksize=4))
    wall = time.perf_counter() - t0
    limit = {(r[0], r[3]): r[4]["position_rms_hold"] for r in done if r[1] == "frictionless"}
    print(f"compensation goals: {len(done)} runs of 20 s in {wall:.0f} s on "
          f"{os.cpu_count()} cores (seeds 0-4; hold rms over the frictionless plant's)")
    for plant in PLANTS:
        lim = [limit[(plant, s)] for s in SEEDS]
        print(f"{plant}: frictionless hold rms {np.median(lim) * 1e3:.3f} mm; goal "
              f"{GOAL[plant]} x")
        for m, law in (("ideal", "-"),) + PAIRS:
            rows = [r for r in done if r[0] == plant and r[1] == m and r[2] == law]
            ok = [r for r in rows if r[4] is not None]
            ratio = [r[4]["position_rms_hold"] / limit[(plant, r[3])] for r in ok]
            learn = [r[4]["position_max_learn"] for r in ok]
            cycles = sum(r[4]["v_sign_changes_hold"] > r[4]["x1d_dot_sign_changes_hold"]
                         + 2 * r[4]["reversals_hold"] for r in ok)
            stops = len(rows) - len(ok)
            met = sum(x <= GOAL[plant] for x in ratio)
            print(f"  {m:12s} {law:9s} hold/limit median {np.median(ratio):7.2f} max "
                  f"{np.max(ratio):7.2f} (within goal: {met} of {len(rows)}); learning max "
                  f"{np.max(learn) * 1e3:6.2f} mm; limit cycles {cycles}; safety stops {stops}"
                  if ok else f"  {m:12s} {law:9s} every run stopped: {rows[0][5]}")
    return 0
