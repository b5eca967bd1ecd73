"""The outer loop: the on-line genetic friction learner of section 3.2 (Fig. 3).

At each sample k the learner receives the measured joint state and normal force, judges the
candidate it applied over sample k-1 (eqs 16-19), and answers with the compensation force
u(k) = mu_e |f_n(k)| sgn(x1dot(k)) + sigma_e x1dot(k) of the next candidate. One generation
takes N samples; after N_gen generations (the learning period, eq 20) it holds the best-fit
pair of the last generation.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import isfinite

import numpy as np

from ._jit import jit
from .fitness import HELD, fitness
from .friction import compensation
from .ga import Best, SimpleGA
from .model import constrained_terms, robot_array, task_state
from .params import INDEXINGS
from .task import desired_motion


@jit
def observe(q1, q2, qd1, qd2, t, amplitude, omega, robot):
    """What the learner needs of a measurement at time t: (x1dot, e, edot, x1d_ddot, M_t)."""
    x1, _, v, _ = task_state(q1, q2, qd1, qd2, robot)
    x1d, vd, a_d = desired_motion(t, amplitude, omega)
    return v, x1 - x1d, v - vd, a_d, constrained_terms(q1, q2, qd1, qd2, robot)[0]


@jit
def judge(prev, now, f_n, dt, g_v, g_e, f_nd, delta1, delta2, held):
    """F of the candidate applied at the sample of ``prev``, seen at the sample of ``now``
    (both as returned by observe); ``held`` picks the errors at k, else at k+1 (eq 17)."""
    then = prev if held else now
    return fitness(prev[4], prev[0], now[0], then[1], then[2], then[3], f_n, dt, g_v, g_e,
                   f_nd, delta1, delta2)[0]


@dataclass(frozen=True)
class Output:
    """The learner's answer to sample k."""
    k: int
    u: float  # N
    mu_e: float
    sigma_e: float
    learning: bool  # (mu_e, sigma_e) is a candidate under test, not the held best
    generation: Best | None  # set at the sample that completed a generation
    fitness: float  # F of the candidate judged at this sample (nan if none)


class Learner:
    """One individual per sample, see the module docstring."""

    def __init__(self, p, rng: np.random.Generator | None = None):
        self.p = p
        self.robot = robot_array(p)
        self.enabled = p.compensation == "ga"
        self.ga = SimpleGA.from_params(p, rng if rng is not None else np.random.default_rng(
            [p.seed, 2]))
        self.indexing = INDEXINGS.index(p.fitness_indexing)
        self.dt = float(p.dt)
        self._prev = None  # (M_t, v, e, edot, a_d) at the sample of the pending candidate
        self.held = (0.0, 0.0)  # (mu_e, sigma_e) once learning is over

    @property
    def history(self) -> list[Best]:
        return self.ga.history

    def step(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
             f_n: float) -> Output:
        values = (t, q1, q2, qd1, qd2, f_n)
        if not all(isfinite(x) for x in values):
            raise ValueError(f"non-finite measurement at sample {k}: t, q1, q2, qd1, qd2, f_n = "
                             f"{values}")
        p = self.p
        if not self.enabled:
            return Output(k, 0.0, 0.0, 0.0, False, None, float("nan"))
        now = observe(q1, q2, qd1, qd2, t, p.x1d_amplitude, p.x1d_omega, self.robot)
        score = float("nan")
        if self._prev is not None:
            score = judge(self._prev, now, f_n, self.dt, p.g_v, p.g_e, p.f_n_desired, p.delta1,
                          p.delta2, self.indexing == HELD)
        worst_u = p.mu_max * abs(f_n) + p.sigma_max * abs(now[0])
        if not (all(isfinite(x) for x in now) and isfinite(worst_u)
                and (self._prev is None or isfinite(score))):
            raise ValueError(f"measurement at sample {k} gives a non-finite model state "
                             f"(x1dot, e, edot, x1d_ddot, M_t) = {now}: refused")
        best = None
        if self._prev is not None:
            best = self.ga.tell(score)
            self._prev = None
            if self.ga.done:
                self.held = (best.mu, best.sigma)
        learning = not self.ga.done
        if learning:
            mu_e, sigma_e = self.ga.ask()
            self._prev = now
        else:
            mu_e, sigma_e = self.held
        return Output(k, compensation(mu_e, sigma_e, f_n, now[0]), mu_e, sigma_e, learning, best,
                      score)
