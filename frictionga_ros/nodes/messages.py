"""The message contract in rclpy terms: the QoS and message classes of the topic table
(frictionga_ros.topics), and conversions between messages and the core.

Stamps name samples: sample k is stamped k * dt exactly (integer nanoseconds), and every
message that answers sample k carries that stamp.
"""
from __future__ import annotations

from math import isfinite

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from .. import cdr, topics
from ..core import description

JOINTS = list(description.JOINTS)
SURFACE_FRAME = description.SURFACE
BEST_LABEL = "gen,mu_e,sigma_e,fitness,se_mu,se_sigma"
BEST_LABEL_PLAIN = "gen,mu_e,sigma_e,fitness"

# Lock-step traffic: reliable, and deep enough that a subscriber lagging by up to DEPTH
# samples (the recorder, say) still receives every message.
DEPTH = 1000
STREAM_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                        depth=DEPTH, durability=DurabilityPolicy.VOLATILE)
# the history of each stream a node subscribes that the loop goes on without (the recorder
# always, the learner while the controller runs degraded): it must hold what arrives while the
# node does not run. With DEPTH, a recorder starved of CPU for 1.6-2.2 s (2 cores, the live
# view and a client beside the graph) lost 100-400 of 5,001 messages a stream (none in 4 of 4
# such runs with ten times DEPTH: benchmarks/live.py's "view + reading client"), and a learner
# paused for 3 s while the loop went on at 777 samples/s lost its next sample (2,300 arrived).
# A reader's history is its own: it does not enter the QoS match.
CATCH_UP_DEPTH = 10 * DEPTH
CATCH_UP_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                          depth=CATCH_UP_DEPTH, durability=DurabilityPolicy.VOLATILE)
# once-per-node data that late joiners (a recorder) must still get
LATCHED_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                         depth=10, durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST, depth=10,
                             durability=DurabilityPolicy.VOLATILE)
# rcl's /rosout publishers: RELIABLE, TRANSIENT_LOCAL, KEEP_LAST(1000)
ROSOUT_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                        depth=1000, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# the live view's subscriptions: best effort, so that no publisher of the graph ever waits
# for the viewer (nodes/viewer.py)
VIEW_QOS = QoSProfile(reliability=ReliabilityPolicy.BEST_EFFORT, history=HistoryPolicy.KEEP_LAST,
                      depth=DEPTH, durability=DurabilityPolicy.VOLATILE)
_QOS = {"stream": STREAM_QOS, "latched": LATCHED_QOS, "status": DIAGNOSTICS_QOS,
        "rosout": ROSOUT_QOS}
try:  # not among the ROS 2 wheels on PyPI; present on a ROS install
    from tf2_msgs.msg import TFMessage
except ImportError:
    TFMessage = None
_TYPES = {"diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray, "rcl_interfaces/msg/Log": Log,
          "rosgraph_msgs/msg/Clock": Clock, "sensor_msgs/msg/JointState": JointState,
          "geometry_msgs/msg/WrenchStamped": WrenchStamped,
          "geometry_msgs/msg/Vector3Stamped": Vector3Stamped,
          "std_msgs/msg/Float64MultiArray": Float64MultiArray, "std_msgs/msg/String": String}


def qos(topic: topics.Topic) -> QoSProfile:
    """The QoS profile of a row of the topic table."""
    return _QOS[topic.qos]


def type_of(topic: topics.Topic):
    """The message class of a row of the topic table (tf2_msgs: only where it is installed)."""
    if topic.type == "tf2_msgs/msg/TFMessage":
        if TFMessage is None:
            raise ImportError("tf2_msgs is not installed")
        return TFMessage
    return _TYPES[topic.type]


def _time(d) -> QosTime:
    return QosTime(sec=int(d.nanoseconds // 1_000_000_000), nsec=int(d.nanoseconds % 1_000_000_000))


def to_rosbags_qos(q) -> Qos:
    """An rclpy QoSProfile as rosbags' Qos (a bag's offered_qos_profiles)."""
    return Qos(
        history=QosHistory(int(q.history)), depth=int(q.depth),
        reliability=QosReliability(int(q.reliability)),
        durability=QosDurability(int(q.durability)),
        deadline=_time(q.deadline), lifespan=_time(q.lifespan),
        liveliness=QosLiveliness(int(q.liveliness)),
        liveliness_lease_duration=_time(q.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))


class MessageError(ValueError):
    """A message that does not meet the contract; the reason says what is wrong."""


# magnitudes beyond these are not measurements of this arm: rejected like NaN
LIMITS = {"position": 100.0, "velocity": 1e4, "effort": 1e6, "force": 1e6}


def dt_ns(dt: float) -> int:
    return int(round(dt * 1e9))


def stamp(k: int, dt: float) -> Time:
    ns = k * dt_ns(dt)
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def sample_of(t: Time, dt: float) -> int:
    """The sample index a stamp names; MessageError unless it is a whole sample."""
    return _sample(t.sec, t.nanosec, dt)


def _sample(sec: int, nanosec: int, dt: float) -> int:
    ns = sec * 1_000_000_000 + nanosec
    step = dt_ns(dt)
    if ns < 0 or ns % step:
        raise MessageError(f"stamp {sec}.{nanosec:09d} s is not a whole multiple of dt = {dt} s")
    return ns // step


def _finite(name: str, values, limit: float) -> list[float]:
    vals = [float(v) for v in values]
    if not all(isfinite(v) for v in vals):
        raise MessageError(f"non-finite {name} {vals}")
    if not all(abs(v) <= limit for v in vals):
        raise MessageError(f"implausible {name} {vals} (beyond {limit:g})")
    return vals


def _joint_arrays(names, arrays: dict, fields: tuple[str, ...], what: str) -> list[list[float]]:
    if list(names) != JOINTS:
        raise MessageError(f"{what} names joints {list(names)}, expected {JOINTS}")
    out = []
    for f in fields:
        arr = arrays[f]
        if len(arr) != len(JOINTS):
            raise MessageError(f"{what} has {len(arr)} {f} values, expected {len(JOINTS)}")
        out.append(_finite(f"{what} {f}", arr, LIMITS[f]))
    return out


def _joint_state_fields(data) -> tuple:
    """(sec, nanosec, names, {position, velocity, effort}) of a JointState's CDR bytes."""
    try:
        sec, nsec, _, names, pos, vel, eff = cdr.JOINT_STATE.decode(data)
    except cdr.CdrError as exc:
        raise MessageError(str(exc)) from None
    return sec, nsec, names, {"position": pos, "velocity": vel, "effort": eff}


def read_joint_state(data, dt: float):
    """(k, q1, q2, qd1, qd2, tau1, tau2) of a /joint_states message's CDR bytes; the efforts
    (the torque the plant held over the sample before, N m) nan where it carries none."""
    sec, nsec, names, arrays = _joint_state_fields(data)
    k = _sample(sec, nsec, dt)
    (q1, q2), (qd1, qd2) = _joint_arrays(names, arrays, ("position", "velocity"), "joint state")
    if len(arrays["effort"]) == 0:
        return k, q1, q2, qd1, qd2, float("nan"), float("nan")
    ((tau1, tau2),) = _joint_arrays(names, arrays, ("effort",), "joint state")
    return k, q1, q2, qd1, qd2, tau1, tau2


def read_joint_command(data, dt: float):
    """(k, tau1, tau2) of a /joint_command message's CDR bytes (a JointState: effort only)."""
    sec, nsec, names, arrays = _joint_state_fields(data)
    k = _sample(sec, nsec, dt)
    ((tau1, tau2),) = _joint_arrays(names, arrays, ("effort",), "torque command")
    return k, tau1, tau2


def read_wrench(data, dt: float, field: str = "y"):
    """(k, force.<field>) of a WrenchStamped's CDR bytes, in the surface frame."""
    try:
        sec, nsec, frame, force, _ = cdr.WRENCH.decode(data)
    except cdr.CdrError as exc:
        raise MessageError(str(exc)) from None
    if frame != SURFACE_FRAME:
        raise MessageError(f"wrench in frame '{frame}', expected '{SURFACE_FRAME}'")
    k = _sample(sec, nsec, dt)
    (value,) = _finite("force", [force["xyz".index(field)]], LIMITS["force"])
    return k, value


# The lock-step streams as the nodes publish them: CDR bytes from the graph's coders (the
# same bytes rclpy would serialize, no message object per sample; cdr.py says why)


def encode_joint_state(k: int, dt: float, q, qd, effort) -> bytes:
    """A JointState stamped with sample k: the joints' positions, velocities, efforts."""
    return cdr.JOINT_STATE.encode(k * dt_ns(dt), q, qd, effort)


def encode_joint_command(k: int, dt: float, tau1: float, tau2: float) -> bytes:
    """A JointState stamped with sample k carrying the torques as its effort (N m)."""
    return cdr.JOINT_STATE.encode(k * dt_ns(dt), (), (), (tau1, tau2))


def encode_wrench(k: int, dt: float, fx: float, fy: float) -> bytes:
    """A WrenchStamped in the surface frame stamped with sample k: force (fx, fy, 0) N."""
    return cdr.WRENCH.encode(k * dt_ns(dt), (fx, fy, 0.0))


def encode_clock(k: int, dt: float) -> bytes:
    """A rosgraph_msgs/Clock at sample k."""
    return cdr.clock(k * dt_ns(dt))


def encode_candidate(k: int, dt: float, mu_e: float, sigma_e: float, fitness: float) -> bytes:
    """A Vector3Stamped stamped with sample k: (mu_e, sigma_e, fitness)."""
    return cdr.VECTOR3.encode(k * dt_ns(dt), (mu_e, sigma_e, fitness))


def encode_loop_delay(k: int, dt: float, delay_ns: int) -> bytes:
    """A Vector3Stamped stamped with command k's sample: (its loop delay in s, the sample its
    arrival falls in, 0)."""
    step = dt_ns(dt)
    arrival = float((k * step + delay_ns) // step)
    return cdr.VECTOR3.encode(k * step, (delay_ns * 1e-9, arrival, 0.0))


def encode_tf(k: int, dt: float, transforms) -> bytes:
    """A tf2_msgs/TFMessage stamped with sample k from (parent, child, xyz, xyzw) tuples."""
    return cdr.tf_message(k * dt_ns(dt), transforms)


def best(gen: int, mu: float, sigma: float, fitness: float, se_mu: float = float("nan"),
         se_sigma: float = float("nan")) -> Float64MultiArray:
    """/learner/best: a window's estimate, [gen, mu_e, sigma_e, fitness] (fitness -1: none),
    and the standard errors [se_mu, se_sigma] after them for a learner that states them
    (BEST_LABEL; a learner without, the GAs, sends the four of BEST_LABEL_PLAIN)."""
    best = Float64MultiArray()
    data = [float(gen), float(mu), float(sigma), float(fitness)]
    if se_mu == se_mu or se_sigma == se_sigma:  # either stated (not NaN)
        data += [float(se_mu), float(se_sigma)]
    label = BEST_LABEL if len(data) == 6 else BEST_LABEL_PLAIN
    best.layout.dim = [MultiArrayDimension(label=label, size=len(data), stride=len(data))]
    best.data = data
    return best


DIAGNOSTIC_LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
                     "error": DiagnosticStatus.ERROR, "stale": DiagnosticStatus.STALE}


def diagnostics(k: int, dt: float, name: str, hardware_id: str, level: str, message: str,
                values: dict) -> DiagnosticArray:
    """One node's status as a DiagnosticArray stamped with the node's current sample k."""
    m = DiagnosticArray()
    m.header.stamp = stamp(max(0, k), dt) if dt else Time()
    m.status = [DiagnosticStatus(level=DIAGNOSTIC_LEVELS[level], name=name, message=message,
                                 hardware_id=hardware_id,
                                 values=[KeyValue(key=str(a), value=str(b))
                                         for a, b in values.items()])]
    return m
