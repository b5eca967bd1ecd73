"""python -m benchmarks core|graph|sweep|soak|realtime|recorder|mujoco|compensation|playback|wayout|teardown|delay [--repeat N] [--samples N]
[--minutes M] [--idle] [--fifo PRIO] [--bare] [--graphs K] [--spy S] [--keep DIR] [--workers W] [--free]"""
from __future__ import annotations

import argparse
import sys


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m benchmarks",
                                 description="speed benchmarks of frictionga_ros; print figures")
    ap.add_argument("which", choices=["core", "graph", "sweep", "soak", "realtime", "recorder",
                                      "mujoco", "compensation", "playback", "wayout",
                                      "teardown", "delay"])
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
    ap.add_argument("--graphs", type=int, default=1,
                    help="wayout: graphs run at once in each round (each in its own domain)")
    ap.add_argument("--spy", type=float, default=0.0, metavar="S",
                    help="wayout: catch (py-spy --native) a node still running S s after "
                         "the first node of its graph ended (0: never)")
    ap.add_argument("--keep", default="", metavar="DIR",
                    help="wayout: where the caught stacks and the watchdog's logs go")
    ap.add_argument("--workers", type=int, default=4,
                    help="teardown: processes that make and destroy their nodes at once")
    ap.add_argument("--way", choices=["exit", "destroy"], default="exit",
                    help="teardown: how each process ends its node: exit (the nodes' way out: "
                         "os._exit, the node not destroyed) or destroy (destroy_node, then "
                         "rclpy.shutdown: the way out the nodes had, where Fast DDS can spin)")
    ap.add_argument("--free", action="store_true",
                    help="delay: the free-running graph (--repeat runs idle, as many with a "
                         "busy core) instead of the in-process goals")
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
    elif args.which == "teardown":
        from .teardown import main as run
    elif args.which == "delay":
        from .delay import main as run
    elif args.which == "soak":
        from .graph import soak as run
    elif args.which == "realtime":
        from .graph import realtime as run
    else:
        from .sweep import main as run
    return run(args)


if __name__ == "__main__":
    sys.exit(main(parser().parse_args()))
