"""viewer: the graph live in Foxglove, over the Foxglove WebSocket protocol (foxglove-sdk).

Every row of the topic table is a channel of its server, named as this node resolves it
(namespace, remaps), with the row's ros2msg schema (rosbags' Jazzy type store, as the bag
has it) and the CDR bytes the nodes send, logged at the message's stamp (the sample's time,
as the recorder writes it: a layout opens on a live run as on its bag). /tf, /tf_static and
the task-space topics are derived from /joint_states and the ground truth as the recorder
derives them (frictionga_ros/derived.py), once the plant's and the controller's parameter
sets came.
The server's time (the protocol's "time" capability) follows the newest stamp. The
protocol has no latching: the latched rows' messages and /tf_static are kept and sent again
when a client subscribes to their channel (every client subscribed to it gets them again).

A subscriber nobody waits for: its subscriptions are BEST_EFFORT (a reliable publisher never
waits for a best-effort subscriber's acknowledgement; the latched rows are RELIABLE
TRANSIENT_LOCAL, so that the URDF and parameters of a run already going still come), it
announces no readiness, and it publishes nothing (no parameters, no /diagnostics, no
/rosout): a run with the viewer is the run without it. It subscribes the streams only while
a client is connected (with none, the graph sends it nothing but the latched rows) and runs
at the lowest CPU priority. A client that reads slower than the run loses its own oldest
messages (``client_backlog`` per client, foxglove-sdk's message_backlog_size); the bag keeps
everything.

    viewer --ros-args -p port:=8765

then, in Foxglove: Open connection -> Foxglove WebSocket -> ws://127.0.0.1:8765. The viewer
runs until stopped (SIGINT, SIGTERM); ``frictionga run --live`` and ``frictionga play``
start and stop it with the graph or the player.
"""
from __future__ import annotations

import json
import os
import struct
import sys

from .. import bagfile, cdr, topics
from ..core.extras import MissingExtra, need
from ..derived import Derived, robot_of
from . import base
from . import messages as msg
from .runtime import run


def schema(row: topics.Topic):
    """The row's ros2msg schema: its definition with those it uses (as MCAP's ros2msg)."""
    text, _ = bagfile.definitions()[row.type]
    return need("live").Schema(name=row.type, encoding="ros2msg", data=text.encode())


class Listener:
    """foxglove-sdk's server listener (called from the server's threads): the channels each
    client is subscribed to; a client's first subscription is logged (the launcher waits for
    that line with --live-wait)."""

    def __init__(self, node: "ViewerNode"):
        self.node = node
        self.clients: dict[int, int] = {}  # client id -> channels it is subscribed to

    def on_subscribe(self, client, channel) -> None:
        self.node.resend.add(channel.topic)  # the latched rows again, from the node's thread
        if client.id not in self.clients:
            self.node.get_logger().info(f"client {client.id} connected (subscribed to "
                                        f"{channel.topic})")
        self.clients[client.id] = self.clients.get(client.id, 0) + 1

    def on_unsubscribe(self, client, channel) -> None:
        left = self.clients.get(client.id, 0) - 1
        if left > 0:
            self.clients[client.id] = left
        elif self.clients.pop(client.id, None) is not None:
            self.node.get_logger().info(f"client {client.id} left")


class ViewerNode(base.GraphNode):
    node_name = "viewer"
    publishes_parameters = False
    publishes_diagnostics = False
    #: the viewer has no timeouts: a pause of its own (a core the graph starves it of) is
    #: not worth a warning
    PAUSE = float("inf")

    def __init__(self):
        super().__init__()
        self.now_ns = 0  # the newest stamp: the log time of unstamped rows, the server's time
        self.sent_time = -1
        self.node_params: dict[str, dict] = {}  # "plant", "controller" -> its parameter set
        self.derived: Derived | None = None
        # the latched rows' messages (and /tf_static), sent again to a client that subscribes
        # later: the protocol has no latching, and a late 3D panel needs the URDF and frames
        self.kept: dict[str, dict[bytes, int]] = {t.name: {} for t in topics.TABLE
                                                  if t.qos == "latched"}
        self.resend: set[str] = set()  # channel topics a client subscribed to since last tick
        foxglove = need("live")
        self.channels = {row.name: foxglove.Channel(self.topic_name(row), schema=schema(row),
                                                    message_encoding="cdr")
                         for row in topics.TABLE}
        self.row_of = {ch.topic(): name for name, ch in self.channels.items()}
        self.listener = Listener(self)
        host, port = self.parameters.host, self.parameters.port
        try:
            self.server = foxglove.start_server(
                name=f"frictionga_ros {self.fqn}", host=host, port=port,
                capabilities=[foxglove.websocket.Capability.Time],
                message_backlog_size=self.parameters.client_backlog,
                server_listener=self.listener)
        except RuntimeError as exc:  # foxglove-sdk's FoxgloveError
            why = str(exc).removeprefix("FoxgloveError: ")
            raise base.NodeExit.logged_by(
                self.get_logger(), 2, f"parameter 'port' = {port}: cannot serve on "
                f"{host}:{port}: {why} (another port: -p port:=N; 0 for a free one)") from None
        self.latched = [self.subscribe(row) for row in topics.TABLE
                        if row.source == "topic" and row.qos == "latched"]
        self.subs: list = []  # the other rows', while a client is connected
        self.get_logger().info(f"serving ws://{host}:{self.server.port} ({len(self.channels)}"
                               f" channels; Foxglove: Open connection -> Foxglove WebSocket)")

    def start(self) -> None:
        self.handshake.peers = []  # nobody to wait for

    def subscribe(self, row: topics.Topic):
        return self.create_subscription(
            msg.type_of(row), row.name, self.guarded(lambda data: self.on_message(row, data)),
            msg.LATCHED_QOS if row.qos == "latched" else msg.VIEW_QOS, raw=True)

    def follow_clients(self) -> None:
        """Subscribe the streams, the diagnostics and the log while a client is connected,
        and nothing but the latched rows while none is: with no client the graph sends the
        viewer nothing (each subscriber of a stream costs its publisher a send per message)."""
        if self.listener.clients and not self.subs:
            self.subs = [self.subscribe(row) for row in topics.TABLE
                         if row.source == "topic" and row.qos != "latched"]
        elif not self.listener.clients and self.subs:
            for sub in self.subs:
                self.destroy_subscription(sub)
            self.subs = []

    def on_message(self, row: topics.Topic, data: bytes) -> None:
        if row.stamped:
            try:
                ns = cdr.stamp_ns(data)
            except (struct.error, IndexError):
                return  # not a message of the row's type: not shown
            self.now_ns = max(self.now_ns, ns)
        else:
            ns = self.now_ns
        self.log(row, ns, bytes(data))
        if row is topics.PARAMETERS:
            self.on_parameters(data)
        elif self.derived is not None:
            self.derived.recorded(row, ns, data)

    def log(self, row: topics.Topic, ns: int, data: bytes) -> None:
        """To the row's channel at log time ``ns``; a latched row's message is kept."""
        self.channels[row.name].log(data, log_time=ns)
        kept = self.kept.get(row.name)
        if kept is not None and len(kept) < 64:  # one a node, a few nodes
            kept.setdefault(data, ns)

    def on_parameters(self, data: bytes) -> None:
        """Keep the plant's and the controller's parameter sets (the run's geometry and task,
        and dt), as the graph's nodes or a player of their bag publish them."""
        try:
            m = json.loads(cdr.string_data(bytes(data)))
            node, values = str(m["node"]).rsplit("/", 1)[-1], dict(m["params"])
        except (cdr.CdrError, ValueError, KeyError, TypeError):  # not a set: not used
            return
        if node in ("plant", "controller") and node not in self.node_params:
            self.node_params[node] = values
            if self.derived is None and "dt" in values:
                self.derived = Derived(float(values["dt"]))

    def robot(self):
        return robot_of(self.node_params.get("controller", {}), self.node_params.get("plant", {}))

    def tick(self) -> None:
        """Every spin_timeout: the subscriptions the clients need, the derived topics of what
        came since, the server's time."""
        self.follow_clients()
        while self.resend:
            name = self.row_of.get(self.resend.pop())
            for data, ns in list(self.kept.get(name, {}).items()):
                self.channels[name].log(data, log_time=ns)
        if self.derived:
            for row, ns, data in self.derived.take(self.robot()):
                self.log(row, ns, data)
        if self.now_ns != self.sent_time:
            self.server.broadcast_time(self.now_ns)
            self.sent_time = self.now_ns

    def on_exit(self) -> None:
        self.server.stop()


#: the viewer's CPU priority (Linux nice): the lowest, so that where the cores are short it
#: is the viewer that waits, not the graph
NICE = 19


def main(argv=None) -> None:
    try:
        need("live")
    except MissingExtra as exc:
        print(f"viewer: error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    os.nice(NICE - os.nice(0))  # every thread started from here on (DDS, the server) too
    raise SystemExit(run(ViewerNode, argv))
