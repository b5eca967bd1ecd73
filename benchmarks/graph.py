"""``python -m benchmarks graph`` (or ``frictionga bench graph``): lock-step samples per second
of the node graph (case 1), with and without the recorder, beside a bare three-process ring of
the same message types (ring.py) and the graph's own messages without its work (skeleton.py);
``soak``: a long recorded run's memory; ``realtime``: deadline misses paced at real time."""
from __future__ import annotations

import os
import re
import sys
import tempfile
import time
from pathlib import Path

from frictionga_ros.core import params

from frictionga_ros.launch.procs import Procs, start_graph

TIMEOUT = 120.0


def _ring(samples: int, env: dict, logdir: Path, raw: bool = False,
          tag: str = "") -> tuple[float, float]:
    """(round trips/s, wall s from the processes' start to the last one's exit). A ring
    process that has not exited within TIMEOUT (its rclpy shutdown hung: the ring destroys
    its node, as the graph's nodes do not) is said and the ring measured again, twice at
    most: its whole time is not the ring's."""
    for attempt in range(3):
        with Procs(logdir / (("ring_raw" if raw else "ring") + tag + f"_{attempt}"), env) as procs:
            t0 = time.monotonic()
            for role in "cba":
                procs.start(role, [sys.executable, "-m", "benchmarks.ring", role,
                                   str(samples)] + (["raw"] if raw else []))
            status = procs.wait(TIMEOUT)
            whole = time.monotonic() - t0
            m = re.search(r"ring: (\d+) round trips in ([\d.]+) s", procs.log("a"))
            hung = [r for r, rc in status.items() if rc is None]
            if m and hung:
                print(f"  (a ring process, {', '.join(hung)}, had not exited {TIMEOUT:.0f} s "
                      f"after its start: its shutdown hung; measured again)", flush=True)
                continue
            if not m or any(status.values()):
                raise RuntimeError(f"ring failed: {status}\n{procs.log('a')}")
            return int(m.group(1)) / float(m.group(2)), whole
    raise RuntimeError("ring: its shutdown hung three times")


def _skeleton(samples: int, env: dict, logdir: Path, sink: bool) -> float:
    """Samples/s of the graph's messages, as CDR bytes as the nodes send them, without the
    nodes' work (skeleton.py), with the recording subscriber ``sink`` or without."""
    with Procs(logdir / ("skeleton_sink" if sink else "skeleton"), env) as procs:
        roles = ("sink",) * sink + ("learner", "controller", "plant")
        for role in roles:
            procs.start(role, [sys.executable, "-m", "benchmarks.skeleton", role, str(samples),
                               "raw"] + (["sink"] if sink else []))
        status = procs.wait(TIMEOUT)
        m = re.search(r"skeleton: (\d+) samples in ([\d.]+) s", procs.log("plant"))
        if not m or any(status.values()):
            raise RuntimeError(f"skeleton failed: {status}\n{procs.log('plant')}")
        return int(m.group(1)) / float(m.group(2))


def _graph(samples: int, env: dict, logdir: Path, record: bool) -> tuple[float, ...]:
    """(samples/s, plant start-up to sample 0 in s, the slowest peer's start-up to ready in s,
    wall s from the processes' start to the last one's exit: the bag closed)"""
    cfg = params.config_dir() / "case1.yaml"
    dur = f"duration:={samples * 0.002:.3f}"
    tag = ("graph_rec" if record else "graph") + ("_nofork" if env.get("FRICTIONGA_FORK") == "0"
                                                  else "")
    with Procs(logdir / tag, env) as procs:
        t0, epoch0 = time.monotonic(), time.time()
        start_graph(procs, cfg, dur, bag=procs.logdir / "bag" if record else None)
        status = procs.wait(TIMEOUT)
        whole = time.monotonic() - t0
        m = re.search(r"run complete: (\d+) samples .* in ([\d.]+) s wall", procs.log("plant"))
        if not m or any(status.values()):
            raise RuntimeError(f"graph failed: {status}\n{procs.log('plant')}")
        # from the first process's start (the zygote's, or the first node's) to the log line's
        # ROS time stamp: a forked node's own "after process start" counts from its fork
        start = float(re.search(r"\[([\d.]+)\] \[plant\]: sample 0 ", procs.log("plant"))
                      .group(1)) - epoch0
        ready = [float(x) - epoch0 for n in ("learner", "controller", "recorder") if n in status
                 for x in re.findall(r"\[([\d.]+)\] \[\w+\]: ready ", procs.log(n))]
        return int(m.group(1)) / float(m.group(2)), start, max(ready), whole


def _profile_env(env: dict) -> dict:
    """``env`` with run_case.sh's Fast DDS profile file (config/fastdds_loopback.xml: its
    writers' heartbeat); the discovery range stays the benchmarks' LOCALHOST (Procs)."""
    return dict(env, FASTRTPS_DEFAULT_PROFILES_FILE=str(params.config_dir() / "fastdds_loopback.xml"))


def _run_case(samples: int, env: dict, out: Path) -> tuple[float, float]:
    """(wall s of a whole ``scripts/run_case.sh case1`` (set-up check, the recorded graph
    with the transport profile run_case.sh gives it, the report from the bag): the "whole
    recorded run"; s from the graph's end to the report written, as the launcher says)"""
    import subprocess
    script = Path(__file__).resolve().parents[1] / "scripts" / "run_case.sh"
    t0 = time.monotonic()
    done = subprocess.run([str(script), "case1", str(out), "0", "--", "-p",
                           f"duration:={samples * 0.002:.3f}"], env=env, capture_output=True,
                          text=True, timeout=TIMEOUT * 3)
    whole = time.monotonic() - t0
    if done.returncode:
        raise RuntimeError(f"run_case.sh failed ({done.returncode}):\n{done.stderr[-2000:]}")
    report = re.search(r"report written ([\d.]+) s after the graph ended", done.stderr)
    return whole, float(report.group(1)) if report else float("nan")


def main(args) -> int:
    samples = args.samples or params.load_case("case1").samples
    rows = []
    with tempfile.TemporaryDirectory(prefix="frictionga-bench-") as tmp:
        for executor in ("events", "single"):
            env = dict(os.environ, FRICTIONGA_EXECUTOR=executor)
            ring, ring_whole = _ring(samples, env, Path(tmp) / executor)
            ring_raw, _ = _ring(samples, env, Path(tmp) / executor, raw=True)
            skel = _skeleton(samples, env, Path(tmp) / executor, sink=False)
            skel_rec = _skeleton(samples, env, Path(tmp) / executor, sink=True)
            graph, start, ready, _ = _graph(samples, env, Path(tmp) / executor, record=False)
            rec, start_rec, ready_rec, rec_whole = _graph(samples, env, Path(tmp) / executor,
                                                          record=True)
            _, start_cold, _, _ = _graph(samples, dict(env, FRICTIONGA_FORK="0"),
                                         Path(tmp) / executor, record=True)
            rows.append((executor, ring, graph, rec))
            whole_rc, report = _run_case(samples, env, Path(tmp) / executor / "run_case")
            # the ring again with run_case.sh's profile file (its heartbeats end the
            # processes' final wait for acknowledgements sooner, as they do the graph's)
            _, ring_whole_rc = _ring(samples, _profile_env(env), Path(tmp) / executor,
                                     tag="_profile")
            print(f"{executor} executor, {samples} samples (real time is 500 samples/s):\n"
                  f"  bare ring, message objects (the reference) {ring:.0f} round trips/s"
                  f"; as CDR bytes {ring_raw:.0f}\n"
                  f"  skeleton (the graph's messages as bytes, no work) {skel:.0f} samples/s, "
                  f"with a recording subscriber {skel_rec:.0f}\n"
                  f"  graph {graph:.0f} samples/s: {graph / ring:.0%} of the ring, "
                  f"{graph / ring_raw:.0%} of the bytes ring, {graph / skel:.0%} of the skeleton"
                  f"\n  graph + recorder {rec:.0f} samples/s: {rec / ring:.0%} of the ring, "
                  f"{rec / ring_raw:.0%} of the bytes ring, {rec / skel_rec:.0%} of the "
                  f"skeleton with its subscriber\n"
                  f"  whole processes, start to the last exit: ring {ring_whole:.2f} s, the "
                  f"recorded graph {rec_whole:.2f} s ({rec_whole / ring_whole:.2f} x; "
                  f"the report not included)\n"
                  f"  run_case.sh case1, whole (its transport profile, the recorded graph, the "
                  f"report): {whole_rc:.2f} s, {whole_rc / ring_whole:.2f} x the ring's whole "
                  f"processes (goal: 1.15), {whole_rc / ring_whole_rc:.2f} x those of a ring "
                  f"with run_case.sh's profile file ({ring_whole_rc:.2f} s)\n"
                  f"  start-up (the first process's start to sample 0 in the plant; slowest "
                  f"peer ready): {start:.2f} s ({ready:.2f} s), with the recorder "
                  f"{start_rec:.2f} s ({ready_rec:.2f} s) (goal: 1.0 s); with the recorder "
                  f"and each node an interpreter of its own (FRICTIONGA_FORK=0) "
                  f"{start_cold:.2f} s\n"
                  f"  the report, from the graph's end to summary and figures written: "
                  f"{report:.2f} s (goal: 1.0 s)", flush=True)
    return 0


def _rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def soak(args) -> int:
    """A long run (default 10 simulated minutes) with the recorder: each node's resident
    memory and the graph's samples per second, minute by minute."""
    minutes = args.minutes
    cfg = params.config_dir() / "case1.yaml"
    common = (f"duration:={minutes * 60.0:.1f}", "progress_period:=60.0")
    nodes = ("plant", "learner", "controller", "recorder")
    with tempfile.TemporaryDirectory(prefix="frictionga-soak-") as tmp, \
            Procs(Path(tmp) / "logs") as procs:
        start_graph(procs, cfg, *common, "command_timeout:=10.0", bag=f"{tmp}/bag")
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


def _steal() -> float:
    """Seconds of CPU time stolen from this (virtual) machine so far, all CPUs (/proc/stat;
    0 where there is none)."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
        return int(fields[8]) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return 0.0


BARE = """
import os, sys, time
from frictionga_ros.nodes.process import sleep_until  # the paced plant's own sleep
from frictionga_ros.nodes.wallclock import Lateness  # and bookkeeping
minutes, fifo = float(sys.argv[1]), int(sys.argv[2])
if fifo:
    os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(fifo))
dt = 0.002
n, late, t0 = int(round(minutes * 60.0 / dt)), Lateness(dt), time.monotonic()
for k in range(1, n + 1):
    due = t0 + k * dt
    sleep_until(due)
    late.record(k, time.monotonic() - due)
print(f"{n} {late.misses} {late.stretches} {late.latest}")
"""


def _bare(args, busy) -> int:
    """The floor under the graph: a process that sleeps until each 2 ms due time and does
    nothing else (no ROS, no messages), with the paced plant's sleep and bookkeeping; it
    counts how late it woke (the plant counts how late a sample was when its turn came, so a
    late wake-up shows there at the next sample)."""
    import subprocess
    out = subprocess.run([sys.executable, "-c", BARE, str(args.minutes), str(args.fifo)],
                         capture_output=True, text=True, timeout=args.minutes * 90 + 60)
    if out.returncode:
        print(f"realtime --bare: failed: {out.stderr[-1000:]}")
        return 1
    n, late, stretches, worst = out.stdout.split()
    print(f"realtime --bare: {n} wake-ups at 500 Hz ({args.minutes:g} minutes), the other core "
          f"{'idle' if busy is None else 'busy'}, "
          + (f"SCHED_FIFO {args.fifo}" if args.fifo else "the default scheduler")
          + f": {late} more than one period (2 ms) late, in {stretches} stretches; the latest "
          f"{float(worst) * 1e3:.1f} ms late (the platform's floor for the graph's goal)")
    return 0


def realtime(args) -> int:
    """The graph paced at real time (real_time_factor 1.0) with the recorder, for ``--minutes``
    simulated minutes (10), with a busy loop on the other core unless ``--idle``, the lock-step
    nodes under SCHED_FIFO with ``--fifo PRIO``: the samples
    the plant published more than one sample period after their wall-clock due time (its
    deadline misses) and the latest, from its last log line."""
    import subprocess
    cfg = params.config_dir() / "case1.yaml"
    minutes = args.minutes
    busy = None if args.idle else subprocess.Popen(
        [sys.executable, "-c", "while True: pass"], stdin=subprocess.DEVNULL)
    env = dict(os.environ, **({"FRICTIONGA_SCHED_FIFO": str(args.fifo)} if args.fifo else {}))
    if getattr(args, "bare", False):
        try:
            return _bare(args, busy)
        finally:
            if busy is not None:
                busy.kill()
                busy.wait()
    try:
        with tempfile.TemporaryDirectory(prefix="frictionga-realtime-") as tmp, \
                Procs(Path(tmp) / "logs", env) as procs:
            print(f"realtime: {minutes:g} simulated minutes paced at 500 Hz, case 1 with the "
                  f"recorder, the other core {'idle' if busy is None else 'busy'}, "
                  + (f"plant, controller and learner under SCHED_FIFO {args.fifo}" if args.fifo
                     else "the default scheduler"), flush=True)
            steal0 = _steal()
            start_graph(procs, cfg, f"duration:={minutes * 60.0:.1f}", "progress_period:=60.0",
                        "real_time_factor:=1.0", "command_timeout:=10.0", bag=f"{tmp}/bag")
            status = procs.wait(minutes * 60.0 * 1.5 + 120)
            steal = _steal() - steal0
            log = procs.log("plant")
            others = {n: procs.log(n) for n in status if n != "plant"}
    finally:
        if busy is not None:
            busy.kill()
            busy.wait()
    m = re.search(r"run complete: (\d+) samples .* in ([\d.]+) s wall.*paced at .*: (\d+) "
                  r"samples late by more than one period \(in (\d+) stretches\), the latest by "
                  r"([\d.]+) ms \(sample (\d+)\)", log)
    if not m:
        print(f"realtime: failed: {status}\n{log[-2000:]}")
        return 1
    n, wall, misses, stretches, worst, at = (int(m.group(1)), float(m.group(2)),
                                             int(m.group(3)), int(m.group(4)), m.group(5),
                                             int(m.group(6)))
    print(f"realtime: {n} samples in {wall:.1f} s wall ({n / wall:.1f} samples/s); deadline "
          f"misses (a sample later than one period, 2 ms): {misses} ({misses / n:.3%}) in "
          f"{stretches} stretches (one stall, the samples that catch up after it); the "
          f"latest sample {worst} ms late (sample {at}, t = {at * 0.002:.1f} s); goal: none; "
          f"CPU time the hypervisor took from this machine meanwhile (steal, /proc/stat): "
          f"{steal:.2f} s", flush=True)
    for name, text in others.items():
        last = [line for line in text.splitlines() if line.strip()][-2:]
        print(f"  {name}: exit {status[name]}: " + " | ".join(last)[-400:], flush=True)
    return 0 if not any(status.values()) else 1
