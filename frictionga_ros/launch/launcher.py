"""``frictionga run CASE OUTDIR``: the node graph started without ROS 2 launch, as
``scripts/run_case.sh`` runs it: the case checked before any node starts, a private ROS
domain and the loopback transport profile (:mod:`frictionga_ros.launch.procs`), the nodes in the
graph's start order, waiting with a time limit, the node that failed named with its log's
first error, every process ended, then the report from the bag. No ROS import.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import threading
import time
from pathlib import Path

import yaml

from ..core import extras, params
from ..liveness import RECOVERY
from .forked import Zygote
from .procs import (
    GRAPH,
    Domain,
    LaunchError,
    Procs,
    exit_status,
    first_error,
    hung_phase,
    loopback_env,
    node_argv,
    start_graph,
)

#: exit statuses after which the other nodes are stopped at once: a safety stop (3) and a
#: publisher that is not the graph's (4)
ENDS_RUN = (3, 4)
#: wall seconds the launcher waits for timed-out nodes to write their stacks to their logs
NAMESPACE = re.compile(r"^/?[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$")


def check_run(case: str, seed: str | None, extra: list[str], live: bool = False) -> tuple[Path, int]:
    """The case file, the seed and every ``-p NAME:=VALUE`` of ``extra`` (its value read as
    rclpy reads it, YAML) checked before any node starts (the run as a whole, then each node
    as it reads it), and the optional features the run needs (core/extras.py); the case file
    and the run's samples."""
    path = params.case_path(case)
    if seed and not seed.isdigit():
        raise params.ParameterError(f"SEED {seed!r} is not a whole number")
    over = {"seed": int(seed)} if seed else {}
    for flag, item in zip(extra, extra[1:]):
        if flag in ("-p", "--param") and ":=" in item:
            key, raw = item.split(":=", 1)
            if key == "use_sim_time":
                continue
            if key.startswith("qos_overrides."):
                raise params.ParameterError(params.qos_override_message(key))
            if key not in params.SPECS:
                raise params.ParameterError(params.unknown_message(key))
            try:
                over[key] = yaml.safe_load(raw)
            except yaml.YAMLError:
                over[key] = raw
    run = params.load_case(str(path), over)
    for node in GRAPH:
        params.load_case(str(path), over, node=node)
    extras.for_params(run)
    if live:
        extras.need("live")
    return path, run.samples


def run_env() -> tuple[dict, Domain | None]:
    """The environment of the run's nodes and the domain lock it holds (None when the
    user's ROS_DOMAIN_ID is taken as it is)."""
    given = os.environ.get("ROS_DOMAIN_ID")
    if given:
        if not given.isdigit() or int(given) > 232:
            raise LaunchError(2, f"ROS_DOMAIN_ID '{given}' is not a domain id (0 to 232)")
        env, domain = dict(os.environ), None
    else:
        domain = Domain()
        env = domain.env()
    env = loopback_env(env)
    # every node gets SIGTERM when the launcher dies, however it dies (no orphaned nodes)
    env["FRICTIONGA_DIE_WITH_PARENT"] = "1"
    return env, domain


class Run:
    """One run of the graph: start, wait, name what failed, clean up."""

    def __init__(self, prog: str, out: Path, limit: float, procs: Procs, *, case_file: Path,
                 figures: bool = True):
        self.prog, self.out, self.limit, self.procs = prog, out, limit, procs
        self.failed, self.failed_rc = "", 0
        self.figures = figures  # the report draws its figures (--no-figures: not)
        self.case_file = case_file  # the run's parameters (the report's kernels, preload)

    def say(self, text: str) -> None:
        print(f"{self.prog}: {text}", file=sys.stderr, flush=True)

    def wait(self, t0: float) -> None:
        """Until every node of the graph has ended or the time limit: each node has its own
        watchdog, so when one fails the others end by themselves within their timeouts (a
        lost learner even lets the run go on, degraded). The viewer is not waited for."""
        ended: set[str] = set()
        graph = {n: p for n, p in self.procs.procs.items() if n in GRAPH}
        preload = threading.Thread(target=self.preload, name="preload", daemon=True)
        while len(ended) < len(graph):
            if not preload.ident and self.started():
                preload.start()
            for name, p in graph.items():
                if name in ended or p.poll() is None:
                    continue
                ended.add(name)
                rc = exit_status(p.returncode)
                if rc and not self.failed:
                    self.failed, self.failed_rc = name, rc
                if rc in ENDS_RUN:
                    for other in self.procs.running():
                        self.procs.signal(other, signal.SIGTERM)
            if time.monotonic() - t0 > self.limit:
                self.timed_out()
                return
            time.sleep(0.05)

    def started(self) -> bool:
        """Whether the plant has sent sample 0 (its log says so)."""
        try:
            return "sample 0 " in self.procs.log("plant")
        except OSError:
            return False

    def preload(self) -> None:
        """The report's modules imported and its kernels loaded while the graph runs, once
        every node has started (the plant sent sample 0): they took 0.8 s and 0.3 s after it
        otherwise, and before sample 0 they would slow the nodes' own start; the plotting
        library only if the report draws."""
        from ..analysis import report
        try:
            report.warm_up(params.load_case(str(self.case_file)))
        except Exception:  # noqa: BLE001 - only a head start: the report loads them itself
            pass
        if not self.figures:
            return
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot  # noqa: F401

    def timed_out(self) -> None:
        """Every node still running writes its Python stacks to its log (SIGUSR1), is named
        with its last log lines, and is stopped."""
        self.failed = self.failed or "timeout"
        still = [n for n in self.procs.running() if n in GRAPH]
        for name in still:
            self.procs.signal(name, signal.SIGUSR1)
        self.say(f"the run exceeded {self.limit:g} s (FRICTIONGA_RUN_TIMEOUT); still running: "
                 f"{' '.join(still)}; their Python stacks are in their logs; stopping every node")
        # the stacks are written by each node's own faulthandler thread ("Current thread 0x..."
        # and "Thread 0x..." headers): wait until every log holds them (a node stuck hard may
        # never write them: at most liveness.RECOVERY s, as for a message in transit)
        deadline = time.monotonic() + RECOVERY
        while time.monotonic() < deadline and not all(
                "hread 0x" in self.procs.log(n) or self.procs.procs[n].poll() is not None
                for n in still):
            time.sleep(0.05)
        skip = re.compile(r"^(  File|    |Thread|Current thread|$)")
        for name in still:
            lines = [ln for ln in self.procs.log(name).splitlines() if not skip.match(ln)]
            print(f"    {name}, last lines of its log:", file=sys.stderr)
            for ln in lines[-3:]:
                print(f"      {ln}", file=sys.stderr)

    def report_failure(self) -> None:
        logs = self.out / "logs"
        if self.failed != "timeout":
            why = first_error(logs / f"{self.failed}.log")
            if self.failed_rc >= 128:
                why = f"killed by signal {self.failed_rc - 128}" + (f"; {why}" if why else "")
            if why.startswith("Timeout ("):
                why = (f"hung: {hung_phase(logs / f'{self.failed}.log')} (ended after "
                       f"{why[len('Timeout ('):].rstrip(')!')} by its hang bound; every thread's "
                       f"Python stack is in {logs / self.failed}.log)")
            self.say(f"FAILED: node '{self.failed}' failed first (exit status {self.failed_rc}): "
                     f"{why or f'see {logs / self.failed}.log'}")
        for name in GRAPH:
            if name != self.failed:
                line = first_error(logs / f"{name}.log")
                if line:
                    print(f"    then {name}: {line}", file=sys.stderr)
        self.say(f"logs in {logs}; the bag, if any, in {self.out / 'bag'}")


def split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    """(the launcher's own arguments, the ROS arguments after ``--``)."""
    if "--" not in argv:
        return argv, []
    i = argv.index("--")
    return argv[:i], argv[i + 1:]


def parse_run(prog: str, argv: list[str]) -> argparse.Namespace:
    ap = argparse.ArgumentParser(
        prog=prog, usage=f"{prog} [-h] [--namespace NS] [--live [--live-port N] [--live-wait S]] "
                         f"[--no-figures] "
                         f"CASE OUTDIR [SEED] [-- ROS_ARGS...]",
        description="Run one case through the node graph without ROS 2 launch: "
        "recorder, learner, controller and plant as separate processes, then the report "
        "from the bag alone. ROS_ARGS (after --) go to every node's --ros-args (-p NAME:=VALUE, -r ...). Writes OUTDIR/bag (rosbag2, MCAP), OUTDIR/logs/NODE.log, "
        "OUTDIR/summary.json, OUTDIR/summary.md and OUTDIR/figures/*.png; exits non-zero, "
        "naming the node, if any node fails; leaves no process behind.",
        epilog="The ROS domain is ROS_DOMAIN_ID when it is set, else a free one of this "
        "machine. FRICTIONGA_RUN_TIMEOUT (s; default 120 s plus 20 ms a sample) bounds the run.")
    ap.add_argument("--namespace", default="", metavar="NS",
                    help="run every node under NS (-r __ns:=NS): topics /NS/joint_states, ..., "
                         "nodes /NS/plant, ...; graphs in different namespaces share a domain")
    add_live(ap)
    ap.add_argument("--no-figures", action="store_true",
                    help="the report without figures: summary.json and summary.md only")
    ap.add_argument("case", metavar="CASE",
                    help="a case of config/ (case1 ... case5, no_compensation) or a parameter file")
    ap.add_argument("out", metavar="OUTDIR", help="the run's folder (its bag must not exist)")
    ap.add_argument("seed", metavar="SEED", nargs="?", default="", help="the GA's seed")
    argv, args_ros = split_ros_args(argv)
    args = ap.parse_args(argv)
    args.ros_args = args_ros
    ns = args.namespace
    if ns and not NAMESPACE.match(ns):
        ap.exit(2, f"{prog}: --namespace '{ns}' is not a ROS namespace (names of letters, digits "
                   f"and _, each starting with a letter, separated by /)\n")
    args.namespace = ns if not ns or ns.startswith("/") else "/" + ns
    return args


def add_live(ap: argparse.ArgumentParser, flag: bool = True) -> None:
    """The live view's options (the viewer node: nodes/viewer.py); ``flag``: with --live."""
    if flag:
        ap.add_argument("--live", action="store_true",
                        help="serve the run live to Foxglove (the viewer node, started first): "
                             "Open connection -> Foxglove WebSocket -> ws://127.0.0.1:PORT")
    ap.add_argument("--live-port", type=int, default=8765, metavar="N",
                    help="the viewer's port (default 8765; 0: a free one, printed)")
    ap.add_argument("--live-wait", type=float, default=0.0, metavar="S",
                    help="wait up to S s for a Foxglove client before the graph starts; if "
                         "one connects, the view begins at sample 0 (default 0: start at once, "
                         "a client sees the run from when it connects)")


#: wall seconds the viewer has to start serving


def start_viewer(say, procs: Procs, params_file: Path | None, args,
                 ros_args: list[str]) -> tuple[str, bool]:
    """Start the viewer and wait until it serves (and, with --live-wait S, until a client
    subscribed, at most S s); its ws:// address and whether a client came. LaunchError when
    it does not start."""
    procs.start("viewer", node_argv("viewer", params_file, f"port:={args.live_port}",
                                    ros_args=ros_args))
    deadline = time.monotonic() + params.SPECS["startup_timeout"].default  # a node's start-up
    while not (m := re.search(r"serving (ws://\S+)", procs.log("viewer"))):
        if procs.procs["viewer"].poll() is not None or time.monotonic() > deadline:
            why = first_error(procs.logdir / "viewer.log") or "see its log"
            raise LaunchError(2 if procs.procs["viewer"].poll() == 2 else 1,
                              f"the viewer did not start: {why}")
        time.sleep(0.05)
    say(f"live view at {m.group(1)} (Foxglove: Open connection -> Foxglove WebSocket)")
    if args.live_wait <= 0:
        return m.group(1), False
    say(f"waiting up to {args.live_wait:g} s for a Foxglove client")
    deadline = time.monotonic() + args.live_wait
    while " connected (subscribed to " not in procs.log("viewer"):
        if time.monotonic() > deadline:
            say("no client connected; starting anyway")
            return m.group(1), False
        time.sleep(0.05)
    return m.group(1), True


def prepare(args) -> tuple[Path, int, dict, Domain | None]:
    """Everything checked before any node starts: the case file, its samples, the run's
    environment and the domain it holds; LaunchError names what is wrong."""
    out = Path(args.out)
    if (out / "bag").exists():
        raise LaunchError(2, f"{out / 'bag'} exists already; choose a new OUTDIR (nothing is "
                             f"overwritten)")
    try:
        case_file, samples = check_run(args.case, args.seed, args.ros_args,
                                       getattr(args, "live", False))
    except params.ParameterError as exc:
        raise LaunchError(2, str(exc)) from None
    (out / "logs").mkdir(parents=True, exist_ok=True)
    env, domain = run_env()
    return case_file, samples, env, domain


def run_graph(run: Run, args, case_file: Path, domain: Domain | None) -> float:
    """Start the graph, wait for it, stop whatever is left; the wall seconds it took. A
    SIGINT, SIGTERM or SIGHUP meanwhile stops every node and ends the launcher (128 + N)."""
    procs, out = run.procs, run.out

    def on_signal(signum, _frame):
        run.say(f"stopped by {signal.Signals(signum).name}; stopping every node (the bag, if "
                f"any, in {out / 'bag'})")
        procs.stop_all()
        if domain:
            domain.release()
        os._exit(128 + signum)

    ros_args = (["-r", f"__ns:={args.namespace}"] if args.namespace else []) + args.ros_args
    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    run.say(f"{args.case}{f' seed {args.seed}' if args.seed else ''} in ROS domain "
            f"{procs.env['ROS_DOMAIN_ID']}"
            f"{f', namespace {args.namespace}' if args.namespace else ''} -> {out}")
    t0 = time.monotonic()
    try:
        watched = False
        if args.live:
            # a client came: the graph also waits for the viewer's subscriptions, so that the
            # view begins at sample 0 (the viewer subscribes while a client is connected)
            _, watched = start_viewer(run.say, procs, case_file, args, ros_args)
            t0 = time.monotonic()
        start_graph(procs, case_file, *([f"seed:={args.seed}"] if args.seed else []),
                    *(["wait_for_viewer:=true"] if watched else []),
                    bag=out.resolve() / "bag", ros_args=ros_args)
        run.wait(t0)
    finally:
        procs.stop_all()
        if domain:
            domain.release()
        for s, handler in old.items():
            signal.signal(s, handler)
    return time.monotonic() - t0


def main(argv: list[str] | None = None, prog: str = "frictionga run",
         zygote: Zygote | None = None) -> int:
    """``frictionga run [--namespace NS] CASE OUTDIR [SEED] [-- ros-args for every node]``:
    the run's exit status (0; 1 a node failed or the run timed out; 2 bad arguments;
    128 + N stopped by signal N). ``zygote``: one started already (forked.early, loading
    while the run is checked), ended at once when the run does not start."""
    try:
        args = parse_run(prog, sys.argv[1:] if argv is None else argv)
        case_file, samples, env, domain = prepare(args)
    except BaseException as exc:  # --help, bad arguments: no node starts
        if zygote is not None:
            zygote.discard()
        if not isinstance(exc, LaunchError):
            raise
        print(f"{prog}: {exc}", file=sys.stderr)
        return exc.status
    limit = float(os.environ.get("FRICTIONGA_RUN_TIMEOUT") or 120 + samples // 50)
    procs = Procs(Path(args.out) / "logs", env, own_domain=False, zygote=zygote)
    run = Run(prog, Path(args.out), limit, procs, figures=not args.no_figures,
              case_file=case_file)
    try:
        wall = run_graph(run, args, case_file, domain)
    except LaunchError as exc:  # the viewer did not start: no node of the graph did
        print(f"{prog}: {exc}", file=sys.stderr)
        return exc.status
    if run.failed:
        run.report_failure()
        return 1
    run.say(f"graph finished in {wall:.3f} s; reporting from the bag")
    t_report = time.monotonic()

    def stopped(signum, _frame):  # the bag is whole: the report alone is to be made again
        run.say(f"stopped by {signal.Signals(signum).name} while reporting; the bag "
                f"{run.out / 'bag'} is whole: 'frictionga report {run.out / 'bag'} --out "
                f"{run.out} --force' makes the report")
        os._exit(128 + signum)

    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, stopped)
    from ..analysis import report  # imported already while the graph ran (Run.preload)
    try:
        status = report.main(argparse.Namespace(bag=str(run.out / "bag"), out=str(run.out),
                                                wall=round(wall, 3),
                                                no_figures=args.no_figures))
    except params.InputError as exc:  # the bag cannot be reported
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    run.say(f"report written {time.monotonic() - t_report:.2f} s after the graph ended")
    return status
