"""plant: the simulated arm on the frictional surface (core: frictionga_ros.core.plant.Plant).

Publishes sample k (/joint_states, /contact_wrench, /clock, ground truth), then waits for the
/joint_command stamped k, holds it over the sample and publishes k+1. The plant is the time
source of the graph (/clock) and runs on wall time itself.
"""
from __future__ import annotations

import time

from std_msgs.msg import String

from .. import topics
from ..core import description
from ..core import plant as core
from ..core.registry import make_plant
from . import base
from . import messages as msg
from .runtime import process_age, run, sleep_until


class Lateness:
    """A paced plant's deadlines: the samples published more than one ``period`` (s) after
    their wall-clock due time t0 + k dt / pace (misses), the runs of consecutive misses
    (stretches: one stall, and the samples that catch up after it, make one), the latest."""

    def __init__(self, period: float):
        self.period = period
        self.misses = self.stretches = 0
        self.latest, self.latest_sample = 0.0, 0  # s, and the sample it was
        self._was_late = False

    def record(self, k: int, late_by: float) -> None:
        """Sample k published ``late_by`` s after its due time (negative: it waited)."""
        if late_by > self.latest:
            self.latest, self.latest_sample = late_by, k
        late = late_by > self.period
        if late:
            self.misses += 1
            self.stretches += not self._was_late
        self._was_late = late

    def __str__(self) -> str:
        return (f"{self.misses} samples late by more than one period (in {self.stretches} "
                f"stretches), the latest by {self.latest * 1e3:.1f} ms (sample "
                f"{self.latest_sample})")


class PlantNode(base.GraphNode):
    node_name = "plant"
    states_counts = True

    def __init__(self):
        super().__init__()
        self.plant = make_plant(self.p)
        self.pub_js = self.publisher(topics.JOINT_STATES)
        self.pub_wrench = self.publisher(topics.CONTACT_WRENCH)
        self.pub_clock = self.publisher(topics.CLOCK)
        self.pub_true_js = self.publisher(topics.TRUE_JOINT_STATES)
        self.pub_true_wrench = self.publisher(topics.TRUE_WRENCH)
        self.sub = self.subscription(topics.JOINT_COMMAND, self.on_command, raw=True)
        self.peers_ready: set[str] = set()
        self.subscription(topics.READY, self.on_ready)
        # the arm for 3D tools: its URDF latched, as robot_state_publisher would
        self.pub_description = self.publisher(topics.ROBOT_DESCRIPTION)
        self.pub_description.publish(String(data=description.urdf(self.p)))
        self.tf = msg.TFMessage is not None  # live TF where tf2_msgs is installed
        if self.tf:
            self.pub_tf = self.publisher(topics.TF)
            self.pub_tf_static = self.publisher(topics.TF_STATIC)
            self.pub_tf_static.publish(msg.encode_tf(0, self.dt,
                                                      description.static_transforms(self.p)))
        core.warm_up(self.p)  # compile (or load) the kernels, so that no sample waits for them
        self.pace = self.p.real_time_factor
        self.duplicates = 0
        self.lateness = Lateness(self.dt / self.pace if self.pace > 0.0 else 0.0)

    def on_ready(self, m) -> None:
        self.peers_ready.add(m.data)
        self.check_peers()

    def ready_peers(self) -> set[str]:
        """The announced peers whose own node publishes on the ready topic: an announcement
        is taken only from the node it names (one from a foreign node is not)."""
        if not self.peers_ready:
            return set()
        return self.peers_ready & set(self.publishers_of(topics.READY).values())

    def start(self) -> None:
        peers = [self.peer_name(n.strip()) for n in self.p.wait_for.split(",") if n.strip()]
        n = len(peers)
        self.peers = ([
            (f"{', '.join(peers)} to be ready", lambda: self.ready_peers() >= set(peers)),
            (f"{n} subscribers of {self.topic_name(topics.JOINT_STATES)}",
             lambda: self.pub_js.get_subscription_count() >= n),
            (f"{n} subscribers of {self.topic_name(topics.CONTACT_WRENCH)}",
             lambda: self.pub_wrench.get_subscription_count() >= n),
            (f"the publisher of {self.topic_name(topics.JOINT_COMMAND)} (the controller)",
             lambda: self.sub.get_publisher_count() >= 1),
        ])
        self.peers += self.viewer_peers()

    def on_peers(self) -> None:
        self.get_logger().info(f"sample 0 {process_age():.2f} s after process start "
                               f"(imports, kernels, discovery, the peers' handshake)")
        self.t0 = time.monotonic()
        self.publish_sample()

    def publish_sample(self) -> None:
        plant, k, dt = self.plant, self.plant.k, self.dt
        if self.pace > 0.0:
            delay = sleep_until(self.t0 + k * dt / self.pace)
            self.lateness.record(k, -delay)
        every = max(1, int(round(self.p.progress_period / dt)))
        if k and k % every == 0:
            self.get_logger().info(f"sample {k} (t = {k * dt:.1f} s) at "
                                   f"{time.monotonic() - self.t0:.2f} s wall")
        m = plant.measure()
        # the lock-step streams as CDR bytes (messages.encode_*: the same bytes on the wire)
        self.pub_js.publish(msg.encode_joint_state(k, dt, (m.q1, m.q2), (m.qd1, m.qd2),
                                                   plant.tau))
        self.pub_wrench.publish(msg.encode_wrench(k, dt, 0.0, m.f_n))  # f_t is not measured
        self.pub_clock.publish(msg.encode_clock(k, dt))
        q1, q2, qd1, qd2 = plant.true_joint_state()
        self.pub_true_js.publish(msg.encode_joint_state(k, dt, (q1, q2), (qd1, qd2), plant.tau))
        self.pub_true_wrench.publish(msg.encode_wrench(k, dt, plant.f_t, plant.f_n))
        if self.tf:
            self.pub_tf.publish(msg.encode_tf(k, dt, description.link_transforms(
                m.q1, m.q2, self.p)))
        if k >= self.samples:
            self.finish(0, f"run complete: {self.samples} samples "
                           f"({self.samples * dt:.1f} s simulated) in "
                           f"{time.monotonic() - self.t0:.1f} s wall, {self.rejected} commands "
                           f"rejected, {self.duplicates} duplicates ignored"
                           + (f"; paced at {self.pace:g} x real time: {self.lateness}"
                              if self.pace > 0.0 else ""))

    def on_command(self, m) -> None:
        try:
            k, tau1, tau2 = msg.read_joint_command(m, self.dt)
        except msg.MessageError as exc:
            return self.reject(topics.JOINT_COMMAND, str(exc))
        if k < self.plant.k:
            self.duplicates += 1
            return
        if k > self.plant.k:
            return self.reject(topics.JOINT_COMMAND, f"command for sample {k} while at {self.plant.k}")
        if self.status is not None:
            return
        try:
            self.plant.step(tau1, tau2)
        except core.SafetyStop as exc:
            raise base.NodeExit(3, f"safety stop: {exc}") from None
        self.progress()
        self.publish_sample()

    def outputs(self):
        return [self.pub_js, self.pub_wrench, self.pub_clock, self.pub_true_js,
                self.pub_true_wrench] + ([self.pub_tf] if self.tf else [])

    def current_sample(self) -> int:
        return self.plant.k

    def diagnostic_status(self):
        level, message, values = super().diagnostic_status()
        values.update(duplicate_commands=self.duplicates, samples=self.samples)
        if self.pace > 0.0:
            late = self.lateness
            values.update(deadline_misses=late.misses, late_stretches=late.stretches,
                          max_lateness_ms=round(late.latest * 1e3, 3))
        return level, message, values

    def tick(self) -> None:
        limit = self.p.command_timeout
        if self.waited() > limit:
            raise base.NodeExit(1, f"no {self.topic_name(topics.JOINT_COMMAND)} for sample {self.plant.k} within "
                                   f"{limit} s: is the controller running?")


def main(argv=None) -> None:
    raise SystemExit(run(PlantNode, argv))



