"""``python -m benchmarks graph`` (or ``frictionga bench graph``): lock-step samples per second of the node graph (case 1), with
and without the recorder, beside a bare three-process ring of the same message types."""
from __future__ import annotations

import os
import re
import sys
import tempfile
from pathlib import Path

from frictionga_ros.core import params as P

from .procs import Procs, start_graph

TIMEOUT = 120.0


def _ring(samples: int, env: dict, logdir: Path) -> float:
    with Procs(logdir / "ring", env) as procs:
        for role in "cba":
            procs.start(role, [sys.executable, "-m", "benchmarks.ring", role,
                               str(samples)])
        status = procs.wait(TIMEOUT)
        m = re.search(r"ring: (\d+) round trips in ([\d.]+) s", procs.log("a"))
        if not m or any(status.values()):
            raise RuntimeError(f"ring failed: {status}\n{procs.log('a')}")
        return int(m.group(1)) / float(m.group(2))


def _graph(samples: int, env: dict, logdir: Path, record: bool) -> tuple[float, float, float]:
    """(samples/s, plant start-up to sample 0 in s, the slowest peer's start-up to ready in s)"""
    cfg = P.config_dir() / "case1.yaml"
    dur = f"duration:={samples * 0.002:.3f}"
    with Procs(logdir / ("graph_rec" if record else "graph"), env) as procs:
        start_graph(procs, cfg, dur, bag=procs.logdir / "bag" if record else None)
        status = procs.wait(TIMEOUT)
        m = re.search(r"run complete: (\d+) samples .* in ([\d.]+) s wall", procs.log("plant"))
        if not m or any(status.values()):
            raise RuntimeError(f"graph failed: {status}\n{procs.log('plant')}")
        start = re.search(r"sample 0 ([\d.]+) s after process start", procs.log("plant"))
        ready = [float(x) for n in ("learner", "controller", "recorder") if n in status
                 for x in re.findall(r"ready ([\d.]+) s after process start", procs.log(n))]
        return int(m.group(1)) / float(m.group(2)), float(start.group(1)), max(ready)


def main(args) -> int:
    samples = args.samples or P.load_case("case1").samples
    rows = []
    with tempfile.TemporaryDirectory(prefix="frictionga-bench-") as tmp:
        for executor in ("events", "single"):
            env = dict(os.environ, FRICTIONGA_EXECUTOR=executor)
            ring = _ring(samples, env, Path(tmp) / executor)
            graph, start, ready = _graph(samples, env, Path(tmp) / executor, record=False)
            rec, start_rec, ready_rec = _graph(samples, env, Path(tmp) / executor, record=True)
            rows.append((executor, ring, graph, rec))
            print(f"{executor:7s} executor: bare ring {ring:7.0f} round trips/s | graph "
                  f"{graph:6.0f} samples/s ({graph / ring:4.0%} of the ring) | graph + "
                  f"recorder {rec:6.0f} samples/s ({rec / ring:4.0%}; real time is 500) | "
                  f"start-up (process start to sample 0 in the plant; slowest peer ready): "
                  f"{start:.2f} s ({ready:.2f} s), with the recorder {start_rec:.2f} s "
                  f"({ready_rec:.2f} s)", flush=True)
    return 0


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def soak(args) -> int:
    """A long run (default 10 simulated minutes) with the recorder: each node's resident
    memory and the graph's samples per second, minute by minute."""
    import time
    minutes = args.minutes
    cfg = P.config_dir() / "case1.yaml"
    common = (f"duration:={minutes * 60.0:.1f}", "progress_period:=60.0")
    nodes = ("plant", "learner", "controller", "recorder")
    with tempfile.TemporaryDirectory(prefix="frictionga-soak-") as tmp, \
            Procs(Path(tmp) / "logs") as procs:
        start_graph(procs, cfg, *common, "idle_timeout:=10.0", bag=f"{tmp}/bag")
        seen, rows, last_wall = 0, [], 0.0
        print(f"soak: {minutes} simulated minutes, case 1 with the recorder", flush=True)
        print("minute  samples/s  " + "  ".join(f"{n:>10s} MB" for n in nodes), flush=True)
        deadline = time.monotonic() + minutes * 60.0 * 2 + 120
        while time.monotonic() < deadline:
            lines = re.findall(r"sample (\d+) \(t = ([\d.]+) s\) at ([\d.]+) s wall",
                               procs.log("plant"))
            for k, t, wall in lines[seen:]:
                rss = [_rss_mb(procs.procs[n].pid) for n in nodes]
                rate = 30000 / (float(wall) - last_wall)
                last_wall = float(wall)
                rows.append((float(t) / 60.0, rate, rss))
                print(f"{float(t) / 60:6.0f}  {rate:9.0f}  " + "  ".join(f"{r:13.1f}" for r in rss),
                      flush=True)
            seen = len(lines)
            if procs.procs["plant"].poll() is not None:
                break
            time.sleep(0.5)
        status = procs.wait(60)
    if any(status.values()) or len(rows) < 2:
        print(f"soak: failed: {status}")
        return 1
    first, end = rows[0], rows[-1]
    for i, n in enumerate(nodes):
        change = (end[2][i] - first[2][i]) / first[2][i]
        print(f"{n:10s} RSS after minute 1: {first[2][i]:7.1f} MB, at the end: {end[2][i]:7.1f} MB "
              f"({change:+.1%}; target within 10 %)")
    print(f"samples/s: minute 1 {first[1]:.0f}, last minute {end[1]:.0f} "
          f"({(end[1] - first[1]) / first[1]:+.1%})")
    return 0
