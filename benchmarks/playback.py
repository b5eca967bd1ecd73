"""python -m benchmarks playback: the player's pace, and the graph started by hand, under each
Fast DDS profile.

Records case 1 once (scripts/run_case.sh, 5,001 samples, 10 s simulated), then plays its
/joint_states and /clock to a plain subscriber (benchmarks/listener.py, the graph's QoS) at
rate 0 and 1 with: the nodes' own writer profile (config/fastdds_writers.xml, what a node
loads when the user set none), no profile at all (FRICTIONGA_TRANSPORT_PROFILE=none: Fast
DDS's defaults) and run_case.sh's (config/fastdds_loopback.xml); prints the messages received
and the span from the first to the last. Then the graph (recorder, learner, controller,
plant) started by hand as benchmarks.procs.start_graph does, with its own profile and with
none: the wall time from the first start to the last exit, and the plant's way out (from
"run complete" to its exit). Nothing is asserted.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PROFILES = {
    "own (fastdds_writers.xml)": {},
    "none (Fast DDS defaults)": {"FRICTIONGA_TRANSPORT_PROFILE": "none"},
    "run_case.sh's (fastdds_loopback.xml)": {
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(ROOT / "config" / "fastdds_loopback.xml")},
}


def _env(extra: dict) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE",
                        "FRICTIONGA_TRANSPORT_PROFILE")}
    env.update(extra)
    return env


def play(bag: Path, rate: float, extra: dict, logdir: Path) -> dict:
    from frictionga_ros import topics
    from frictionga_ros.launch.procs import Procs, executable
    played = f"{topics.JOINT_STATES.name},{topics.CLOCK.name}"
    with Procs(logdir, _env(extra)) as procs:
        procs.start("listener", [sys.executable, str(ROOT / "benchmarks" / "listener.py"),
                                 topics.JOINT_STATES.default, "5001", "300"])
        t0 = time.monotonic()
        procs.start("player", [executable("player"), "--ros-args", "-p", f"bag:={bag}", "-p",
                               f"rate:={rate}", "-p", f"topics:={played}", "-p",
                               "wait_for_subscribers:=1"])
        status = procs.wait(400)
        wall = time.monotonic() - t0
        got = json.loads(procs.log("listener").strip().splitlines()[-1])
    return {"status": status, "wall": wall, **got}


def by_hand(extra: dict, logdir: Path) -> tuple[float, str]:
    from frictionga_ros.core import params
    from frictionga_ros.launch.procs import Procs, start_graph
    with Procs(logdir, _env(extra)) as procs:
        t0 = time.monotonic()
        start_graph(procs, params.config_dir() / "case1.yaml", bag=logdir / "bag")
        status = procs.wait(300)
        wall = time.monotonic() - t0
        log = procs.log("plant")
    return wall, f"statuses {status}; the plant's last line: {log.strip().splitlines()[-1][:120]}"


def main(args) -> int:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        subprocess.run([str(ROOT / "scripts" / "run_case.sh"), "case1", str(tmp / "case1")],
                       check=True, capture_output=True)
        bag = tmp / "case1" / "bag"
        print("playback of case 1 (its 5,001 joint states and clock messages, 10 s simulated) "
              "to a plain subscriber:")
        for name, extra in PROFILES.items():
            for rate in (0.0, 1.0):
                r = play(bag, rate, extra, tmp / f"play-{len(name)}-{rate}")
                span = (r["last"] - r["first"]) if r["count"] else float("nan")
                print(f"  profile {name:38s} rate {rate:3.1f}: {r['count']} of 5001 received, "
                      f"first to last {span:6.2f} s (player started to exit {r['wall']:6.2f} s; "
                      f"{r['status']})")
        print("the graph started by hand (start_graph, case 1, recorded):")
        for name, extra in list(PROFILES.items())[:2]:
            wall, what = by_hand(extra, tmp / f"hand-{len(name)}")
            print(f"  profile {name:38s}: {wall:6.2f} s from the first start to the last exit; "
                  f"{what}")
    return 0
