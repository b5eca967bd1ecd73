"""recorder: writes every topic of the graph to a rosbag2 bag (metadata version 9, MCAP, CDR).

Raw subscriptions hand over the CDR bytes as rosbag2 stores them; the bag writer
(frictionga_ros.bagfile.BagWriter, over the mcap library) writes them with the type definitions
and the publishers' offered QoS, each at its simulated time (its stamp; the latest /clock for
unstamped ones), duplicates (samples the plant sent again) dropped by stamp. No message is
lost: the plant waits for the recorder's ready (/frictionga/ready, once every subscription
matched) before sample 0, and the recorder's reliable histories hold messages.CATCH_UP_DEPTH
samples, so it may lag that far behind.

Names are resolved as rclpy resolves them (the recorder's namespace and remaps: give it the
same ``-r __ns:=`` and remaps as the graph) and recorded as resolved. Besides the graph's
topics it records robot_description, /diagnostics and the /rosout lines of the nodes of its
namespace, and writes tf_static and tf (one per sample, from the recorded /joint_states and
the URDF's kinematics, frictionga_ros.core.description) into the bag itself with the
project's CDR coders (frictionga_ros.cdr), since tf2_msgs is not among the ROS 2 wheels on
PyPI. Each channel's schema is its type's definition as rosbags' Jazzy type store generates
it, stored (frictionga_ros.bagfile.definitions).

custom_data in metadata.yaml: frictionga.params (this run's parameters, JSON),
frictionga.complete ("true" when every expected message arrived), frictionga.samples,
frictionga.parameters_from (the nodes whose parameters make frictionga.params),
frictionga.topics (row name -> recorded name, JSON), frictionga.namespace,
frictionga.versions (the versions of the packages the run's numbers depend on, JSON: the
recorder's environment, which run_case.sh and the tests share with the other nodes).
"""
from __future__ import annotations

import json
import os
import time
from datetime import datetime
from pathlib import Path

from .. import cdr, derived, topics
from ..bagfile import BagWriter, versions
from ..core import params
from ..liveness import RECOVERY, Silence
from . import base, status
from . import messages as msg
from .completeness import Completeness
from .runtime import run
from .vetting import Vetting


class RecorderNode(base.GraphNode):
    node_name = "recorder"
    catches_up = True

    #: the recorder's CPU priority (Linux nice) beside a free-running graph, whose loop runs on
    #: the wall clock: where the cores are short the recorder waits (its history holds
    #: messages.CATCH_UP_DEPTH samples), not the loop
    FREE_NICE = 10

    def __init__(self):
        super().__init__()
        if self.parameters.free_running and os.nice(0) < self.FREE_NICE:
            os.nice(self.FREE_NICE - os.nice(0))
        # the case name becomes a path component only through safe_name ('../..' stays here)
        case = params.safe_name(self.parameters.case)
        path = self.parameters.path or f"bags/{case}_{datetime.now():%Y%m%d_%H%M%S}"
        self.path = Path(path)
        if self.path.exists():
            raise base.NodeExit(2, f"parameter 'path': {self.path} exists already; the recorder "
                                   f"never overwrites a bag")
        self.last_stamp = {t.name: -1 for t in topics.RECORDED}
        self.duplicates = 0
        self.now_ns = 0
        self.writer = None
        self.names = {t.name: self.topic_name(t) for t in topics.TABLE}  # row -> resolved name
        derived.warm_up()
        self.derived = derived.Derived(self.dt)  # tf and task topics pending to be written
        self.last_checkpoint = time.monotonic()
        self.broken = False  # a write failed: the bag is left as it is on disk
        self.lock_step = {self.handshake.peer_name(n): n
                          for n in ("plant", "controller", "learner")}
        self.vetting = Vetting(self)  # what is the graph's
        self.completeness = Completeness(self, self.vetting)  # what was recorded, and is due

    def start(self) -> None:
        self.subs = {t.name: self.subscription(t, (lambda data, t=t: self.on_message(t, data)),
                                               raw=True, on_publishers=self.vetting.on_publishers)
                     for t in topics.RECORDED}
        # latched messages that came before the writer opened
        self.early: list[tuple[topics.Topic, bytes]] = []
        self.handshake.peers = [
            (f"its subscription to {self.names[t.name]} to match a publisher",
             (lambda s=self.subs[t.name]: s.get_publisher_count() >= 1))
            for t in topics.REQUIRED]

    def on_peers(self) -> None:
        """Every topic has its publisher: open the bag with their offered QoS, then say so."""
        try:
            self.open_bag()
        except OSError as exc:  # an unwritable or full place
            self.writer = None
            raise base.NodeExit.logged_by(
                self.get_logger(), 2, f"cannot write the bag at {self.path}: "
                f"{exc.strerror or exc} ({type(exc).__name__})") from None
        for row, data in self.early:
            self.on_message(row, data)
        self.early = []
        self.handshake.ready()
        self.get_logger().info(f"recording to {self.path}")

    def open_bag(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = BagWriter(self.path)
        self.writer.set_custom_data("frictionga.samples", str(self.parameters.samples))
        self.writer.set_custom_data("frictionga.complete", "false")
        self.writer.set_custom_data("frictionga.topics", json.dumps(
            {t.name: self.names[t.name] for t in topics.RECORDED + topics.WRITTEN}))
        self.writer.set_custom_data("frictionga.namespace", self.get_namespace())
        self.writer.set_custom_data("frictionga.versions", json.dumps(versions()))
        self.writer.open()
        self.conn = {}
        for topic in topics.RECORDED + topics.WRITTEN:
            name = self.names[topic.name]
            offered = ([msg.to_rosbags_qos(i.qos_profile)
                        for i in self.get_publishers_info_by_topic(name)]
                       if topic.source == "topic" else [msg.to_rosbags_qos(msg.qos(topic))])
            self.conn[topic.name] = self.writer.add_connection(
                name, topic.type, serialization_format="cdr",
                offered_qos_profiles=offered)

    def on_message(self, row: topics.Topic, data: bytes, since: float | None = None) -> None:
        if self.guard.intruded:
            return  # a second publisher appeared: nothing more is recorded as the run's
        if self.writer is None:
            if self.status is None and len(self.early) < 1000:
                self.early.append((row, bytes(data)))
            return
        topic, vetting, ledger = row.name, self.vetting, self.completeness
        if row is topics.ROSOUT and not vetting.ours(data):
            return
        if row.per_sample:
            if topic not in self.guard.confirmed:  # its publisher's node not identified yet
                return vetting.keep_pending(row, data, since)
            if since is None and vetting.pending.get(topic):  # what waited goes first
                vetting.release_pending(topic)
            try:
                cdr.check(row.type, data)
            except cdr.CdrError as exc:
                ledger.undecodable += 1
                return status.reject(self, row, f"not recorded, it does not decode: {exc}")
        elif topic in vetting.sources:
            verdict = vetting.source_of(row)
            if verdict == "unidentified":
                return vetting.keep_pending(row, data, since)
            if verdict:
                return vetting.drop(row, verdict)
            if row is topics.PARAMETERS and not vetting.parameters_of(data):
                return
            if row is topics.COUNTS and not ledger.counts_of(data):
                return
        if not row.stamped:
            ns = self.now_ns
        else:
            ns = cdr.stamp_ns(data)
            if ns <= self.last_stamp[topic]:
                self.duplicates += 1
                return
            self.last_stamp[topic] = ns
            self.now_ns = max(self.now_ns, ns)
        try:
            self.writer.write(self.conn[topic], ns, data)
        except OSError as exc:
            self.write_failed(exc)
        ledger.count(row)
        self.derived.recorded(row, ns, data)
        if row is topics.DIAGNOSTICS:
            ledger.diagnostics_of(data)
        elif row.per_sample:
            self.liveness.progress()

    def write_derived(self) -> None:
        """The derived topics of what was recorded since the last call (frictionga_ros/derived.py),
        once the run's geometry and task (the plant's l1, l2, surface_x2, the controller's
        x1d_amplitude, x1d_omega, f_n_desired) came with their parameters."""
        given = self.vetting.node_params
        robot = derived.robot_of(given.get(self.handshake.peer_name("controller"), {}),
                                 given.get(self.handshake.peer_name("plant"), {}))
        for row, ns, data in self.derived.take(robot):
            self.writer.write(self.conn[row.name], ns, data)
            self.completeness.count(row)

    def current_sample(self) -> int:
        return max(0, self.last_stamp[topics.JOINT_STATES.name]) // msg.dt_ns(self.dt)

    def diagnostic_status(self):
        level, message, values = super().diagnostic_status()
        ledger = self.completeness
        values.update(bag=str(self.path), complete=self.writer is not None and ledger.complete(),
                      messages=sum(ledger.counts.values()), duplicates_dropped=self.duplicates,
                      missing=ledger.missing() if ledger.began else "")
        if ledger.plant_sample is not None:
            values["lag_samples"] = max(0, ledger.plant_sample - self.current_sample())
        return level, message, values

    #: wall seconds between checkpoints: the pending MCAP chunk written out and the file
    #: flushed, so that a recorder killed (SIGKILL, a full disk) loses at most this much;
    #: ``frictionga reindex`` makes such a bag readable again
    CHECKPOINT = 0.5

    def checkpoint(self) -> None:
        self.writer.checkpoint()
        self.last_checkpoint = time.monotonic()

    def write_failed(self, exc: OSError):
        """A write failed (a full disk, say): stop; what is on disk stays (reindex)."""
        self.broken = True
        raise base.NodeExit.logged_by(
            self.get_logger(), 1, f"cannot write the bag {self.path}: {exc.strerror or exc} "
            f"({type(exc).__name__}); what was written up to the last checkpoint is kept: "
            f"'frictionga reindex {self.path}' makes it readable")

    def silences(self):
        if self.broken:
            return []
        waits, ledger = [], self.completeness
        if not ledger.began and self.writer is not None:
            # twice startup_timeout: the plant itself may wait startup_timeout for its peers
            first = 2 * self.parameters.startup_timeout
            waits.append(Silence(first, lambda: self.finish(
                1, f"no sample came within {first:.0f} s of the recorder being ready: the "
                   f"plant never started (or ended before sample 0); bag {self.path} closed "
                   f"INCOMPLETE")))
        if ledger.completed_at is not None:  # the nodes' final counts still to come
            waits.append(Silence(RECOVERY, self.finish_complete, since=ledger.completed_at))
        if ledger.began:
            waits.append(Silence(self.parameters.command_timeout, lambda: self.finish(
                1, f"no message for {self.parameters.command_timeout} s: bag {self.path} closed "
                   f"INCOMPLETE, missing {ledger.missing()}")))
        return waits

    def finish_complete(self) -> None:
        self.finish(0, f"bag complete: {self.path} "
                       f"({sum(self.completeness.counts.values())} messages, "
                       f"{self.duplicates} duplicates dropped)")

    def tick(self) -> None:
        if self.broken:
            return
        if self.vetting.pending:
            self.vetting.release_pending()
        try:
            if self.writer is not None and self.derived:
                self.write_derived()
            if self.writer is not None and \
                    time.monotonic() - self.last_checkpoint >= self.CHECKPOINT:
                self.checkpoint()
        except OSError as exc:
            self.write_failed(exc)
        ledger = self.completeness
        if self.status is None and ledger.completed_at is not None and \
                set(ledger.stated) >= set(self.lock_step):
            self.finish_complete()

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
            for key, value in self.completeness.closing_record().items():
                self.writer.set_custom_data(key, value)
            self.writer.close()
            self.writer = None


def main(argv=None) -> None:
    raise SystemExit(run(RecorderNode, argv))
