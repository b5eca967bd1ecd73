"""A node of the graph: the parts every node shares, each with one home.

- :mod:`.status`: the parameters of the one table (declared, validated, published), the
  node's /diagnostics, the messages it rejects (logged at most once a second), and its final
  counts (``self.final_counts``, an object of the node's);
- :mod:`.handshake`: start-up, once the node's peers have matched, and the peers' names
  (``self.handshake``);
- :mod:`.guard`: one publisher per lock-step stream, and it is the graph's (``self.guard``);
- :mod:`..liveness`: what silence means and what follows (``self.liveness``; the watchdog
  tick in runtime.py asks it);
- here: publishers and subscriptions of the topic table's rows, callbacks that turn an
  exception into the node's finish, and the hooks a node overrides;
- :mod:`.runtime`: the process around the node (spin, the watchdog tick and heartbeat,
  signals, flush, a bounded way out).

Each object names what it uses of its node (NODE_USES; test_layers checks). Topic names are
relative: a node started with ``-r __ns:=/arm`` publishes and subscribes under /arm, remaps
apply, and the ready handshake names nodes fully qualified."""
from __future__ import annotations

import time
import traceback

from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node

from .. import topics
from ..liveness import Liveness, NodeExit, Silence
from . import messages as msg
from . import status
from .guard import PublisherGuard
from .handshake import Handshake
from .status import Counts

#: the clock of throttled log lines (steady: wall time that does not jump)
LOG_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)


class GraphNode(Node):
    """A node of the graph: its parameters in ``self.parameters``, its objects (``handshake``,
    ``final_counts``, ``guard``, ``liveness``). Subclasses set ``node_name`` and override the
    hooks (``start``, ``on_peers``, ``tick``, ``silences``, ``on_resumed``, ``on_stop``,
    ``on_exit``, ``current_sample``, ``diagnostic_status``)."""

    node_name = "node"
    #: longest wait of the executor between ticks, s
    spin_timeout = 0.05
    #: the loop goes on without this node (the recorder; the learner, the controller running
    #: degraded): its streams' histories are messages.CATCH_UP_DEPTH deep
    catches_up = False
    #: state the counts at the end of the run (the lock-step nodes: plant, controller, learner)
    states_counts = False
    #: publish the parameters (every node of the run; not the player)
    publishes_parameters = True
    #: publish /diagnostics and log to /rosout (every node of the graph; not the viewer,
    #: which a run must not see)
    publishes_diagnostics = True
    #: /diagnostics, about once a second of wall time (a steady timer started by run())
    diagnostics_period = 1.0
    #: the publishers whose last messages must reach their subscribers before the node exits
    #: (run() waits for their acknowledgements, after the final diagnostics and counts); a
    #: node sets its own once it has made them
    outputs: tuple | list = ()

    def __init__(self):
        # use_sim_time is the user's (rclpy's own parameter): no node reads its clock (stamps
        # are sample indexes, timeouts are wall-clock), so by default none subscribes /clock
        super().__init__(self.node_name, enable_rosout=self.publishes_diagnostics)
        self.fqn = self.get_fully_qualified_name()
        self.handshake = Handshake(self)  # what it waits for before it starts
        self.final_counts = Counts(self)  # its streams counted, stated at the end of the run
        self.parameters = status.declare_parameters(self)
        self.dt = getattr(self.parameters, "dt", None)
        self.samples = self.parameters.samples if self.dt else 0
        self.status: int | None = None  # set when the node has finished
        self.why = ""  # the line logged when it finishes
        self.reason = ""  # why the node stopped, when it failed
        self.rejected = 0
        # the keyword arguments of a log call that logs at most once a second of LOG_CLOCK
        # from that line (rclpy's throttle filter, keyed by the calling line), for lines that
        # could come at the sample rate (a test gives its own clock)
        self.once_a_second = {"throttle_duration_sec": 1.0, "throttle_time_source_type": LOG_CLOCK}
        self.liveness = Liveness()
        self.guard = PublisherGuard(self)
        self.diagnostics_publisher = self.publisher(topics.DIAGNOSTICS) \
            if self.publishes_diagnostics else None
        self.final_counts.open()
        self.parameters_publisher = self.publisher(topics.PARAMETERS) \
            if self.publishes_parameters else None
        if self.parameters_publisher:
            self.parameters_publisher.publish(status.parameters_message(self))

    def topic_name(self, topic: topics.Topic) -> str:
        """The row's name as this node resolves it (namespace, remaps)."""
        return self.resolve_topic_name(topic.name)

    def publisher(self, topic: topics.Topic):
        """A publisher of a row of the topic table, with its type and QoS; each match with a
        subscriber re-checks the node's peers; the node's own streams counted (Counts)."""
        return self.final_counts.counted(self.create_publisher(
            msg.type_of(topic), topic.name, msg.qos(topic),
            event_callbacks=PublisherEventCallbacks(matched=self.handshake.on_matched)), topic)

    def subscription(self, topic: topics.Topic, callback, raw: bool = False,
                     on_publishers=None):
        """A subscription to a row of the topic table, with its type and QoS; each match with
        a publisher re-checks the node's peers, and for a lock-step stream its publisher
        (the guard), whose messages are taken only while it is not withheld. For any other
        row, ``on_publishers(topic, info)`` hears each publisher that matched or left
        (``info``: rclpy's matched status, with the cumulative ``total_count``)."""
        holder = {}
        single = topic.per_sample

        def matched(info=None):
            if single:
                self.guarded(self.guard.check)(topic, holder["sub"])
            elif info is not None and on_publishers is not None:
                self.guarded(on_publishers)(topic, info)
            self.handshake.on_matched()

        if single:
            last, name, inner = self.guard.last_message, topic.name, callback
            withheld = self.guard.withheld

            def callback(m):
                if name in withheld:
                    return status.reject(self, topic, "from a new publisher whose node is "
                                                      "not identified yet")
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
                    if exc.logged:
                        self.why = ""  # logged already
            except Exception as exc:  # noqa: BLE001 - a bug: fail the node, say where
                if self.status is None:
                    self.get_logger().error("internal error:\n" + traceback.format_exc())
                    self.status, self.why = 1, f"internal error: {type(exc).__name__}: {exc}"
        return call

    def finish(self, status: int = 0, why: str = "") -> None:
        if self.status is None:
            self.status, self.why, self.reason = status, why, why

    def current_sample(self) -> int:
        """The sample the node is at (stamps its diagnostics)."""
        return 0

    def diagnostic_status(self) -> tuple[str, str, dict]:
        """(level 'ok'|'warn'|'error', message, key values) of the node now, for its
        /diagnostics and its final counts; subclasses add to the dictionary of the base."""
        state = ("finished" if self.status is not None else
                 "running" if self.handshake.started else "waiting for its peers")
        values = {"state": state, "sample": self.current_sample(),
                  "rejected_messages": self.rejected, "pauses": self.liveness.pauses,
                  "replaced_publishers": sum(len(d) for d in self.guard.departed.values())}
        if not self.handshake.started and self.handshake.peers is not None and \
                self.status is None:
            values["waiting_for"] = self.handshake.missing()
        level = "warn" if self.rejected else "ok"
        if self.status:
            level = "error"
        return level, (self.why or state), values

    def silences(self) -> list[Silence]:
        """What the started node waits for now, in the order they are judged (liveness.py)."""
        return []

    def on_resumed(self, gap: float) -> None:
        """The node ran again after ``gap`` s without running (its waits start again)."""

    def tick(self) -> None:
        """The started node's periodic work, at every watchdog tick."""

    def start(self) -> None:
        """Called once the node is in its executor: set ``handshake.peers`` (then checked at
        once and at every match)."""

    def on_peers(self) -> None:
        """Everything in ``handshake.peers`` holds: start the lock-step."""

    def on_stop(self) -> None:
        """A signal stopped the node mid-run."""

    def on_exit(self) -> None:
        """Last call before the node is destroyed, however it ends (close files here)."""
