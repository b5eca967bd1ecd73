"""recorder: writes every topic of the graph to a rosbag2 bag (metadata version 9, MCAP, CDR).

Raw subscriptions hand over the CDR bytes exactly as rosbag2 stores them; rosbags' Writer
writes them with the type definitions and the publishers' real offered QoS. Every message is
logged at its simulated time (its stamp; the latest /clock for unstamped ones). Duplicates
(samples the plant sent again) are dropped by stamp. No message is lost: the recorder
announces itself ready (/frictionga/ready) once every subscription has matched its
publisher, and the plant waits for that before sample 0; all traffic is RELIABLE with a history of
messages.DEPTH samples, so the recorder may lag that far behind without losing any.

Names are resolved as rclpy resolves them (the recorder's namespace and remaps: give it the
same ``-r __ns:=`` and remaps as the graph) and recorded as resolved. Besides the graph's
topics it records robot_description, /diagnostics and the /rosout lines of the nodes of its
namespace, and writes tf_static and tf (one per sample, from the recorded /joint_states and
the URDF's kinematics, frictionga_ros.core.description) into the bag itself with rosbags'
typestore, since tf2_msgs is not among the ROS 2 wheels on PyPI.

custom_data in metadata.yaml: frictionga.params (this run's parameters, JSON),
frictionga.complete ("true" when every expected message arrived), frictionga.samples,
frictionga.parameters_from (the nodes whose parameters make frictionga.params),
frictionga.topics (row name -> recorded name, JSON), frictionga.namespace,
frictionga.versions (the versions of the packages the run's numbers depend on, JSON: the
recorder's environment, which run_case.sh and the tests share with the other nodes).
"""
from __future__ import annotations

import json
import struct
import time
from datetime import datetime
from pathlib import Path

from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from . import base
from .runtime import run
from .. import cdr
from ..bagfile import versions
from . import messages as msg
from .. import topics
from ..core import description
from ..core import params


def _time(d) -> QosTime:
    return QosTime(sec=int(d.nanoseconds // 1_000_000_000), nsec=int(d.nanoseconds % 1_000_000_000))


def to_rosbags_qos(q) -> Qos:
    """An rclpy QoSProfile as rosbags' Qos (for offered_qos_profiles)."""
    return Qos(
        history=QosHistory(int(q.history)), depth=int(q.depth),
        reliability=QosReliability(int(q.reliability)),
        durability=QosDurability(int(q.durability)),
        deadline=_time(q.deadline), lifespan=_time(q.lifespan),
        liveliness=QosLiveliness(int(q.liveliness)),
        liveliness_lease_duration=_time(q.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions))


class RecorderNode(base.GraphNode):
    node_name = "recorder"
    LINGER = 1.0  # s

    def __init__(self):
        super().__init__()
        # the case name becomes a path component only through safe_name ('../..' stays here)
        path = self.p.path or f"bags/{params.safe_name(self.p.case)}_{datetime.now():%Y%m%d_%H%M%S}"
        self.path = Path(path)
        if self.path.exists():
            raise base.NodeExit(2, f"parameter 'path': {self.path} exists already; the recorder "
                                   f"never overwrites a bag")
        self.expected = topics.expected_counts(self.p)
        self.counts = {t.name: 0 for t in topics.RECORDED + topics.WRITTEN}
        self.last_stamp = {t.name: -1 for t in topics.RECORDED}
        self.duplicates = 0
        self.now_ns = 0
        self.writer = None
        self.began = False
        self.node_params: dict[str, dict] = {}  # fully qualified node name -> its parameters
        self.names = {t.name: self.topic_name(t) for t in topics.TABLE}  # row -> resolved name
        from ..core.model import robot_record
        from ..core.truth import desired_path, task_path
        task_path([(0.1, -1.0, 0.0, 0.0)], robot_record(params.validate({})))  # load the kernels now
        desired_path([0.0], 0.3, 0.5)
        ns = self.get_namespace().strip("/")
        self.log_prefix = ns.replace("/", ".") + "." if ns else ""  # loggers of this namespace
        self.tf_pending: list[tuple[int, float, float]] = []  # (ns, q1, q2) to write as tf
        self.task_pending: list[tuple[topics.Topic, int, float]] = []  # ground truth x1 or f_n
        self.plant_sample = None  # the plant's sample in its latest diagnostics
        # once complete, the recorder waits up to LINGER wall seconds for the final
        # diagnostics (and /rosout lines) of the graph's nodes
        self.completed_at = None
        self.last_checkpoint = time.monotonic()
        self.broken = False  # a write failed: the bag is left as it is on disk
        self.graph = [f"frictionga_ros: {self.peer_name(n)}"
                      for n in ("plant", "controller", "learner")]
        self.finished: set[str] = set()
        self.node_status: dict[str, dict] = {}  # each node's latest diagnostics values
        self._expected_now: dict[str, int] | None = None  # expected_now(), until diagnostics
        # what is recorded comes from the graph's own nodes only: messages whose publisher is
        # not identified yet wait in ``held``; those of other nodes are dropped and counted
        self.held: dict[str, list[tuple[topics.Topic, bytes, float]]] = {}  # row -> in order
        self.dropped: dict[str, int] = {}  # row -> messages not recorded: not the graph's
        self.undecodable = 0
        self.sources = {t.name: {"gids": set(), "graph": set(), "foreign": set(), "total": 0}
                        for t in self.VETTED}

    def start(self) -> None:
        self.subs = {t.name: self.subscription(t, (lambda data, t=t: self.on_message(t, data)),
                                               raw=True) for t in topics.RECORDED}
        self.early: list[tuple[topics.Topic, bytes]] = []  # latched messages before the writer opened
        self.peers = [(f"its subscription to {self.names[t.name]} to match a publisher",
                       (lambda s=self.subs[t.name]: s.get_publisher_count() >= 1))
                      for t in topics.REQUIRED]

    def on_peers(self) -> None:
        """Every topic has its publisher: open the bag with their offered QoS, then say so."""
        try:
            self.open_bag()
        except OSError as exc:  # an unwritable or full place
            self.writer = None
            raise self.fatal(2, f"cannot write the bag at {self.path}: {exc.strerror or exc}"
                                f" ({type(exc).__name__})") from None
        for row, data in self.early:
            self.on_message(row, data)
        self.early = []
        self.ready()
        self.get_logger().info(f"recording to {self.path}")

    def open_bag(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        store = get_typestore(Stores.ROS2_JAZZY)
        self.writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.set_custom_data("frictionga.samples", str(self.p.samples))
        self.writer.set_custom_data("frictionga.complete", "false")
        self.writer.set_custom_data("frictionga.topics", json.dumps(
            {t.name: self.names[t.name] for t in topics.RECORDED + topics.WRITTEN}))
        self.writer.set_custom_data("frictionga.namespace", self.get_namespace())
        self.writer.set_custom_data("frictionga.versions", json.dumps(versions()))
        self.writer.open()
        self.store = store
        self.conn = {}
        for topic in topics.RECORDED + topics.WRITTEN:
            name = self.names[topic.name]
            offered = ([to_rosbags_qos(i.qos_profile)
                        for i in self.get_publishers_info_by_topic(name)]
                       if topic.source == "topic" else [to_rosbags_qos(msg.qos(topic))])
            self.conn[topic.name] = self.writer.add_connection(
                name, topic.type, typestore=store, serialization_format="cdr",
                offered_qos_profiles=offered)

    #: rows of several publishers or of one that is not a lock-step stream, each message
    #: taken only while every publisher of the row is one of the graph's nodes
    VETTED = (topics.PARAMETERS, topics.DIAGNOSTICS, topics.ROBOT_DESCRIPTION)
    #: wall seconds a message waits in ``held`` for discovery to identify its publisher
    HOLD = 5.0

    def on_message(self, row: topics.Topic, data: bytes, since: float | None = None) -> None:
        if self.intruded:
            return  # a second publisher appeared: nothing more is recorded as the run's
        if self.writer is None:
            if self.status is None and len(self.early) < 1000:
                self.early.append((row, bytes(data)))
            return
        topic = row.name
        if row is topics.ROSOUT and not self.ours(data):
            return
        if row.per_sample:
            if topic not in self.confirmed:  # its publisher's node not identified yet
                return self.hold(row, data, since)
            if since is None and self.held.get(topic):  # what waited goes first (in order)
                self.release_held(topic)
            try:
                cdr.check(row.type, data)
            except cdr.CdrError as exc:
                self.undecodable += 1
                return self.reject(row, f"not recorded, it does not decode: {exc}")
        elif topic in self.sources:
            verdict = self.source_of(row)
            if verdict == "unidentified":
                return self.hold(row, data, since)
            if verdict:
                return self.drop(row, verdict)
            if row is topics.PARAMETERS and not self.parameters_of(data):
                return
        if not row.stamped:
            ns = self.now_ns
        else:
            sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
            ns = sec * 1_000_000_000 + nsec
            if ns <= self.last_stamp[topic]:
                self.duplicates += 1
                return
            self.last_stamp[topic] = ns
            self.now_ns = max(self.now_ns, ns)
        try:
            self.writer.write(self.conn[topic], ns, data)
        except OSError as exc:
            self.write_failed(exc)
        self.counts[topic] += 1
        if row is topics.JOINT_STATES:
            self.tf_pending.append((ns, *self.joint_positions(data)))
        elif row is topics.TRUE_JOINT_STATES:
            self.task_pending.append((topics.TASK_POSITION, ns, self.joint_positions(data)))
        elif row is topics.TRUE_WRENCH:
            self.task_pending.append((topics.TASK_FORCE, ns, self.normal_force(data)))
        if not row.per_sample:  # parameters, description, diagnostics, log
            if row is topics.DIAGNOSTICS:
                self.diagnostics_of(data)
        else:
            self.began = True
            self.progress()
            if self.complete() and self.completed_at is None:
                self.completed_at = time.monotonic()  # now the nodes' last words (tick)

    def hold(self, row: topics.Topic, data: bytes, since: float | None) -> None:
        """Keep a message until discovery identifies its publisher's node (``tick`` hands it
        back), at most HOLD wall seconds; then it is dropped as not the graph's."""
        since = time.monotonic() if since is None else since
        held = self.held.setdefault(row.name, [])
        if time.monotonic() - since > self.HOLD or len(held) >= 4 * msg.DEPTH:
            return self.drop(row, "its publisher's node was never identified")
        held.append((row, bytes(data), since))

    def source_of(self, row: topics.Topic) -> str:
        """'' when every publisher of ``row`` is a node of the graph (the robot description:
        the plant), 'unidentified' while one is not identified yet, else what is wrong."""
        src = self.sources[row.name]
        infos = self.publishers_of(row)
        src["gids"] |= set(infos)
        allowed = self.owners(row)
        foreign = {n for n in infos.values() if n and n not in allowed}
        src["foreign"] |= foreign
        # kept once identified: the node of a publisher that is ending turns unknown again
        src["graph"] |= {g for g, n in infos.items() if n in allowed}
        if foreign:
            if row is topics.PARAMETERS:  # the run's truth could be forged: stop
                self.intruded = True
                raise self.fatal(4, f"a node that is not the graph's publishes on "
                                    f"{self.names[row.name]} (node {', '.join(sorted(foreign))})"
                                    f": the run's parameters cannot be told from forged ones; "
                                    f"stopping (give each graph its own ROS_DOMAIN_ID)")
            return f"published by {', '.join(sorted(foreign))}, not a node of the graph"
        if any(not n and g not in src["graph"] for g, n in infos.items()):
            return "unidentified"
        if src["total"] > len(src["gids"]):
            return "a publisher came and went before its node was identified"
        return ""

    def on_publishers(self, topic: topics.Topic, info) -> None:
        """Every publisher that ever matched a vetted row is counted (rclpy's cumulative
        ``total_count``): one that came and went before it was seen leaves the row suspect."""
        if topic.name in self.sources:
            src = self.sources[topic.name]
            src["total"] = max(src["total"], int(info.total_count))
            src["gids"] |= set(self.publishers_of(topic))

    def drop(self, row: topics.Topic, why: str) -> None:
        """A message that is not the graph's: not recorded, counted (a deviation), said."""
        self.dropped[row.name] = self.dropped.get(row.name, 0) + 1
        self.reject(row, f"not recorded, {why}")

    def release_held(self, row: str | None = None) -> None:
        """Hand back what waits in ``held``, of one row or of all, in order."""
        for name in [row] if row is not None else list(self.held):
            for row_, data, since in self.held.pop(name, []):
                self.on_message(row_, data, since)

    def ours(self, data: bytes) -> bool:
        """A /rosout line of a node in the recorder's namespace."""
        from rclpy.serialization import deserialize_message
        try:
            name = deserialize_message(data, msg.Log).name
        except Exception:  # noqa: BLE001 - a line that cannot be read is not recorded
            return False
        return name.startswith(self.log_prefix) and "." not in name[len(self.log_prefix):]

    @staticmethod
    def joint_positions(data: bytes) -> tuple[float, float]:
        try:
            pos = cdr.joint_positions(data)
        except cdr.CdrError:
            pos = ()
        return (pos[0], pos[1]) if len(pos) == 2 else (float("nan"), float("nan"))

    @staticmethod
    def normal_force(data: bytes) -> float:
        try:
            return cdr.wrench_force(data)[1]
        except cdr.CdrError:
            return float("nan")

    def diagnostics_of(self, data: bytes) -> None:
        """Keep the plant's sample from its diagnostics (the recorder's lag is measured
        against it)."""
        from rclpy.serialization import deserialize_message
        try:
            for st in deserialize_message(data, msg.DiagnosticArray).status:
                if st.name in self.graph and st.values and st.values[0].value == "finished":
                    self.finished.add(st.name)
                if st.name in self.graph:
                    self.node_status[st.name] = {kv.key: kv.value for kv in st.values}
                    self._expected_now = None
                if st.name in self.graph and self.began and self.completed_at is None and \
                        self.complete():  # a learner's last count may complete the bag
                    self.completed_at = time.monotonic()
                if st.name == self.graph[0]:  # the plant
                    self.plant_sample = int(next(kv.value for kv in st.values
                                                 if kv.key == "sample"))
        except Exception:  # noqa: BLE001 - someone else's diagnostics
            pass

    def robot(self):
        """The run's geometry and task (the plant's l1, l2, surface_x2, the controller's
        x1d_amplitude, x1d_omega, f_n_desired: the truth), or None before their parameters
        came."""
        from types import SimpleNamespace
        values = {}
        for node in ("controller", "plant"):
            values.update(self.node_params.get(self.peer_name(node), {}))
        need = ("l1", "l2", "m1", "m2", "gravity", "surface_x2", "x1d_amplitude", "x1d_omega",
                "f_n_desired")
        return SimpleNamespace(**values) if all(k in values for k in need) else None

    def write_derived(self) -> None:
        """What the recorder writes into the bag itself, from what it recorded since the last
        call, once the run's geometry is known: tf_static once, the links' TF of each
        /joint_states, the task-space position and force of each ground-truth sample."""
        robot = self.robot()
        if robot is None:
            return
        from ..core.model import robot_record
        from ..core.truth import desired_path, sample_index, task_path
        if not self.counts[topics.TF_STATIC.name]:
            self.writer.write(self.conn[topics.TF_STATIC.name], 0,
                              cdr.tf_message(0, description.static_transforms(robot)))
            self.counts[topics.TF_STATIC.name] = 1
            self.kinematics = robot_record(robot)
        pending, self.tf_pending = self.tf_pending, []
        for ns, q1, q2 in pending:
            self.writer.write(self.conn[topics.TF.name], ns,
                              cdr.tf_message(ns, description.link_transforms(q1, q2, robot)))
        self.counts[topics.TF.name] += len(pending)
        pending, self.task_pending = self.task_pending, []
        # x1 and x1d as the report computes them (core.truth), in one call for what is pending
        at = [i for i, (row, _, _) in enumerate(pending) if row is topics.TASK_POSITION]
        x1 = task_path([(*pending[i][2], 0.0, 0.0) for i in at], self.kinematics)[0]
        x1d = desired_path([sample_index(pending[i][1], self.dt) * self.dt for i in at],
                           robot.x1d_amplitude, robot.x1d_omega)[0]
        position = {i: (float(a), float(b), float(a - b)) for i, a, b in zip(at, x1, x1d)}
        for i, (row, ns, value) in enumerate(pending):
            if row is topics.TASK_POSITION:
                vec = position[i]
            else:
                vec = (abs(value), robot.f_n_desired, abs(value) - robot.f_n_desired)
            self.writer.write(self.conn[row.name], ns, cdr.vector3_stamped(ns, vec))
            self.counts[row.name] += 1

    def current_sample(self) -> int:
        return max(0, self.last_stamp[topics.JOINT_STATES.name]) // msg.dt_ns(self.dt)

    def diagnostic_status(self):
        level, message, values = super().diagnostic_status()
        values.update(bag=str(self.path), complete=self.writer is not None and self.complete(),
                      messages=sum(self.counts.values()), duplicates_dropped=self.duplicates,
                      missing=self.missing() if self.began else "")
        if self.plant_sample is not None:
            values["lag_samples"] = max(0, self.plant_sample - self.current_sample())
        return level, message, values

    def parameters_of(self, data: bytes) -> bool:
        """Keep a node's parameter set (the JSON of a parameters message) if it is one of the
        graph's nodes' and the first that node sent (a node publishes its set once; the same
        set again is a restarted node); whether it is recorded. Two different sets for one
        node stop the run: one of them is not that node's."""
        from rclpy.serialization import deserialize_message
        try:
            m = json.loads(deserialize_message(data, msg.String).data)
            node, values = str(m["node"]), dict(m["params"])
        except (ValueError, KeyError, TypeError) as exc:
            self.drop(topics.PARAMETERS, f"a parameters message that is not one: {exc}")
            return False
        if node not in self.graph_nodes():
            self.drop(topics.PARAMETERS, f"a parameter set for {node}, not a node of the graph")
            return False
        if node == self.fqn and values != self.p.as_dict():
            return False  # the recorder's own set is its own (a played bag has its recorder's)
        if node in self.node_params:
            if self.node_params[node] != values:
                self.intruded = True
                raise self.fatal(4, f"two different parameter sets for {node} on "
                                    f"{self.names[topics.PARAMETERS.name]}: one of them is not that "
                                    f"node's; stopping")
            return False
        self.node_params[node] = values
        return True

    def run_parameters(self) -> dict:
        """The run's parameters: each row as the node that takes it declared it (the plant's
        mu is the truth, not the recorder's), the recorder's own where no node sent it."""
        return params.run_from_nodes(self.node_params, self.p.as_dict(), self.get_namespace())

    #: what, in a node's diagnostics, makes a run deviate from the lock-step (and so not
    #: comparable with an undisturbed run): samples commanded with the fallback u, samples a
    #: learner never answered (it resumed after the loop went on without it), a publisher
    #: that replaced a lost one. Pauses and rejected messages alone do not change the numbers
    #: (the lock-step waits; a repeated sample is answered again).
    DEVIATIONS = ("degraded_samples", "skipped_samples", "replaced_publishers")

    def deviations(self) -> dict:
        """{node: {key: count}} of what made the run deviate, from the nodes' last
        diagnostics; also the nodes whose final diagnostics never came."""
        out = {}
        for name, values in self.node_status.items():
            dev = {k: int(values[k]) for k in self.DEVIATIONS
                   if k in values and values[k].lstrip("-").isdigit() and int(values[k])}
            if dev:
                out[name.split(": ", 1)[-1]] = dev
        dropped = {self.names[k]: n for k, n in self.dropped.items() if n}
        for name, src in self.sources.items():  # a publisher gone before it was identified
            if src["total"] > len(src["gids"]):
                dropped.setdefault(self.names[name], 0)
        if dropped:
            out["not_recorded"] = dropped  # topic -> messages that were not the graph's
        if self.undecodable:
            out.setdefault("recorder", {})["undecodable_messages"] = self.undecodable
        if self.complete() and set(self.graph) - self.finished:
            missing = sorted(n.split(": ", 1)[-1] for n in set(self.graph) - self.finished)
            out["unconfirmed"] = {"final_diagnostics_missing": len(missing)}
        return out

    def expected_now(self) -> dict[str, int]:
        """The messages a complete bag holds: those of a whole run, less what a learner that
        resynced never published (learner.py: its diagnostics count its ``resyncs``, the
        samples the loop went on without it, ``skipped_samples``, and the windows it closed,
        ``windows``). A resync changes the windows even when it skipped no sample (it resumed
        at the sample it was on, the candidate in flight not judged: a fresh-clone CI run
        waited for a 30th window that a learner with 0 skipped samples never closed)."""
        if self._expected_now is not None:
            return self._expected_now
        out = dict(self.expected)
        for name, values in self.node_status.items():
            skipped, windows, resyncs = (_count(values.get(k)) for k in (
                "skipped_samples", "windows", "resyncs"))
            if not (skipped or resyncs):
                continue
            node = name.rsplit("/", 1)[-1]
            for row in topics.COUNTED:
                if row.publisher == node and row.name in out:
                    out[row.name] = (windows if row.count == "windows" else
                                     max(0, out[row.name] - skipped))
        self._expected_now = out  # until the next diagnostics
        return out

    def complete(self) -> bool:
        return all(self.counts[t] >= n for t, n in self.expected_now().items())

    def missing(self) -> str:
        return ", ".join(f"{t} {self.counts[t]}/{n}" for t, n in self.expected_now().items()
                         if self.counts[t] < n)

    #: wall seconds between checkpoints: the pending MCAP chunk written out and the file
    #: flushed, so that a recorder killed (SIGKILL, a full disk) loses at most this much;
    #: ``frictionga reindex`` makes such a bag readable again
    CHECKPOINT = 0.5

    def checkpoint(self) -> None:
        storage = getattr(self.writer, "storage", None)
        try:  # rosbags' MCAP writer keeps one chunk of up to 1 MiB in memory
            if storage.chunk.bio.tell():
                storage.close_chunk()
            storage.bio.flush()
        except AttributeError:  # a rosbags without these internals: no checkpoints
            self.CHECKPOINT = float("inf")
            self.get_logger().warning("this rosbags' MCAP writer cannot be checkpointed: a "
                                      "killed recorder loses its last chunk (up to 1 MiB)")
        self.last_checkpoint = time.monotonic()

    def write_failed(self, exc: OSError):
        """A write failed (a full disk, say): stop; what is on disk stays (reindex)."""
        self.broken = True
        raise self.fatal(1, f"cannot write the bag {self.path}: {exc.strerror or exc} "
                            f"({type(exc).__name__}); what was written up to the last "
                            f"checkpoint is kept: 'frictionga reindex {self.path}' makes it "
                            f"readable")

    #: a run whose plant has not sent sample 0 this many times ``startup_timeout`` wall
    #: seconds after the recorder was ready is given up (a plant that never starts)
    FIRST_SAMPLE = 2.0

    def tick(self) -> None:
        if self.broken:
            return
        if self.held:
            self.release_held()
        if self.status is None and not self.began and self.writer is not None and \
                self.waited() > self.FIRST_SAMPLE * self.p.startup_timeout:
            return self.finish(1, f"no sample came within "
                                  f"{self.FIRST_SAMPLE * self.p.startup_timeout:.0f} s of the "
                                  f"recorder being ready: the plant never started (or ended "
                                  f"before sample 0); bag {self.path} closed INCOMPLETE")
        try:
            if self.writer is not None and (self.tf_pending or self.task_pending):
                self.write_derived()
            if self.writer is not None and \
                    time.monotonic() - self.last_checkpoint >= self.CHECKPOINT:
                self.checkpoint()
        except OSError as exc:
            self.write_failed(exc)
        if self.status is None and self.completed_at is not None and (
                self.finished >= set(self.graph) or
                time.monotonic() - self.completed_at > self.LINGER):
            self.finish(0, f"bag complete: {self.path} ({sum(self.counts.values())} messages, "
                           f"{self.duplicates} duplicates dropped)")
        if self.status is None and self.began and self.waited() > self.p.idle_timeout:
            self.finish(1, f"no message for {self.p.idle_timeout} s: bag {self.path} closed "
                           f"INCOMPLETE, missing {self.missing()}")

    def on_exit(self) -> None:
        if self.writer is not None and self.broken:
            self.get_logger().error(f"the bag {self.path} is not closed (a write failed): run "
                                    f"'frictionga reindex {self.path}'")
            self.writer = None
            return
        if self.writer is not None:
            try:
                self.close_bag()
            except OSError as exc:
                self.get_logger().error(f"cannot close the bag {self.path}: {exc.strerror or exc}"
                                        f"; run 'frictionga reindex {self.path}'")
            self.writer = None

    def close_bag(self) -> None:
        if self.writer is not None:
            self.write_derived()
            try:
                run = self.run_parameters()
            except params.ParameterError as exc:  # a node sent values the table refuses
                self.get_logger().error(f"the nodes' parameters do not make a run: {exc}")
                run = params.validate(self.p.as_dict()).as_dict()
            self.writer.set_custom_data("frictionga.params", json.dumps(run))
            self.writer.set_custom_data("frictionga.parameters_from",
                                        ",".join(sorted(self.node_params)))
            self.writer.set_custom_data("frictionga.complete",
                                        str(self.complete() and not self.status).lower())
            if self.status != 0 and self.reason:  # a failure, or a signal (status None)
                self.writer.set_custom_data("frictionga.stopped", self.reason)
            self.writer.set_custom_data("frictionga.deviations",
                                        json.dumps(self.deviations(), sort_keys=True))
            foreign = {self.names[k]: sorted(v["foreign"]) for k, v in self.sources.items()
                       if v["foreign"]}
            if foreign:  # who sent what was not recorded
                self.writer.set_custom_data("frictionga.foreign_publishers",
                                            json.dumps(foreign, sort_keys=True))
            self.writer.close()
            self.writer = None


def main(argv=None) -> None:
    raise SystemExit(run(RecorderNode, argv))


def _count(value) -> int:
    """A diagnostics value that is a whole count, else 0."""
    return int(value) if isinstance(value, str) and value.isdigit() else 0

