"""Start-up, the one liveness mechanism: a node names what it needs of its peers (``peers``:
matched publishers and subscribers, for the plant also the peers' ready announcements);
every matched event (and every announcement) re-checks the list, and once all holds the node
starts (its ``on_peers``). The consumers announce on the latched ready topic when they start:
a match is seen by each side on its own, and a sample the plant sends before a subscriber has
matched the plant's publisher would be lost."""
from __future__ import annotations

from typing import Callable

from std_msgs.msg import String

from .. import topics
from .process import process_age


def qualified(namespace: str, name: str) -> str:
    """A node's fully qualified name: ``name`` as given when it starts with '/', else in
    ``namespace`` ('/ns' or '/')."""
    return name if name.startswith("/") else f"{namespace.rstrip('/')}/{name}"


class Handshake:
    """The start-up handshake of a node (``node.handshake``, an object of the node's): what it
    waits for (``peers``, set by the node's ``start``), whether it has started, its ready
    announcement. It uses of its node only NODE_USES."""

    #: what the handshake uses of its node (test_layers checks)
    NODE_USES = ("status", "parameters", "liveness", "on_peers", "guarded", "topic_name",
                 "get_namespace", "node_name", "get_subscriptions_info_by_topic", "publisher",
                 "fqn", "get_logger", "guard")

    def __init__(self, node) -> None:
        self.node = node
        #: (what, holds) of each thing the node waits for before it starts; None until start
        self.peers: list[tuple[str, Callable[[], bool]]] | None = None
        self.started = False
        self.publisher = None  # the ready announcement's, once made
        self.announcements: set[str] = set()  # the nodes whose ready came (the plant hears)

    def peer_name(self, name: str) -> str:
        """A node name of ``wait_for`` fully qualified: '/ns/learner' as given, 'learner' in
        the node's namespace."""
        return qualified(self.node.get_namespace(), name)

    def on_matched(self, _info=None) -> None:
        """A matched event of one of the node's publishers or subscriptions."""
        self.node.guarded(self.check)()

    def check(self) -> None:
        """Start the node (its ``on_peers``) once everything in ``peers`` holds."""
        if self.started or self.peers is None or self.node.status is not None:
            return
        if all(ok() for _, ok in self.peers):
            self.started = True
            self.node.liveness.progress()
            self.node.on_peers()

    def missing(self) -> str:
        """What the node still waits for, in words."""
        return "; ".join(what for what, ok in self.peers or [] if not ok())

    def recorders(self) -> int:
        """1 when a recorder is part of the run (``wait_for``), so that it must subscribe each
        of the node's topics before the node starts; else 0."""
        return int("recorder" in [n.strip() for n in self.node.parameters.wait_for.split(",")])

    def viewer_peers(self) -> list[tuple[str, Callable[[], bool]]]:
        """With ``wait_for_viewer``: the viewer's subscription of every lock-step stream the
        node publishes, as one peer (discovery matched the viewer late otherwise: 1.2 s after
        sample 0 was measured, and the view missed the run's first 400-800 samples); else
        none."""
        node = self.node
        if not node.parameters.wait_for_viewer:
            return []
        viewer = self.peer_name("viewer")
        names = [node.topic_name(t) for t in topics.TABLE
                 if t.per_sample and t.publisher == node.node_name and t.source == "topic"]

        def subscribed(name: str) -> bool:
            return any(qualified(i.node_namespace, i.node_name) == viewer
                       for i in node.get_subscriptions_info_by_topic(name))
        return [(f"the viewer {viewer} to subscribe {', '.join(names)}",
                 lambda: all(subscribed(n) for n in names))]

    def on_ready(self, m) -> None:
        """A ready announcement (the plant subscribes them): the node it names."""
        self.announcements.add(m.data)
        self.check()

    def announced(self) -> set[str]:
        """The announced peers whose own node publishes on the ready topic: an announcement
        is taken only from the node it names (one from a foreign node is not)."""
        if not self.announcements:
            return set()
        return self.announcements & set(self.node.guard.publishers_of(topics.READY).values())

    def ready(self) -> None:
        """Tell the plant (latched, on the ready topic) that the node hears its peers."""
        self.publisher = self.node.publisher(topics.READY)
        self.publisher.publish(String(data=self.node.fqn))
        self.node.get_logger().info(f"ready {process_age():.2f} s after process start")
