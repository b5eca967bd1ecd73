"""The message contract of the graph: one row per topic, read by the nodes, the recorder, the
player, the report and the tests (ROS-free: types are interface names, QoS a kind).

Sample k is stamped k * dt exactly (integer nanoseconds) and every message that answers
sample k carries that stamp; ``stamped`` topics begin with that stamp (a header or, for
/clock, the time itself). ``count`` says how many messages a complete run of S samples
carries: ``S+1`` (samples 0..S), ``S`` (0..S-1), ``S delayed`` (0..S-1 in a run with a loop
delay, none without), ``windows`` (one per learner window), or ``per node`` (latched, one
per node). Adding a topic is one row here (and its row in the
README's topic table, which a test compares with this one).

Names are relative (ROS 2 name resolution): under ``-r __ns:=/arm`` the plant publishes
/arm/joint_states, and every remap applies as usual. ``Topic.default`` is the name under the
root namespace (what a bag of an un-namespaced run holds); a bag says the names it recorded
in its custom_data ``frictionga.topics``. /rosout is rclpy's own and stays absolute. ``source``
"bag" marks rows the recorder writes into the bag itself rather than records from a
publisher (tf, tf_static: tf2_msgs is not among the ROS 2 wheels on PyPI, so the TF of a run
is computed by the recorder from the recorded joint states; on a ROS install with tf2_msgs
the plant also publishes it live; ground_truth/task_* are the task-space quantities of the
paper's figures, for plots of a bag).
"""
from __future__ import annotations

import json
from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    name: str
    type: str  # ROS interface, package/msg/Name
    publisher: str  # node name, or "every node"
    subscribers: tuple[str, ...]
    qos: str  # "stream": RELIABLE, KEEP_LAST(DEPTH), VOLATILE; "latched": TRANSIENT_LOCAL;
    #           "status": RELIABLE, KEEP_LAST(10), VOLATILE; "rosout": rcl's own profile
    stamped: bool
    count: str  # "S+1", "S", "windows", "per node", "wall" (about 1 Hz), "any"
    recorded: bool = True
    source: str = "topic"  # "topic": recorded from its publisher; "bag": written by the recorder

    @property
    def per_sample(self) -> bool:
        """A lock-step stream: counted by samples or windows, one publisher (the row's)."""
        return self.count in ("S+1", "S", "windows", "S delayed")

    @property
    def default(self) -> str:
        """The fully qualified name under the root namespace, no remaps."""
        return self.name if self.name.startswith("/") else "/" + self.name

    def expected(self, p) -> int | None:
        """Messages a complete run of the parameter set ``p`` carries; None if not counted."""
        if self.count == "S+1":
            return p.samples + 1
        if self.count == "S":
            return p.samples
        if self.count == "S delayed":  # only a run with a loop delay carries it
            return p.samples if delayed(p) else 0
        if self.count == "windows":
            return min(p.generations, p.samples // p.population) if p.compensation == "learner" \
                else 0
        return None


_GRAPH = ("learner", "controller", "recorder")
CLOCK = Topic("clock", "rosgraph_msgs/msg/Clock", "plant", ("recorder",), "stream", True, "S+1")
JOINT_STATES = Topic("joint_states", "sensor_msgs/msg/JointState", "plant", _GRAPH, "stream",
                     True, "S+1")
CONTACT_WRENCH = Topic("contact_wrench", "geometry_msgs/msg/WrenchStamped", "plant", _GRAPH,
                       "stream", True, "S+1")
JOINT_COMMAND = Topic("joint_command", "sensor_msgs/msg/JointState", "controller",
                      ("plant", "recorder"), "stream", True, "S")
COMPENSATION = Topic("friction_compensation", "geometry_msgs/msg/WrenchStamped", "learner",
                     ("controller", "recorder"), "stream", True, "S")
CANDIDATE = Topic("learner/candidate", "geometry_msgs/msg/Vector3Stamped", "learner",
                  ("recorder",), "stream", True, "S")
BEST = Topic("learner/best", "std_msgs/msg/Float64MultiArray", "learner",
             ("controller", "recorder"), "stream", False, "windows")
TRUE_JOINT_STATES = Topic("ground_truth/joint_states", "sensor_msgs/msg/JointState", "plant",
                          ("recorder",), "stream", True, "S+1")
TRUE_WRENCH = Topic("ground_truth/contact_wrench", "geometry_msgs/msg/WrenchStamped", "plant",
                    ("recorder",), "stream", True, "S+1")
# each command's arrival at the plant (core/delay.py): x = its loop delay in s, y = the sample
# it arrives in, stamped with the command's sample k
LOOP_DELAY = Topic("plant/loop_delay", "geometry_msgs/msg/Vector3Stamped", "plant",
                   ("recorder",), "stream", True, "S delayed")
PARAMETERS = Topic("frictionga/parameters", "std_msgs/msg/String", "every node", ("recorder",),
                   "latched", False, "per node")
READY = Topic("frictionga/ready", "std_msgs/msg/String", "learner, controller, recorder",
              ("plant",), "latched", False, "per node", recorded=False)
ROBOT_DESCRIPTION = Topic("robot_description", "std_msgs/msg/String", "plant", ("recorder",),
                          "latched", False, "per node")
# each lock-step node's own count of every stream it published, at the end of its run (JSON:
# node, complete, published {row: n}, deviations {key: n}); the recorder's completeness
COUNTS = Topic("frictionga/counts", "std_msgs/msg/String", "plant, controller, learner",
               ("recorder", "learner"), "latched", False, "per node")
DIAGNOSTICS = Topic("diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "every node",
                    ("recorder",), "status", False, "wall")
ROSOUT = Topic("/rosout", "rcl_interfaces/msg/Log", "every node", ("recorder",), "rosout", False,
               "any")
TF = Topic("tf", "tf2_msgs/msg/TFMessage", "recorder", (), "stream", True, "S+1", source="bag")
# for plots of a bag (Foxglove): the paper's Figs 5-11 quantities, from the ground truth
TASK_POSITION = Topic("ground_truth/task_position", "geometry_msgs/msg/Vector3Stamped", "recorder",
                      (), "stream", True, "S+1", source="bag")  # x1, x1d, x1 - x1d in m
TASK_FORCE = Topic("ground_truth/task_force", "geometry_msgs/msg/Vector3Stamped", "recorder", (),
                   "stream", True, "S+1", source="bag")  # |f_n|, |f_n^d|, difference in N
TF_STATIC = Topic("tf_static", "tf2_msgs/msg/TFMessage", "recorder", (), "latched", False,
                  "per node", source="bag")

TABLE: tuple[Topic, ...] = (JOINT_STATES, CONTACT_WRENCH, JOINT_COMMAND, COMPENSATION, CANDIDATE,
                            BEST, CLOCK, TRUE_JOINT_STATES, TRUE_WRENCH, LOOP_DELAY, PARAMETERS,
                            READY,
                            COUNTS, ROBOT_DESCRIPTION, DIAGNOSTICS, ROSOUT, TF, TF_STATIC, TASK_POSITION,
                            TASK_FORCE)
BY_NAME = {t.name: t for t in TABLE}
#: what the recorder subscribes and records
RECORDED = tuple(t for t in TABLE if t.recorded and t.source == "topic")
#: what the recorder writes into the bag itself
WRITTEN = tuple(t for t in TABLE if t.source == "bag")
#: what a complete bag must hold, counted
COUNTED = tuple(t for t in RECORDED if t.per_sample)
#: what the recorder waits for a publisher of before it opens the bag
REQUIRED = COUNTED + (PARAMETERS,)


def delayed(p) -> bool:
    """Whether a run's commands have a loop delay (simulated, or free running): only then does
    the plant publish their arrivals (/plant/loop_delay); without, every one is 0."""
    return bool(getattr(p, "loop_delay", 0.0) or getattr(p, "loop_delay_jitter", 0.0)
                or getattr(p, "loop_delay_trace", "") or getattr(p, "free_running", False))


def row(name: str) -> Topic | None:
    """The row of a topic name as the table writes it or under the root namespace
    ('joint_states' or '/joint_states'); None if it is not one of the graph's."""
    return BY_NAME.get(name) or BY_NAME.get(name.lstrip("/"))


def recorded_names(custom_data: dict) -> dict[str, str]:
    """Row name -> the topic name a bag recorded it under (its custom_data
    ``frictionga.topics``; bags before it hold the root-namespace names)."""
    names = {t.name: t.default for t in TABLE}
    try:
        given = json.loads(custom_data.get("frictionga.topics", "{}"))
    except (TypeError, ValueError):
        given = {}
    if isinstance(given, dict):
        names.update({k: str(v) for k, v in given.items() if k in names})
    return names


def expected_counts(p) -> dict[str, int]:
    """Messages a complete run carries on each counted topic."""
    return {t.name: t.expected(p) for t in COUNTED}
