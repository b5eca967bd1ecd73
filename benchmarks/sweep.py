"""Sweeps: Table IV on this machine's cores, a 5,000-run grid locally and on a 2-worker Dask
cluster on 127.0.0.1, the overhead per task, and what a 10^6-run study would take."""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from frictionga_ros.analysis import grid, runner
from frictionga_ros.core import params
from frictionga_ros.analysis.paper import MUS
from frictionga_ros.analysis.sweep import table_iv_grid

from frictionga_ros.analysis.cluster import DaskCluster

#: the 5,000-run grid: Table IV's pairs x 5 mutation probabilities x seeds 1-100, with a
#: population of 20 (1,000 samples a run)
GRID = dict(cases=["case1"], dims=[
    grid.Dim(("mu", "sigma"), [(mu, round(2 * mu, 10)) for mu in MUS]),
    grid.parse_set("mutation_probability=0.001,0.002,0.005,0.01,0.02"),
    grid.parse_set("population=20")], seeds=list(range(1, 101)))
#: tiny runs (2 x 1 samples), one per task: what a task costs beyond its runs
TINY = dict(cases=["case1"], dims=[grid.parse_set("population=2"), grid.parse_set("generations=1")],
            seeds=list(range(1, 201)))


def _timed(g, out: Path, **kw) -> float:
    res = grid.run_grid(g, out, progress=False, **kw)
    assert res["new"] == g.size, res
    return res["wall_s"]


def main(args) -> int:
    cores = os.cpu_count() or 1
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t4 = table_iv_grid(MUS, 5, {})
        _timed(table_iv_grid(MUS[:1], 1, {}), tmp / "warm")
        wall = _timed(t4, tmp / "t4")
        t0 = time.perf_counter()
        for d in list(t4.runs())[:5]:
            runner.run(params.validate(d))
        one = (time.perf_counter() - t0) / 5
        print(f"Table IV: {t4.size} runs of 5,000 samples on {cores} cores in {wall:.2f} s "
              f"({t4.size / wall:.1f} runs/s); one run at a time in process {one:.2f} s a run "
              f"({one * t4.size / wall:.1f}x slower)")
        big = grid.Grid(**GRID)
        local = _timed(big, tmp / "local")
        tiny_local = _timed(grid.Grid(**TINY), tmp / "tiny_local", task_size=1)
        with DaskCluster(2, tmp / "logs") as cluster:
            _timed(grid.Grid(**dict(TINY, seeds=[1])), tmp / "warm_dask",
                   scheduler=cluster.address)
            remote = _timed(big, tmp / "dask", scheduler=cluster.address)
            tiny_dask = _timed(grid.Grid(**TINY), tmp / "tiny_dask", scheduler=cluster.address,
                               task_size=1)
        n = big.size
        print(f"grid: {n} runs of 1,000 samples, tasks of {grid.TASK_SIZE}: local {local:.1f} s "
              f"({n / local:.0f} runs/s); 2-worker Dask cluster {remote:.1f} s "
              f"({n / remote:.0f} runs/s, {local / remote:.0%} of local; target >= 80 %)")
        print(f"overhead per task (200 tasks of one 2-sample run): local "
              f"{tiny_local / 200 * 1e3:.1f} ms, Dask {tiny_dask / 200 * 1e3:.1f} ms")
        per_core = t4.size / wall / cores * (local / remote)
        study = 1e6 / (per_core * 100)
        print(f"on paper: 10^6 runs of 5,000 samples on 100 cores (Dask, this machine's "
              f"per-core rate and the cluster's efficiency): {study / 60:.0f} min")
    return 0
