"""Compensators of the friction the model does not have: a disturbance observer on the
friction residual of eq 14, alone (``dob``) or beside the static model (``rls_dob``).

After sample k-1 the friction force it met is reconstructed from the measurements
(regression.friction_sample, eq 14): y(k-1) = -f_t(k-1), the force the compensation should
have applied, whatever the friction's form (Stribeck, position-dependent, LuGre, MuJoCo's
contact, or the controller's own model error of case 4, which shows up in the residual too).
A disturbance observer (Ohnishi; Sariyildiz & Ohnishi's design guide) feeds the low-pass
filtered residual forward:

    r(k-1) = y(k-1) - u_s(k-1),   d(k) = d(k-1) + alpha (r(k-1) - d(k-1)),
    alpha = 1 - exp(-2 pi f_c dt),  u(k) = u_s(k) + d(k)

with f_c = ``observer_cutoff`` (Hz; the Q filter's bandwidth: above it the measurement noise
of the finite-difference acceleration, below it the rejection) and u_s the static part:

- ``dob``: u_s = 0, model-free: the observer carries the whole friction, one sample late and
  filtered (it lags each reversal by about 1 / (2 pi f_c));
- ``rls_dob``: u_s = the compensation law (core/compensation.py) on the estimate (mu_e,
  sigma_e) of recursive least squares (regression.RLS, learned while learning, then held),
  and the observer carries what eq 12 lacks. The regression's y is -f_t, independent of u,
  so the observer does not bias the estimate.

While the end effector sticks, y is the net applied force, and the update adds alpha times
the controller's own tangential force each sample: integral action that breaks the arm away
without waiting for the tracking error to build the breakaway force. The observer runs in
every sample of the run, the hold phase included (it is a state estimate, not a learned
parameter). The estimate per sample and per window are the static part's (mu_e, sigma_e);
the observer's d is the difference u - u_s.
"""
from __future__ import annotations

from collections import deque
from math import exp, isfinite, pi

from .delay import assumed_delay
from .learner import X1DOT, Output
from .regression import RLS


class ResidualObserver(RLS):
    """``dob`` (``static=False``) and ``rls_dob`` (``static=True``): see the module docstring."""

    def __init__(self, p, static: bool):
        super().__init__(p)
        self.static = static
        self.alpha = 1.0 - exp(-2.0 * pi * float(p.observer_cutoff) * self.dt)
        self.d = 0.0  # the observer's estimate, N
        self._last = None  # (Seen, u applied) of the previous sample
        # u_s of the last samples: the static part acting over sample k-1 is the one computed
        # `lag` samples before it (under a loop delay, for the time it acts)
        self.lag = int(round(assumed_delay(p) / self.dt))
        self._static = deque(maxlen=self.lag + 1)

    def resync(self) -> None:
        self._last = None
        self._static.clear()

    def step(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
             f_n: float, effort: tuple = (0.0, 0.0)) -> Output:
        now = self.seen(k, t, q1, q2, qd1, qd2, f_n, effort)
        if isinstance(now, Output):
            return now
        obs = now.obs
        learning = k < self.n * self.generations
        window = None
        if self._last is not None:
            prev, u_prev = self._last
            valid, phi1, phi2, y = self.sample(prev, u_prev, now)
            if self.static and learning:
                self.update_with(valid, phi1, phi2, y)
            if isfinite(y) and len(self._static) == self._static.maxlen:
                self.d += self.alpha * ((y - self._static[0]) - self.d)
            if k % self.n == 0 and k // self.n <= self.generations:
                window = self.close_window(k // self.n)
        mu_e, sigma_e = self.estimate() if self.static else (0.0, 0.0)
        u_s = self.law.static(mu_e, sigma_e, f_n, obs[X1DOT], t) if self.static else 0.0
        u = self.law.apply(u_s + self.d)
        self._last = (now, u)
        self._static.append(u_s)
        return Output(k, u, mu_e, sigma_e, learning, window, float("nan"))
