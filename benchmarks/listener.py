"""A plain rclpy subscriber, not one of the graph's nodes: counts the messages of one topic.

    python benchmarks/listener.py TOPIC COUNT TIMEOUT [DEPTH]

Subscribes TOPIC (sensor_msgs/JointState or whatever the table says; RELIABLE, VOLATILE,
KEEP_LAST(DEPTH), default the graph's depth) with a SingleThreadedExecutor, and prints one
JSON line when COUNT messages came or TIMEOUT wall seconds passed: {"count", "first",
"last"} (monotonic seconds of the first and the last arrival). Used by the playback test and
benchmark as a user's own node would be, started without the project's transport profile.
"""
from __future__ import annotations

import json
import sys
import time


def main(argv: list[str]) -> int:
    topic, want, timeout = argv[0], int(argv[1]), float(argv[2])
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from frictionga_ros import topics
    from frictionga_ros.nodes import messages as msg
    depth = int(argv[3]) if len(argv) > 3 else msg.DEPTH
    rclpy.init()
    node = rclpy.create_node("plain_listener")
    seen = {"count": 0, "first": None, "last": None}

    def on_message(_m) -> None:
        now = time.monotonic()
        seen["count"] += 1
        seen["first"] = seen["first"] or now
        seen["last"] = now

    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                     reliability=ReliabilityPolicy.RELIABLE)
    node.create_subscription(msg.type_of(topics.row(topic)), topic, on_message, qos)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + timeout
    try:
        while seen["count"] < want and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
    finally:
        print(json.dumps(seen), flush=True)
        ex.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
