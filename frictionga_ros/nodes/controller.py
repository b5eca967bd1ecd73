"""controller: the inner computed-torque loop, eqs 6-7 (core: frictionga_ros.core.controller).

For each sample k it takes /joint_states and /friction_compensation stamped k and publishes
the joint torque on /joint_command stamped k.

The learner is an outer loop and may fail: when u(k) has not come within
``compensation_timeout`` wall seconds of the learner's inputs for k (the joint state and the
normal force, both seen here too), the controller runs degraded, building u from the
learner's last best-fit estimate on /learner/best (u = 0 before the first generation) and the
measured normal force; it logs this once, and goes back to the learner's u as soon as the
learner answers again (a restarted learner starts a fresh search). Degraded, it commands no
faster than the graph ran with the learner (its mean period from the first command to the
learner's silence): plant and controller alone would run several times faster, and outrun the
recorder by more than its history (messages.DEPTH samples).

Free running (``free_running``) it answers the newest joint state: the older ones waiting
are skipped (``skipped_measurements``), and it commands as soon as that sample's u is in
(degraded, at once: the plant's clock paces the loop).
"""
from __future__ import annotations

import time

from .. import topics
from ..core import controller as core
from ..core.compensation import CompensationLaw
from ..core.model import task_state
from ..liveness import RECOVERY, Silence
from . import base, status
from . import messages as msg
from .lockstep import Inbox, LockStepNode
from .process import sleep_until
from .runtime import run


class ControllerNode(LockStepNode):
    node_name = "controller"
    states_counts = True

    def __init__(self):
        super().__init__()
        self.controller = core.Controller(self.parameters)
        self.pub = self.publisher(topics.JOINT_COMMAND)
        self.answer_pub = self.pub
        self.outputs = [self.pub]
        self.free = self.parameters.free_running
        self.inbox = Inbox(("joint_state", "compensation", "normal_force"), free=self.free)
        self.skipped_measurements = 0  # free running: joint states a newer one made stale
        self.last_commanded: int | None = None
        self.degraded = False
        self.degraded_samples = 0  # samples commanded with the fallback u
        self.best = (0.0, 0.0)  # the learner's latest best-fit (mu_e, sigma_e)
        self.law = CompensationLaw(self.parameters)  # the learner's law, for the degraded mode
        self.law.warm_up()
        self.f_n = -self.parameters.f_n_desired
        self.since = None  # wall time since which next_k's joint state waits for u
        self.grace_until = 0.0  # after the controller's own pause: no timeout before this
        self.heard_learner = False  # degraded mode only for a learner once heard and then lost
        self.first_command = None  # (wall time, k) of the first command
        self.degraded_pace = None  # (wall time, k, period s) from which degraded mode is paced
        self.sub_js = self.subscription(topics.JOINT_STATES, self.on_joint_state, raw=True)
        self.sub_u = self.subscription(topics.COMPENSATION, self.on_u, raw=True)
        self.sub_fn = self.subscription(topics.CONTACT_WRENCH, self.on_wrench, raw=True)
        self.subscription(topics.BEST, self.on_best)
        self.inputs = [self.sub_js, self.sub_u, self.sub_fn]
        core.warm_up(self.parameters)  # compile (or load) every kernel now, not in the lock-step

    def start(self) -> None:
        recorders, name = self.handshake.recorders(), self.topic_name
        also = ", the recorder" if recorders else ""
        self.handshake.peers = [
            (f"{1 + recorders} subscribers of {name(topics.JOINT_COMMAND)} (the plant{also})",
             lambda: self.pub.get_subscription_count() >= 1 + recorders),
            (f"the publisher of {name(topics.JOINT_STATES)} (the plant)",
             lambda: self.sub_js.get_publisher_count() >= 1),
            (f"the publisher of {name(topics.COMPENSATION)} (the learner)",
             lambda: self.sub_u.get_publisher_count() >= 1),
        ] + self.handshake.viewer_peers()

    def on_u(self, m) -> None:
        try:
            k, u = msg.read_wrench(m, self.dt, "x")
        except msg.MessageError as exc:
            return status.reject(self, topics.COMPENSATION, str(exc))
        self.heard_learner = True
        if self.degraded:  # the learner is alive again (it may lag a few samples: wait for it)
            self.degraded = False
            self.get_logger().warning(f"the learner answers again (sample {k}): using its "
                                      f"compensation from the next sample on")
        if k < self.inbox.next_k:
            return  # late: already commanded without it (free running: a newer sample came)
        why = self.inbox.put("compensation", k, u)
        if why:
            return status.reject(self, topics.COMPENSATION, why)
        if not self.free or self.drain():
            self.advance()

    def on_wrench(self, m) -> None:
        try:
            k, f_n = msg.read_wrench(m, self.dt)
        except msg.MessageError as exc:
            return status.reject(self, topics.CONTACT_WRENCH, str(exc))
        self.inbox.put("normal_force", k, f_n)
        if self.since is None and (not self.free or self.drain()):
            self.advance()  # the learner's timeout may start now

    def on_best(self, m) -> None:
        if len(m.data) in (4, 6) and all(abs(x) < 1e6 for x in m.data[:4]):
            self.best = (float(m.data[1]), float(m.data[2]))

    def fallback_u(self, k, q1, q2, qd1, qd2) -> float:
        """u from the last best-fit estimate and the measured normal force under the run's
        compensation law (degraded mode)."""
        if self.inbox.has("normal_force"):
            self.f_n = self.inbox.take("normal_force")
        v = task_state(q1, q2, qd1, qd2, self.controller.robot)[2]
        return self.law(self.best[0], self.best[1], self.f_n, v, k * self.parameters.dt)

    def advance(self) -> None:
        box = self.inbox
        if self.free and self.handshake.started:
            box.jump("joint_state")
        while self.handshake.started and self.status is None and box.has("joint_state"):
            k = box.next_k
            if k >= self.samples:
                self.finish(0, f"run complete: {k} commands, {self.controller.saturations} "
                               f"saturated, {self.rejected} messages rejected")
                return
            q1, q2, qd1, qd2 = box.items["joint_state"][k][:4]
            if box.has("compensation") and not self.degraded:
                u = box.take("compensation")
            elif self.degraded:
                u = self.fallback_u(k, q1, q2, qd1, qd2)
                self.degraded_samples += 1
                if not self.free:
                    self.pace_degraded(k)
            else:
                # the learner's time runs from when it has all it needs (this sample's joint
                # state and normal force, seen here too): a plant paused between the two
                # messages does not make the learner look lost
                if self.since is None and box.has("normal_force"):
                    self.since = max(time.monotonic(), self.grace_until)
                return  # wait for the learner (tick() decides when to stop waiting)
            self.since = None
            try:
                cmd = self.controller.command(k, k * self.dt, q1, q2, qd1, qd2, u)
            except core.SafetyStop as exc:
                raise base.NodeExit(3, f"safety stop: {exc}") from None
            if cmd.saturated:
                self.get_logger().warning(
                    f"torque saturated at {self.controller.limit} N m (sample {k}, "
                    f"{self.controller.saturations} so far)", **self.once_a_second)
            self.answer = msg.encode_joint_command(k, self.dt, cmd.tau1, cmd.tau2)
            self.pub.publish(self.answer)
            if self.last_commanded is not None and k != self.last_commanded + 1:
                self.skipped_measurements += k - self.last_commanded - 1
            self.last_commanded = k
            if self.first_command is None:
                self.first_command = (time.monotonic(), k)
            box.advance()
            self.liveness.progress()

    def pace_degraded(self, k: int) -> None:
        """Degraded: command k no earlier than the graph's own rate with the learner allows."""
        t, k0, period = self.degraded_pace
        sleep_until(t + (k - k0) * period)

    def graph_period(self) -> float:
        """Wall seconds a sample took, on average, from the first command until the learner
        fell silent (``since``); 0 before the first command."""
        if self.first_command is None or self.since is None:
            return 0.0
        t0, k0 = self.first_command
        return max(0.0, self.since - t0) / max(1, self.inbox.next_k - k0)

    def on_resumed(self, gap: float) -> None:
        """The controller itself was paused: the learner gets its compensation_timeout again
        from now (degraded mode is for a learner that is gone, not for a paused controller)."""
        super().on_resumed(gap)
        # plus the transport's recovery: a u whose delivery the pause interrupted comes on
        # the learner's next heartbeat; also for a sample whose inputs are taken only after
        # the resume
        self.grace_until = time.monotonic() + RECOVERY
        if self.since is not None:
            self.since = self.grace_until

    def diagnostic_status(self):
        level, message, values = super().diagnostic_status()
        values.update(degraded=self.degraded, degraded_samples=self.degraded_samples,
                      torque_saturations=self.controller.saturations)
        if self.free:
            values["skipped_measurements"] = self.skipped_measurements
        if level == "ok" and (self.degraded or self.degraded_samples):
            level, message = "warn", ("degraded: the learner is lost, u from its last estimate"
                                      if self.degraded else
                                      f"{self.degraded_samples} samples ran degraded")
        return level, message, values

    def silences(self):
        limit = self.peer_limit()
        learner = self.inbox.has("joint_state")  # the joint state is in: the learner's u is due
        missing = self.topic_name(topics.COMPENSATION if learner else topics.JOINT_STATES)
        waits = [Silence(limit, base.NodeExit.later(
            1, f"no {missing} for sample {self.inbox.next_k} within {limit} s: is the "
               f"{'learner' if learner else 'plant'} running?"))]
        if self.since is not None and self.heard_learner and not self.degraded:
            waits.insert(0, Silence(self.parameters.compensation_timeout, self.go_degraded,
                                    since=self.since))
        return waits

    def go_degraded(self) -> None:
        """The learner is lost (no u within compensation_timeout): u from its last estimate,
        at most at the graph's rate until then."""
        self.degraded = True
        period = self.graph_period()
        self.degraded_pace = (time.monotonic(), self.inbox.next_k, period)
        est = (f"the last best-fit estimate mu_e = {self.best[0]:.4f}, sigma_e = "
               f"{self.best[1]:.4f}" if self.best != (0.0, 0.0) else "no compensation (u = 0)")
        self.get_logger().error(
            f"no {self.topic_name(topics.COMPENSATION)} for sample {self.inbox.next_k} within "
            f"{self.parameters.compensation_timeout} s: the learner is lost; running degraded "
            f"with {est}, at most at the graph's rate until then "
            f"({1.0 / period if period else float('inf'):.0f} samples/s)")
        self.advance()


def main(argv=None) -> None:
    raise SystemExit(run(ControllerNode, argv))
