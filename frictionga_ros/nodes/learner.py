"""learner: the on-line friction learner (core: frictionga_ros.core.registry.make_learner; the
parameter ``learner`` picks the paper's GA or one of the others).

For each sample k it takes the measured joint state and normal force stamped k, hands them to
the core learner (the GA judges the candidate it applied at k-1, the others update their
estimate) and publishes u(k), the (mu_e, sigma_e) it applies, and at the end of each window
(a generation) its estimate; the topics are rows of frictionga_ros.topics. The measurement at
the last sample only completes the last update. A learner started mid-run (after a crash)
begins afresh at the latest sample for which it has both inputs.

A learner paused or starved long enough for the controller to run degraded (it did not answer
within compensation_timeout) finds, when it runs again, measurements of samples beyond the
one it was answering: the loop went on without it. It resyncs rather than asking for what is
gone (its history may no longer hold it): the candidate it had applied is not judged (the
paper's GA tries it again), and it goes on from the latest sample for which it has both
inputs, as a restarted learner does but with its search kept. The samples it never answered
are counted (``skipped_samples`` in its diagnostics: a deviation the bag and the report carry).

The degraded loop may reach the run's end before such a learner runs again (a fast machine:
2,450 samples at 1,198 samples/s while a learner was stopped for 3 s), and then no measurement
comes any more. The plant states on /frictionga/counts that it ran its whole run; a learner
that has that statement and has made no progress for :attr:`LearnerNode.AFTER_THE_END` s
ends (status 0), the measurements it never took (from the one it waited for to the run's
last) counted as ``skipped_samples``: the bag is complete with what it published, and not
comparable.

Free running (``free_running``) the learner answers the newest measurement: the older ones
waiting are skipped (``skipped_measurements``, not a deviation: the loop as hardware runs it),
and after a skip the learner resyncs as above, so that ``frictionga replay`` can rerun it
from the samples it answered (/friction_compensation's stamps).
"""
from __future__ import annotations

import json
import math
import time

from .. import topics
from ..core.registry import make_learner
from ..liveness import PAUSE, Silence
from . import base, status
from . import messages as msg
from .lockstep import Inbox, LockStepNode
from .runtime import run


class LearnerNode(LockStepNode):
    node_name = "learner"
    states_counts = True
    catches_up = True

    def __init__(self):
        super().__init__()
        self.learner = make_learner(self.parameters)
        self.pub_u = self.publisher(topics.COMPENSATION)
        self.pub_cand = self.publisher(topics.CANDIDATE)
        self.pub_best = self.publisher(topics.BEST)
        self.answer_pub = self.pub_u
        self.outputs = [self.pub_u, self.pub_cand, self.pub_best]
        self.learner.warm_up()  # compile (or load) its kernels before the lock-step starts
        self.free = self.parameters.free_running
        self.inbox = Inbox(("joint_state", "normal_force"), next_k=None, free=self.free)
        self.skipped_samples = 0  # samples the loop went on without this learner's answer
        self.skipped_measurements = 0  # free running: measurements a newer one made stale
        self.last_answered: int | None = None
        self.resyncs = 0
        self._resync_from = None  # the sample it was answering when it resynced
        self.plant_ended: float | None = None  # when the plant's "whole run" statement came
        self.subscription(topics.COUNTS, self.on_counts)
        self.subs = [self.subscription(topics.JOINT_STATES, self.on_joint_state, raw=True),
                     self.subscription(topics.CONTACT_WRENCH, self.on_wrench, raw=True)]
        self.inputs = self.subs

    def start(self) -> None:
        js, fn = self.subs
        recorders, name = self.handshake.recorders(), self.topic_name
        also = ", the recorder" if recorders else ""
        self.handshake.peers = [
            (f"{1 + recorders} subscribers of {name(topics.COMPENSATION)} (the controller"
             f"{also})", lambda: self.pub_u.get_subscription_count() >= 1 + recorders),
            (f"{recorders} subscribers of {name(topics.CANDIDATE)} and {1 + recorders} of "
             f"{name(topics.BEST)}",
             lambda: self.pub_cand.get_subscription_count() >= recorders
             and self.pub_best.get_subscription_count() >= 1 + recorders),
            (f"the publisher of {name(topics.JOINT_STATES)} (the plant)",
             lambda: js.get_publisher_count() >= 1),
            (f"the publisher of {name(topics.CONTACT_WRENCH)} (the plant)",
             lambda: fn.get_publisher_count() >= 1),
        ] + self.handshake.viewer_peers()

    def on_wrench(self, m) -> None:
        try:
            k, f_n = msg.read_wrench(m, self.dt)
        except msg.MessageError as exc:
            return status.reject(self, topics.CONTACT_WRENCH, str(exc))
        if self.inbox.next_k is not None and k > self.inbox.next_k and not self.free:
            self.on_ahead(k)
        why = self.inbox.put("normal_force", k, f_n)
        next_k = self.inbox.next_k
        if why and not (next_k is not None and (k == next_k - 1 or self.free)):
            return status.reject(self, topics.CONTACT_WRENCH, why)
        if not self.free or self.drain():
            self.advance()

    def on_ahead(self, k: int) -> None:
        """A measurement of sample k > next_k: the plant went on, so the controller commanded
        next_k without this learner's answer (it ran degraded while the learner was paused or
        starved). Resync: see the module docstring."""
        box = self.inbox
        if not self.handshake.started or box.next_k is None:
            return
        if self._resync_from is None:
            self._resync_from = box.next_k
        self.resyncs += 1
        self.get_logger().warning(
            f"measurement of sample {k} while sample {box.next_k} is unanswered: the loop "
            f"went on without this learner (paused or starved); resuming at the latest "
            f"sample, the candidate in flight not judged ({self.resyncs} resyncs)",
            **self.once_a_second)
        self.learner.resync()
        box.next_k = None  # start again at the latest sample for which both inputs are in

    def on_counts(self, m) -> None:
        """A node's final counts: the plant's, saying it ran its whole run, starts the wait
        after which this learner stops waiting for measurements (the module docstring)."""
        try:
            stated = json.loads(m.data)
            # the plant's whole run: every sample published (a statement of fewer is not
            # one the plant of this run can make: a stranger's, not an end)
            ended = (stated["node"] == self.handshake.peer_name("plant")
                     and stated["complete"] is True
                     and stated["published"][topics.JOINT_STATES.name] == self.samples + 1)
        except (ValueError, KeyError, TypeError):
            return  # not a statement (the recorder says what it did not record)
        if ended and self.plant_ended is None:
            self.plant_ended = time.monotonic()

    def estimate(self) -> str:
        best = self.learner.best
        model = self.learner.describe_model()
        return (f"{self.parameters.learner}: estimate of window {best.gen}: mu_e = {best.mu:.4f}, "
                f"sigma_e = {best.sigma:.4f}" if best else "no compensation") + (
                    f"; model: {model}" if model else "")

    def advance(self) -> None:
        box = self.inbox
        started = self.handshake.started  # once true, true
        if self.free and started:
            box.jump("joint_state", "normal_force")
        while started and self.status is None and box.has("joint_state", "normal_force"):
            k = box.next_k
            if self._resync_from is not None:
                self.skipped_samples += k - self._resync_from
                self._resync_from = None
            if self.free and self.last_answered is not None and k != self.last_answered + 1:
                self.skipped_measurements += k - self.last_answered - 1
                self.learner.resync()
            self.last_answered = k
            q1, q2, qd1, qd2, tau1, tau2 = box.take("joint_state")
            f_n = box.take("normal_force")
            try:
                out = self.learner.step(k, k * self.dt, q1, q2, qd1, qd2, f_n, (tau1, tau2))
            except ValueError as exc:  # a measurement the learner cannot use
                box.advance()
                status.reject(self, topics.JOINT_STATES, str(exc))
                continue
            box.advance()
            self.liveness.progress()
            if out.generation is not None:
                g = out.generation
                self.pub_best.publish(msg.best(g.gen, g.mu, g.sigma,
                                              -1.0 if math.isnan(g.fitness) else g.fitness,
                                              g.se_mu, g.se_sigma))
            if k >= self.samples:
                self.finish(0, "learning complete: " + self.estimate())
                return
            self.answer = msg.encode_wrench(k, self.dt, out.u, 0.0)
            self.pub_u.publish(self.answer)
            fitness = -1.0 if math.isnan(out.fitness) else out.fitness
            self.pub_cand.publish(msg.encode_candidate(k, self.dt, out.mu_e, out.sigma_e, fitness))

    def diagnostic_status(self):
        level, message, values = super().diagnostic_status()
        values.update(skipped_samples=self.skipped_samples, resyncs=self.resyncs,
                      windows=len(self.learner.history) if self.learner.enabled else 0)
        if self.free:
            values["skipped_measurements"] = self.skipped_measurements
        if level == "ok" and self.skipped_samples:
            level, message = "warn", (f"{self.skipped_samples} samples went on without this "
                                      f"learner ({self.resyncs} resyncs)")
        return level, message, values

    def silences(self):
        waits = [Silence(self.peer_limit(), self.no_measurement)]
        if self.plant_ended is not None:  # after the plant's whole-run statement: a pause
            since = max(self.plant_ended, self.liveness.last_progress)
            waits.insert(0, Silence(PAUSE, self.ended_without_it, since=since))
        return waits

    def no_measurement(self) -> None:
        box = self.inbox
        limit = self.peer_limit()
        have = [self.topic_name(t) for t, n in ((topics.JOINT_STATES, "joint_state"),
                                                (topics.CONTACT_WRENCH, "normal_force"))
                if box.next_k is not None and box.next_k in box.items[n]]
        raise base.NodeExit(1, f"no measurement ({self.topic_name(topics.JOINT_STATES)} and "
                               f"{self.topic_name(topics.CONTACT_WRENCH)}) for "
                               f"sample {box.next_k or 0} within {limit} s (have: "
                               f"{', '.join(have) or 'neither'}; matched publishers: "
                               f"{[s.get_publisher_count() for s in self.subs]}): is the "
                               f"plant running?")

    def ended_without_it(self) -> None:
        """The plant ran its whole run and nothing came for this learner since: end, the
        measurements it never took (from the one it waited for to the run's last) skipped."""
        box = self.inbox
        first = self._resync_from if self._resync_from is not None else box.next_k
        first = 0 if first is None else first  # none taken yet: all of them
        self.skipped_samples += max(0, self.samples + 1 - first)
        self._resync_from = None
        self.finish(0, f"the run ended without this learner: the plant stated its run complete "
                       f"and no measurement came for {PAUSE} s (samples "
                       f"{first} to {self.samples} not taken; {self.skipped_samples} samples "
                       f"skipped in all); "
                       + self.estimate())


def main(argv=None) -> None:
    raise SystemExit(run(LearnerNode, argv))
