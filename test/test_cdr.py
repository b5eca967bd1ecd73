"""The recorder's own CDR codings against rclpy's and rosbags' (byte for byte)."""
import math

import pytest
from hypothesis import given, settings, strategies as st

from frictionga_ros import cdr

floats = st.floats(allow_nan=False, allow_infinity=False, width=64)
names = st.text(alphabet="abcdefghij_/0123456789", max_size=9)


@settings(max_examples=60, deadline=None)
@given(k=st.integers(0, 10**7), q=st.lists(floats, min_size=0, max_size=3),
       frame=names, joint_names=st.lists(names, max_size=3))
def test_joint_state_decoded_as_rclpy_serializes_it(k, q, frame, joint_names):
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = k, k % 1000
    m.header.frame_id = frame
    m.name = joint_names
    m.position = q
    m.velocity = [1.0] * len(q)
    raw = serialize_message(m)
    got = (k, k % 1000, frame, joint_names, tuple(q), (1.0,) * len(q), ())
    assert cdr.JOINT_STATE.decode(raw) == got  # another layout: read field by field
    coder = cdr.JointStateCoder(joint_names, frame).expect((len(q), len(q), 0))
    assert coder.decode(raw) == got  # its own layout (one unpack where rclpy's bytes fit)
    assert coder.decode(coder.encode(k * 10**9 + k % 1000, q, [1.0] * len(q), ())) == got


@settings(max_examples=40, deadline=None)
@given(f=st.tuples(floats, floats, floats), frame=names)
def test_wrench_decoded_as_rclpy_serializes_it(f, frame):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.serialization import serialize_message
    m = WrenchStamped()
    m.header.frame_id = frame
    m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = f
    m.wrench.torque.x = 7.0
    for coder in (cdr.WRENCH, cdr.WrenchStampedCoder(frame)):
        assert coder.decode(serialize_message(m))[2:] == (frame, f, (7.0, 0.0, 0.0))


@settings(max_examples=40, deadline=None)
@given(text=st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters='\x00'),
               max_size=200))  # (a lone surrogate is no UTF-8 string: rclpy refuses it)
def test_string_data_as_rclpy_writes_it(text):
    """The recorder's parameter messages (std_msgs/String with JSON) read back by reindex."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    assert cdr.string_data(serialize_message(String(data=text))) == text


def _store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


@settings(max_examples=40, deadline=None)
@given(ns=st.integers(0, 2**40), q1=floats, q2=floats, parent=names, child=names)
def test_tf_message_is_rosbags_serialization(ns, q1, q2, parent, child):
    store = _store()
    ty = store.types
    transforms = [(parent, child, (0.0, q1, 0.5), (0.0, math.sin(q2), 0.0, 1.0)),
                  ("link1", "link2", (q2, 0.0, 0.4), (0.1, 0.2, 0.3, 0.4))]
    stamp = ty["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
    msg = ty["tf2_msgs/msg/TFMessage"](transforms=[
        ty["geometry_msgs/msg/TransformStamped"](
            header=ty["std_msgs/msg/Header"](stamp=stamp, frame_id=p), child_frame_id=c,
            transform=ty["geometry_msgs/msg/Transform"](
                translation=ty["geometry_msgs/msg/Vector3"](x=t[0], y=t[1], z=t[2]),
                rotation=ty["geometry_msgs/msg/Quaternion"](x=r[0], y=r[1], z=r[2], w=r[3])))
        for p, c, t, r in transforms])
    assert cdr.tf_message(ns, transforms) == bytes(store.serialize_cdr(msg,
                                                                        "tf2_msgs/msg/TFMessage"))


@settings(max_examples=40, deadline=None)
@given(ns=st.integers(0, 2**40), v=st.tuples(floats, floats, floats), frame=names)
def test_vector3_stamped_is_rosbags_serialization(ns, v, frame):
    store = _store()
    ty = store.types
    msg = ty["geometry_msgs/msg/Vector3Stamped"](
        header=ty["std_msgs/msg/Header"](
            stamp=ty["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
            frame_id=frame),
        vector=ty["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=v[2]))
    assert cdr.Vector3StampedCoder(frame).encode(ns, v) == bytes(
        store.serialize_cdr(msg, "geometry_msgs/msg/Vector3Stamped"))


def test_bytes_that_are_not_the_message_are_refused():
    for bad in (b"", b"\x00\x00\x00\x00" + b"\x00" * 20, b"\x00\x01\x00\x00" + b"\xff" * 9):
        with pytest.raises(cdr.CdrError):
            cdr.JOINT_STATE.decode(bad)
        with pytest.raises(cdr.CdrError):
            cdr.WRENCH.decode(bad)
        with pytest.raises(cdr.CdrError):
            cdr.string_data(bad)


# -- the lock-step streams as the nodes publish and take them (messages.encode_*, read_*) --

def _objects(k, dt, q, qd, e):
    """The messages of the lock-step streams as rclpy objects, built field by field here: the
    reference the nodes' bytes are checked against."""
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from frictionga_ros.nodes import messages as msg
    stamp = msg.stamp(k, dt)
    js = JointState(name=msg.JOINTS, position=list(q), velocity=list(qd), effort=list(e))
    cmd = JointState(name=msg.JOINTS, effort=list(e))
    wrench = WrenchStamped()
    wrench.header.frame_id = msg.SURFACE_FRAME
    wrench.wrench.force.x, wrench.wrench.force.y = q
    cand = Vector3Stamped()
    cand.vector.x, cand.vector.y, cand.vector.z = qd[0], qd[1], e[0]
    for m in (js, cmd, wrench, cand):
        m.header.stamp = stamp
    return js, cmd, wrench, Clock(clock=stamp), cand


@settings(max_examples=60, deadline=None)
@given(k=st.integers(0, 10**8), q=st.tuples(floats, floats), qd=st.tuples(floats, floats),
       e=st.tuples(floats, floats))
def test_the_nodes_cdr_is_what_rclpy_reads_as_the_message(k, q, qd, e):
    """Each encoder's bytes, deserialised by rclpy, are the message built field by field;
    each reader gives from rclpy's serialisation of it what it gives from the encoder's."""
    from rclpy.serialization import deserialize_message, serialize_message
    from frictionga_ros.nodes import messages as msg
    dt = 0.002
    raws = [msg.encode_joint_state(k, dt, q, qd, e), msg.encode_joint_command(k, dt, *e),
            msg.encode_wrench(k, dt, q[0], q[1]), msg.encode_clock(k, dt),
            msg.encode_candidate(k, dt, *qd, e[0])]
    pairs = list(zip(raws, _objects(k, dt, q, qd, e)))
    for raw, obj in pairs:
        assert deserialize_message(raw, type(obj)) == obj, type(obj)
        # rclpy's bytes: the same, but for what padding holds (rclpy leaves it unset) and
        # trailing bytes after the last field (Fast CDR's buffer)
        theirs = serialize_message(obj)
        assert len(theirs) >= len(raw)
        assert deserialize_message(theirs[:len(raw)], type(obj)) == obj
    small = all(abs(x) < 1.0 for x in q + qd + e)  # within the plausibility limits
    if small:
        raw, obj = pairs[0]
        assert msg.read_joint_state(raw, dt) == msg.read_joint_state(serialize_message(obj), dt)
        raw, obj = pairs[1]
        assert msg.read_joint_command(raw, dt) == \
            msg.read_joint_command(serialize_message(obj), dt)
        raw, obj = pairs[2]
        for field in "xy":
            assert msg.read_wrench(raw, dt, field) == \
                msg.read_wrench(serialize_message(obj), dt, field)


@settings(max_examples=300, deadline=None)
@given(data=st.binary(max_size=200), cut=st.integers(0, 120))
def test_bytes_that_are_no_message_are_refused_with_a_message_error(data, cut):
    """Garbage, and every truncation of a real message: MessageError (a rejection), never
    another exception."""
    from frictionga_ros.nodes import messages as msg
    real = [msg.encode_joint_state(3, 0.002, (0.1, 0.2), (0.0, 0.0), (0.0, 0.0)),
            msg.encode_wrench(3, 0.002, 0.0, -10.0), msg.encode_joint_command(3, 0.002, 1.0, 2.0)]
    for blob in [data] + [r[:cut] for r in real] + [r[:4] + data for r in real]:
        for read in (msg.read_joint_state, msg.read_joint_command,
                     lambda b, dt: msg.read_wrench(b, dt, "y")):
            try:
                read(blob, 0.002)
            except msg.MessageError:
                pass
