"""``frictionga play BAG``: a recorded run into the live view, as ``frictionga run --live``
shows a run going: the viewer (nodes/viewer.py) started first, then the player
(nodes/player.py) at the recorded pace times ``--rate``, in a private ROS domain with the
loopback transport profile (:mod:`frictionga_ros.launch.procs`), both ended when the bag has been
played (or at SIGINT). Their logs go to a temporary folder, removed at the end unless a node
failed (then the error names it). No ROS import: the nodes are processes.
"""
from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
import tempfile
import time
from pathlib import Path

from ..bagfile import BagError, metadata
from ..core.extras import MissingExtra, need
from .launcher import add_live, run_env, split_ros_args, start_viewer
from .procs import LaunchError, Procs, exit_status, first_error, node_argv, yaml_string


def parse(prog: str, argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog=prog, usage=f"{prog} [-h] [--rate R] [--start-offset S] [--loop] [--live-port N] "
                         f"[--live-wait S] BAG [-- ROS_ARGS...]",
        description="Play a recorded bag into the live view (Foxglove: Open connection -> "
        "Foxglove WebSocket -> ws://127.0.0.1:PORT): the viewer, then the player, in a ROS "
        "domain of their own. ROS_ARGS (after --) go to both nodes' --ros-args (-r __ns:=/a to "
        "play into a namespace, -p ...). Exits with the player's status.")
    ap.add_argument("bag", metavar="BAG", help="a bag folder (OUTDIR/bag of a run)")
    ap.add_argument("--rate", type=float, default=1.0,
                    help="playback speed relative to the recorded time (default 1; 0: as fast "
                         "as the subscribers take it)")
    ap.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                    help="recorded seconds to skip from the bag's start")
    ap.add_argument("--loop", action="store_true", help="play again until stopped (Ctrl-C)")
    add_live(ap, flag=False)
    argv, ros_args = split_ros_args(argv)
    args = ap.parse_args(argv)
    args.ros_args, args.live = ros_args, True
    return args


def main(argv: list[str] | None = None, prog: str = "frictionga play") -> int:
    """The player's exit status (2 bad arguments; 128 + N stopped by signal N)."""
    args = parse(prog, sys.argv[1:] if argv is None else argv)

    def say(text: str) -> None:
        print(f"{prog}: {text}", file=sys.stderr, flush=True)

    try:
        metadata(Path(args.bag))
        need("live")
    except (BagError, MissingExtra) as exc:
        say(f"error: {exc}")
        return 2
    try:
        env, domain = run_env()
    except LaunchError as exc:
        say(f"error: {exc}")
        return exc.status
    # the nodes' logs: removed once the bag has played or the user stopped it, kept (and
    # named) when a node failed
    logs = Path(tempfile.mkdtemp(prefix="frictionga-play-"))
    procs = Procs(logs, env, own_domain=False)

    def on_signal(signum, _frame):
        procs.stop_all()
        if domain:
            domain.release()
        shutil.rmtree(logs, ignore_errors=True)
        say(f"stopped by {signal.Signals(signum).name}")
        os._exit(128 + signum)

    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, on_signal)
    try:
        _, watched = start_viewer(say, procs, None, args, args.ros_args)
        # a client came: the player waits for the viewer's subscription (it subscribes while
        # a client is connected), so that the view begins with the bag
        procs.start("player", node_argv(
            "player", None, f"bag:={yaml_string(str(Path(args.bag).resolve()))}",
            f"rate:={args.rate}", f"start_offset:={args.start_offset}",
            f"loop:={str(args.loop).lower()}", f"wait_for_subscribers:={int(watched)}",
            ros_args=args.ros_args))
        say(f"playing {args.bag} at rate {args.rate:g} (logs in {logs} until it has played)")
        t0 = time.monotonic()
        rc = exit_status(procs.procs["player"].wait())
    except LaunchError as exc:
        say(f"error: {exc} (the nodes' logs: {logs})")
        return exc.status
    finally:
        procs.stop_all()
        if domain:
            domain.release()
    if rc:
        say(f"the player failed (exit status {rc}): "
            f"{first_error(logs / 'player.log') or f'see {logs}/player.log'}")
    else:
        shutil.rmtree(logs, ignore_errors=True)
        say(f"played in {time.monotonic() - t0:.3f} s")
    return rc
