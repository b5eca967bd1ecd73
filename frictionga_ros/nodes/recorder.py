"""recorder: writes every topic of the graph to a rosbag2 bag (metadata version 9, MCAP, CDR).

Raw subscriptions hand over the CDR bytes exactly as rosbag2 stores them; rosbags' Writer
writes them with the type definitions and the publishers' real offered QoS. Every message is
logged at its simulated time (its stamp; the latest /clock for unstamped ones). Duplicates
(samples the plant sent again) are dropped by stamp. No message is lost: the recorder
announces itself ready (/frictionga/ready) once every subscription has matched its
publisher, and the plant waits for that before sample 0; all traffic is RELIABLE with a history of
messages.DEPTH samples, so the recorder may lag that far behind without losing any.

custom_data in metadata.yaml: frictionga.params (this run's parameters, JSON),
frictionga.complete ("true" when every expected message arrived), frictionga.samples.
"""
from __future__ import annotations

import json
import struct
from datetime import datetime
from pathlib import Path

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from . import base
from . import messages as msg
from .. import topics as T
from ..core import params as P


def _time(d) -> QosTime:
    return QosTime(sec=int(d.nanoseconds // 1_000_000_000), nsec=int(d.nanoseconds % 1_000_000_000))


def to_rosbags_qos(q) -> Qos:
    """An rclpy QoSProfile as rosbags' Qos (for offered_qos_profiles)."""
    return Qos(
        history=QosHistory(int(q.history)), depth=int(q.depth),
        reliability=QosReliability(int(q.reliability)),
        durability=QosDurability(int(q.durability)),
        deadline=_time(q.deadline), lifespan=_time(q.lifespan),
        liveliness=QosLiveliness(int(q.liveliness)),
        liveliness_lease_duration=_time(q.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))


class RecorderNode(base.GraphNode):
    node_name = "recorder"

    def __init__(self):
        super().__init__()
        # the case name becomes a path component only through safe_name ('../..' stays here)
        path = self.p.path or f"bags/{P.safe_name(self.p.case)}_{datetime.now():%Y%m%d_%H%M%S}"
        self.path = Path(path)
        if self.path.exists():
            raise base.NodeExit(2, f"parameter 'path': {self.path} exists already; the recorder "
                                   f"never overwrites a bag")
        self.expected = T.expected_counts(self.p)
        self.counts = {t.name: 0 for t in T.RECORDED}
        self.last_stamp = {t.name: -1 for t in T.RECORDED}
        self.duplicates = 0
        self.now_ns = 0
        self.writer = None
        self.began = False
        self.node_params: dict[str, dict] = {}  # fully qualified node name -> its parameters

    def start(self) -> None:
        self.subs = {t.name: self.subscription(t, (lambda data, t=t: self.on_message(t, data)),
                                               raw=True) for t in T.RECORDED}
        self.early: list[tuple[T.Topic, bytes]] = []  # latched messages before the writer opened
        self.peers = [(f"its subscription to {name} to match a publisher",
                       (lambda s=sub: s.get_publisher_count() >= 1))
                      for name, sub in self.subs.items()]

    def on_peers(self) -> None:
        """Every topic has its publisher: open the bag with their offered QoS, then say so."""
        self.path.parent.mkdir(parents=True, exist_ok=True)
        store = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.set_custom_data("frictionga.samples", str(self.p.samples))
        self.writer.set_custom_data("frictionga.complete", "false")
        self.writer.open()
        self.conn = {}
        for topic in T.RECORDED:
            offered = [to_rosbags_qos(i.qos_profile)
                       for i in self.get_publishers_info_by_topic(topic.name)]
            self.conn[topic.name] = self.writer.add_connection(
                topic.name, topic.type, typestore=store, serialization_format="cdr",
                offered_qos_profiles=offered)
        for row, data in self.early:
            self.on_message(row, data)
        self.early = []
        self.ready()
        self.get_logger().info(f"recording to {self.path}")

    def on_message(self, row: T.Topic, data: bytes) -> None:
        if self.writer is None:
            if self.status is None and len(self.early) < 1000:
                self.early.append((row, bytes(data)))
            return
        topic = row.name
        if not row.stamped:
            ns = self.now_ns
        else:
            sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
            ns = sec * 1_000_000_000 + nsec
            if ns <= self.last_stamp[topic]:
                self.duplicates += 1
                return
            self.last_stamp[topic] = ns
            self.now_ns = max(self.now_ns, ns)
        self.writer.write(self.conn[topic], ns, data)
        self.counts[topic] += 1
        if row is T.PARAMETERS:
            self.parameters_of(data)
        else:
            self.began = True
            self.progress()
            if self.complete():
                self.finish(0, f"bag complete: {self.path} ({sum(self.counts.values())} messages, "
                               f"{self.duplicates} duplicates dropped)")

    def parameters_of(self, data: bytes) -> None:
        """Keep a node's parameter set (the JSON of a parameters message)."""
        from rclpy.serialization import deserialize_message
        try:
            m = json.loads(deserialize_message(data, msg.String).data)
            self.node_params[str(m["node"])] = dict(m["params"])
        except (ValueError, KeyError, TypeError) as exc:
            self.get_logger().warning(f"a parameters message that is not one: {exc}")

    def run_parameters(self) -> dict:
        """The run's parameters: each row as the node that takes it declared it (the plant's
        mu is the truth, not the recorder's), the recorder's own where no node sent it."""
        merged = self.p.as_dict()
        for node in ("learner", "controller", "plant"):
            for name, values in self.node_params.items():
                if name.rsplit("/", 1)[-1] == node:
                    merged.update({k: v for k, v in values.items()
                                   if k in P.SPECS and node in P.SPECS[k].takes})
        return P.validate(merged).as_dict()

    def complete(self) -> bool:
        return all(self.counts[t] >= n for t, n in self.expected.items())

    def missing(self) -> str:
        return ", ".join(f"{t} {self.counts[t]}/{n}" for t, n in self.expected.items()
                         if self.counts[t] < n)

    def tick(self) -> None:
        if self.status is None and self.began and self.waited() > self.p.idle_timeout:
            self.finish(1, f"no message for {self.p.idle_timeout} s: bag {self.path} closed "
                           f"INCOMPLETE, missing {self.missing()}")

    def on_exit(self) -> None:
        if self.writer is not None:
            try:
                run = self.run_parameters()
            except P.ParameterError as exc:  # a node sent values the table refuses
                self.get_logger().error(f"the nodes' parameters do not make a run: {exc}")
                run = P.validate(self.p.as_dict()).as_dict()
            self.writer.set_custom_data("frictionga.params", json.dumps(run))
            self.writer.set_custom_data("frictionga.parameters_from",
                                        ",".join(sorted(self.node_params)))
            self.writer.set_custom_data("frictionga.complete", str(self.complete()).lower())
            self.writer.close()
            self.writer = None


def main(argv=None) -> None:
    raise SystemExit(base.run(RecorderNode, argv))
