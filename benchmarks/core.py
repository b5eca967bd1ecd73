"""One case-1 run in process (the core and the in-process runner)."""
from __future__ import annotations

import statistics
import time

from frictionga_ros.analysis import runner
from frictionga_ros.core import params


def bench_core(repeat: int) -> dict:
    """Wall time of one full case-1 run (5,000 samples) in process, after a warm-up run."""
    p = params.load_case("case1")
    runner.run(p)  # compile / load the kernels
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        runner.run(p)
        times.append(time.perf_counter() - t0)
    return {"samples": p.samples, "best_s": min(times), "median_s": statistics.median(times)}


def main(args) -> int:
    r = bench_core(args.repeat)
    print(f"core: one case-1 run of {r['samples']} samples in process: "
          f"best {r['best_s'] * 1e3:.1f} ms, median {r['median_s'] * 1e3:.1f} ms "
          f"over {args.repeat} runs (target < 250 ms)")
    return 0
