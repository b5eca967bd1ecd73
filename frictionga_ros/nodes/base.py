"""What every node of the graph shares: parameters from the one table, a wall-clock watchdog,
/diagnostics at about 1 Hz of wall time, clean exits on SIGINT/SIGTERM/SIGHUP and at the end of
a run (a fatal exit is logged through the node's logger, so that it reaches /rosout), and a
main() that does nothing else.

Topic names are relative: a node started with ``-r __ns:=/arm`` publishes and subscribes
under /arm, remaps apply, and the ready handshake names nodes fully qualified."""
from __future__ import annotations

import faulthandler
import gc
import json
import signal
import sys
import threading
import time
from typing import Callable

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from ..core import params as P
from .. import topics as T
from . import messages as msg


def process_age() -> float:
    """Wall seconds since this process started (Linux: from /proc; elsewhere since this
    module was imported)."""
    import os
    try:
        start = int(open("/proc/self/stat").read().rsplit(")", 1)[1].split()[19])
        uptime = float(open("/proc/uptime").read().split()[0])
        return uptime - start / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.monotonic() - _IMPORTED


_IMPORTED = time.monotonic()


def sleep_until(due: float) -> float:
    """Sleep until the monotonic time ``due`` (s); how long that was ahead (negative: late)."""
    delay = due - time.monotonic()
    if delay > 0.0:
        time.sleep(delay)
    return delay


class NodeExit(Exception):
    """Stop the node with this status and one line saying why."""

    def __init__(self, status: int, why: str):
        super().__init__(why)
        self.status = status


def _descriptor(spec: P.Spec) -> ParameterDescriptor:
    """Read-only, with the accepted values in words: the values themselves are checked once,
    by the core's table (dynamic typing lets an int reach it where a float is meant, which
    it accepts, and a wrong type reach it, which it names)."""
    return ParameterDescriptor(description=spec.description, read_only=True,
                               dynamic_typing=True, additional_constraints=spec.accepts())


class Throttle:
    """True at most once per ``period`` seconds of ``now()`` (a steady clock; a test passes
    its own), for log lines that could come at the sample rate."""

    def __init__(self, period: float, now: Callable[[], float] = time.monotonic):
        self.period, self.now, self.last = period, now, None

    def __call__(self) -> bool:
        t = self.now()
        if self.last is not None and t - self.last < self.period:
            return False
        self.last = t
        return True


class GraphNode(Node):
    """A node of the graph: declares the rows of the parameter table that it takes
    (``node_name``, see params.Spec.takes), validates them with the core's rules into a
    frozen ``self.p`` and, for the nodes of the run, publishes them latched on the
    parameters topic, so that a recording says how the run was made."""

    node_name = "node"
    #: publish the parameters (every node of the run; not the player)
    publishes_parameters = True
    #: longest wait of the executor between ticks, s
    spin_timeout = 0.05

    def __init__(self):
        # use_sim_time is the user's (rclpy's own parameter): no node reads its clock (stamps
        # are sample indexes, timeouts are wall-clock), so by default none subscribes /clock
        super().__init__(self.node_name)
        values = {}
        for spec in P.rows(self.node_name):
            try:
                values[spec.name] = self.declare_parameter(spec.name, spec.default,
                                                           _descriptor(spec)).value
            except ParameterException as exc:
                raise self.fatal(2, f"parameter '{spec.name}' is not accepted: it takes "
                                    f"{spec.accepts()} ({type(exc).__name__}: {exc})") from None
        self.refuse_unknown_parameters()
        try:
            self.p = P.validate(values, self.node_name)
        except P.ParameterError as exc:
            raise self.fatal(2, str(exc)) from None
        self.dt = getattr(self.p, "dt", None)
        self.samples = self.p.samples if self.dt else 0
        self.status: int | None = None  # set when the node has finished
        self.intruded = False  # a second publisher of a lock-step stream appeared
        self.reason = ""  # why the node stopped, when it failed
        self.pauses = 0  # times the node itself did not run for PAUSE s
        # streams with one publisher each: accepted and departed endpoint GIDs, the wall time
        # of the last message, streams watched by the watchdog while an old endpoint lingers
        self.known_publishers: dict[str, set] = {}
        self.confirmed: set[str] = set()
        self.identified: dict[str, set] = {}  # stream -> GIDs once identified as the graph's
        self.withheld: set[str] = set()  # a replacement publisher not identified yet
        self.departed: dict[str, set] = {}
        self.last_message: dict[str, float] = {}
        self.suspects: dict = {}
        self.why = ""
        self.rejected = 0
        self.reject_log = Throttle(1.0)  # at most a line a second about rejected messages
        self._last_progress = time.monotonic()
        self.fqn = self.get_fully_qualified_name()
        self._diag_pub = self.publisher(T.DIAGNOSTICS)
        if self.publishes_parameters:
            self._param_pub = self.publisher(T.PARAMETERS)
            self._param_pub.publish(String(data=json.dumps(
                {"node": self.get_fully_qualified_name(), "params": self.p.as_dict()})))

    def refuse_unknown_parameters(self) -> None:
        """A value given for a name that is neither a row of the parameter table nor one of
        rclpy's own (a misspelt ``-p durration:=2.0``, say) stops the node, naming it and the
        closest known names, as a parameter file with that name is refused."""
        known = set(P.SPECS) | set(self._parameters)
        unknown = sorted(n for n in self._parameter_overrides
                         if n not in known and not n.startswith("qos_overrides."))
        if unknown:
            raise self.fatal(2, P.unknown_message(*unknown))

    def graph_nodes(self) -> set[str]:
        """The fully qualified names of the graph's nodes in this node's namespace (and any
        ``wait_for`` names), the player (a played bag) among them: the only nodes whose
        messages the graph takes."""
        names = {"plant", "controller", "learner", "recorder", "player"}
        names |= {n.strip() for n in getattr(self.p, "wait_for", "").split(",") if n.strip()}
        return {self.peer_name(n) for n in names} | {self.fqn}

    def owners(self, topic: T.Topic) -> set[str]:
        """The nodes whose messages on ``topic`` the graph takes: the row's publisher in this
        namespace and the player there (a played bag stands in for the graph); for a row
        every node publishes, every node of the graph."""
        if topic.publisher not in {"plant", "controller", "learner", "recorder"}:
            return self.graph_nodes()
        return {self.peer_name(topic.publisher), self.peer_name("player")}

    def publishers_of(self, topic: T.Topic) -> dict[bytes, str]:
        """Endpoint GID -> fully qualified node name of every publisher of the row now ('' for
        one whose node discovery has not identified yet)."""
        return {bytes(i.endpoint_gid): "" if "_UNKNOWN_" in i.node_name else
                f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                for i in self.get_publishers_info_by_topic(self.topic_name(topic))}

    def fatal(self, status: int, why: str) -> "NodeExit":
        """A NodeExit whose reason is already logged through the node's logger (console and
        /rosout); raise what it returns."""
        self.get_logger().error(why)
        exc = NodeExit(status, why)
        exc.logged = True
        return exc

    def topic_name(self, topic: T.Topic) -> str:
        """The row's name as this node resolves it (namespace, remaps)."""
        return self.resolve_topic_name(topic.name)

    def peer_name(self, name: str) -> str:
        """A node name of ``wait_for`` fully qualified: '/ns/learner' as given, 'learner' in
        this node's namespace."""
        if name.startswith("/"):
            return name
        ns = self.get_namespace().rstrip("/")
        return f"{ns}/{name}"

    # /diagnostics, about once a second of wall time (a steady timer started by run())
    diagnostics_period = 1.0

    def current_sample(self) -> int:
        """The sample the node is at (stamps its diagnostics)."""
        return 0

    def diagnostic_status(self) -> tuple[str, str, dict]:
        """(level 'ok'|'warn'|'error', message, key values) of the node now; subclasses add
        to the dictionary of the base."""
        state = ("finished" if self.status is not None else
                 "running" if self.started else "waiting for its peers")
        values = {"state": state, "sample": self.current_sample(),
                  "rejected_messages": self.rejected, "pauses": self.pauses,
                  "replaced_publishers": sum(len(d) for d in self.departed.values())}
        if not self.started and self.peers is not None and self.status is None:
            values["waiting_for"] = self.missing_peers()
        level = "warn" if self.rejected else "ok"
        if self.status:
            level = "error"
        return level, (self.why or state), values

    def publish_diagnostics(self) -> None:
        level, message, values = self.diagnostic_status()
        self._diag_pub.publish(msg.diagnostics(self.current_sample(), self.dt or 0.0,
                                               f"frictionga_ros: {self.fqn}", "frictionga_arm",
                                               level, message, values))

    def heartbeat(self) -> None:
        """The 1 Hz steady timer: diagnostics, and the hang guard re-armed (the executor
        runs)."""
        arm_hang_guard(HANG_LIMIT)
        self.publish_diagnostics()

    def progress(self) -> None:
        """The node's peers answered: reset the watchdog."""
        self._last_progress = time.monotonic()

    def waited(self) -> float:
        return time.monotonic() - self._last_progress

    def publisher(self, topic: T.Topic):
        """A publisher of a row of the topic table, with its type and QoS; each match with a
        subscriber re-checks the node's peers."""
        return self.create_publisher(msg.type_of(topic), topic.name, msg.qos(topic),
                                     event_callbacks=PublisherEventCallbacks(
                                         matched=self._on_matched))

    def subscription(self, topic: T.Topic, callback, raw: bool = False):
        """A subscription to a row of the topic table, with its type and QoS; each match with
        a publisher re-checks the node's peers."""
        holder = {}
        single = topic.per_sample  # a lock-step stream: one publisher

        def matched(info=None):
            if single:
                self.guarded(self.check_single_publisher)(topic, holder["sub"])
            elif info is not None:
                self.guarded(self.on_publishers)(topic, info)
            self._on_matched()

        if single:
            last, name, inner, withheld = self.last_message, topic.name, callback, self.withheld

            def callback(m):
                if name in withheld:
                    return self.reject(topic, "from a new publisher whose node is not "
                                              "identified yet")
                last[name] = time.monotonic()
                inner(m)
        sub = self.create_subscription(msg.type_of(topic), topic.name, self.guarded(callback),
                                       msg.qos(topic), raw=raw,
                                       event_callbacks=SubscriptionEventCallbacks(
                                           matched=matched))
        holder["sub"] = sub
        return sub

    #: wall seconds a stream must have been silent (once begun) for a new publisher of it to
    #: count as the replacement of a lost one (a restarted learner), not as a second one
    REPLACE_AFTER = 0.5

    def check_single_publisher(self, topic: T.Topic, sub) -> None:
        """A lock-step stream has exactly one live publisher, the graph's node the topic table
        names (``topic.publisher`` in this namespace). A publisher of any other node (a foreign
        node there before the graph or after it, a second graph in this ROS domain and
        namespace), or a second one, stops the node before any of its messages is taken (its
        matched event comes first), unless the stream had begun and then been silent for
        REPLACE_AFTER seconds and the new publisher is the graph's node of that name: then the
        old one is lost (a killed node's endpoint lingers until its lease ends) and the new one
        replaces it. Publishers are told apart by their endpoint GIDs; one whose node is not
        identified yet is watched (``suspects``) until it is, and ``confirmed`` holds the
        streams whose publisher is identified as the graph's."""
        if topic.name in self.confirmed and sub.get_publisher_count() <= 1:
            return
        name = self.topic_name(topic)
        owner = self.peer_name(topic.publisher)
        owners = self.owners(topic)
        infos = self.publishers_of(topic)
        departed = self.departed.setdefault(topic.name, set())
        live = {g: n for g, n in infos.items() if g not in departed}
        known = self.known_publishers.setdefault(topic.name, set())
        foreign = sorted(n for n in live.values() if n and n not in owners)
        if foreign and len(live) == 1:
            self.intruded = True
            raise self.fatal(4, f"a publisher of {name} that is not the graph's {owner} "
                                f"appeared (node {foreign[0]}): a foreign node; stopping, so "
                                f"that nothing it sends is applied or recorded (give each graph "
                                f"its own ROS_DOMAIN_ID or --namespace)")
        identified = self.identified.setdefault(topic.name, set())
        # kept once identified: the node of a publisher that is ending turns unknown again
        identified |= {g for g, n in live.items() if n in owners}
        if len(live) <= 1:
            known |= set(live)
            if live and set(live) <= identified:
                self.confirmed.add(topic.name)
            elif live:  # a publisher discovery has not identified yet: watched until it is
                self.confirmed.discard(topic.name)
                self.suspects[topic.name] = (topic, sub)
            # (none left: the publisher ended; what it sent last is still the accepted one's)
            if len(infos) > 1:
                self.suspects[topic.name] = (topic, sub)  # watched while the old one lingers
            return
        last = self.last_message.get(topic.name)
        new = set(live) - known
        if not foreign and known and len(new) == 1 and last is not None and \
                time.monotonic() - last >= self.REPLACE_AFTER:
            (gid,) = new
            self.suspects[topic.name] = (topic, sub)
            if gid not in identified:
                self.withheld.add(topic.name)  # nothing taken until it is identified
                return
            self.withheld.discard(topic.name)
            departed |= known
            known.clear()
            known.add(gid)
            self.confirmed.add(topic.name)
            self.get_logger().warning(
                f"{name}: {live[gid]} replaces its lost publisher (silent for "
                f"{time.monotonic() - last:.1f} s)")
            return
        self.intruded = True
        raise self.fatal(4, f"a second publisher of {name} appeared (publishers: "
                            f"{', '.join(sorted(n or '(a node not identified yet)' for n in live.values()))}"
                            f"): a duplicate node, a second graph in this ROS domain and "
                            f"namespace, or a foreign node; stopping, so that nothing it sends "
                            f"is applied or recorded (give each graph its own ROS_DOMAIN_ID or "
                            f"--namespace)")

    def on_publishers(self, topic: T.Topic, info) -> None:
        """A publisher of a row that is not a lock-step stream matched or left (``info``:
        rclpy's matched status, with the cumulative ``total_count``)."""

    def guarded(self, callback):
        """``callback`` with a NodeExit turned into the node's finish, and any other exception
        into a failure (status 1) with its traceback in the log: the executor never sees
        them (rclpy's EventsExecutor logs every exception of a callback as FATAL, and one in
        a matched-event callback was measured to crash it with a segmentation fault)."""
        def call(*args):
            try:
                callback(*args)
            except NodeExit as exc:
                if self.status is None:
                    self.status, self.why, self.reason = exc.status, str(exc), str(exc)
                    if getattr(exc, "logged", False):
                        self.why = ""  # logged already
            except Exception as exc:  # noqa: BLE001 - a bug: fail the node, say where
                import traceback
                if self.status is None:
                    self.get_logger().error("internal error:\n" + traceback.format_exc())
                    self.status, self.why = 1, f"internal error: {type(exc).__name__}: {exc}"
        return call

    # Start-up, the one liveness mechanism: the node names what it needs of its peers
    # (``peers``: matched publishers and subscribers, for the plant also the peers' ready
    # announcements); every matched event (and every announcement) re-checks the list, and
    # once all holds the node starts (``on_peers``). The consumers announce on the latched
    # ready topic when they start: a match is seen by each side on its own, and a sample the
    # plant sends before a subscriber has matched the plant's publisher would be lost.
    peers: list[tuple[str, Callable[[], bool]]] | None = None
    started = False

    def _on_matched(self, _info=None) -> None:
        self.guarded(self.check_peers)()

    def check_peers(self) -> None:
        if self.started or self.peers is None or self.status is not None:
            return
        if all(ok() for _, ok in self.peers):
            self.started = True
            self.progress()
            self.on_peers()

    def recorded(self) -> int:
        """1 when a recorder is part of the run (``wait_for``), so that it must subscribe each
        of this node's topics before the node starts; else 0."""
        return int("recorder" in [n.strip() for n in self.p.wait_for.split(",")])

    def missing_peers(self) -> str:
        return "; ".join(what for what, ok in self.peers or [] if not ok())

    def on_peers(self) -> None:
        """Everything in ``peers`` holds: start the lock-step."""

    def reject(self, topic: T.Topic, reason: str) -> None:
        self.rejected += 1
        if self.reject_log():
            self.get_logger().warning(f"rejected a message on {self.topic_name(topic)}: {reason} "
                                      f"({self.rejected} rejected so far)")

    def finish(self, status: int = 0, why: str = "") -> None:
        if self.status is None:
            self.status, self.why, self.reason = status, why, why

    #: a watchdog tick this late (s) means the node itself did not run (SIGSTOP, a starved
    #: core): its peers' silence over that time says nothing about them
    PAUSE = 0.5

    def watchdog(self) -> None:
        """The steady-clock timer's callback: the start-up timeout, then the node's own."""
        now = time.monotonic()
        gap, self._last_tick = now - getattr(self, "_last_tick", now), now
        if self.status is not None:
            return
        if gap > self.PAUSE:
            self.pauses += 1
            self.get_logger().warning(f"this node did not run for {gap:.1f} s (paused or "
                                      f"starved); its timeouts start again")
            self.on_resumed(gap)
        for topic, sub in list(self.suspects.values()):
            self.check_single_publisher(topic, sub)
            if sub.get_publisher_count() <= 1 and topic.name in self.confirmed:
                self.suspects.pop(topic.name, None)
        if not self.started:
            self.check_peers()  # what discovery identified since the last event
        if not self.started:
            if self.peers is not None and self.waited() > self.p.startup_timeout:
                raise NodeExit(1, f"gave up after {self.p.startup_timeout:.0f} s waiting for "
                                  + self.missing_peers())
            return
        self.tick()

    def on_resumed(self, gap: float) -> None:
        """The node ran again after ``gap`` s without running: what waited, waits afresh."""
        self._last_progress = time.monotonic()

    def on_ahead(self, k: int) -> None:
        """An input of sample k arrived while sample next_k < k is not done; by default the
        node waits for next_k's other inputs (the lock-step)."""

    def tick(self) -> None:
        """The node's watchdog once started; subclasses raise NodeExit on a timeout."""

    def start(self) -> None:
        """Called once the node is in its executor: set ``peers`` (then checked at once and
        at every match)."""

    def on_stop(self) -> None:
        """A signal stopped the node mid-run."""

    def on_exit(self) -> None:
        """Last call before the node is destroyed, however it ends (close files here)."""

    def ready(self) -> None:
        """Tell the plant (latched, on the ready topic) that this node hears its peers."""
        self._ready_pub = self.publisher(T.READY)
        self._ready_pub.publish(String(data=self.fqn))
        self.get_logger().info(f"ready {process_age():.2f} s after process start")

    def outputs(self) -> list:
        """The publishers whose last messages must reach their subscribers before the node
        exits (run() waits for their acknowledgements, after the final diagnostics)."""
        return []

    def flush(self, publishers, timeout: float = 2.0) -> bool:
        """Wait until reliable subscribers acknowledged what was published, at most
        ``timeout`` wall seconds in all; whether everything was acknowledged."""
        from rclpy.duration import Duration
        deadline = time.monotonic() + timeout
        acked = True
        for pub in publishers:
            left = max(0.0, deadline - time.monotonic())
            try:
                acked = pub.wait_for_all_acked(Duration(seconds=left)) and acked
            except Exception:  # noqa: BLE001 - best effort at shutdown
                acked = False
        return acked


class Inbox:
    """The inputs of a lock-step node, by sample: what arrives for sample next_k and later
    waits here until everything for next_k is in. ``next_k = None`` starts at the latest
    sample for which all inputs are in (a node restarted mid-run)."""

    def __init__(self, names: tuple[str, ...], next_k: int | None = 0):
        self.items: dict[str, dict[int, object]] = {n: {} for n in names}
        self.next_k = next_k

    def put(self, name: str, k: int, value) -> str | None:
        """Keep ``value`` for sample k; the reason if it is refused."""
        if self.next_k is None:  # not started: keep the latest DEPTH samples of each input
            box = self.items[name]
            box[k] = value
            while len(box) > msg.DEPTH:
                box.pop(min(box))
            return None
        if k < self.next_k:
            return f"sample {k} is behind the current sample {self.next_k}"
        if k > self.next_k + msg.DEPTH:
            return f"sample {k} is more than {msg.DEPTH} samples ahead of {self.next_k}"
        self.items[name][k] = value
        return None

    def has(self, *names: str) -> bool:
        if self.next_k is None:
            # start at the latest sample for which every input is in: a node restarted
            # mid-run answers the current sample instead of a backlog its queues may drop
            common = set.intersection(*(set(self.items[n]) for n in self.items))
            if not common:
                return False
            self.next_k = max(common)
            for box in self.items.values():
                for k in [k for k in box if k < self.next_k]:
                    del box[k]
        return all(self.next_k in self.items[n] for n in names)

    def take(self, name: str):
        return self.items[name].pop(self.next_k)

    def advance(self) -> None:
        """Done with next_k: drop whatever else is left for it, move on."""
        for box in self.items.values():
            box.pop(self.next_k, None)
        self.next_k += 1


class LockStepNode(GraphNode):
    """A node that answers every sample once all its inputs for it are in (learner,
    controller). Subclasses set ``inbox``, ``answer_pub`` and implement ``advance()``; the
    last answer is kept in ``answer`` so that a sample the plant sends again is answered
    again, never computed twice."""

    inbox: Inbox
    answer = None
    answer_pub = None

    def current_sample(self) -> int:
        return self.inbox.next_k or 0

    def on_peers(self) -> None:
        """Say so to the plant, handle what already came."""
        self.ready()
        self.advance()

    def advance(self) -> None:
        raise NotImplementedError

    def on_joint_state(self, m) -> None:
        try:
            k, *state = msg.read_joint_state(m, self.dt)
        except msg.MessageError as exc:
            return self.reject(T.JOINT_STATES, str(exc))
        nk = self.inbox.next_k
        if nk is not None and k == nk - 1 and self.answer is not None:
            self.answer_pub.publish(self.answer)  # the plant sent k again: answer it again
            return
        if nk is not None and k > nk:
            self.on_ahead(k)
        why = self.inbox.put("js", k, tuple(state))
        if why:
            return self.reject(T.JOINT_STATES, why)
        self.advance()


def make_executor():
    """rclpy's EventsExecutor (measured here: about twice the lock-step rate of the
    SingleThreadedExecutor at half the CPU, see README); FRICTIONGA_EXECUTOR=single selects
    the SingleThreadedExecutor."""
    import os
    if os.environ.get("FRICTIONGA_EXECUTOR", "events") == "single":
        return SingleThreadedExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


def die_with_parent() -> None:
    """With FRICTIONGA_DIE_WITH_PARENT=1 (scripts/run_case.sh sets it), a SIGTERM when the
    process that started the node dies, however it dies (SIGKILL included): no node outlives
    its run. Linux only (prctl PR_SET_PDEATHSIG); elsewhere nothing."""
    import os
    if os.environ.get("FRICTIONGA_DIE_WITH_PARENT") != "1" or not sys.platform.startswith("linux"):
        return
    import ctypes
    parent = os.getppid()
    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        signal.raise_signal(signal.SIGTERM)


def real_time_scheduling(name: str) -> None:
    """``FRICTIONGA_SCHED_FIFO=P`` (1-98): the lock-step nodes (plant, controller, learner;
    not the recorder, which is outside the lock-step and must not take their cores) run under
    Linux's SCHED_FIFO at priority P, set before rclpy starts its threads (they inherit it).
    Needs CAP_SYS_NICE (root) or an rtprio limit (ulimit -r). ValueError says what is wrong."""
    import os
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


#: the Fast DDS profile a node loads for itself when the user gave none (config/)
WRITER_PROFILE = "fastdds_writers.xml"


def transport_profile() -> str:
    """Point Fast DDS at config/fastdds_writers.xml (writers' heartbeat 100 ms) unless a
    profile is set already (FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE,
    as run_case.sh sets its own), another RMW is chosen, or FRICTIONGA_TRANSPORT_PROFILE=none;
    before rclpy.init, which is when Fast DDS reads it. Returns the profile in force ("" for
    Fast DDS's defaults)."""
    import os
    env = os.environ
    given = env.get("FASTRTPS_DEFAULT_PROFILES_FILE") or env.get("FASTDDS_DEFAULT_PROFILES_FILE")
    if given:
        return given
    if env.get("FRICTIONGA_TRANSPORT_PROFILE", "").lower() == "none" or \
            env.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") != "rmw_fastrtps_cpp":
        return ""
    try:
        path = P.config_dir() / WRITER_PROFILE
    except P.ParameterError:
        return ""
    if not path.is_file():
        return ""
    env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(path)
    return str(path)


def run(factory: Callable[[], GraphNode], argv: list[str] | None = None) -> int:
    """init, spin until the node finishes or a signal arrives, shut down; the exit status."""
    argv = sys.argv if argv is None else argv
    name = getattr(factory, "node_name", "node")
    try:
        real_time_scheduling(name)
    except ValueError as exc:
        print(f"[{name}] error: {exc}", file=sys.stderr, flush=True)
        return 2
    transport_profile()
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: BLE001 - rcl's own error type is not exported
        print(f"[{name}] error: bad ROS arguments: {exc}", file=sys.stderr, flush=True)
        return 2
    stop = {"signal": None}

    def on_signal(signum, _frame):
        stop["signal"] = signum

    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # SIGHUP: a lost terminal
        signal.signal(sig, on_signal)
    # SIGUSR1: every thread's Python stack to stderr (the node's log), the node going on;
    # run_case.sh sends it to every node still running when a run exceeds its time limit
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    die_with_parent()
    node, executor, status = None, None, 0
    try:
        node = factory()
        executor = make_executor()
        executor.add_node(node)
        # the watchdog runs on a steady-clock timer, which also wakes the executor so that a
        # signal is seen when no message comes (the EventsExecutor's spin_once has no timeout)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        node.create_timer(node.spin_timeout, node.guarded(node.watchdog), clock=steady)
        node.create_timer(node.diagnostics_period, node.guarded(node.heartbeat), clock=steady)
        arm_hang_guard(HANG_LIMIT)
        # what start-up made (imports, rclpy, the kernels: about 120,000 objects) lives as long
        # as the process: out of the collector's way, so that a full collection during the run
        # walks only what the run allocates (measured: the lock-step nodes allocate little
        # cyclic garbage, a handful of young collections per 5,000 samples; a paced run must
        # not meet a full one over everything). Frozen as they are, not collected first: a
        # gc.collect() here left the node's parameter services unanswered in 2 of 8 runs of
        # test_nodes' parameter test (rclpy objects in use but reachable only through a cycle)
        gc.freeze()
        node.progress()
        node.start()
        node.check_peers()
        while node.status is None and stop["signal"] is None:
            executor.spin_once(timeout_sec=node.spin_timeout)
        if node.status is not None:
            status = node.status
            if node.why:
                log = node.get_logger().error if status else node.get_logger().info
                log(node.why)
        else:
            node.reason = f"stopped by signal {signal.Signals(stop['signal']).name}"
            node.get_logger().info(node.reason)
            node.on_stop()
        # the final state first (the recorder waits for it), then every output acknowledged
        node.publish_diagnostics()
        # at the end of a run, as long as a lagging recorder may take to catch up (its own
        # give-up: idle_timeout); after a failure or a signal, briefly
        wait = float(getattr(node.p, "command_timeout", 5.0)) + 5.0 \
            if node.status == 0 else 1.0
        # the way out has its own bound: a node that hangs there (a CI run once waited 120 s
        # for a node stopped by SIGTERM after another's safety stop) writes its stacks to its
        # log and exits 1 after the flush's wait and EXIT_GRACE, not after HANG_LIMIT
        arm_hang_guard(wait + EXIT_GRACE)
        if not node.flush(node.outputs() + [node._diag_pub], timeout=wait) and node.outputs() \
                and node.status == 0:
            node.get_logger().warning(f"exiting with messages not acknowledged by every "
                                      f"subscriber after {wait:.0f} s")
    except NodeExit as exc:
        status = exc.status
        if node is not None and not getattr(exc, "logged", False):
            node.status, node.why = status, str(exc)
            node.get_logger().error(str(exc))  # console and /rosout
            try:
                node.publish_diagnostics()  # the final state, level error
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
        elif node is None and not getattr(exc, "logged", False):
            print(f"[{name}] error: {exc}", file=sys.stderr, flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        status = 0
    finally:
        # the way out is bounded: a shutdown that hangs must not leave the process behind
        # (seen: in rcl/Fast DDS after a node stopped at start-up; in rclpy's destroy_node,
        # in C with the GIL held, after a complete run)
        way_out = WayOut(name, status)
        if executor is not None:
            # rclpy's order (its examples): the executor shut down while the context lives.
            # Left to Python's teardown after rclpy.shutdown, the EventsExecutor was seen once
            # to hang in an event handler's __exit__ as it was destroyed (session 5)
            try:
                executor.shutdown(timeout_sec=EXIT_GRACE / 2)
            except Exception:  # noqa: BLE001 - best effort on the way out
                pass
            # and destroyed now, while the node and the context live (the last reference:
            # the node and the context hold it weakly), not when run() returns after
            # rclpy.shutdown, where session 5's hang was
            executor = None
        if node is not None:
            try:
                node.on_exit()
                way_out.closed(status)
            finally:
                node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
        way_out.python_teardown()
    return status


#: wall seconds the executor may go without running the node's 1 Hz heartbeat before the
#: process is taken as hung (seen once in CI: a run whose nodes never ended): every thread's
#: Python stack goes to the log, and the process exits with status 1. A C-level watchdog
#: thread (faulthandler), so it fires even when the executor is stuck in C without the GIL;
#: a node stopped (SIGSTOP) for longer than this exits as hung when it resumes.
HANG_LIMIT = 120.0


def arm_hang_guard(seconds: float) -> None:
    """(Re)start the hang guard: exit 1, with the stacks logged, unless re-armed in time."""
    faulthandler.dump_traceback_later(seconds, exit=True)


#: wall seconds the node's way out (closing its files, destroying the node, rcl shutdown)
#: may take before the process exits anyway
EXIT_GRACE = 20.0


class WayOut:
    """The bound on a node's way out (executor, files, node and rcl teardown, Python's own):
    EXIT_GRACE seconds from its start, then every thread's stack to the log and the process
    ends. A hang there after the node closed its files (on_exit) loses nothing: all was
    published, acknowledged (or said not to be) and written, so the process ends with the
    run's status; before that, with the run's status or 1. The end comes from a C thread
    (_exit.ExitLater): the hang was caught in C with the GIL held, where no Python timer runs
    and faulthandler's exit is always status 1. Without compiled code (NUMBA_DISABLE_JIT) a
    Python timer and faulthandler's exit do it, as they did before."""

    def __init__(self, name: str, status: int):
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
        """rcl is shut down; what is left is Python's teardown (session 5 saw a process hang
        there, in an event handler's __exit__ after a complete run), still bounded."""
        if self.timer is not None:
            self.timer.cancel()
            arm_hang_guard(EXIT_GRACE)


def _hung_exit(name: str, status: int) -> None:
    import os
    print(f"[{name}] error: shutdown did not finish within {EXIT_GRACE:.0f} s; exiting "
          f"with status {status or 1}", file=sys.stderr, flush=True)
    os._exit(status or 1)
