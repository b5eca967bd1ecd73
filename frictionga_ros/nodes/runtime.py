"""A node's process: what runs before rclpy starts (real-time scheduling, the transport
profile, signals, dying with the parent), the spin loop until the node finishes or a signal
arrives, the end-of-run flush, and a way out that is bounded (a process never stays behind).

:func:`run` is the whole life of a node's process; each node's ``main`` is
``raise SystemExit(run(NodeClass, argv))``.
"""
from __future__ import annotations

import ctypes
import faulthandler
import gc
import os
import signal
import sys
import threading
import time
from typing import Callable

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.signals import SignalHandlerOptions

from ..core import params

#: wall seconds the executor may go without running the node's 1 Hz heartbeat before the
#: process is taken as hung: every thread's Python stack goes to the log, and the process
#: exits with status 1. A C-level watchdog thread (faulthandler), so it fires even when the
#: executor is stuck in C without the GIL; a node stopped (SIGSTOP) for longer than this
#: exits as hung when it resumes.
HANG_LIMIT = 120.0
#: wall seconds the node's way out (closing its files, destroying the node, rcl shutdown)
#: may take before the process exits anyway
EXIT_GRACE = 20.0
#: the Fast DDS profile a node loads for itself when the user gave none (config/)
WRITER_PROFILE = "fastdds_writers.xml"
PR_SET_PDEATHSIG = 1  # prctl(2)
_IMPORTED = time.monotonic()


class NodeExit(Exception):
    """Stop the node with this status and one line saying why."""

    def __init__(self, status: int, why: str):
        super().__init__(why)
        self.status = status


def process_age() -> float:
    """Wall seconds since this process started (Linux: from /proc; elsewhere since this
    module was imported)."""
    try:
        start = int(open("/proc/self/stat").read().rsplit(")", 1)[1].split()[19])
        uptime = float(open("/proc/uptime").read().split()[0])
        return uptime - start / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.monotonic() - _IMPORTED


def sleep_until(due: float) -> float:
    """Sleep until the monotonic time ``due`` (s); how long that was ahead (negative: late)."""
    delay = due - time.monotonic()
    if delay > 0.0:
        time.sleep(delay)
    return delay


def make_executor():
    """rclpy's EventsExecutor (measured: about twice the lock-step rate of the
    SingleThreadedExecutor at half the CPU, docs/benchmarks.md); FRICTIONGA_EXECUTOR=single
    selects the SingleThreadedExecutor."""
    if os.environ.get("FRICTIONGA_EXECUTOR", "events") == "single":
        return SingleThreadedExecutor()
    return EventsExecutor()


def die_with_parent() -> None:
    """With FRICTIONGA_DIE_WITH_PARENT=1 (the launcher sets it), a SIGTERM when the process
    that started the node dies, however it dies (SIGKILL included): no node outlives its
    run. Linux only (prctl PR_SET_PDEATHSIG); elsewhere nothing."""
    if os.environ.get("FRICTIONGA_DIE_WITH_PARENT") != "1" or not sys.platform.startswith("linux"):
        return
    parent = os.getppid()
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        signal.raise_signal(signal.SIGTERM)


def real_time_scheduling(name: str) -> None:
    """``FRICTIONGA_SCHED_FIFO=P`` (1-98): the lock-step nodes (plant, controller, learner;
    not the recorder, which is outside the lock-step and must not take their cores) run under
    Linux's SCHED_FIFO at priority P, set before rclpy starts its threads (they inherit it).
    Needs CAP_SYS_NICE (root) or an rtprio limit (ulimit -r). ValueError says what is wrong."""
    raw = os.environ.get("FRICTIONGA_SCHED_FIFO", "").strip()
    if not raw or name == "recorder":
        return
    try:
        prio = int(raw)
    except ValueError:
        prio = 0
    if not 1 <= prio <= 98:
        raise ValueError(f"FRICTIONGA_SCHED_FIFO={raw!r}: a SCHED_FIFO priority 1-98 is "
                         f"expected (unset: the default scheduler)")
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(prio))
    except (OSError, AttributeError) as exc:
        raise ValueError(f"FRICTIONGA_SCHED_FIFO={prio}: cannot run under SCHED_FIFO "
                         f"({getattr(exc, 'strerror', None) or exc}): it needs CAP_SYS_NICE "
                         f"(root) or an rtprio limit (ulimit -r {prio})") from None


def transport_profile() -> str:
    """Point Fast DDS at config/fastdds_writers.xml (writers' heartbeat 100 ms) unless a
    profile is set already (FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE,
    as the launcher sets its own), another RMW is chosen, or FRICTIONGA_TRANSPORT_PROFILE=none;
    before rclpy.init, which is when Fast DDS reads it. Returns the profile in force ("" for
    Fast DDS's defaults)."""
    env = os.environ
    given = env.get("FASTRTPS_DEFAULT_PROFILES_FILE") or env.get("FASTDDS_DEFAULT_PROFILES_FILE")
    if given:
        return given
    if env.get("FRICTIONGA_TRANSPORT_PROFILE", "").lower() == "none" or \
            env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return ""
    try:
        path = params.config_dir() / WRITER_PROFILE
    except params.ParameterError:
        return ""
    if not path.is_file():
        return ""
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(path)
    return str(path)


def arm_hang_guard(seconds: float) -> None:
    """(Re)start the hang guard: exit 1, with the stacks logged, unless re-armed in time."""
    faulthandler.dump_traceback_later(seconds, exit=True)


def _say(name: str, text: str) -> None:
    print(f"[{name}] error: {text}", file=sys.stderr, flush=True)


def _start_process(name: str, argv: list[str]) -> int:
    """Scheduling, transport profile, rclpy; 0, or the exit status of a failure (logged)."""
    try:
        real_time_scheduling(name)
    except ValueError as exc:
        _say(name, str(exc))
        return 2
    transport_profile()
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - rcl's own error type is not exported
        _say(name, f"bad ROS arguments: {exc}")
        return 2
    return 0


def _catch_signals() -> dict:
    """SIGINT, SIGTERM and SIGHUP (a lost terminal) end the spin loop; SIGUSR1 writes every
    thread's Python stack to stderr (the node's log) and the node goes on (the launcher sends
    it to every node still running when a run exceeds its time limit)."""
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, on_signal)
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    die_with_parent()
    return stop


def _spin_up(node):
    """The node in its executor, its steady-clock timers (the watchdog also wakes the
    executor, so that a signal is seen when no message comes: the EventsExecutor's spin_once
    has no timeout; the 1 Hz heartbeat), the hang guard armed, start-up's objects frozen."""
    executor = make_executor()
    executor.add_node(node)
    steady = Clock(clock_type=ClockType.STEADY_TIME)
    node.create_timer(node.spin_timeout, node.guarded(node.watchdog), clock=steady)
    node.create_timer(node.diagnostics_period, node.guarded(node.heartbeat), clock=steady)
    arm_hang_guard(HANG_LIMIT)
    # what start-up made (imports, rclpy, the kernels: about 120,000 objects) lives as long as
    # the process: out of the collector's way, so that a full collection during the run walks
    # only what the run allocates (the lock-step nodes allocate little cyclic garbage: a
    # handful of young collections per 5,000 samples). Frozen as they are, not collected
    # first: a gc.collect() here left the node's parameter services unanswered in 2 of 8 runs
    # of test_nodes' parameter test (rclpy objects in use but reachable only through a cycle)
    gc.freeze()
    node.progress()
    node.start()
    node.check_peers()
    return executor


def _spin(node, executor, stop: dict) -> int:
    """Until the node finishes or a signal arrives; the node's status."""
    while node.status is None and stop["signal"] is None:
        executor.spin_once(timeout_sec=node.spin_timeout)
    if node.status is not None:
        if node.why:
            (node.get_logger().error if node.status else node.get_logger().info)(node.why)
        return node.status
    node.reason = f"stopped by signal {signal.Signals(stop['signal']).name}"
    node.get_logger().info(node.reason)
    node.on_stop()
    return 0


def _flush_at_exit(node) -> None:
    """The final diagnostics first (the recorder waits for them), then every output
    acknowledged: at the end of a run as long as a lagging recorder may take to catch up (its
    own give-up: idle_timeout), after a failure or a signal briefly. The flush has its own
    bound: a node that hangs there writes its stacks and exits 1 after the wait and
    EXIT_GRACE, not after HANG_LIMIT."""
    node.publish_diagnostics()
    wait = float(getattr(node.p, "command_timeout", 5.0)) + 5.0 if node.status == 0 else 1.0
    arm_hang_guard(wait + EXIT_GRACE)
    if not flush(node.outputs() + [p for p in [node.diagnostics_publisher] if p], timeout=wait) \
            and node.outputs() and node.status == 0:
        node.get_logger().warning(f"exiting with messages not acknowledged by every "
                                  f"subscriber after {wait:.0f} s")


def flush(publishers, timeout: float = 2.0) -> bool:
    """Wait until reliable subscribers acknowledged what was published, at most ``timeout``
    wall seconds in all; whether everything was acknowledged."""
    deadline = time.monotonic() + timeout
    acked = True
    for pub in publishers:
        left = max(0.0, deadline - time.monotonic())
        try:
            acked = pub.wait_for_all_acked(Duration(seconds=left)) and acked
        except Exception:  # noqa: BLE001 - best effort at shutdown
            acked = False
    return acked


def _fatal_exit(node, name: str, exc: NodeExit) -> int:
    """A NodeExit out of the node's construction or spin: logged once (console and /rosout)
    with the final diagnostics at level error; its status."""
    if getattr(exc, "logged", False):
        return exc.status
    if node is None:
        _say(name, str(exc))
        return exc.status
    node.status, node.why = exc.status, str(exc)
    node.get_logger().error(str(exc))
    try:
        node.publish_diagnostics()
    except Exception:  # noqa: BLE001 - best effort on the way out
        pass
    return exc.status


def _way_out(name: str, status: int, held: dict) -> None:
    """Executor, files, node and rcl torn down, bounded by :class:`WayOut`. The executor is
    shut down and dropped first, while the node and the context live (rclpy's order; left to
    Python's teardown after rclpy.shutdown, the EventsExecutor was seen to hang in an event
    handler's __exit__); ``held`` holds the last references to node and executor."""
    way_out = WayOut(name, status)
    executor = held.pop("executor", None)
    if executor is not None:
        try:
            executor.shutdown(timeout_sec=EXIT_GRACE / 2)
        except Exception:  # noqa: BLE001 - best effort on the way out
            pass
        del executor
    node = held.pop("node", None)
    if node is not None:
        try:
            node.on_exit()
            way_out.closed(status)
        finally:
            node.destroy_node()
    if rclpy.ok():
        rclpy.shutdown()
    way_out.python_teardown()


def run(factory: Callable, argv: list[str] | None = None) -> int:
    """A node's process: init, spin until the node finishes or a signal arrives, flush,
    shut down; the exit status."""
    argv = sys.argv if argv is None else argv
    name = getattr(factory, "node_name", "node")
    status = _start_process(name, argv)
    if status:
        return status
    stop = _catch_signals()
    held: dict = {}
    try:
        held["node"] = factory()
        held["executor"] = _spin_up(held["node"])
        status = _spin(held["node"], held["executor"], stop)
        _flush_at_exit(held["node"])
    except NodeExit as exc:
        status = _fatal_exit(held.get("node"), name, exc)
    except (KeyboardInterrupt, ExternalShutdownException):
        status = 0
    finally:
        _way_out(name, status, held)
    return status


class WayOut:
    """The bound on a node's way out (executor, files, node and rcl teardown, Python's own):
    EXIT_GRACE seconds from its start, then every thread's stack to the log and the process
    ends. A hang there after the node closed its files (on_exit) loses nothing: all was
    published, acknowledged (or said not to be) and written, so the process ends with the
    run's status; before that, with the run's status or 1. The end comes from a C thread
    (_exit.ExitLater): a hang was caught in rclpy's destroy_node, in C with the GIL held,
    where no Python timer runs and faulthandler's exit is always status 1. Without compiled
    code (NUMBA_DISABLE_JIT) a Python timer and faulthandler's exit do it."""

    def __init__(self, name: str, status: int):
        # imported here: its compiled thread routine takes 0.15-0.56 s to load (measured,
        # python -X importtime), paid at the way out rather than before the first sample
        from . import _exit
        self.name, self.status = name, status
        self.c = _exit.ExitLater(EXIT_GRACE, status or 1, self._line(status or 1, "before "
                                 "its files were closed"))
        self.timer = None
        if self.c.started:
            faulthandler.dump_traceback_later(EXIT_GRACE - 1.0, exit=False)
        else:
            self.timer = threading.Timer(EXIT_GRACE, _hung_exit, args=(name, status))
            self.timer.daemon = True
            self.timer.start()

    def _line(self, status: int, when: str) -> str:
        return (f"[{self.name}] {'error' if status else 'warning'}: the way out did not finish "
                f"within {EXIT_GRACE:.0f} s (the stacks above); exiting with status {status} "
                f"({when})")

    def closed(self, status: int) -> None:
        """The node's files are closed (on_exit returned): a later hang loses nothing."""
        self.c.set_status(status, self._line(status, "after its files were closed: nothing "
                                                     "of the run is lost"))

    def python_teardown(self) -> None:
        """rcl is shut down; what is left is Python's teardown, still bounded."""
        if self.timer is not None:
            self.timer.cancel()
            arm_hang_guard(EXIT_GRACE)


def _hung_exit(name: str, status: int) -> None:
    _say(name, f"shutdown did not finish within {EXIT_GRACE:.0f} s; exiting with status "
               f"{status or 1}")
    os._exit(status or 1)
