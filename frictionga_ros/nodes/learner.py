"""learner: the on-line GA friction learner (core: frictionga_ros.learner.Learner).

For each sample k it takes /joint_states and /contact_wrench stamped k, judges the
candidate it applied at k-1 and publishes u(k) on /friction_compensation, the candidate on
/learner/candidate, and at the end of each generation its best-fit individual on
/learner/best. The measurement at the last sample only completes the last judgement.
"""
from __future__ import annotations

import math

from .. import learner as core
from . import base
from . import messages as msg

TIMEOUT = (2.0, "wall seconds to wait for the next measurement before giving up", 0.01, 3600.0)


class LearnerNode(base.GraphNode):
    node_name = "learner"
    extras = {"command_timeout": TIMEOUT,
              "startup_timeout": (30.0, "wall seconds to wait for the controller at start", 0.1,
                                  3600.0)}

    def __init__(self):
        super().__init__("learner")
        self.learner = core.Learner(self.p)
        qos = msg.STREAM_QOS
        self.pub_u = self.create_publisher(msg.WrenchStamped, "/friction_compensation", qos)
        self.pub_cand = self.create_publisher(msg.Vector3Stamped, "/learner/candidate", qos)
        self.pub_best = self.create_publisher(msg.Float64MultiArray, "/learner/best", qos)
        self.js: dict[int, tuple] = {}
        self.fn: dict[int, float] = {}
        self.next_k = 0
        self.last_u = None
        self.started = False
        self.create_subscription(msg.JointState, "/joint_states", self.on_joint_state, qos)
        self.create_subscription(msg.WrenchStamped, "/contact_wrench", self.on_wrench, qos)

    def start(self) -> None:
        self.wait_matched([("a subscriber of /friction_compensation (the controller)",
                            lambda: self.pub_u.get_subscription_count() >= 1)],
                          self.x["startup_timeout"])
        self.started = True
        self.advance()

    def on_joint_state(self, m) -> None:
        try:
            k, *state = msg.read_joint_state(m, self.dt)
        except msg.MessageError as exc:
            return self.reject("/joint_states", str(exc))
        if k < self.next_k:
            if k == self.next_k - 1 and self.last_u is not None:
                self.pub_u.publish(self.last_u)  # a resent sample: answer it again
            return
        self.js[k] = tuple(state)
        self.advance()

    def on_wrench(self, m) -> None:
        try:
            k, f_n = msg.read_wrench(m, self.dt)
        except msg.MessageError as exc:
            return self.reject("/contact_wrench", str(exc))
        if k >= self.next_k:
            self.fn[k] = f_n
            self.advance()

    def advance(self) -> None:
        while self.started and self.status is None and self.next_k in self.js \
                and self.next_k in self.fn:
            k = self.next_k
            q1, q2, qd1, qd2 = self.js.pop(k)
            out = self.learner.step(k, k * self.dt, q1, q2, qd1, qd2, self.fn.pop(k))
            if out.generation is not None:
                g = out.generation
                self.pub_best.publish(msg.best(g.gen, g.mu, g.sigma, g.fitness))
            self.next_k = k + 1
            self.progress()
            if k >= self.samples:
                self.flush([self.pub_u, self.pub_cand, self.pub_best])
                best = self.learner.ga.best
                self.finish(0, "learning complete: " + (
                    f"best of generation {best.gen}: mu_e = {best.mu:.4f}, "
                    f"sigma_e = {best.sigma:.4f}" if best else "no compensation"))
                return
            self.last_u = msg.wrench(k, self.dt, out.u, 0.0)
            self.pub_u.publish(self.last_u)
            self.pub_cand.publish(msg.candidate(k, self.dt, out.mu_e, out.sigma_e,
                                                out.fitness if not math.isnan(out.fitness)
                                                else -1.0))

    def tick(self) -> None:
        if self.status is None and self.started and self.waited() > self.x["command_timeout"]:
            raise base.NodeExit(1, f"no measurement (/joint_states and /contact_wrench) for "
                                   f"sample {self.next_k} within {self.x['command_timeout']} s: "
                                   f"is the plant running?")


def main(argv=None) -> None:
    raise SystemExit(base.run(LearnerNode, argv))
