"""python -m benchmarks delay [--free] [--repeat N]: the loop-delay goals, printed.

1. The table of the loop-delay issue remeasured: case 1, 20 s, hold-phase position rms over
   the frictionless plant's at D = 0, for the frictionless plant, no compensation, rls and
   rls_dob under the desired law as they were (assumed_delay 0: no predictor, no lead, the
   recomputed torque), the paper's ga, and the recommended configuration (config/
   recommended.yaml: rls_dob, desired, learner_torque measured, predictor smith).
2. The recommended configuration on case 1 and Table IV's ten pairs (mu = 0.1 ... 1.0,
   sigma = 2 mu, seed 1) at delays of 0 to 20 ms, fractional ones included: safety stops,
   limit cycles (v changing sign while holding more than x1d_dot plus two per reversal), hold
   rms over the frictionless plant's at D = 0 (largest over the runs), learning max.
3. The delay-aware GA (ga_delayed) against the paper's ga at D = 0 over Table IV's 50 runs:
   mean and median delta_mu at D = 1, 2, 5 samples, both of its fitness readings.
4. ``--free``: the free-running graph (scripts/run_case.sh recommended with free_running,
   assumed_delay 0.002 s, recorded), ``--repeat`` runs with the other core idle and as many
   with a busy loop on one core: the loop delay the bag holds (p50, p99, max, samples with no
   new command), the hold rms over the lock-step run's (frictionga sim --case recommended),
   safety stops, and whether ``frictionga replay`` reproduces the recording bit for bit;
   ``--fifo P``: plant, controller and learner under SCHED_FIFO at P (FRICTIONGA_SCHED_FIFO).

Nothing is asserted: the goals are printed beside the figures.
"""
from __future__ import annotations

import json
import multiprocessing
import os
import subprocess
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

DT = 0.002
ISSUE_DELAYS = (0, 1, 2, 3, 5, 10, 25)  # samples
GOAL_DELAYS = (0, 0.5, 1, 1.5, 2, 2.5, 3, 4, 5, 7.5, 10)  # samples: 0 to 20 ms
PAIRS = [(round(0.1 * i, 1), round(0.2 * i, 1)) for i in range(1, 11)]
#: the columns of the issue's table: (name, case, overrides)
AS_WAS = {"learner_torque": "recomputed", "assumed_delay": 0.0}
COLUMNS = [("frictionless", "case1", {"friction_model": "none", "compensation": "none"}),
           ("no compensation", "case1", {"compensation": "none"}),
           ("rls + desired", "case1", {"learner": "rls", "compensation_law": "desired", **AS_WAS}),
           ("rls_dob + desired (as was)", "case1", {"learner": "rls_dob",
                                                     "compensation_law": "desired", **AS_WAS}),
           ("ga + measured", "case1", {"learner": "ga"}),
           ("recommended", "recommended", {})]


def _run(task):
    from frictionga_ros.analysis import runner
    from frictionga_ros.core import params
    from frictionga_ros.core.plant import SafetyStop
    case, over = task
    p = params.load_case(case, {"duration": 20.0, **over})
    try:
        s = runner.run(p).summary()
    except SafetyStop as exc:
        return {"stopped": str(exc)}
    t = s["tracking"]
    return {"hold": t["position_rms_hold"], "learn_max": t["position_max_learn"],
            "cycle": t["v_sign_changes_hold"] > t["x1d_dot_sign_changes_hold"]
            + 2 * t["reversals_hold"], "delta_mu": s["delta_mu"],
            "delta_sigma": s["delta_sigma"]}


def _map(tasks):
    with ProcessPoolExecutor(os.cpu_count(), mp_context=get_context("fork")) as pool:
        return list(pool.map(_run, tasks, chunksize=2))


def issue_table() -> None:
    tasks = [(case, {**over, "loop_delay": d * DT}) for d in ISSUE_DELAYS
             for _, case, over in COLUMNS]
    res = _map(tasks)
    base = res[0]["hold"]
    print("1. Hold rms over the frictionless plant's at D = 0 "
          f"({base * 1e3:.4f} mm), case 1, seed 0, 20 s")
    print("| D | " + " | ".join(c[0] for c in COLUMNS) + " |")
    for i, d in enumerate(ISSUE_DELAYS):
        row = res[i * len(COLUMNS):(i + 1) * len(COLUMNS)]
        cells = [("stop: " + r["stopped"][:28]) if "stopped" in r else f"{r['hold'] / base:.3g}"
                 for r in row]
        print(f"| {d} ({d * DT * 1e3:g} ms) | " + " | ".join(cells) + " |")


def recommended_goals() -> None:
    scen = [{"seed": 0}] + [{"mu": mu, "sigma": s, "seed": 1} for mu, s in PAIRS]
    base = _map([("case1", {**o, "friction_model": "none", "compensation": "none"})
                 for o in scen])
    tasks = [("recommended", {**o, "loop_delay": d * DT}) for d in GOAL_DELAYS for o in scen]
    res = _map(tasks)
    print("\n2. The recommended configuration, case 1 and Table IV's ten pairs (11 runs a "
          "delay); hold / frictionless at D = 0: largest over the runs")
    print("| D, ms | stops | limit cycles | hold / frictionless (max) | learning max, mm (max) |")
    worst = {"stop": 0, "cycle": 0, "le6": 0.0, "le20": 0.0, "learn6": 0.0}
    for i, d in enumerate(GOAL_DELAYS):
        row = res[i * len(scen):(i + 1) * len(scen)]
        ok = [(r, b) for r, b in zip(row, base) if "stopped" not in r]
        stops = len(row) - len(ok)
        cycles = sum(r["cycle"] for r, _ in ok)
        ratio = max((r["hold"] / b["hold"] for r, b in ok), default=float("nan"))
        learn = max((r["learn_max"] for r, _ in ok), default=float("nan")) * 1e3
        ms = d * DT * 1e3
        worst["stop"] += stops
        worst["cycle"] += cycles
        worst["le20"] = max(worst["le20"], ratio)
        if ms <= 6.0:
            worst["le6"] = max(worst["le6"], ratio)
            worst["learn6"] = max(worst["learn6"], learn)
        print(f"| {ms:g} | {stops} | {cycles} | {ratio:.3f} | {learn:.3f} |")
    print(f"goals: no stop and no limit cycle up to 20 ms: {worst['stop']} stops, "
          f"{worst['cycle']} limit cycles; hold <= 1.2x up to 6 ms: {worst['le6']:.3f}; "
          f"<= 2x up to 20 ms: {worst['le20']:.3f}; learning max <= 1.5 mm up to 6 ms: "
          f"{worst['learn6']:.3f} mm")


def delayed_ga() -> None:
    scen = [{"mu": mu, "sigma": s, "seed": seed} for mu, s in PAIRS for seed in range(1, 6)]
    variants = [("ga, D = 0", 0, {"learner": "ga"})]
    for d in (1, 2, 5):
        for fi in ("paper", "residual"):
            extra = {"learner_torque": "measured"} if fi == "residual" else {}
            variants.append((f"ga_delayed {fi}, D = {d}", d,
                             {"learner": "ga_delayed", "fitness_indexing": fi,
                              "predictor": "smith", **extra}))
    tasks = [("case1", {**o, **v, "loop_delay": d * DT,
                        "duration": 10.0 + 50 * d * DT + 0.2}) for _, d, v in variants
             for o in scen]
    res = _map(tasks)
    print("\n3. Delta mu over Table IV's 50 runs (the predictor on for ga_delayed)")
    print("| learner | mean | median | runs within 0.005 | stops |")
    ref = None
    for i, (name, _, _) in enumerate(variants):
        row = res[i * len(scen):(i + 1) * len(scen)]
        dm = np.array([r["delta_mu"] for r in row if "stopped" not in r])
        ref = ref if ref is not None else dm.mean()
        print(f"| {name} | {dm.mean():.4f} ({dm.mean() / ref:.2f}x ga's) | {np.median(dm):.4f} "
              f"| {int((dm <= 0.005).sum())} of {len(row)} | {len(row) - len(dm)} |")


def _busy(stop) -> None:
    while not stop.is_set():
        pass


def free_running(repeat: int, fifo: int = 0) -> None:
    root = Path(__file__).resolve().parent.parent
    from frictionga_ros.analysis import replay, runner
    from frictionga_ros.core import params
    locked = runner.run(params.load_case("recommended")).summary()["tracking"]
    ref = locked["position_rms_hold"]
    print(f"\n4. Free-running graph, recommended, assumed_delay 0.002 s, recorded; the "
          f"lock-step run holds {ref * 1e3:.4f} mm rms")
    print("| load | run | stop | p50, ms | p99, ms | max, ms | held samples | hold rms / "
          "lock-step | replay |")
    for load in ("idle", "one core busy"):
        stop = multiprocessing.Event()
        busy = None
        if load != "idle":
            busy = multiprocessing.Process(target=_busy, args=(stop,), daemon=True)
            busy.start()
        try:
            for i in range(repeat):
                out = Path(tempfile.mkdtemp()) / "run"
                env = dict(os.environ, **({"FRICTIONGA_SCHED_FIFO": str(fifo)} if fifo else {}))
                proc = subprocess.run(
                    [str(root / "scripts" / "run_case.sh"), "recommended", str(out), "0", "--",
                     "-p", "free_running:=true", "-p", "assumed_delay:=0.002"],
                    capture_output=True, text=True, timeout=600, env=env)
                if proc.returncode:
                    print(f"| {load} | {i} | exit {proc.returncode}: "
                          f"{(proc.stdout + proc.stderr).strip().splitlines()[-1][:80]} |")
                    continue
                s = json.loads((out / "summary.json").read_text())
                ld, tr = s["loop_delay"], s["tracking"]
                rep = replay.replay(out / "bag")
                print(f"| {load} | {i} | no | {ld['p50'] * 1e3:.2f} | {ld['p99'] * 1e3:.2f} | "
                      f"{ld['max'] * 1e3:.1f} | {ld['held_samples']} | "
                      f"{tr['position_rms_hold'] / ref:.2f} | "
                      f"{'bit for bit' if rep['equal'] else 'differs'} |", flush=True)
        finally:
            stop.set()
            if busy is not None:
                busy.join(timeout=5)


def main(args) -> int:
    t0 = time.perf_counter()
    if args.free:
        free_running(args.repeat, args.fifo)
    else:
        issue_table()
        recommended_goals()
        delayed_ga()
    print(f"\n({time.perf_counter() - t0:.0f} s on {os.cpu_count()} cores)")
    return 0
