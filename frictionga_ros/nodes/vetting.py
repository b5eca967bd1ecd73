"""What the recorder believes: a message is recorded as the run's only when it is the graph's
own. A lock-step stream's messages wait (``pending``) until discovery identifies their
publisher's node; the rows several nodes publish (parameters, diagnostics, the robot
description) are taken only while every publisher of the row is a node of the graph (rclpy's
messages do not say which publisher sent them); what is not the graph's is dropped and
counted. An object of the recorder (``recorder.vetting``)."""
from __future__ import annotations

import json
import time

from rclpy.serialization import deserialize_message

from .. import topics
from ..liveness import NodeExit
from . import messages as msg
from . import status


class Vetting:
    """What the recorder takes as the run's: an object of the recorder (``recorder.vetting``),
    with its own state (the pending messages, the dropped counts, each vetted row's
    publishers, the graph's nodes' parameter sets) and, of the recorder, only NODE_USES."""

    #: what it uses of the recorder: the rows' resolved names, its parameters, name and
    #: logger, the guard (graph_nodes, owners, publishers_of, intruded), ``on_message`` (a
    #: message handed back: the row, its bytes, when it came first); and, through
    #: status.reject, its count of rejected messages
    NODE_USES = ("names", "parameters", "fqn", "guard", "get_logger", "on_message",
                 "get_namespace")

    def __init__(self, node) -> None:
        """What is recorded comes from the graph's own nodes only: messages whose publisher
        is not identified yet wait in ``pending``; those of other nodes are dropped and
        counted; ``sources`` follows each vetted row's publishers."""
        self.node = node
        self.pending: dict[str, list[tuple[topics.Topic, bytes, float]]] = {}  # row -> in order
        self.dropped: dict[str, int] = {}  # row -> messages not recorded: not the graph's
        self.sources = {t.name: {"gids": set(), "graph": set(), "foreign": set(), "total": 0}
                        for t in self.VETTED}
        self.node_params: dict[str, dict] = {}  # fully qualified node name -> its parameters
        ns = node.get_namespace().strip("/")
        self.log_prefix = ns.replace("/", ".") + "." if ns else ""  # loggers of its namespace

    #: rows of several publishers or of one that is not a lock-step stream, each message
    #: taken only while every publisher of the row is one of the graph's nodes
    VETTED = (topics.PARAMETERS, topics.COUNTS, topics.DIAGNOSTICS, topics.ROBOT_DESCRIPTION)

    def keep_pending(self, row: topics.Topic, data: bytes, since: float | None) -> None:
        """Keep a message until discovery identifies its publisher's node (``tick`` hands it
        back), at most ``command_timeout`` wall seconds (a peer's longest silence); then it is
        dropped as not the graph's."""
        since = time.monotonic() if since is None else since
        pending = self.pending.setdefault(row.name, [])
        if time.monotonic() - since > self.node.parameters.command_timeout or \
                len(pending) >= 4 * msg.DEPTH:
            return self.drop(row, "its publisher's node was never identified")
        pending.append((row, bytes(data), since))

    def source_of(self, row: topics.Topic) -> str:
        """'' when every publisher of ``row`` is a node of the graph (the robot description:
        the plant), 'unidentified' while one is not identified yet, else what is wrong."""
        src = self.sources[row.name]
        infos = self.node.guard.publishers_of(row)
        src["gids"] |= set(infos)
        allowed = self.node.guard.owners(row)
        foreign = {n for n in infos.values() if n and n not in allowed}
        src["foreign"] |= foreign
        # kept once identified: the node of a publisher that is ending turns unknown again
        src["graph"] |= {g for g, n in infos.items() if n in allowed}
        if foreign:
            if row is topics.PARAMETERS:  # the run's truth could be forged: stop
                self.node.guard.intruded = True
                raise NodeExit.logged_by(
                    self.node.get_logger(), 4, f"a node that is not the graph's publishes on "
                    f"{self.node.names[row.name]} (node {', '.join(sorted(foreign))}): the run's "
                    f"parameters cannot be told from forged ones; stopping (give each graph its "
                    f"own ROS_DOMAIN_ID)")
            return f"published by {', '.join(sorted(foreign))}, not a node of the graph"
        if any(not n and g not in src["graph"] for g, n in infos.items()):
            return "unidentified"
        if src["total"] > len(src["gids"]):
            return "a publisher came and went before its node was identified"
        return ""

    def on_publishers(self, topic: topics.Topic, info) -> None:
        """Every publisher that ever matched a vetted row is counted (rclpy's cumulative
        ``total_count``): one that came and went before it was seen leaves the row suspect."""
        if topic.name in self.sources:
            src = self.sources[topic.name]
            src["total"] = max(src["total"], int(info.total_count))
            src["gids"] |= set(self.node.guard.publishers_of(topic))

    def drop(self, row: topics.Topic, why: str) -> None:
        """A message that is not the graph's: not recorded, counted (a deviation), said."""
        self.dropped[row.name] = self.dropped.get(row.name, 0) + 1
        status.reject(self.node, row, f"not recorded, {why}")

    def release_pending(self, row: str | None = None) -> None:
        """Hand back what waits in ``pending``, of one row or of all, in order."""
        for name in [row] if row is not None else list(self.pending):
            for row_, data, since in self.pending.pop(name, []):
                self.node.on_message(row_, data, since)

    def ours(self, data: bytes) -> bool:
        """A /rosout line of a node in the recorder's namespace."""
        try:
            name = deserialize_message(data, msg.Log).name
        except Exception:  # noqa: BLE001 - a line that cannot be read is not recorded
            return False
        return name.startswith(self.log_prefix) and "." not in name[len(self.log_prefix):]

    def parameters_of(self, data: bytes) -> bool:
        """Keep a node's parameter set (the JSON of a parameters message) if it is one of the
        graph's nodes' and the first that node sent (a node publishes its set once; the same
        set again is a restarted node); whether it is recorded. Two different sets for one
        node stop the run: one of them is not that node's."""
        try:
            m = json.loads(deserialize_message(data, msg.String).data)
            node, values = str(m["node"]), dict(m["params"])
        except (ValueError, KeyError, TypeError) as exc:
            self.drop(topics.PARAMETERS, f"a parameters message that is not one: {exc}")
            return False
        if node not in self.node.guard.graph_nodes():
            self.drop(topics.PARAMETERS, f"a parameter set for {node}, not a node of the graph")
            return False
        if node == self.node.fqn and values != self.node.parameters.as_dict():
            return False  # the recorder's own set is its own (a played bag has its recorder's)
        if node in self.node_params:
            if self.node_params[node] != values:
                self.node.guard.intruded = True
                raise NodeExit.logged_by(
                    self.node.get_logger(), 4, f"two different parameter sets for {node} on "
                    f"{self.node.names[topics.PARAMETERS.name]}: one of them is not that node's; "
                    f"stopping")
            return False
        self.node_params[node] = values
        return True
