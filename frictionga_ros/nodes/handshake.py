"""Start-up, the one liveness mechanism: a node names what it needs of its peers (``peers``:
matched publishers and subscribers, for the plant also the peers' ready announcements);
every matched event (and every announcement) re-checks the list, and once all holds the node
starts (``on_peers``). The consumers announce on the latched ready topic when they start: a
match is seen by each side on its own, and a sample the plant sends before a subscriber has
matched the plant's publisher would be lost."""
from __future__ import annotations

from typing import Callable

from std_msgs.msg import String

from .. import topics
from .process import process_age


class Handshake:
    """The start-up handshake (a mixin of GraphNode). Besides rclpy's Node and GraphNode's own
    (base.py), it uses only what is declared here."""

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

    def missing_peers(self) -> str:
        return "; ".join(what for what, ok in self.peers or [] if not ok())

    def on_peers(self) -> None:
        """Everything in ``peers`` holds: start the lock-step."""

    def recorded(self) -> int:
        """1 when a recorder is part of the run (``wait_for``), so that it must subscribe each
        of this node's topics before the node starts; else 0."""
        return int("recorder" in [n.strip() for n in self.parameters.wait_for.split(",")])

    def viewer_peers(self) -> list[tuple[str, Callable[[], bool]]]:
        """With ``wait_for_viewer``: the viewer's subscription of every lock-step stream this
        node publishes, as one peer (discovery matched the viewer late otherwise: 1.2 s after
        sample 0 was measured, and the view missed the run's first 400-800 samples); else
        none."""
        if not self.parameters.wait_for_viewer:
            return []
        viewer = self.peer_name("viewer")
        names = [self.topic_name(t) for t in topics.TABLE
                 if t.per_sample and t.publisher == self.node_name and t.source == "topic"]

        def subscribed(name: str) -> bool:
            return any(f"{i.node_namespace.rstrip('/')}/{i.node_name}" == viewer
                       for i in self.get_subscriptions_info_by_topic(name))
        return [(f"the viewer {viewer} to subscribe {', '.join(names)}",
                 lambda: all(subscribed(n) for n in names))]

    def peer_name(self, name: str) -> str:
        """A node name of ``wait_for`` fully qualified: '/ns/learner' as given, 'learner' in
        this node's namespace."""
        if name.startswith("/"):
            return name
        return f"{self.get_namespace().rstrip('/')}/{name}"

    def ready(self) -> None:
        """Tell the plant (latched, on the ready topic) that this node hears its peers."""
        self.ready_publisher = self.publisher(topics.READY)
        self.ready_publisher.publish(String(data=self.fqn))
        self.get_logger().info(f"ready {process_age():.2f} s after process start")
