"""player: republishes a recorded bag, so that a node can run against recorded data.

``start_offset`` skips the bag's first seconds, ``loop`` plays it again until stopped (as
ros2 bag play's --start-offset and --loop).

Every message goes out as recorded (the CDR bytes, on its topic, with its type and the
graph's QoS), in log-time order: /clock from the bag (or made from the log times when the
bag has none) carries the simulated time. ``rate`` 1.0 replays at the recorded pace (or
slower), 0 as fast as the subscribers acknowledge: at any rate the player waits for their
acknowledgements every half history (messages.DEPTH / 2 messages), so that a subscriber
that keeps up is never more than that behind (a listener under load once lost 844 of 5,001
/joint_states at rate 5 without it). An acknowledgement says a message reached the
subscriber's history, not that the subscriber took it: a KEEP_LAST subscriber slower than
the player (at rate 0, a Python listener of depth 1000 in 2 of 4 runs here) drops the oldest;
for a lossless playback as fast as possible use KEEP_ALL, or a rate it keeps up with.

    player --ros-args -p bag:=runs/case1/bag -p topics:=joint_states,contact_wrench,clock

runs a learner against a recorded plant stream, for example. Topics are named as in the
table (with or without the leading '/'); the bag's own names (those of a namespaced run say)
are read from its custom_data, and the player publishes under its own namespace and remaps.
"""
from __future__ import annotations

import itertools
import time
from pathlib import Path

from rclpy.duration import Duration

from .. import topics
from ..bagfile import BagError, custom_data, metadata
from . import base
from . import messages as msg
from .runtime import flush, run


class PlayerNode(base.GraphNode):
    node_name = "player"
    publishes_parameters = False
    spin_timeout = 0.001

    def __init__(self):
        super().__init__()
        self.heard = False  # a subscriber matched a played topic while it played
        from rosbags.highlevel import AnyReader
        path = Path(self.parameters.bag)
        if not self.parameters.bag:
            raise base.NodeExit(2, "parameter 'bag' is empty: name the bag folder to play")
        try:
            metadata(path)
            self.reader = AnyReader([path])
            self.reader.open()
        except BagError as exc:
            raise base.NodeExit(2, f"parameter 'bag': {exc}") from None
        except Exception as exc:  # noqa: BLE001 - rosbags raises several types
            raise base.NodeExit(2, f"parameter 'bag': {path} cannot be read as a bag: {exc}") \
                from None
        # the bag's names (a namespaced run's /a/joint_states) -> the table's rows, which this
        # player publishes under its own namespace and remaps
        names = topics.recorded_names(self.custom_data(path))
        by_row = {t.name: names[t.name] for t in topics.RECORDED}
        conns = {c.topic: c for c in self.reader.connections}
        recorded = {row: conns[name] for row, name in by_row.items() if name in conns}
        asked = [t.strip() for t in self.parameters.topics.split(",") if t.strip()]
        unknown = [t for t in asked if topics.row(t) is None]
        wanted = [topics.row(t).name for t in asked if topics.row(t) is not None] or \
            [t.name for t in topics.RECORDED if t.name in recorded and t is not topics.ROSOUT]
        absent = [by_row.get(t, t) for t in wanted if t not in recorded]
        if unknown or absent:
            raise base.NodeExit(2, "parameter 'topics': " + "; ".join(
                ([f"not topics of the graph: {', '.join(unknown)}"] if unknown else [])
                + ([f"not in {path}: {', '.join(absent)}"] if absent else [])))
        self.topics = wanted
        self.row_of = {recorded[t].topic: t for t in wanted}
        self.pubs = {t: self.publisher(topics.BY_NAME[t]) for t in wanted}
        self.make_clock = topics.CLOCK.name not in recorded
        if self.make_clock:
            self.pubs[topics.CLOCK.name] = self.publisher(topics.CLOCK)
        self.connections = [recorded[t] for t in wanted]
        self.sent = 0
        self.rewind()
        offset = round(self.parameters.start_offset * 1e9)
        if self.reader.start_time + offset > self.reader.end_time:
            raise base.NodeExit(2, f"parameter 'start_offset' = {self.parameters.start_offset} s: "
                                   f"nothing of {path} is left to play after it")

    def rewind(self) -> None:
        """Start (again) at start_offset: the first message at or after the bag's first log
        time plus start_offset seconds, after the latched rows' messages recorded before it
        (the nodes' parameters, the robot description: the state a subscriber of a run going
        has, as a late joiner gets them)."""
        start = self.reader.start_time + round(self.parameters.start_offset * 1e9)
        latched = [c for c in self.connections if topics.BY_NAME[self.row_of[c.topic]].qos
                   == "latched"]
        before = self.reader.messages(connections=latched, stop=start) \
            if latched and start > self.reader.start_time else iter(())
        self.stream = itertools.chain(before, self.reader.messages(
            connections=self.connections, start=start))
        self.pending = next(self.stream, None)
        # paced from start_offset on (what was recorded before it goes at once)
        self.t_bag0 = max(start, self.pending[1]) if self.pending else 0
        self.t_wall0 = time.monotonic()

    @staticmethod
    def custom_data(path: Path) -> dict:
        return custom_data(path)

    def start(self) -> None:
        # wait_for_all_topics: every played topic matched before the first message (a
        # recorder of the playback: a topic matched late would miss its first messages,
        # VOLATILE, and the recorder close incomplete); else the first topic only
        n = self.parameters.wait_for_subscribers
        waited = self.topics if self.parameters.wait_for_all_topics else self.topics[:1]
        self.handshake.peers = [(f"{n} subscribers of {self.topic_name(topics.BY_NAME[t])}",
                                 lambda pub=self.pubs[t]: pub.get_subscription_count() >= n)
                                for t in waited]

    def on_peers(self) -> None:
        self.t_wall0 = time.monotonic()

    def tick(self) -> None:
        rate = self.parameters.rate
        budget = 200  # messages per tick, so that signals are seen
        while self.pending is not None and budget:
            conn, ts, raw = self.pending
            if rate > 0.0 and (ts - self.t_bag0) * 1e-9 / rate > time.monotonic() - self.t_wall0:
                return
            if self.make_clock:
                self.pubs[topics.CLOCK.name].publish(msg.Clock(clock=msg.Time(sec=ts // 10**9,
                                                                     nanosec=ts % 10**9)))
            pub = self.pubs[self.row_of[conn.topic]]
            pub.publish(bytes(raw))
            self.sent += 1
            self.heard = self.heard or pub.get_subscription_count() > 0
            budget -= 1
            if self.sent % (msg.DEPTH // 2) == 0:  # never outrun a subscriber's history
                for pub in self.pubs.values():
                    pub.wait_for_all_acked(Duration(seconds=10))
            self.pending = next(self.stream, None)
            if self.pending is None and self.parameters.loop:
                flush(self.pubs.values(), timeout=10.0)
                self.rewind()
        if self.pending is None and self.status is None:
            flush(self.pubs.values(), timeout=10.0)
            played = ', '.join(self.topic_name(topics.BY_NAME[t]) for t in self.topics)
            if not self.heard:  # wait_for_subscribers 0 and nobody came: say so, not "played"
                self.get_logger().warning(
                    f"no subscriber matched any played topic while the bag played: its "
                    f"{self.sent} messages reached nobody (-p wait_for_subscribers:=1 waits "
                    f"for one)")
            self.finish(0, f"played {self.sent} messages of {played}")

    def on_exit(self) -> None:
        self.reader.close()


def main(argv=None) -> None:
    raise SystemExit(run(PlayerNode, argv))
