"""python -m benchmarks core|graph|sweep|soak|realtime|recorder|mujoco|compensation|playback|wayout [--repeat N] [--samples N]
[--minutes M] [--idle] [--fifo PRIO] [--bare]"""
from __future__ import annotations

import argparse
import sys


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m benchmarks",
                                 description="speed benchmarks of frictionga_ros; print figures")
    ap.add_argument("which", choices=["core", "graph", "sweep", "soak", "realtime", "recorder",
                                      "mujoco", "compensation", "playback", "wayout"])
    ap.add_argument("--minutes", type=float, default=10.0,
                    help="soak, realtime: simulated minutes")
    ap.add_argument("--idle", action="store_true",
                    help="realtime: leave the other core idle (default: a busy loop on it)")
    ap.add_argument("--fifo", type=int, default=0, metavar="PRIO",
                    help="realtime: the lock-step nodes under SCHED_FIFO at PRIO "
                         "(FRICTIONGA_SCHED_FIFO; needs root or an rtprio limit)")
    ap.add_argument("--bare", action="store_true",
                    help="realtime: the platform's floor instead of the graph: one process "
                         "that only sleeps until each sample's due time (no ROS, no work)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--samples", type=int, default=0, help="graph, wayout: samples per run")
    ap.add_argument("--live", action="store_true",
                    help="graph: the recorded graph with and without the live view (viewer)")
    return ap


def main(args) -> int:
    if args.which == "core":
        from .core import main as run
    elif args.which == "graph" and args.live:
        from .live import main as run
    elif args.which == "graph":
        from .graph import main as run
    elif args.which == "recorder":
        from .recorder import main as run
    elif args.which == "mujoco":
        from .mujoco import main as run
    elif args.which == "compensation":
        from .compensation import main as run
    elif args.which == "playback":
        from .playback import main as run
    elif args.which == "wayout":
        from .wayout import main as run
    elif args.which == "soak":
        from .graph import soak as run
    elif args.which == "realtime":
        from .graph import realtime as run
    else:
        from .sweep import main as run
    return run(args)


if __name__ == "__main__":
    sys.exit(main(parser().parse_args()))
