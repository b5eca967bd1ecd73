"""Malformed and hostile messages into the controller's and the learner's callbacks: nothing
escapes, nothing non-finite is published, every rejection is counted, logging is throttled."""
import math

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rclpy.serialization import deserialize_message, serialize_message

from frictionga_ros.nodes import messages as msg

DT = 0.002
floats = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from([0.0, -0.0, 1e308, -1e308, 1e-300, 0.5, -math.pi / 3]))
arrays = st.lists(floats, min_size=0, max_size=4)
names = st.one_of(st.just(["joint1", "joint2"]), st.lists(st.sampled_from(
    ["joint1", "joint2", "joint3", ""]), max_size=3))
stamps = st.one_of(st.integers(0, 60).map(lambda k: k * 2_000_000),
                   st.integers(0, 2**40))


def joint_states():
    """JointStates as the nodes take them: CDR bytes (rclpy's serialization)."""
    def build(name, pos, vel, eff, ns):
        m = msg.JointState(name=name, position=pos, velocity=vel, effort=eff)
        m.header.stamp = msg.Time(sec=ns // 10**9, nanosec=ns % 10**9)
        return serialize_message(m)
    return st.builds(build, names, arrays, arrays, arrays, stamps)


def wrenches():
    def build(frame, fx, fy, ns):
        m = msg.WrenchStamped()
        m.header.frame_id = frame
        m.header.stamp = msg.Time(sec=ns // 10**9, nanosec=ns % 10**9)
        m.wrench.force.x, m.wrench.force.y = fx, fy
        return serialize_message(m)
    return st.builds(build, st.sampled_from(["surface", "", "world"]), floats, floats, stamps)


def finite_out(m) -> bool:
    if isinstance(m, msg.JointState):
        vals = list(m.effort) + list(m.position) + list(m.velocity)
    elif isinstance(m, msg.WrenchStamped):
        vals = [m.wrench.force.x, m.wrench.force.y, m.wrench.force.z]
    else:
        vals = [m.vector.x, m.vector.y, m.vector.z]
    return all(math.isfinite(v) for v in vals)


def parse_fails(fn, m, *args) -> bool:
    try:
        fn(m, DT, *args)
    except msg.MessageError:
        return True
    return False


def capture(node, *pubs):
    """What the publishers are given, as messages (bytes read back with rclpy's own
    deserialisation)."""
    sent = []
    for p in pubs:
        p.publish = (lambda m, t=p.msg_type: sent.append(
            deserialize_message(m, t) if isinstance(m, bytes) else m))
    return sent


SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


@SETTINGS
@given(st.lists(st.tuples(st.sampled_from(["js", "u", "fn"]), joint_states(), wrenches()),
                min_size=1, max_size=25))
def test_controller_survives_hostile_input(ros, items):
    from frictionga_ros.nodes.controller import ControllerNode
    node = ControllerNode()
    try:
        node.handshake.started = True
        sent = capture(node, node.pub)
        expected = 0
        for kind, js, w in items:
            if kind == "js":
                expected += parse_fails(msg.read_joint_state, js)
                node.on_joint_state(js)
            elif kind == "u":
                expected += parse_fails(msg.read_wrench, w, "x")
                node.on_u(w)
            else:
                node.on_wrench(w)
            node.tick()
        assert all(finite_out(m) for m in sent)
        assert node.rejected >= expected
    finally:
        node.destroy_node()


@SETTINGS
@given(st.lists(st.tuples(st.booleans(), joint_states(), wrenches()), min_size=1, max_size=25))
def test_learner_survives_hostile_input(ros, items):
    from frictionga_ros.nodes.learner import LearnerNode
    node = LearnerNode()
    try:
        node.handshake.started = True
        sent = capture(node, node.pub_u, node.pub_cand, node.pub_best)
        expected = 0
        for is_js, js, w in items:
            if is_js:
                expected += parse_fails(msg.read_joint_state, js)
                node.on_joint_state(js)
            else:
                expected += parse_fails(msg.read_wrench, w)
                node.on_wrench(w)
        assert all(finite_out(m) for m in sent if not isinstance(m, msg.Float64MultiArray))
        assert node.rejected >= expected
    finally:
        node.destroy_node()


def test_rejections_are_logged_at_a_bounded_rate(ros, capfd):
    """A line a second of the throttle's clock (rclpy's throttled logging, on a fake clock
    here), whatever the rate."""
    from rclpy.clock import Clock
    from rclpy.time import Time
    from frictionga_ros.nodes.controller import ControllerNode
    now = [100.0]

    class FakeClock(Clock):
        def now(self):
            return Time(nanoseconds=int(now[0] * 1e9))

    node = ControllerNode()
    node.once_a_second = {**node.once_a_second, "throttle_time_source_type": FakeClock()}
    try:
        bad = msg.encode_joint_state(0, DT, (math.nan, 0.0), (0.0, 0.0), (0.0, 0.0))
        for i in range(500):  # 500 in 2.5 s of the fake clock: lines at 0, 1.0 and 2.0 s
            now[0] = 100.0 + 0.005 * i
            node.on_joint_state(bad)
        assert node.rejected == 500
    finally:
        node.destroy_node()
    lines = [ln for ln in capfd.readouterr().err.splitlines() if "rejected a message" in ln]
    assert len(lines) == 3
    assert "(1 rejected so far)" in lines[0] and "(201 rejected so far)" in lines[1]
