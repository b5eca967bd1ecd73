"""The graph's messages without its work: the transport's ceiling for the topic contract
(benchmark only).

``python -m benchmarks.skeleton plant|learner|controller|sink SAMPLES [sink] [raw]``: per
sample, as the
graph does, the plant publishes the joint state and the wrench (to the learner and the
controller) and the clock, the true joint state and the true wrench; the learner, once it has
both, publishes the compensation and its candidate; the controller, once it has the joint
state and the compensation, publishes the command; the plant then steps. ``sink`` subscribes
every one of those topics and does nothing with them (the recorder's fan-out). The same
message types, QoS, topic names (under /skeleton) and executor as the graph, the messages
built as message objects, or with ``raw`` as CDR bytes as the graph's nodes send them
(messages.encode_*; taken raw, only the stamp read), no dynamics, no learning, no checks. ``sink`` (an argument of every role) adds the recording subscriber. ``plant`` prints
``skeleton: N samples in T s``.

The bare ring (ring.py) sends 3 messages a round trip; the graph's contract, 9 a sample (6 of
them to 2 subscribers without the recorder), so the skeleton tells how close the nodes come
to what their topics cost.
"""
from __future__ import annotations

import struct
import sys
import time

import rclpy
from rclpy.node import Node

from frictionga_ros import topics
from frictionga_ros.nodes import messages as msg
from frictionga_ros.nodes import process

from . import objects

DT = 0.002
NS = "/skeleton/"
#: the rows of the graph's topic table it sends, with their publishers (topics.py)
SENT = (topics.JOINT_STATES, topics.CONTACT_WRENCH, topics.CLOCK, topics.TRUE_JOINT_STATES, topics.TRUE_WRENCH,
        topics.COMPENSATION, topics.CANDIDATE, topics.JOINT_COMMAND)
TOPICS = {row.name: (msg.type_of(row), row.publisher) for row in SENT}
TAKES = {"plant": (topics.JOINT_COMMAND.name,),
         "learner": (topics.JOINT_STATES.name, topics.CONTACT_WRENCH.name),
         "controller": (topics.JOINT_STATES.name, topics.CONTACT_WRENCH.name, topics.COMPENSATION.name),
         "sink": tuple(TOPICS)}
JS, WRENCH, CLOCK = topics.JOINT_STATES.name, topics.CONTACT_WRENCH.name, topics.CLOCK.name


class Skeleton(Node):
    def __init__(self, role: str, samples: int, raw: bool):
        super().__init__(f"skeleton_{role}", start_parameter_services=False)
        self.role, self.samples, self.status = role, samples, None
        self.pubs = {t: self.create_publisher(ty, NS + t, msg.STREAM_QOS)
                     for t, (ty, who) in TOPICS.items() if who == role}
        self.raw = raw
        self.have: dict[str, int] = {}
        for t in TAKES[role]:
            self.create_subscription(TOPICS[t][0], NS + t, self._taker(t), msg.STREAM_QOS,
                                     raw=raw)

    def _taker(self, topic: str):
        if self.raw:
            unpack = struct.Struct("<iI").unpack_from

            def take(data) -> None:
                sec, nsec = unpack(data, 4)
                self.on_msg(topic, round((sec * 1_000_000_000 + nsec) / 2_000_000))
            return take

        def take(m) -> None:
            self.on_msg(topic, msg.sample_of(m.header.stamp if topic != CLOCK else m.clock, DT))
        return take

    def send(self, topic: str, k: int, build, encode) -> None:
        self.pubs[topic].publish(encode() if self.raw else build())

    def publish_sample(self, k: int) -> None:
        z = (0.0, 0.0)
        self.send(JS, k, lambda: objects.joint_state(k, DT, z, z, z),
                  lambda: msg.encode_joint_state(k, DT, z, z, z))
        self.send(WRENCH, k, lambda: objects.wrench(k, DT, 0.0, -10.0),
                  lambda: msg.encode_wrench(k, DT, 0.0, -10.0))
        self.send(CLOCK, k, lambda: objects.clock(k, DT), lambda: msg.encode_clock(k, DT))
        self.send(topics.TRUE_JOINT_STATES.name, k, lambda: objects.joint_state(k, DT, z, z, z),
                  lambda: msg.encode_joint_state(k, DT, z, z, z))
        self.send(topics.TRUE_WRENCH.name, k, lambda: objects.wrench(k, DT, 0.0, -10.0),
                  lambda: msg.encode_wrench(k, DT, 0.0, -10.0))

    def on_msg(self, topic: str, k: int) -> None:
        role = self.role
        if role == "sink":
            if topic == JS and k >= self.samples:
                self.status = 0
            return
        if role == "plant":
            if k + 1 > self.samples:
                return
            self.publish_sample(k + 1)
            if k + 1 >= self.samples:
                print(f"skeleton: {self.samples} samples in {time.perf_counter() - self.t0:.3f} s",
                      flush=True)
                self.status = 0
            return
        if k >= self.samples:  # the last measurement: nothing more to answer
            if topic == JS:
                self.status = 0
            return
        self.have[topic] = k
        if any(self.have.get(t) != k for t in TAKES[role]):
            return
        if role == "learner":
            self.send(topics.COMPENSATION.name, k, lambda: objects.wrench(k, DT, 0.0, 0.0),
                      lambda: msg.encode_wrench(k, DT, 0.0, 0.0))
            self.send(topics.CANDIDATE.name, k, lambda: objects.candidate(k, DT, 0.0, 0.0, -1.0),
                      lambda: msg.encode_candidate(k, DT, 0.0, 0.0, -1.0))
        else:
            self.send(topics.JOINT_COMMAND.name, k, lambda: objects.joint_command(k, DT, 0.0, 0.0),
                      lambda: msg.encode_joint_command(k, DT, 0.0, 0.0))


def main() -> int:
    role, samples = sys.argv[1], int(sys.argv[2])
    sink, raw = "sink" in sys.argv[3:], "raw" in sys.argv[3:]
    rclpy.init()
    node = Skeleton(role, samples, raw)
    ex = process.make_executor()
    ex.add_node(node)
    if role == "plant":
        want = {JS: 2 + sink, WRENCH: 2 + sink}
        while any(node.pubs[t].get_subscription_count() < n for t, n in want.items()) or \
                node.count_publishers(NS + topics.JOINT_COMMAND.name) < 1 or \
                node.count_publishers(NS + topics.COMPENSATION.name) < 1:
            time.sleep(0.05)
        time.sleep(0.5)  # let the others match their own peers
        node.t0 = time.perf_counter()
        node.publish_sample(0)
    deadline = time.monotonic() + 600
    while node.status is None and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    from rclpy.duration import Duration
    for pub in node.pubs.values():
        pub.wait_for_all_acked(Duration(seconds=5))
    node.destroy_node()
    rclpy.shutdown()
    return 0 if node.status == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
