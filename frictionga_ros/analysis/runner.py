"""The closed loop of Fig. 3 in one process, stepping the very objects the nodes wrap.

Per sample k: the plant measures; the learner judges the previous candidate and answers
u(k); the controller computes the torque from the same measurement and u(k); the plant holds
that torque over the sample. This is the lock-step order of the node graph, so the graph and
this loop give the same numbers. The measurement at k = S only completes the learner's last
judgement; no command follows it.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..core.controller import Controller
from ..core.learner import Fixed
from ..core.model import robot_record
from ..core.registry import make_learner, make_plant
from ..core.truth import desired_path, sample_times, task_path
from . import summary

TRACE_FIELDS = ("t", "x1", "x1d", "x1d_dot", "v", "f_n", "f_t", "f_n_measured", "u", "mu_e", "sigma_e",
                "tau1", "tau2", "fitness", "q1", "q2", "qd1", "qd2", "delay")
# fitness[k]: F of the candidate of sample k-1; q1..qd2: the plant's true joint state, from
# which t, x1, v and x1d are computed as every other path computes them (core.truth);
# delay[k]: command k's loop delay in s (nan: it never arrived; core/delay.py)


@dataclass
class Run:
    params: dict
    trace: dict[str, np.ndarray]  # TRACE_FIELDS over samples 0..S (commands nan at S)
    history: list[dict]
    wall_s: float
    saturations: int

    @property
    def samples(self) -> int:
        return len(self.trace["t"]) - 1

    def summary(self) -> dict:
        tr = self.trace
        return summary.summarize(self.params, self.history, tr["x1"], tr["x1d"], tr["f_n"],
                                 self.wall_s, self.samples, v=tr["v"], f_t=tr["f_t"],
                                 x1d_dot=tr["x1d_dot"], u=tr["u"], delays=tr["delay"])

    def save_trace(self, path) -> None:
        np.savez_compressed(path, **self.trace)


def keep_record(tr: dict, record) -> None:
    """Each command's delay from Plant.take_record into the trace's ``delay`` (s)."""
    for k, delay_ns, _ in record:
        if k < len(tr["delay"]):
            tr["delay"][k] = delay_ns * 1e-9


@dataclass(frozen=True)
class Answered:
    """Which samples a free-running graph's learner and controller answered, and when each
    command arrived at the plant (its delay in ns, -1: never): what ``run`` replays
    (analysis/replay.py reads them from a bag)."""
    learner: np.ndarray  # bool over samples 0..S-1
    controller: np.ndarray  # bool over samples 0..S-1
    delays: np.ndarray  # int64 ns over samples 0..S-1


def run(p, oracle: bool = False, progress: Callable[[int, int], None] | None = None,
        fixed: tuple[float, float] | None = None, answered: Answered | None = None) -> Run:
    """Run the closed loop for ``p.samples`` samples.

    ``oracle``: u = -f_t, the true friction read from the plant (a test of the ideal
    compensation; nothing is learned). ``fixed``: (mu_e, sigma_e) applied from sample 0 under
    the compensation law instead of a learner's (core.learner.Fixed; a reference).
    ``answered``: the loop as a free-running graph ran it: the learner steps only on the
    samples it answered (resynced after a skip, as the learner node does), the controller
    commands only those it answered, each command arriving at its recorded delay, over the
    samples it holds (an incomplete bag's run, stopped early, is replayed as far as it went).
    """
    start = time.perf_counter()
    plant, controller = make_plant(p, free=answered is not None), Controller(p)
    learner = make_learner(p) if fixed is None else Fixed(p, *fixed)
    n = p.samples if answered is None else min(p.samples, len(answered.learner))
    tr = {f: np.full(n + 1, np.nan) for f in TRACE_FIELDS}
    last = None  # the sample the learner answered last (replay)
    for k in range(n + 1):
        m = plant.measure()
        if answered is None or k == n or answered.learner[k]:
            if answered is not None and last is not None and k != last + 1:
                learner.resync()
            last = k
            out = learner.step(m.k, m.t, m.q1, m.q2, m.qd1, m.qd2, m.f_n, (m.tau1, m.tau2))
            tr["fitness"][k] = out.fitness
        tr["q1"][k], tr["q2"][k], tr["qd1"][k], tr["qd2"][k] = plant.true_joint_state()
        tr["f_n"][k], tr["f_t"][k], tr["f_n_measured"][k] = plant.f_n, plant.f_t, m.f_n
        if k == n:
            break
        if answered is None or answered.controller[k]:
            u = -plant.f_t if oracle else out.u
            cmd = controller.command(m.k, m.t, m.q1, m.q2, m.qd1, m.qd2, u)
            tr["u"][k], tr["mu_e"][k], tr["sigma_e"][k] = u, out.mu_e, out.sigma_e
            tr["tau1"][k], tr["tau2"][k] = cmd.tau1, cmd.tau2
            if answered is None:
                plant.command(k, cmd.tau1, cmd.tau2)
            elif answered.delays[k] >= 0:
                plant.command(k, cmd.tau1, cmd.tau2, k * plant.step_ns + int(answered.delays[k]))
        plant.advance()
        keep_record(tr, plant.take_record())
        if progress is not None and k % 500 == 0:
            progress(k, n)
    keep_record(tr, [(k, d, -1) for k, d in plant.in_flight()])
    tr["t"] = sample_times(n, p.dt)
    tr["x1"], tr["v"] = task_path(np.column_stack([tr[f] for f in ("q1", "q2", "qd1", "qd2")]),
                                  robot_record(p))
    tr["x1d"], tr["x1d_dot"] = desired_path(tr["t"], p.x1d_amplitude, p.x1d_omega)[:2]
    history = [g.as_dict() for g in learner.history] if learner.enabled else []
    return Run(p.as_dict(), tr, history, time.perf_counter() - start, controller.saturations)
