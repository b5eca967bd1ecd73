"""One publisher per lock-step stream, and it is the graph's: the node the topic table names
(``topic.publisher`` in this node's namespace), or, in a run that plays a bag (no plant in the
graph), the player there, which stands in for the nodes whose bag it plays. A publisher of
any other node (a foreign node there before the graph or after it, a second graph in this ROS
domain and namespace), or a second one, stops
the node before any of its messages is taken (its matched event comes first), unless the
stream had begun and then been silent for liveness.PAUSE seconds and the new publisher is the
graph's node of that name: then the old one is lost (a killed node's endpoint lingers until
its lease ends) and the new one replaces it.

Publishers are told apart by their endpoint GIDs and named by discovery (rclpy's messages do
not say which publisher sent them); one whose node is not identified yet is watched
(``suspects``, re-checked at every watchdog tick) until it is.

The guard is an object of its node (``node.guard``): it keeps its own state and uses of its
node only what :class:`PublisherGuard` names."""
from __future__ import annotations

import time

from .. import topics
from ..liveness import PAUSE, NodeExit
from .handshake import qualified

#: the graph's nodes, and the player (a played bag), by their names in a namespace
GRAPH_NODES = ("plant", "controller", "learner", "recorder", "player")
#: the advice every refusal ends with
ADVICE = "give each graph its own ROS_DOMAIN_ID or --namespace"


class PublisherGuard:
    """The single-publisher guard of ``node`` (a GraphNode), which uses of the node only
    :data:`NODE_USES` (test_layers checks)."""

    #: what the guard uses of its node: its names, ``wait_for``, the resolved names (its own
    #: topics', its peers' by the handshake), its logger, and rclpy's graph queries
    NODE_USES = ("node_name", "fqn", "parameters", "handshake", "topic_name", "get_logger",
                 "get_publishers_info_by_topic", "get_node_names_and_namespaces")
    #: wall seconds between two looks for the plant (plays_a_bag)
    LIVE_CHECK = 0.2

    def __init__(self, node):
        self.node = node
        self.intruded = False  # a second or foreign publisher of a stream appeared
        self._live = False  # the plant of this namespace is (or was) in the graph
        self._live_checked = -1e9
        # per stream: accepted and departed endpoint GIDs, GIDs once identified as the
        # graph's, the wall time of the last message; streams whose publisher is identified
        # (confirmed), a replacement not identified yet (withheld), streams watched (suspects)
        self.known_publishers: dict[str, set] = {}
        self.departed: dict[str, set] = {}
        self.identified: dict[str, set] = {}
        self.last_message: dict[str, float] = {}
        self.confirmed: set[str] = set()
        self.withheld: set[str] = set()
        self.suspects: dict = {}

    def plays_a_bag(self) -> bool:
        """Whether this run plays a bag, so that the player stands in for the graph's nodes:
        never for the plant, the controller and the learner (they run the loop; a played bag
        does not answer it), and for the others (recorder, viewer) not while the plant of
        their namespace is (or was) in the graph: in a live run a node named player is a
        stranger."""
        if self._live or self.node.node_name in GRAPH_NODES[:3]:
            self._live = True
            return False
        now = time.monotonic()
        if now - self._live_checked >= self.LIVE_CHECK:  # a graph query, not every message
            self._live_checked = now
            plant = self.node.handshake.peer_name("plant")
            self._live = any(qualified(ns, n) == plant
                             for n, ns in self.node.get_node_names_and_namespaces())
        return not self._live

    def graph_nodes(self) -> set[str]:
        """The fully qualified names of the graph's nodes in this node's namespace (and any
        ``wait_for`` names), the player among them in a run that plays a bag: the only nodes
        whose messages the graph takes."""
        names = set(GRAPH_NODES) if self.plays_a_bag() else set(GRAPH_NODES) - {"player"}
        wait_for = getattr(self.node.parameters, "wait_for", "")
        names |= {n.strip() for n in wait_for.split(",") if n.strip()}
        return {self.node.handshake.peer_name(n) for n in names} | {self.node.fqn}

    def owners(self, topic: topics.Topic) -> set[str]:
        """The nodes whose messages on ``topic`` the graph takes: the row's publisher in this
        namespace, and the player there in a run that plays a bag; for a row every node
        publishes, every graph node."""
        if topic.publisher not in GRAPH_NODES[:4]:
            return self.graph_nodes()
        mine = {self.node.handshake.peer_name(topic.publisher)}
        return mine | {self.node.handshake.peer_name("player")} if self.plays_a_bag() else mine

    def publishers_of(self, topic: topics.Topic) -> dict[bytes, str]:
        """Endpoint GID -> fully qualified node name of every publisher of the row now ('' for
        one whose node discovery has not identified yet)."""
        return {bytes(i.endpoint_gid): "" if "_UNKNOWN_" in i.node_name else
                qualified(i.node_namespace, i.node_name)
                for i in self.node.get_publishers_info_by_topic(self.node.topic_name(topic))}

    def check(self, topic: topics.Topic, sub) -> None:
        """The stream's publishers now, against what the guard knows (see the module)."""
        if topic.name in self.confirmed and sub.get_publisher_count() <= 1:
            return
        infos = self.publishers_of(topic)
        departed = self.departed.setdefault(topic.name, set())
        live = {g: n for g, n in infos.items() if g not in departed}
        owners = self.owners(topic)
        foreign = sorted(n for n in live.values() if n and n not in owners)
        if foreign and len(live) == 1:
            self.intruded = True
            node = self.node
            raise NodeExit.logged_by(
                node.get_logger(), 4, f"a publisher of {node.topic_name(topic)} that is not "
                f"the graph's {node.handshake.peer_name(topic.publisher)} appeared (node "
                f"{foreign[0]}): a foreign node; stopping, so that nothing it sends is "
                f"applied or recorded ({ADVICE})")
        identified = self.identified.setdefault(topic.name, set())
        # kept once identified: the node of a publisher that is ending turns unknown again
        identified |= {g for g, n in live.items() if n in owners}
        if len(live) <= 1:
            return self._one_publisher(topic, sub, live, identified, len(infos))
        if not foreign and self._replaces_a_lost_one(topic, sub, live, identified):
            return
        self.intruded = True
        names = ", ".join(sorted(n or "(a node not identified yet)" for n in live.values()))
        raise NodeExit.logged_by(
            self.node.get_logger(), 4, f"a second publisher of "
            f"{self.node.topic_name(topic)} appeared (publishers: {names}): a duplicate node, "
            f"a second graph in this ROS domain and namespace, or a foreign node; stopping, so "
            f"that nothing it sends is applied or recorded ({ADVICE})")

    def _one_publisher(self, topic, sub, live: dict, identified: set, listed: int) -> None:
        """One live publisher (or none: it ended, and what it sent last is still the accepted
        one's): confirmed once identified as the graph's, watched until then and while an
        old endpoint lingers."""
        self.known_publishers.setdefault(topic.name, set()).update(live)
        if live and set(live) <= identified:
            self.confirmed.add(topic.name)
        elif live:
            self.confirmed.discard(topic.name)
            self.suspects[topic.name] = (topic, sub)
        if listed > 1:
            self.suspects[topic.name] = (topic, sub)

    def _replaces_a_lost_one(self, topic, sub, live: dict, identified: set) -> bool:
        """Whether a new publisher, after liveness.PAUSE s of silence, is taken (or withheld
        until identified) as the replacement of the lost one."""
        known = self.known_publishers.setdefault(topic.name, set())
        last = self.last_message.get(topic.name)
        new = set(live) - known
        if not (known and len(new) == 1 and last is not None
                and time.monotonic() - last >= PAUSE):
            return False
        (gid,) = new
        self.suspects[topic.name] = (topic, sub)
        if gid not in identified:
            self.withheld.add(topic.name)  # nothing taken until it is identified
            return True
        self.withheld.discard(topic.name)
        self.departed[topic.name] |= known
        known.clear()
        known.add(gid)
        self.confirmed.add(topic.name)
        self.node.get_logger().warning(f"{self.node.topic_name(topic)}: {live[gid]} replaces "
                                       f"its lost publisher (silent for "
                                       f"{time.monotonic() - last:.1f} s)")
        return True

    def watch_suspects(self) -> None:
        """Every watchdog tick: the streams whose publisher is not identified yet, or whose
        old endpoint lingers, checked again."""
        for topic, sub in list(self.suspects.values()):
            self.check(topic, sub)
            if sub.get_publisher_count() <= 1 and topic.name in self.confirmed:
                self.suspects.pop(topic.name, None)
