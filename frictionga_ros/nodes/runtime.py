"""A node's process: what runs before rclpy starts (real-time scheduling, the transport
profile, signals, dying with the parent), the spin loop until the node finishes or a signal
arrives, the end-of-run flush, and the way out: the node's files closed, then ``os._exit``
with the run's status. All of it is bounded (:func:`bound`): a process never stays behind.

The way out does not destroy the node nor shut rclpy down: once the outputs are acknowledged
(or said not to be) and the files are closed nothing of the run is left to lose, and rcl's node
destruction is where Fast DDS 2.14's participant deletion can spin for good (about once in
1,000 node exits, docs/faults.md). To its peers the process then ends as a killed one does,
which the graph already tolerates (its endpoints go with the participant's lease); it first
stays long enough for what it took last to be acknowledged, so that their flushes end.

:func:`run` is the whole life of a node's process; each node's ``main`` is
``raise SystemExit(run(NodeClass, argv))``.
"""
from __future__ import annotations

import faulthandler
import gc
import os
import signal
import sys
import time
import traceback
from typing import Callable

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException
from rclpy.signals import SignalHandlerOptions

from ..core import params
from ..liveness import EXIT_GRACE, HANG_LIMIT, NodeExit, Silence
from .process import (
    die_with_parent,
    heartbeat_period,
    make_executor,
    profile_in_force,
    real_time_scheduling,
    transport_profile,
    usage,
)
from .status import publish_diagnostics


def bound(seconds: float) -> None:
    """The process ends ``seconds`` from now with status 1 unless bound again before:
    faulthandler's own C thread writes "Timeout (H:MM:SS)!" and every thread's Python stack to
    stderr (the node's log), then calls ``_exit(1)``. It needs no GIL, so it also ends a
    process stuck in C holding it; where the stacks show which phase hung (the spin, the
    flush, the way out), the launcher says so."""
    faulthandler.dump_traceback_later(seconds, exit=True)


def guard_the_run() -> None:
    """The heartbeat's bound: the executor runs again within HANG_LIMIT s, or the process
    exits 1 as hung."""
    bound(HANG_LIMIT)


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
    has no timeout; the 1 Hz heartbeat), the hang bound armed, start-up's objects frozen."""
    executor = make_executor()
    executor.add_node(node)
    steady = Clock(clock_type=ClockType.STEADY_TIME)
    node.create_timer(node.spin_timeout, node.guarded(lambda: _watchdog(node)), clock=steady)
    node.create_timer(node.diagnostics_period, node.guarded(lambda: _heartbeat(node)),
                      clock=steady)
    guard_the_run()
    # what start-up made (imports, rclpy, the kernels: about 120,000 objects) lives as long as
    # the process: out of the collector's way, so that a full collection during the run walks
    # only what the run allocates (the lock-step nodes allocate little cyclic garbage: a
    # handful of young collections per 5,000 samples). Frozen as they are, not collected
    # first: a gc.collect() here left the node's parameter services unanswered in 2 of 8 runs
    # of test_nodes' parameter test (rclpy objects in use but reachable only through a cycle)
    gc.freeze()
    node.liveness.progress()
    node.start()
    node.handshake.check()
    return executor


def _watchdog(node) -> None:
    """The node's steady-clock timer, every ``spin_timeout``: the node's own pause, the
    guard's suspects, start-up, the node's periodic work (``tick``), then whichever of its
    waits has run out (``silences``; liveness.py has the policy)."""
    gap = node.liveness.tick()
    if node.status is not None:
        return
    if gap:
        node.get_logger().warning(f"this node did not run for {gap:.1f} s (paused or "
                                  f"starved); its timeouts start again")
        node.on_resumed(gap)
    node.guard.watch_suspects()
    handshake = node.handshake
    if not handshake.started:
        handshake.check()  # what discovery identified since the last event
    if not handshake.started:
        if handshake.peers is not None:
            limit = node.parameters.startup_timeout

            def gave_up():  # what is missing when the limit has passed
                raise NodeExit(1, f"gave up after {limit:.0f} s waiting for "
                                  + handshake.missing())
            node.liveness.expire([Silence(limit, gave_up)])
        return
    node.tick()
    if node.status is None:
        node.liveness.expire(node.silences())


def _heartbeat(node) -> None:
    """The node's 1 Hz steady timer: its diagnostics, and the process's hang bound moved on
    (the executor runs)."""
    guard_the_run()
    publish_diagnostics(node)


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
    """The final diagnostics and counts first (the recorder waits for the counts), then every
    output acknowledged: at the end of a run twice ``command_timeout`` (a lagging recorder gives
    up after one, and may be that far behind), after a failure or a signal briefly. The flush
    has its own bound: a node that hangs there writes its stacks and exits 1 after the wait
    and EXIT_GRACE, not after HANG_LIMIT."""
    publish_diagnostics(node)
    node.final_counts.state()
    timeout = getattr(node.parameters, "command_timeout", params.SPECS["command_timeout"].default)
    wait = 2.0 * float(timeout) if node.status == 0 else 1.0
    bound(wait + EXIT_GRACE)
    if not flush([*node.outputs] + [p for p in [node.diagnostics_publisher,
                                                node.final_counts.publisher] if p], timeout=wait) \
            and node.outputs and node.status == 0:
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
    with the final diagnostics at level error and the final counts; its status."""
    if exc.logged:
        return exc.status
    if node is None:
        _say(name, str(exc))
        return exc.status
    node.status, node.why = exc.status, str(exc)
    node.get_logger().error(str(exc))
    try:
        publish_diagnostics(node)
        node.final_counts.state()
    except Exception:  # noqa: BLE001 - best effort on the way out
        pass
    return exc.status


def _way_out(status: int, refs: dict) -> None:
    """The node's files closed (on_exit), then two of the writers' heartbeat periods for
    what it took last to be acknowledged, all within EXIT_GRACE s; then the process ends
    with the run's status (``os._exit``: no node destruction, no rclpy shutdown, no
    interpreter teardown; the module docstring says why). ``refs`` holds the node and its
    executor.

    The wait is for the peers: a process gone before it acknowledged a message stays matched
    to its writer until its participant's lease ends (8 s in the project's profiles, Fast
    DDS's default 20 s), and each peer's own
    flush waits for it until its time runs out (measured: every lock-step node waited its
    whole 10 s for the recorder, which had what it needed and left at once). A reader
    acknowledges in answer to a heartbeat, which comes within one period; two allow for one
    lost on the way."""
    bound(EXIT_GRACE)
    node = refs.pop("node", None)
    try:
        if node is not None:
            node.on_exit()
            time.sleep(2.0 * heartbeat_period(profile_in_force()))
    except Exception:  # noqa: BLE001 - a bug in on_exit: say where, fail the run
        traceback.print_exc()
        status = status or 1
    finally:
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except (OSError, ValueError, AttributeError):  # closed, or None (a broken pipe)
                pass
        os._exit(status)


def run(factory: Callable, argv: list[str] | None = None) -> int:
    """A node's process: init, spin until the node finishes or a signal arrives, flush,
    shut down; the exit status."""
    argv = sys.argv if argv is None else argv
    name = getattr(factory, "node_name", "node")
    ours = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    if "-h" in ours or "--help" in ours:
        try:
            print(usage(name, sys.modules[factory.__module__].__doc__ or ""), flush=True)
        except BrokenPipeError:  # `plant --help | head`: the reader has what it wanted
            sys.stdout = None
        return 0
    status = _start_process(name, argv)
    if status:
        return status
    stop = _catch_signals()
    refs: dict = {}  # the node and its executor
    try:
        refs["node"] = factory()
        refs["executor"] = _spin_up(refs["node"])
        status = _spin(refs["node"], refs["executor"], stop)
        _flush_at_exit(refs["node"])
    except NodeExit as exc:
        status = _fatal_exit(refs.get("node"), name, exc)
    except (KeyboardInterrupt, ExternalShutdownException):
        status = 0
    finally:
        _way_out(status, refs)
    return status
