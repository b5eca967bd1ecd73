"""What a node says about itself: the rows of the parameter table it takes, declared as
read-only ROS parameters, validated by the core's rules and published latched on
/frictionga/parameters (a recording says how the run was made); its /diagnostics status
about once a second of wall time and at exit; and, for the lock-step nodes, at the end of
their run, how many messages they published on each stream, latched on /frictionga/counts
(what the recorder's completeness is judged against)."""
from __future__ import annotations

import json
from collections.abc import Callable

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from std_msgs.msg import String

from .. import topics
from ..core import params
from . import messages as msg
from .guard import PublisherGuard


def descriptor(spec: params.Spec) -> ParameterDescriptor:
    """Read-only, with the accepted values in words: the values themselves are checked once,
    by the core's table (dynamic typing lets an int reach it where a float is meant, which
    it accepts, and a wrong type reach it, which it names)."""
    return ParameterDescriptor(description=spec.description, read_only=True,
                               dynamic_typing=True, additional_constraints=spec.accepts())


class Parameters:
    """A node's parameters (a mixin of GraphNode): ``self.parameters``, frozen and validated.
    Besides rclpy's Node and GraphNode's own (base.py), it uses only what is declared here."""

    #: publish the parameters (every node of the run; not the player)
    publishes_parameters = True

    def declare_rows(self) -> params.Params:
        """Declare every row this node takes (``node_name``, see params.Spec.takes), refuse
        names the table does not have, validate; the node's parameters."""
        values = {}
        for spec in params.rows(self.node_name):
            try:
                values[spec.name] = self.declare_parameter(spec.name, spec.default,
                                                           descriptor(spec)).value
            except ParameterException as exc:
                raise self.fatal(2, f"parameter '{spec.name}' is not accepted: it takes "
                                    f"{spec.accepts()} ({type(exc).__name__}: {exc})") from None
        self.refuse_unknown_parameters()
        try:
            return params.validate(values, self.node_name)
        except params.ParameterError as exc:
            raise self.fatal(2, str(exc)) from None

    def refuse_unknown_parameters(self) -> None:
        """A value given for a name that is neither a row of the parameter table nor one of
        rclpy's own (a misspelt ``-p durration:=2.0``, say) stops the node, naming it and the
        closest known names, as a parameter file with that name is refused."""
        known = set(params.SPECS) | set(self._parameters)
        qos = sorted(n for n in self._parameter_overrides if n.startswith("qos_overrides."))
        if qos:
            raise self.fatal(2, params.qos_override_message(qos[0]))
        unknown = sorted(n for n in self._parameter_overrides if n not in known)
        if unknown:
            raise self.fatal(2, params.unknown_message(*unknown))

    def publish_parameters(self) -> None:
        """The node's name and its whole parameter set, latched."""
        if self.publishes_parameters:
            self.parameters_publisher = self.publisher(topics.PARAMETERS)
            self.parameters_publisher.publish(String(data=json.dumps(
                {"node": self.fqn, "params": self.parameters.as_dict()})))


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


class Diagnostics:
    """A node's /diagnostics status (a mixin of GraphNode), published by the 1 Hz heartbeat
    and once more at exit. Besides rclpy's Node and GraphNode's own (base.py), it uses only
    what is declared here."""

    started: bool  # Handshake
    peers: list | None  # Handshake
    missing_peers: Callable[[], str]  # Handshake
    guard: PublisherGuard  # GraphNode's: its ``departed``, the publishers replaced per stream

    #: /diagnostics, about once a second of wall time (a steady timer started by run())
    diagnostics_period = 1.0
    #: publish /diagnostics and log to /rosout (every node of the graph; not the viewer,
    #: which a run must not see)
    publishes_diagnostics = True

    def current_sample(self) -> int:
        """The sample the node is at (stamps its diagnostics)."""
        return 0

    def diagnostic_status(self) -> tuple[str, str, dict]:
        """(level 'ok'|'warn'|'error', message, key values) of the node now; subclasses add
        to the dictionary of the base."""
        state = ("finished" if self.status is not None else
                 "running" if self.started else "waiting for its peers")
        values = {"state": state, "sample": self.current_sample(),
                  "rejected_messages": self.rejected, "pauses": self.liveness.pauses,
                  "replaced_publishers": sum(len(d) for d in self.guard.departed.values())}
        if not self.started and self.peers is not None and self.status is None:
            values["waiting_for"] = self.missing_peers()
        level = "warn" if self.rejected else "ok"
        if self.status:
            level = "error"
        return level, (self.why or state), values

    def publish_diagnostics(self) -> None:
        if not self.publishes_diagnostics:
            return
        level, message, values = self.diagnostic_status()
        self.diagnostics_publisher.publish(msg.diagnostics(
            self.current_sample(), self.dt or 0.0, f"frictionga_ros: {self.fqn}",
            "frictionga_arm", level, message, values))
