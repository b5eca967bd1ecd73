"""``frictionga replay BAG``: a recorded run rerun in process with the loop as it ran, and
compared with its recording sample by sample.

A free-running graph (``free_running``) is not deterministic: when each command arrived, and
which samples the learner and the controller answered, came from the machine. The bag holds
both (/plant/loop_delay: each command's delay; /friction_compensation and /joint_command:
the samples answered), so the in-process loop (runner.run with runner.Answered) can take
them as given and must then give the recorded trajectory: the true x1, v, f_n and f_t of
every sample, compared exactly. A lock-step bag replays the same way (every sample answered,
the delays of its loop_delay model). What cannot be replayed is said: samples the controller
commanded without the learner's u (degraded mode builds u from the last estimate instead).
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..core import delay
from ..core.params import validate
from . import report, runner

COMPARED = ("x1", "v", "f_n", "f_t")  # the true trajectory of every sample


def answered_of(rec: report.Recording) -> runner.Answered:
    """What the bag says of the loop: the samples answered, each command's delay (ns)."""
    s = rec.samples
    return runner.Answered(learner=np.isfinite(rec.u[:s]), controller=rec.commanded[:s],
                           delays=answered_of_delays(rec))


def replay(bag: str | Path) -> dict:
    """The comparison of the bag's run with its in-process replay: samples, ``equal`` (every
    compared value of every sample the same float), ``first_difference`` (the first sample
    where one is not, or None), ``max_abs`` {x1, v, f_n, f_t} (the largest difference, m,
    m/s, N), ``degraded`` (commands without the learner's u: not replayable exactly)."""
    rec = report.read(bag, incomplete=True, commands=True)
    p = validate(rec.params)
    ans = answered_of(rec)
    trace = runner.run(p, answered=ans).trace
    n = min(len(rec.t), len(trace["x1"]))
    mine = {"x1": rec.x1, "v": rec.v, "f_n": rec.f_n, "f_t": rec.f_t}
    differs = np.zeros(n, dtype=bool)
    worst = {}
    for name in COMPARED:
        a, b = np.asarray(mine[name][:n]), trace[name][:n]
        differs |= ~((a == b) | (np.isnan(a) & np.isnan(b)))
        worst[name] = float(np.nanmax(np.abs(a - b))) if n else 0.0
    first = int(np.argmax(differs)) if differs.any() else None
    return {"bag": str(bag), "samples": int(n - 1), "complete": rec.complete,
            "equal": first is None,
            "first_difference": first, "max_abs": worst,
            "degraded": int((ans.controller & ~ans.learner).sum()),
            "learner_skipped": int((~ans.learner).sum()),
            "controller_skipped": int((~ans.controller).sum()),
            "loop_delay": runner.summary.loop_delay(rec.delays, rec.samples, p.dt)}


def main(args) -> int:
    out = replay(args.bag)
    print(f"replay of {out['bag']}: {out['samples']} samples; the learner answered all but "
          f"{out['learner_skipped']}, the controller all but {out['controller_skipped']}"
          + ("" if out["complete"] else " (an incomplete bag: the run stopped early, replayed "
                                        "as far as it went)"))
    if out["equal"]:
        print("the in-process run with the recorded delays and answers gives the recorded "
              "trajectory bit for bit (x1, v, f_n, f_t of every sample)")
    else:
        print(f"the replay differs from sample {out['first_difference']} on: largest "
              + ", ".join(f"|d{k}| {v:.3g}" for k, v in out["max_abs"].items())
              + (f" ({out['degraded']} samples commanded degraded, without the learner's u: "
                 f"not replayable)" if out["degraded"] else ""))
    if getattr(args, "out", None):
        Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    if getattr(args, "trace", None):
        rec = report.read(args.bag, incomplete=True)
        delay.write_trace(args.trace, answered_of_delays(rec))
        print(f"wrote the per-command delays to {args.trace} (a loop_delay_trace)")
    return 0 if out["equal"] else 1


def answered_of_delays(rec: report.Recording) -> np.ndarray:
    """Each command's delay in ns (-1: it never arrived) of a recording."""
    s = rec.samples
    delays = rec.delays if rec.delays is not None else np.zeros(s + 1)
    return np.where(np.isfinite(delays[:s]), np.round(np.nan_to_num(delays[:s], nan=-1.0) * 1e9),
                    -1).astype(np.int64)
