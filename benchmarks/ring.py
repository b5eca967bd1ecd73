"""A bare three-process lock-step ring, the ceiling of the graph's step rate (benchmark only).

``python -m benchmarks.ring a|b|c SAMPLES [raw]``: ``a`` publishes a JointState stamped k
on /ring/a; ``b`` answers with a WrenchStamped on /ring/b; ``c`` answers with a JointState on
/ring/c; ``a`` then sends k+1. Same message types, QoS and executor as the graph, no
computation; message objects, or with ``raw`` their CDR bytes (messages.encode_*, taken raw),
as the graph's nodes send them. ``a`` prints ``ring: N round trips in T s``.
"""
from __future__ import annotations

import sys
import time

import rclpy
from rclpy.node import Node

from frictionga_ros.nodes import messages as msg
from frictionga_ros.nodes import process

from . import objects

DT = 0.002


class Ring(Node):
    def __init__(self, role: str, samples: int, raw: bool = False):
        super().__init__(f"ring_{role}", start_parameter_services=False)
        self.role, self.samples, self.status, self.why = role, samples, None, ""
        self.raw = raw
        out = {"a": ("/ring/a", msg.JointState), "b": ("/ring/b", msg.WrenchStamped),
               "c": ("/ring/c", msg.JointState)}[role]
        inp = {"a": ("/ring/c", msg.JointState), "b": ("/ring/a", msg.JointState),
               "c": ("/ring/b", msg.WrenchStamped)}[role]
        self.pub = self.create_publisher(out[1], out[0], msg.STREAM_QOS)
        self.create_subscription(inp[1], inp[0], self.on_msg, msg.STREAM_QOS, raw=raw)
        self.reader = inp[1]

    def send(self, k: int) -> None:
        if self.raw:
            self.pub.publish(msg.encode_joint_state(k, DT, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0))
                             if self.pub.msg_type is msg.JointState else
                             msg.encode_wrench(k, DT, 0.0, 0.0))
        elif self.pub.msg_type is msg.JointState:
            self.pub.publish(objects.joint_state(k, DT, (0.0, 0.0), (0.0, 0.0), (0.0, 0.0)))
        else:
            self.pub.publish(objects.wrench(k, DT, 0.0, 0.0))

    def on_msg(self, m) -> None:
        if self.raw:
            k = (msg.read_joint_state(m, DT) if self.reader is msg.JointState else
                 msg.read_wrench(m, DT))[0]
        else:
            k = msg.sample_of(m.header.stamp, DT)
        if self.role != "a":
            self.send(k)
            if k >= self.samples:
                self.status = 0
            return
        if k >= self.samples:
            dt = time.perf_counter() - self.t0
            print(f"ring: {self.samples} round trips in {dt:.3f} s", flush=True)
            self.status = 0
        else:
            self.send(k + 1)


def main() -> int:
    role, samples = sys.argv[1], int(sys.argv[2])
    rclpy.init()
    node = Ring(role, samples, raw="raw" in sys.argv[3:])
    ex = process.make_executor()
    ex.add_node(node)
    if role == "a":
        while node.pub.get_subscription_count() < 1 or node.count_publishers("/ring/c") < 1:
            time.sleep(0.05)
        time.sleep(0.5)  # let b and c match their own peers
        node.t0 = time.perf_counter()
        node.send(0)
    deadline = time.monotonic() + 600
    while node.status is None and time.monotonic() < deadline:
        ex.spin_once(timeout_sec=0.05)
    from rclpy.duration import Duration
    node.pub.wait_for_all_acked(Duration(seconds=5))
    node.destroy_node()
    rclpy.shutdown()
    return 0 if node.status == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
