"""``frictionga sweep grid``: a cartesian grid of runs, resumable, stored in Parquet, on this
machine's cores or on a Dask cluster.

A grid is a list of dimensions, each a tuple of parameter names and the values they take
together (``--set mu=0.1,0.2``: one name; ``--zip mu,sigma=0.1/0.2,0.2/0.4``: two names moving
together, as Table IV's pairs), the cases, and the seeds. Every run of the product is
validated before anything is written (a bad value stops the sweep with one error naming it).

The store is a Parquet dataset folder, DIR/runs/, one file per finished task, written by the
driver (never by a worker) through a temporary name and a rename, so that a file is either
whole or absent. Each run has an id, the hash of its full parameter set; a sweep started again
with the same command reads the ids already stored and runs only the others: each run is in
the store exactly once, whatever stopped the sweep before (SIGINT, SIGKILL, a lost machine).
DIR/sweep.json holds the grid; a different grid in the same DIR is refused.

Tasks group runs that the batch engine can run together (``batch.batch_key``), at most
``task_size`` runs each; runs it cannot take (other learners, a duration) run one by one
through ``runner.run``. A run that crosses a safety limit is stored with ``stopped`` > 0 and
NaN metrics; the sweep goes on.
"""
from __future__ import annotations

import ctypes
import itertools
import math
import os
import re
import signal
import sys
import threading
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Iterable

from ..core import params
from ..core.extras import need
from . import summary
from .store import FIT, FORMAT, HISTORY, METRICS, Store, StoreError, row, run_id  # noqa: F401

TASK_SIZE = 200
#: the most runs a grid may have unless --max-runs says otherwise: every run's parameter set
#: is held in memory while the sweep runs, about RUN_BYTES each (measured: 1.7 kB)
MAX_RUNS = 200_000
RUN_BYTES = 2_000


def check_size(n: int, limit: int, what: str) -> None:
    if n > limit:
        raise params.ParameterError(f"{what} has {n:,} runs, more than --max-runs {limit:,} (about "
                               f"{n * RUN_BYTES / 1e9:.1f} GB of parameter sets in memory); "
                               f"raise --max-runs or split the sweep")


class Dim:
    """One dimension of the grid: ``names`` take ``values`` (tuples) together."""

    def __init__(self, names: tuple[str, ...], values: list[tuple]):
        self.names, self.values = names, values

    def as_json(self) -> dict:
        return {"names": list(self.names), "values": [list(v) for v in self.values]}


def _check(name: str, raw: str, flag: str) -> Any:
    spec = params.SPECS.get(name)
    if spec is None:
        raise params.ParameterError(f"{flag}: unknown parameter '{name}'; known parameters: "
                               + ", ".join(sorted(params.SPECS)))
    if spec.node_only or name in ("case", "seed"):
        raise params.ParameterError(f"{flag}: '{name}' is not a parameter of a run that a grid "
                               f"sweeps (use --case and --seeds)" if name in ("case", "seed")
                               else f"{flag}: '{name}' is a node's own setting, not a "
                               f"parameter of a run")
    return spec.check(raw.strip())


def parse_set(text: str) -> Dim:
    """``NAME=V1,V2,...``."""
    if "=" not in text:
        raise params.ParameterError(f"--set takes NAME=V1,V2,..., got {text!r}")
    name, raw = (t.strip() for t in text.split("=", 1))
    items = [v for v in raw.split(",")]
    if not raw or any(not v.strip() for v in items):
        raise params.ParameterError(f"--set {name}: an empty value in {raw!r}")
    return Dim((name,), [(_check(name, v, f"--set {name}"),) for v in items])


def parse_range(text: str, limit: int = MAX_RUNS) -> Dim:
    """``NAME=LO:HI:N``: N values from LO to HI, both included (N = 1: LO alone); N at most
    ``limit`` (a grid's size limit)."""
    if "=" not in text or text.count(":") != 2:
        raise params.ParameterError(f"--range takes NAME=LO:HI:N, got {text!r}")
    name, raw = (t.strip() for t in text.split("=", 1))
    lo_s, hi_s, n_s = raw.split(":")
    try:
        lo, hi, n = float(lo_s), float(hi_s), int(n_s)
    except ValueError:
        raise params.ParameterError(f"--range {name}={raw}: LO and HI must be numbers and N an "
                               f"integer") from None
    if n < 1:
        raise params.ParameterError(f"--range {name}={raw}: N = {n} gives an empty range")
    check_size(n, limit, f"--range {name}={raw}")
    if hi < lo:
        raise params.ParameterError(f"--range {name}={raw}: reversed (HI {hi} < LO {lo})")
    if n > 1 and hi == lo:
        raise params.ParameterError(f"--range {name}={raw}: LO = HI gives one value, not {n}")
    spec = params.SPECS.get(name)
    vals = [lo + (hi - lo) * i / (n - 1) if n > 1 else lo for i in range(n)]
    if spec is not None and spec.kind is int:
        if any(not float(v).is_integer() for v in vals):
            raise params.ParameterError(f"--range {name}={raw}: '{name}' takes integers and the "
                                   f"range's steps are not whole")
        vals = [int(v) for v in vals]
    else:
        vals = [round(v, 12) for v in vals]  # 0.1 + 0.1 * 2 as 0.3, the value a user typed
    return Dim((name,), [(_check(name, str(v), f"--range {name}"),) for v in vals])


def parse_zip(text: str) -> Dim:
    """``N1,N2=A1/B1,A2/B2,...``: the names take each tuple together."""
    if "=" not in text:
        raise params.ParameterError(f"--zip takes NAME1,NAME2=A1/B1,A2/B2,..., got {text!r}")
    names_s, raw = (t.strip() for t in text.split("=", 1))
    names = tuple(n.strip() for n in names_s.split(","))
    if not raw:
        raise params.ParameterError(f"--zip {names_s}: no values")
    values = []
    for item in raw.split(","):
        parts = item.split("/")
        if len(parts) != len(names):
            raise params.ParameterError(f"--zip {names_s}: {item!r} has {len(parts)} values for "
                                   f"{len(names)} names")
        values.append(tuple(_check(n, v, f"--zip {names_s}") for n, v in zip(names, parts)))
    return Dim(names, values)


def parse_seeds(text: str) -> list[int]:
    """``A-B`` (both included) or ``A``."""
    try:
        a, _, b = text.partition("-")
        lo, hi = int(a), int(b or a)
    except ValueError:
        raise params.ParameterError(f"--seeds takes A-B or A, got {text!r}") from None
    if hi < lo:
        raise params.ParameterError(f"--seeds {text}: reversed ({hi} < {lo})")
    spec = params.SPECS["seed"]
    spec.check(lo), spec.check(hi)
    return list(range(lo, hi + 1))


class Grid:
    """The cases x dimensions x seeds of a sweep."""

    def __init__(self, cases: list[str], dims: list[Dim], seeds: list[int],
                 fixed: dict[str, Any] | None = None):
        seen: dict[str, str] = {}
        for d in dims:
            for n in d.names:
                if n in seen:
                    raise params.ParameterError(f"parameter '{n}' is given twice ({seen[n]} and "
                                           f"{'/'.join(d.names)})")
                seen[n] = "/".join(d.names)
        self.cases, self.dims, self.seeds = list(cases), dims, list(seeds)
        self.fixed = dict(fixed or {})
        self._base = {c: params.run_values(params.read_params_file(params.case_path(c))) for c in self.cases}

    @property
    def size(self) -> int:
        return len(self.cases) * math.prod(len(d.values) for d in self.dims) * len(self.seeds)

    def as_json(self) -> dict:
        return {"format": FORMAT, "cases": self.cases, "dims": [d.as_json() for d in self.dims],
                "seeds": [self.seeds[0], self.seeds[-1]] if self.seeds else [],
                "fixed": self.fixed}

    def runs(self) -> Iterable[dict]:
        """Every run's full, validated parameter set (a plain dict), in grid order: a bad
        combination raises ParameterError naming the run."""
        for case in self.cases:
            for combo in itertools.product(*(d.values for d in self.dims)):
                over = dict(self.fixed)
                for d, vals in zip(self.dims, combo):
                    over.update(zip(d.names, vals))
                for seed in self.seeds:
                    values = {**self._base[case], **over, "seed": seed}
                    try:
                        yield params.validate(values).as_dict()
                    except params.ParameterError as exc:
                        raise params.ParameterError(f"case {case}, {over}, seed {seed}: {exc}") \
                            from None


# ---------------------------------------------------------------------------------------------
# the work of one task (runs in a worker: a process of this machine or a Dask worker)

def run_task(plist: list[dict]) -> list[dict]:
    """Store rows of the runs ``plist`` (full parameter dicts): one batch when the batch
    engine takes them all (the planner groups them so), else one run after another."""
    from ..core.plant import SafetyStop
    from . import runner
    from .batch import batchable, run_batch
    ps = [params.validate(d) for d in plist]
    if all(batchable(p) for p in ps):
        sums = run_batch(ps, stops="record")
    else:
        sums = []
        for p in ps:
            t0 = time.perf_counter()
            try:
                sums.append(runner.run(p).summary())
            except SafetyStop as exc:  # its message names the sample ("at sample K")
                at = re.search(r"at sample (\d+)", str(exc))
                sums.append(summary.stopped(p.as_dict(), int(at.group(1)) if at else -1, str(exc),
                                      time.perf_counter() - t0))
    return [row(d, s) for d, s in zip(plist, sums)]


def _warm() -> None:
    """Compile (or load from numba's cache) the batch kernels once, before workers fork."""
    run_task([params.load_case("case1", {"population": 2, "generations": 1}).as_dict()])


def plan(runs: list[dict], task_size: int, min_tasks: int = 1) -> list[list[dict]]:
    """Tasks of at most ``task_size`` runs, each of runs that one batch can take together;
    smaller when that gives fewer than ``min_tasks`` tasks (so that every worker has work:
    Table IV's 50 runs are one batch)."""
    from .batch import batch_key, batchable
    task_size = max(1, min(task_size, math.ceil(len(runs) / max(min_tasks, 1))))
    groups: dict[tuple, list[dict]] = {}
    for d in runs:
        p = params.validate(d)
        key = ("batch",) + batch_key(p) if batchable(p) else ("single", p.learner,
                                                              p.population, p.generations)
        groups.setdefault(key, []).append(d)
    tasks = []
    for g in groups.values():
        tasks += [g[i:i + task_size] for i in range(0, len(g), task_size)]
    return tasks


# ---------------------------------------------------------------------------------------------
# engines: this machine's cores, or a Dask cluster

def _worker_init() -> None:
    """A local worker: SIGINT is the driver's to handle; the worker dies with the driver
    (a SIGKILL of the driver leaves no worker computing for nobody; Linux)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass


def _local(tasks, workers: int):
    """Yield each task's rows as it finishes, on ``workers`` forked processes."""
    if workers == 1:
        for t in tasks:
            yield run_task(t)
        return
    pool = ProcessPoolExecutor(workers, mp_context=get_context("fork"),
                               initializer=_worker_init)
    try:
        futures = [pool.submit(run_task, t) for t in tasks]
        for f in as_completed(futures):
            yield f.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


class _sigint_deferred:
    """Hold a SIGINT that arrives while a part file is written until the write is done, then
    raise KeyboardInterrupt: raised inside pyarrow's writer, it ends in a finaliser, where
    Python prints "Exception ignored" and the sweep goes on (seen once in a fresh-clone CI
    run). Outside the main thread, nothing (signals go to the main thread only)."""

    def __enter__(self):
        self.pending = False
        self.old = None
        if threading.current_thread() is threading.main_thread():
            self.old = signal.signal(signal.SIGINT, self._hold)
        return self

    def _hold(self, _signum, _frame):
        self.pending = True

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        if self.pending and exc[0] is None:
            raise KeyboardInterrupt
        return False


def connect(address: str, timeout: float = 10.0):
    """A distributed.Client of the scheduler at ``address``, or one error naming it."""
    client_of = need("dask").Client
    try:
        return client_of(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        raise params.ParameterError(f"--scheduler {address}: cannot reach a Dask scheduler there "
                               f"within {timeout:.0f} s ({type(exc).__name__}: {exc})") from None


def _dask(tasks, client, retries: int = 3):
    """Yield each task's rows as it finishes on the cluster; a task whose worker died is run
    again elsewhere (the scheduler's own rescheduling, and ``retries`` for errors)."""
    from distributed import as_completed as dask_completed
    futures = [client.submit(run_task, t, pure=False, retries=retries) for t in tasks]
    try:
        for f in dask_completed(futures, loop=client.loop):
            yield f.result()
    finally:
        client.cancel([f for f in futures if not f.done()])


def run_grid(grid: Grid, out: Path, workers: int = 0, scheduler: str | None = None,
             task_size: int = TASK_SIZE, progress: bool = True, desc: str = "sweep",
             max_runs: int = MAX_RUNS) -> dict:
    """Run what the store in ``out`` lacks of ``grid``; the counts and the wall time."""
    check_size(grid.size, max_runs, "the grid")
    if task_size < 1:
        raise params.ParameterError(f"--task-size {task_size}: must be at least 1")
    if workers < 0:
        raise params.ParameterError(f"--workers {workers}: must be 0 (every core) or more")
    runs = list(grid.runs())  # every run validated before anything is written
    need("parquet")
    ids = [run_id(d) for d in runs]
    client = connect(scheduler) if scheduler else None
    store = Store(out)
    try:
        store.open(grid)
        done = store.done_ids(set(ids))
        todo = [d for d, i in zip(runs, ids) if i not in done]
        unique = len(set(ids))
        t0 = time.perf_counter()
        slots = (sum(client.nthreads().values()) if client is not None
                 else workers or os.cpu_count() or 1)
        tasks = plan(todo, task_size, min_tasks=4 * slots)
        bar = None
        if progress:
            from tqdm import tqdm
            bar = tqdm(total=unique, initial=unique - len({run_id(d) for d in todo}),
                       unit="run", desc=desc, smoothing=0.05)
        new = 0
        try:
            if client is None:
                _warm()
                engine = _local(tasks, workers or os.cpu_count() or 1)
            else:
                engine = _dask(tasks, client)
            for rows in engine:
                with _sigint_deferred():  # a Ctrl-C inside pyarrow's writer would be lost
                    store.append(rows)
                new += len(rows)
                if bar is not None:
                    bar.update(len(rows))
        finally:
            if bar is not None:
                bar.close()
        wall = time.perf_counter() - t0
    finally:
        if client is not None:
            client.close()
    return {"runs": unique, "new": new, "stored_before": unique - len(todo), "wall_s": wall,
            "tasks": len(tasks), "parts": len(store.parts())}


def summary_line(res: dict, out: Path) -> str:
    rate = res["new"] / res["wall_s"] if res["wall_s"] > 0 and res["new"] else 0.0
    return (f"{res['runs']} runs: {res['new']} run now in {res['wall_s']:.1f} s "
            f"({rate:.1f} runs/s, {res['tasks']} tasks), {res['stored_before']} already in the "
            f"store; {out / 'runs'} holds {res['parts']} Parquet files")


def grid_from_args(args) -> Grid:
    dims = [parse_set(t) for t in args.set or []]
    dims += [parse_range(t, args.max_runs) for t in args.range or []]
    dims += [parse_zip(t) for t in args.zip or []]
    cases = args.case or ["case1"]
    for c in cases:
        params.case_path(c)
    return Grid(cases, dims, parse_seeds(args.seeds))


def main(args) -> int:
    grid = grid_from_args(args)
    out = Path(args.out)
    res = run_grid(grid, out, args.workers, args.scheduler, args.task_size,
                   progress=not args.no_progress, desc="grid", max_runs=args.max_runs)
    print(summary_line(res, out))
    return 0
