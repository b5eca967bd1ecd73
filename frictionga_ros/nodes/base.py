"""A node of the graph: the parts every node shares, put together.

- :mod:`.status`: the parameters of the one table (declared, validated, published) and the
  node's /diagnostics;
- :mod:`.handshake`: start-up, once the node's peers have matched;
- :mod:`.guard`: one publisher per lock-step stream, and it is the graph's (``self.guard``,
  an object of the node's);
- :mod:`.liveness`: what silence means and what follows (the node's watchdog asks it);
- here: publishers and subscriptions of the topic table's rows, callbacks that turn an
  exception into the node's finish, the watchdog tick, rejected messages logged at most
  once a second (rclpy's throttled logging);
- :mod:`.runtime`: the process around the node (spin, signals, flush, a bounded way out).

Topic names are relative: a node started with ``-r __ns:=/arm`` publishes and subscribes
under /arm, remaps apply, and the ready handshake names nodes fully qualified."""
from __future__ import annotations

import time
import traceback

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

from .. import topics
from ..liveness import Liveness, Silence
from . import messages as msg
from .guard import PublisherGuard
from .handshake import Handshake
from .runtime import NodeExit, guard_the_run
from .status import Counts, Diagnostics, Parameters

#: the clock of throttled log lines (steady: wall time that does not jump)
LOG_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)


class GraphNode(Parameters, Diagnostics, Handshake, Node):
    """A node of the graph: its parameters in ``self.parameters``, its diagnostics, the
    handshake, the single-publisher guard (``self.guard``), the watchdog tick and its
    liveness (``self.liveness``). Subclasses set ``node_name`` and override the hooks (``start``,
    ``on_peers``, ``tick``, ``silences``, ``on_resumed``, ``outputs``, ``on_stop``,
    ``on_exit``)."""

    node_name = "node"
    #: longest wait of the executor between ticks, s
    spin_timeout = 0.05
    #: the loop goes on without this node (the recorder; the learner, the controller running
    #: degraded): its streams' histories are messages.CATCH_UP_DEPTH deep
    catches_up = False
    #: state the counts at the end of the run (the lock-step nodes: plant, controller, learner)
    states_counts = False

    def __init__(self):
        # use_sim_time is the user's (rclpy's own parameter): no node reads its clock (stamps
        # are sample indexes, timeouts are wall-clock), so by default none subscribes /clock
        super().__init__(self.node_name, enable_rosout=self.publishes_diagnostics)
        self.fqn = self.get_fully_qualified_name()
        self.final_counts = Counts(self)  # its streams counted, stated at the end of the run
        self.parameters = self.declare_rows()
        self.dt = getattr(self.parameters, "dt", None)
        self.samples = self.parameters.samples if self.dt else 0
        self.status: int | None = None  # set when the node has finished
        self.why = ""  # the line logged when it finishes
        self.reason = ""  # why the node stopped, when it failed
        self.rejected = 0
        self.log_clock = LOG_CLOCK  # of the throttled lines (a test gives its own)
        self.liveness = Liveness()
        self.guard = PublisherGuard(self)
        self.diagnostics_publisher = self.publisher(topics.DIAGNOSTICS) \
            if self.publishes_diagnostics else None
        self.final_counts.open()
        self.publish_parameters()

    def fatal(self, status: int, why: str) -> NodeExit:
        """A NodeExit whose reason is already logged through the node's logger (console and
        /rosout); raise what it returns."""
        self.get_logger().error(why)
        exc = NodeExit(status, why)
        exc.logged = True
        return exc

    @property
    def once_a_second(self) -> dict:
        """The keyword arguments of a log call that logs at most once a second of
        ``log_clock`` from that line (rclpy's throttle filter, keyed by the calling line), for
        lines that could come at the sample rate."""
        return {"throttle_duration_sec": 1.0, "throttle_time_source_type": self.log_clock}

    def topic_name(self, topic: topics.Topic) -> str:
        """The row's name as this node resolves it (namespace, remaps)."""
        return self.resolve_topic_name(topic.name)

    def publisher(self, topic: topics.Topic):
        """A publisher of a row of the topic table, with its type and QoS; each match with a
        subscriber re-checks the node's peers; the node's own streams counted (Counts)."""
        return self.final_counts.counted(self.create_publisher(
            msg.type_of(topic), topic.name, msg.qos(topic),
            event_callbacks=PublisherEventCallbacks(matched=self._on_matched)), topic)

    def subscription(self, topic: topics.Topic, callback, raw: bool = False):
        """A subscription to a row of the topic table, with its type and QoS; each match with
        a publisher re-checks the node's peers, and for a lock-step stream its publisher
        (the guard), whose messages are taken only while it is not withheld."""
        holder = {}
        single = topic.per_sample

        def matched(info=None):
            if single:
                self.guarded(self.guard.check)(topic, holder["sub"])
            elif info is not None:
                self.guarded(self.on_publishers)(topic, info)
            self._on_matched()

        if single:
            last, name, inner = self.guard.last_message, topic.name, callback
            withheld = self.guard.withheld

            def callback(m):
                if name in withheld:
                    return self.reject(topic, "from a new publisher whose node is not "
                                              "identified yet")
                last[name] = time.monotonic()
                inner(m)
        # the row's QoS, with the catch-up history (messages.CATCH_UP_DEPTH) for the streams
        # of a node the loop goes on without
        qos = msg.CATCH_UP_QOS if self.catches_up and topic.qos == "stream" else msg.qos(topic)
        holder["sub"] = self.create_subscription(
            msg.type_of(topic), topic.name, self.guarded(callback), qos, raw=raw,
            event_callbacks=SubscriptionEventCallbacks(matched=matched))
        return holder["sub"]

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
                if self.status is None:
                    self.get_logger().error("internal error:\n" + traceback.format_exc())
                    self.status, self.why = 1, f"internal error: {type(exc).__name__}: {exc}"
        return call

    def reject(self, topic: topics.Topic, reason: str) -> None:
        self.rejected += 1
        self.get_logger().warning(f"rejected a message on {self.topic_name(topic)}: {reason} "
                                  f"({self.rejected} rejected so far)", **self.once_a_second)

    def finish(self, status: int = 0, why: str = "") -> None:
        if self.status is None:
            self.status, self.why, self.reason = status, why, why

    def progress(self) -> None:
        """The node's peers answered: its waits start again."""
        self.liveness.progress()

    def stop(self, status: int, why: str):
        """A Silence's consequence: the node stops with ``status`` and ``why``."""
        def stop():
            raise NodeExit(status, why)
        return stop

    def heartbeat(self) -> None:
        """The 1 Hz steady timer: diagnostics, and the process watchdog's bound moved on
        (the executor runs)."""
        guard_the_run()
        self.publish_diagnostics()

    def watchdog(self) -> None:
        """The steady-clock timer's callback: the node's own pause, the guard's suspects,
        start-up, the node's periodic work (``tick``), then whichever of its waits has run
        out (``silences``; liveness.py has the policy)."""
        gap = self.liveness.tick()
        if self.status is not None:
            return
        if gap:
            self.get_logger().warning(f"this node did not run for {gap:.1f} s (paused or "
                                      f"starved); its timeouts start again")
            self.on_resumed(gap)
        self.guard.watch_suspects()
        if not self.started:
            self.check_peers()  # what discovery identified since the last event
        if not self.started:
            if self.peers is not None:
                limit = self.parameters.startup_timeout

                def gave_up():  # what is missing when the limit has passed
                    raise NodeExit(1, f"gave up after {limit:.0f} s waiting for "
                                      + self.missing_peers())
                self.liveness.expire([Silence(limit, gave_up)])
            return
        self.tick()
        if self.status is None:
            self.liveness.expire(self.silences())

    def silences(self) -> list[Silence]:
        """What the started node waits for now, in the order they are judged (liveness.py)."""
        return []

    def on_publishers(self, topic: topics.Topic, info) -> None:
        """A publisher of a row that is not a lock-step stream matched or left (``info``:
        rclpy's matched status, with the cumulative ``total_count``)."""

    def on_resumed(self, gap: float) -> None:
        """The node ran again after ``gap`` s without running (its waits start again)."""

    def on_ahead(self, k: int) -> None:
        """An input of sample k arrived while sample next_k < k is not done; by default the
        node waits for next_k's other inputs (the lock-step)."""

    def tick(self) -> None:
        """The started node's periodic work, at every watchdog tick."""

    def start(self) -> None:
        """Called once the node is in its executor: set ``peers`` (then checked at once and
        at every match)."""

    def on_stop(self) -> None:
        """A signal stopped the node mid-run."""

    def on_exit(self) -> None:
        """Last call before the node is destroyed, however it ends (close files here)."""

    def outputs(self) -> list:
        """The publishers whose last messages must reach their subscribers before the node
        exits (run() waits for their acknowledgements, after the final diagnostics and counts)."""
        return []
