"""``python -m benchmarks recorder``: the recorder's per-sample work, its own CDR codings
(frictionga_ros.cdr) beside rclpy's deserialization and rosbags' serialization of the
same messages, in microseconds per call."""
from __future__ import annotations

import time


def _us(f, n: int) -> float:
    f()
    t = time.perf_counter()
    for _ in range(n):
        f()
    return (time.perf_counter() - t) / n * 1e6


def main(args) -> int:
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import Stores, get_typestore
    from frictionga_ros.core import description, params
    from frictionga_ros import cdr
    from frictionga_ros.nodes import messages as msg
    p = params.load_case("case1")
    js = msg.encode_joint_state(5, p.dt, (0.1, -1.0), (0.3, 0.4), (1.0, 2.0))  # the plant's
    wrench = msg.encode_wrench(5, p.dt, 0.1, -10.0)
    store = get_typestore(Stores.ROS2_JAZZY)
    ty = store.types
    tf = description.link_transforms(0.1, -1.0, p)

    def rosbags_tf():
        stamp = ty["builtin_interfaces/msg/Time"](sec=0, nanosec=10_000_000)
        m = ty["tf2_msgs/msg/TFMessage"](transforms=[
            ty["geometry_msgs/msg/TransformStamped"](
                header=ty["std_msgs/msg/Header"](stamp=stamp, frame_id=a), child_frame_id=b,
                transform=ty["geometry_msgs/msg/Transform"](
                    translation=ty["geometry_msgs/msg/Vector3"](x=t[0], y=t[1], z=t[2]),
                    rotation=ty["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2],
                                                                 w=q[3])))
            for a, b, t, q in tf])
        store.serialize_cdr(m, "tf2_msgs/msg/TFMessage")

    n = max(1000, args.repeat * 2000)
    rows = [
        ("decode a JointState", _us(lambda: cdr.JOINT_STATE.decode(js), n),
         _us(lambda: deserialize_message(js, msg.JointState), n), "rclpy deserialize"),
        ("decode a WrenchStamped", _us(lambda: cdr.WRENCH.decode(wrench), n),
         _us(lambda: deserialize_message(wrench, msg.WrenchStamped), n), "rclpy deserialize"),
        ("TFMessage of the two links", _us(lambda: cdr.tf_message(10_000_000, tf), n),
         _us(rosbags_tf, n), "rosbags serialize"),
    ]
    for what, ours, theirs, how in rows:
        print(f"recorder: {what:34s} {ours:6.1f} us (cdr.py)  {theirs:6.1f} us ({how})")
    return 0
