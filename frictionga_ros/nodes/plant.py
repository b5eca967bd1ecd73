"""plant: the simulated arm on the frictional surface (core: frictionga_ros.core.plant.Plant).

In the lock-step (``free_running`` false) it publishes sample k (/joint_states,
/contact_wrench, /clock, ground truth), then waits for the /joint_command stamped k, gives it
to the core plant (which applies it after the run's simulated ``loop_delay``, core/delay.py)
and publishes k+1: simulated time stops while the messages travel.

Free running, it is the loop as hardware runs it (a ros2_control hardware interface's
read/write cycle): simulated time is wall time since sample 0, t0 + t. Every dt it advances
over each sample whose end has passed, with the commands that had arrived by then, each
acting from its wall-clock arrival (the step split there), and publishes the sample; it never
waits for a command, holds the last one when none came (``free_running_apply`` arrival, the
default: a command takes effect from its arrival, the step split there; cycle: at the start
of the sample after its arrival, as a ros2_control hardware interface writes once a cycle),
and stops the run (safety stop,
status 3) when none came for ``command_timeout``. A stalled plant process does not stall the
physics: when it runs again it advances over every sample it owes, with the commands that had
arrived by then. Each command's arrival is published on /plant/loop_delay (in both modes), so
the bag holds the loop delay each command had, and ``frictionga replay`` reruns the run in
process with those delays.

The plant is the time source of the graph (/clock).
"""
from __future__ import annotations

import time

import numpy as np
from std_msgs.msg import String

from .. import topics
from ..core import description
from ..core import plant as core
from ..core.registry import make_plant
from ..liveness import Silence
from . import base, status
from . import messages as msg
from .process import process_age, sleep_until
from .runtime import run
from .wallclock import FreeClock, Lateness


class PlantNode(base.GraphNode):
    node_name = "plant"
    states_counts = True

    def __init__(self):
        super().__init__()
        self.free = self.parameters.free_running
        self.plant = make_plant(self.parameters, free=self.free)
        self.pub_delay = self.publisher(topics.LOOP_DELAY)  # only with a loop delay
        self.delayed = topics.delayed(self.parameters)
        self.free_clock = FreeClock(self) if self.free else None  # wallclock.py
        self.delays: list[int] = []  # ns, of each command given (the run's last line)
        self.pub_js = self.publisher(topics.JOINT_STATES)
        self.pub_wrench = self.publisher(topics.CONTACT_WRENCH)
        self.pub_clock = self.publisher(topics.CLOCK)
        self.pub_true_js = self.publisher(topics.TRUE_JOINT_STATES)
        self.pub_true_wrench = self.publisher(topics.TRUE_WRENCH)
        self.sub = self.subscription(topics.JOINT_COMMAND, self.on_command, raw=True)
        self.subscription(topics.READY, self.handshake.on_ready)
        # the arm for 3D tools: its URDF latched, as robot_state_publisher would
        self.pub_description = self.publisher(topics.ROBOT_DESCRIPTION)
        self.pub_description.publish(String(data=description.urdf(self.parameters)))
        self.tf = msg.TFMessage is not None  # live TF where tf2_msgs is installed
        if self.tf:
            self.pub_tf = self.publisher(topics.TF)
            self.pub_tf_static = self.publisher(topics.TF_STATIC)
            static = description.static_transforms(self.parameters)
            self.pub_tf_static.publish(msg.encode_tf(0, self.dt, static))
        self.outputs = [self.pub_js, self.pub_wrench, self.pub_clock, self.pub_true_js,
                        self.pub_true_wrench, self.pub_delay] + ([self.pub_tf] if self.tf else [])
        core.warm_up(self.parameters)  # compile (or load) the kernels: no sample waits for them
        # free running: the wall clock's own pace
        self.pace = 0.0 if self.free else self.parameters.real_time_factor
        self.duplicates = 0
        self.lateness = Lateness(self.dt if self.free else
                                 self.dt / self.pace if self.pace > 0.0 else 0.0)

    def start(self) -> None:
        wait_for = self.parameters.wait_for.split(",")
        peers = [self.handshake.peer_name(n.strip()) for n in wait_for if n.strip()]
        n = len(peers)
        self.handshake.peers = [
            (f"{', '.join(peers)} to be ready", lambda: self.handshake.announced() >= set(peers)),
            (f"{n} subscribers of {self.topic_name(topics.JOINT_STATES)}",
             lambda: self.pub_js.get_subscription_count() >= n),
            (f"{n} subscribers of {self.topic_name(topics.CONTACT_WRENCH)}",
             lambda: self.pub_wrench.get_subscription_count() >= n),
            (f"the publisher of {self.topic_name(topics.JOINT_COMMAND)} (the controller)",
             lambda: self.sub.get_publisher_count() >= 1),
        ] + self.handshake.viewer_peers()

    def on_peers(self) -> None:
        self.get_logger().info(f"sample 0 {process_age():.2f} s after process start "
                               f"(discovery, the peers' handshake; its imports and kernels "
                               f"unless forked from the zygote)")
        self.t0 = time.monotonic()
        t0_ns = time.monotonic_ns()
        self.publish_sample()
        if self.free:
            self.free_clock.start(t0_ns)

    def publish_sample(self) -> None:
        plant, k, dt = self.plant, self.plant.k, self.dt
        if self.pace > 0.0:
            delay = sleep_until(self.t0 + k * dt / self.pace)
            self.lateness.record(k, -delay)
        every = max(1, int(round(self.parameters.progress_period / dt)))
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
                m.q1, m.q2, self.parameters)))
        if k >= self.samples:
            self.finish(0, f"run complete: {self.samples} samples "
                           f"({self.samples * dt:.1f} s simulated) in "
                           f"{time.monotonic() - self.t0:.1f} s wall, {self.rejected} commands "
                           f"rejected, {self.duplicates} duplicates ignored"
                           + (f"; paced at {self.pace:g} x real time: {self.lateness}"
                              if self.pace > 0.0 else "")
                           + (f"; free running: {self.lateness}" if self.free else "")
                           + self.delay_line())

    def delay_line(self) -> str:
        """The loop delay of the run's commands, for its last log line."""
        if not self.delays or not (self.free or max(self.delays)):
            return ""
        d = np.array(self.delays) * 1e-6
        return (f"; loop delay of {len(d)} commands: p50 {np.percentile(d, 50):.2f} ms, p99 "
                f"{np.percentile(d, 99):.2f} ms, max {d.max():.2f} ms")

    def on_command(self, m) -> None:
        try:
            k, tau1, tau2 = msg.read_joint_command(m, self.dt)
        except msg.MessageError as exc:
            return status.reject(self, topics.JOINT_COMMAND, str(exc))
        if self.free:
            return self.free_clock.command(k, tau1, tau2)
        if k < self.plant.k:
            self.duplicates += 1
            return
        if k > self.plant.k:
            return status.reject(self, topics.JOINT_COMMAND,
                                 f"command for sample {k} while at {self.plant.k}")
        if self.status is not None:
            return
        self.give(k, tau1, tau2)
        self.advance()

    def give(self, k: int, tau1: float, tau2: float, arrival_ns: int | None = None) -> None:
        """Command k to the core plant, its arrival on /plant/loop_delay."""
        try:
            delay = self.plant.command(k, tau1, tau2, arrival_ns)
        except core.SafetyStop as exc:
            raise base.NodeExit(3, f"safety stop: {exc}") from None
        if delay >= 0 and self.delayed:
            self.pub_delay.publish(msg.encode_loop_delay(k, self.dt, delay))
            self.delays.append(delay)

    def advance(self) -> None:
        """Sample k of the core plant, then the next sample published."""
        try:
            self.plant.advance()
        except core.SafetyStop as exc:
            raise base.NodeExit(3, f"safety stop: {exc}") from None
        self.liveness.progress()
        self.publish_sample()

    def on_stop(self) -> None:
        self.on_exit()

    def on_exit(self) -> None:
        """The free-running clock, if it ran, stops with the node."""
        if self.free_clock:
            self.free_clock.stop()

    def current_sample(self) -> int:
        return self.plant.k

    def diagnostic_status(self):
        level, message, values = super().diagnostic_status()
        values.update(duplicate_commands=self.duplicates, samples=self.samples)
        if self.pace > 0.0 or self.free:
            late = self.lateness
            values.update(deadline_misses=late.misses, late_stretches=late.stretches,
                          max_lateness_ms=round(late.latest * 1e3, 3))
        return level, message, values

    def silences(self):
        limit, command = self.parameters.command_timeout, self.topic_name(topics.JOINT_COMMAND)
        if self.free:  # the clock runs on: a silent controller is a safety stop
            return [Silence(limit, base.NodeExit.later(
                3, f"safety stop: no {command} for {limit} s while free running (sample "
                   f"{self.plant.k}): is the controller running?"),
                since=self.free_clock.commanded_at)]
        return [Silence(limit, base.NodeExit.later(
            1, f"no {command} for sample {self.plant.k} within {limit} s: is the controller "
               f"running?"))]


def main(argv=None) -> None:
    raise SystemExit(run(PlantNode, argv))



