"""``ga_delayed``: the paper's GA (section 3.2) judging each candidate where its torque acts.

Under a loop delay of d samples (core/delay.py) the torque built from the candidate applied
at sample k acts over sample k + d, so the measurements at k + d and k + d + 1 show its
effect; the paper's GA (:class:`frictionga_ros.core.learner.PaperGA`) judges it at k + 1,
where the arm still moves under the candidate of k - d: its selection is blind from d = 1 on.
This variant keeps the paper's fitness (eqs 16-19, with its two indexings) and its GA, and
only judges each candidate d samples later, d = round(assumed_delay / dt), the delay it is
told. d + 1 candidates are in flight at once; the GA breeds a generation only once all of it
is judged, so the d samples after a generation's last candidate apply the best of the
generation before (or, in the first, the last candidate again), judged by nothing: a
generation takes N + d samples. With d = 0 it is the paper's GA, bit for bit.

Its E_t (eq 17) is the paper's at either indexing, or, ``fitness_indexing`` residual, the
residual of eq 14 itself, |u(k) - y(k + d)|, y the friction over the sample the torque acted
on reconstructed from the torque the plant reports it held (regression.friction_sample,
learner_torque measured): eq 17 assumes the torque was eqs 6-7 at the measured state, which
under the controller's predictor it is not (it was computed for the predicted one), so the
paper's E_t then carries the prediction errors that the other candidates in flight caused.
"""
from __future__ import annotations

from collections import deque
from math import isfinite

import numpy as np

from ._jit import record_array
from .controller import control_record
from .delay import assumed_delay
from .fitness import score as fitness_score
from .learner import X1DOT, Output, PaperGA, judge
from .regression import friction_sample


class DelayedGA(PaperGA):
    """See the module docstring."""

    def __init__(self, p, rng: np.random.Generator | None = None):
        super().__init__(p, rng)
        self.lag = int(round(assumed_delay(p) / self.dt))
        self._flight: deque[tuple[int, float]] = deque()  # (k, u) of the candidates not judged
        self._last = None  # (observation, t, q1, q2, qd1, qd2) of the previous sample
        self._asked = (0.0, 0.0)  # the candidate asked for last
        self.residual = p.fitness_indexing == "residual"
        self.ctrl = record_array(control_record(p, h_error=0.0))  # the nominal model

    def resync(self) -> None:
        """The candidates in flight are never judged: the GA asks them again."""
        for _ in self._flight:
            self.ga.unask()
        self._flight.clear()
        self._last = None

    def step(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
             f_n: float, effort: tuple = (0.0, 0.0)) -> Output:
        now = self.observe(k, t, q1, q2, qd1, qd2, f_n)
        if not self.enabled:
            return Output(k, 0.0, 0.0, 0.0, False, None, float("nan"))
        score, best = float("nan"), None
        if self._last is not None and self._flight and self._flight[0][0] + self.lag + 1 == k:
            score = self.judge(self._flight[0][1], self._last, now, t, q1, q2, qd1, qd2, f_n,
                               effort)
            if not isfinite(score):
                raise ValueError(f"measurement at sample {k} gives a non-finite fitness: "
                                 f"refused")
            self._flight.popleft()
            best = self.ga.tell(score)
            if self.ga.done:
                self.final = (best.mu, best.sigma)
        self._last = (now, t, q1, q2, qd1, qd2)
        ga = self.ga
        learning = not ga.done
        asked = learning and ga.i < ga.n
        if asked:
            mu_e, sigma_e = self._asked = ga.ask()
        elif learning:  # the generation's last candidates are in flight: wait for them
            mu_e, sigma_e = (ga.best.mu, ga.best.sigma) if ga.best else self._asked
        else:
            mu_e, sigma_e = self.final
        u = self.law(mu_e, sigma_e, f_n, now[X1DOT], t)
        if asked:
            self._flight.append((k, u))
        return Output(k, u, mu_e, sigma_e, learning, best, score)

    def judge(self, u: float, last: tuple, now: tuple, t: float, q1: float, q2: float,
              qd1: float, qd2: float, f_n: float, effort: tuple) -> float:
        """F (eq 19) of the candidate whose u acted over the sample from ``last`` to now."""
        p = self.p
        if not self.residual:
            return judge(last[0], now, f_n, self.dt, p.g_v, p.g_e, p.f_n_desired, p.delta1,
                         p.delta2, self.errors_at_k)
        if not (isfinite(effort[0]) and isfinite(effort[1])):
            raise ValueError(f"fitness_indexing residual: the joint state at t = {t:.3f} s "
                             f"reports no torque held (effort {effort})")
        _, t0, r1, r2, rd1, rd2 = last
        y = friction_sample(t0, r1, r2, rd1, rd2, u, q1, q2, qd1, qd2, f_n, self.dt, 0.0,
                            self.ctrl, float(effort[0]), float(effort[1]), True)[3]
        return fitness_score(abs(u - y), abs(abs(f_n) - p.f_n_desired), p.delta1, p.delta2)
