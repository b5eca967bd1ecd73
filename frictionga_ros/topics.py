"""The message contract of the graph: one row per topic, read by the nodes, the recorder, the
player, the report and the tests (ROS-free: types are interface names, QoS a kind).

Sample k is stamped k * dt exactly (integer nanoseconds) and every message that answers
sample k carries that stamp; ``stamped`` topics begin with that stamp (a header or, for
/clock, the time itself). ``count`` says how many messages a complete run of S samples
carries: ``S+1`` (samples 0..S), ``S`` (0..S-1), ``windows`` (one per learner window), or
``per node`` (latched, one per node). Adding a topic is one row here (and its row in the
README's topic table, which a test compares with this one).
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    name: str
    type: str  # ROS interface, package/msg/Name
    publisher: str  # node name, or "every node"
    subscribers: tuple[str, ...]
    qos: str  # "stream": RELIABLE, KEEP_LAST(DEPTH), VOLATILE; "latched": TRANSIENT_LOCAL
    stamped: bool
    count: str  # "S+1", "S", "windows", "per node"
    recorded: bool = True

    def expected(self, p) -> int | None:
        """Messages a complete run of the parameter set ``p`` carries; None if not counted."""
        if self.count == "S+1":
            return p.samples + 1
        if self.count == "S":
            return p.samples
        if self.count == "windows":
            return min(p.generations, p.samples // p.population) if p.compensation == "learner" \
                else 0
        return None


_GRAPH = ("learner", "controller", "recorder")
CLOCK = Topic("/clock", "rosgraph_msgs/msg/Clock", "plant", ("recorder",), "stream", True, "S+1")
JOINT_STATES = Topic("/joint_states", "sensor_msgs/msg/JointState", "plant", _GRAPH, "stream",
                     True, "S+1")
CONTACT_WRENCH = Topic("/contact_wrench", "geometry_msgs/msg/WrenchStamped", "plant", _GRAPH,
                       "stream", True, "S+1")
JOINT_COMMAND = Topic("/joint_command", "sensor_msgs/msg/JointState", "controller",
                      ("plant", "recorder"), "stream", True, "S")
COMPENSATION = Topic("/friction_compensation", "geometry_msgs/msg/WrenchStamped", "learner",
                     ("controller", "recorder"), "stream", True, "S")
CANDIDATE = Topic("/learner/candidate", "geometry_msgs/msg/Vector3Stamped", "learner",
                  ("recorder",), "stream", True, "S")
BEST = Topic("/learner/best", "std_msgs/msg/Float64MultiArray", "learner",
             ("controller", "recorder"), "stream", False, "windows")
TRUE_JOINT_STATES = Topic("/ground_truth/joint_states", "sensor_msgs/msg/JointState", "plant",
                          ("recorder",), "stream", True, "S+1")
TRUE_WRENCH = Topic("/ground_truth/contact_wrench", "geometry_msgs/msg/WrenchStamped", "plant",
                    ("recorder",), "stream", True, "S+1")
PARAMETERS = Topic("/frictionga/parameters", "std_msgs/msg/String", "every node", ("recorder",),
                   "latched", False, "per node")
READY = Topic("/frictionga/ready", "std_msgs/msg/String", "learner, controller, recorder",
              ("plant",), "latched", False, "per node", recorded=False)

TABLE: tuple[Topic, ...] = (JOINT_STATES, CONTACT_WRENCH, JOINT_COMMAND, COMPENSATION, CANDIDATE,
                            BEST, CLOCK, TRUE_JOINT_STATES, TRUE_WRENCH, PARAMETERS, READY)
BY_NAME = {t.name: t for t in TABLE}
RECORDED = tuple(t for t in TABLE if t.recorded)
COUNTED = tuple(t for t in RECORDED if t.count != "per node")  # what a complete bag must hold


def expected_counts(p) -> dict[str, int]:
    """Messages a complete run carries on each counted topic."""
    return {t.name: t.expected(p) for t in COUNTED}
