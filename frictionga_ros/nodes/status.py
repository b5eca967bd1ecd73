"""What a node says about itself: the rows of the parameter table it takes, declared as
read-only ROS parameters, validated by the core's rules and published latched on
/frictionga/parameters (a recording says how the run was made); the messages it rejects;
its /diagnostics status about once a second of wall time and at exit; and, for the lock-step
nodes, at the end of their run, how many messages they published on each stream, latched on
/frictionga/counts (what the recorder's completeness is judged against)."""
from __future__ import annotations

import json

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from std_msgs.msg import String

from .. import topics
from ..core import params
from ..liveness import NodeExit
from . import messages as msg


def descriptor(spec: params.Spec) -> ParameterDescriptor:
    """Read-only, with the accepted values in words: the values themselves are checked once,
    by the core's table (dynamic typing lets an int reach it where a float is meant, which
    it accepts, and a wrong type reach it, which it names)."""
    return ParameterDescriptor(description=spec.description, read_only=True,
                               dynamic_typing=True, additional_constraints=spec.accepts())


def declare_parameters(node) -> params.Params:
    """Declare every row ``node`` takes (its ``node_name``, see params.Spec.takes), refuse
    names the table does not have, validate; the node's parameters, frozen."""
    values = {}
    for spec in params.rows(node.node_name):
        try:
            values[spec.name] = node.declare_parameter(spec.name, spec.default,
                                                       descriptor(spec)).value
        except ParameterException as exc:
            raise NodeExit.logged_by(
                node.get_logger(), 2, f"parameter '{spec.name}' is not accepted: it takes "
                f"{spec.accepts()} ({type(exc).__name__}: {exc})") from None
    refuse_unknown_parameters(node)
    try:
        return params.validate(values, node.node_name)
    except params.ParameterError as exc:
        raise NodeExit.logged_by(node.get_logger(), 2, str(exc)) from None


def refuse_unknown_parameters(node) -> None:
    """A value given for a name that is neither a row of the parameter table nor one of
    rclpy's own (a misspelt ``-p durration:=2.0``, say) stops the node, naming it and the
    closest known names, as a parameter file with that name is refused."""
    known = set(params.SPECS) | set(node._parameters)
    qos = sorted(n for n in node._parameter_overrides if n.startswith("qos_overrides."))
    if qos:
        raise NodeExit.logged_by(node.get_logger(), 2, params.qos_override_message(qos[0]))
    unknown = sorted(n for n in node._parameter_overrides if n not in known)
    if unknown:
        raise NodeExit.logged_by(node.get_logger(), 2, params.unknown_message(*unknown))


def reject(node, topic: topics.Topic, reason: str) -> None:
    """A message on ``topic`` refused for ``reason``: counted (the diagnostics'
    ``rejected_messages``) and logged at most once a second (``node.once_a_second``)."""
    node.rejected += 1
    node.get_logger().warning(f"rejected a message on {node.topic_name(topic)}: {reason} "
                              f"({node.rejected} rejected so far)", **node.once_a_second)


def parameters_message(node) -> String:
    """The node's name and its whole parameter set (latched on /frictionga/parameters)."""
    return String(data=json.dumps({"node": node.fqn, "params": node.parameters.as_dict()}))


#: what, in a node's state, makes a run deviate from the lock-step (and so not comparable with
#: an undisturbed run): samples commanded with the fallback u, samples a learner never
#: answered (it resumed after the loop went on without it), a publisher that replaced a lost
#: one. Pauses and rejected messages alone do not change the numbers (the lock-step waits; a
#: repeated sample is answered again).
DEVIATIONS = ("degraded_samples", "skipped_samples", "replaced_publishers")


class Counted:
    """A publisher of a lock-step stream that counts what it published (``published``);
    everything else is the rclpy publisher's."""

    def __init__(self, publisher):
        self.publisher, self.published = publisher, 0

    def publish(self, message) -> None:
        self.publisher.publish(message)
        self.published += 1

    def repeat(self, message) -> None:
        """Send a message already counted again (an answer the plant asked for twice: the
        recorder keeps one of each stamp)."""
        self.publisher.publish(message)

    def __getattr__(self, name):
        return getattr(self.publisher, name)


class Counts:
    """A node's final counts (``node.final_counts``, an object of the node's): for a lock-step node
    (its class's ``states_counts``) every stream of the topic table it publishes is counted
    (:class:`Counted`), and :meth:`state`, at the end of the run, publishes the counts latched
    on /frictionga/counts with the node's deviations. It uses of its node only
    :data:`NODE_USES`."""

    #: what the counts use of their node (test_layers checks)
    NODE_USES = ("states_counts", "node_name", "fqn", "status", "diagnostic_status", "publisher")

    def __init__(self, node):
        self.node = node
        self.streams: dict[str, Counted] = {}  # row -> its counted publisher
        self.publisher = None  # /frictionga/counts, made by open()

    def open(self) -> None:
        """The latched publisher of the counts (a lock-step node's)."""
        if self.node.states_counts:
            self.publisher = self.node.publisher(topics.COUNTS)

    def counted(self, publisher, topic: topics.Topic):
        """``publisher`` of ``topic``, counted when it is one of this node's streams."""
        node = self.node
        if not (node.states_counts and topic.per_sample and topic.publisher == node.node_name):
            return publisher
        self.streams[topic.name] = Counted(publisher)
        return self.streams[topic.name]

    def state(self) -> None:
        """{"node", "complete" (the node ran its whole run: status 0, not stopped by a
        signal), "published": {row: messages}, "deviations": {key: count}}, latched."""
        if self.publisher is None:
            return
        values = self.node.diagnostic_status()[2]
        self.publisher.publish(String(data=json.dumps({
            "node": self.node.fqn, "complete": self.node.status == 0,
            "published": {row: pub.published for row, pub in self.streams.items()},
            "deviations": {k: int(values[k]) for k in DEVIATIONS if k in values}})))


def diagnostics_name(fqn: str) -> str:
    """The name of a node's status in /diagnostics (the node fully qualified)."""
    return f"frictionga_ros: {fqn}"


def publish_diagnostics(node) -> None:
    """The node's /diagnostics status now (its ``diagnostic_status``), stamped with its
    current sample; nothing for a node that publishes none (the viewer)."""
    if node.diagnostics_publisher is None:
        return
    level, message, values = node.diagnostic_status()
    node.diagnostics_publisher.publish(msg.diagnostics(
        node.current_sample(), node.dt or 0.0, diagnostics_name(node.fqn),
        "frictionga_arm", level, message, values))
