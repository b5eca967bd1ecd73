"""controller: the inner computed-torque loop, eqs 6-7 (core: frictionga_ros.controller).

For each sample k it takes /joint_states and /friction_compensation stamped k and publishes
the joint torque on /joint_command stamped k.
"""
from __future__ import annotations

from .. import controller as core
from . import base
from . import messages as msg
from .learner import TIMEOUT


class ControllerNode(base.GraphNode):
    node_name = "controller"
    extras = {"command_timeout": TIMEOUT,
              "startup_timeout": (30.0, "wall seconds to wait for the plant at start", 0.1,
                                  3600.0)}

    def __init__(self):
        super().__init__("controller")
        self.controller = core.Controller(self.p)
        qos = msg.STREAM_QOS
        self.pub = self.create_publisher(msg.JointState, "/joint_command", qos)
        self.js: dict[int, tuple] = {}
        self.u: dict[int, float] = {}
        self.next_k = 0
        self.last = None
        self.started = False
        self.create_subscription(msg.JointState, "/joint_states", self.on_joint_state, qos)
        self.create_subscription(msg.WrenchStamped, "/friction_compensation", self.on_u, qos)

    def start(self) -> None:
        self.wait_matched([("a subscriber of /joint_command (the plant)",
                            lambda: self.pub.get_subscription_count() >= 1)],
                          self.x["startup_timeout"])
        self.started = True
        self.advance()

    def on_joint_state(self, m) -> None:
        try:
            k, *state = msg.read_joint_state(m, self.dt)
        except msg.MessageError as exc:
            return self.reject("/joint_states", str(exc))
        if k < self.next_k:
            if k == self.next_k - 1 and self.last is not None:
                self.pub.publish(self.last)
            return
        self.js[k] = tuple(state)
        self.advance()

    def on_u(self, m) -> None:
        try:
            k, u = msg.read_wrench(m, self.dt, "x")
        except msg.MessageError as exc:
            return self.reject("/friction_compensation", str(exc))
        if k >= self.next_k:
            self.u[k] = u
            self.advance()

    def advance(self) -> None:
        while self.started and self.status is None and self.next_k in self.js:
            k = self.next_k
            if k >= self.samples:
                self.finish(0, f"run complete: {k} commands, {self.controller.saturations} "
                               f"saturated, {self.rejected} messages rejected")
                return
            if k not in self.u:
                return
            q1, q2, qd1, qd2 = self.js.pop(k)
            cmd = self.controller.command(k, k * self.dt, q1, q2, qd1, qd2, self.u.pop(k))
            if cmd.saturated:
                self.get_logger().warning(
                    f"torque saturated at {self.controller.limit} N m (sample {k}, "
                    f"{self.controller.saturations} so far)", throttle_duration_sec=1.0)
            self.last = msg.joint_command(k, self.dt, cmd.tau1, cmd.tau2)
            self.pub.publish(self.last)
            self.next_k = k + 1
            self.progress()

    def tick(self) -> None:
        if self.status is None and self.started and self.waited() > self.x["command_timeout"]:
            missing = "/joint_states" if self.next_k not in self.js else "/friction_compensation"
            raise base.NodeExit(1, f"no {missing} for sample {self.next_k} within "
                                   f"{self.x['command_timeout']} s: is the "
                                   f"{'plant' if missing == '/joint_states' else 'learner'} "
                                   f"running?")


def main(argv=None) -> None:
    raise SystemExit(base.run(ControllerNode, argv))
