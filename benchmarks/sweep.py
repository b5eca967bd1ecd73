"""The Table IV sweep: the batch engine on every core against one run at a time."""
from __future__ import annotations

import os
import time

from frictionga_ros.analysis import runner
from frictionga_ros.analysis.sweep import MUS, run_sweep, sweep_params


def main(args) -> int:
    """The full sweep (50 runs) with the batch engine on every core, and one run at a time."""
    groups = sweep_params(MUS, 5, {})
    run_sweep(groups[:1], 1, progress=False)
    t0 = time.perf_counter()
    run_sweep(groups, 0, progress=False)
    fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    for g in groups:
        for p in g:
            runner.run(p)
    slow = time.perf_counter() - t0
    n = sum(len(g) for g in groups)
    print(f"sweep: {n} runs of 5000 samples: batch engine on {os.cpu_count()} cores "
          f"{fast:.2f} s (target < 3 s); one run at a time in process {slow:.2f} s; "
          f"ratio {slow / fast:.1f}x")
    return 0
