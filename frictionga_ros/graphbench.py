"""``frictionga bench graph``: lock-step samples per second of the node graph (case 1), with
and without the recorder, beside a bare three-process ring of the same message types."""
from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path

from . import params as P
from .procs import Procs, node_argv

TIMEOUT = 120.0


def _ring(samples: int, env: dict, logdir: Path) -> float:
    with Procs(logdir / "ring", env) as procs:
        for role in "cba":
            procs.start(role, [sys.executable, "-m", "frictionga_ros.nodes.ring", role,
                               str(samples)])
        status = procs.wait(TIMEOUT)
        m = re.search(r"ring: (\d+) round trips in ([\d.]+) s", procs.log("a"))
        if not m or any(status.values()):
            raise RuntimeError(f"ring failed: {status}\n{procs.log('a')}")
        return int(m.group(1)) / float(m.group(2))


def _graph(samples: int, env: dict, logdir: Path, record: bool) -> float:
    cfg = P.config_dir() / "case1.yaml"
    dur = f"duration:={samples * 0.002:.3f}"
    with Procs(logdir / ("graph_rec" if record else "graph"), env) as procs:
        if record:
            procs.start("recorder", node_argv("recorder", cfg, dur,
                                              f"path:={procs.logdir / 'bag'}"))
        procs.start("learner", node_argv("learner", cfg, dur))
        procs.start("controller", node_argv("controller", cfg, dur))
        procs.start("plant", node_argv("plant", cfg, dur,
                                       "wait_for:=learner,controller" + (",recorder" if record else "")))
        status = procs.wait(TIMEOUT)
        m = re.search(r"run complete: (\d+) samples .* in ([\d.]+) s wall", procs.log("plant"))
        if not m or any(status.values()):
            raise RuntimeError(f"graph failed: {status}\n{procs.log('plant')}")
        return int(m.group(1)) / float(m.group(2))


def main(args) -> int:
    samples = args.samples or P.load_case("case1").samples
    rows = []
    with tempfile.TemporaryDirectory(prefix="frictionga-bench-") as tmp:
        for executor in ("events", "single"):
            env = dict(os.environ, FRICTIONGA_EXECUTOR=executor)
            ring = _ring(samples, env, Path(tmp) / executor)
            graph = _graph(samples, env, Path(tmp) / executor, record=False)
            rec = _graph(samples, env, Path(tmp) / executor, record=True)
            rows.append((executor, ring, graph, rec))
            print(f"{executor:7s} executor: bare ring {ring:7.0f} round trips/s | graph "
                  f"{graph:6.0f} samples/s ({graph / ring:4.0%} of the ring) | graph + "
                  f"recorder {rec:6.0f} samples/s ({rec / ring:4.0%}; real time is 500)",
                  flush=True)
    return 0
