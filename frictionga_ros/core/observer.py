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


#: under a loop delay tau the Q filter's bandwidth is at most 1 / (DELAY_MARGIN tau): the
#: delay then costs the observer's loop at most 2 pi / DELAY_MARGIN rad of phase at its
#: bandwidth (30 degrees; Sariyildiz & Ohnishi: the bandwidth falls as the delay grows)
DELAY_MARGIN = 12.0


def cutoff(p) -> float:
    """The Q filter's bandwidth in Hz: observer_cutoff, or 1 / (DELAY_MARGIN tau) when the
    assumed loop delay tau makes that lower."""
    tau = assumed_delay(p)
    return min(float(p.observer_cutoff), 1.0 / (DELAY_MARGIN * tau)) if tau > 0.0 else float(
        p.observer_cutoff)


class ResidualObserver(RLS):
    """``dob`` (``static=False``) and ``rls_dob`` (``static=True``): see the module docstring."""

    def __init__(self, p, static: bool):
        super().__init__(p)
        self.static = static
        self.alpha = 1.0 - exp(-2.0 * pi * cutoff(p) * self.dt)
        self.d = 0.0  # the observer's estimate, N
        self._last = None  # (Seen, u applied) of the previous sample
        # u_s of the last samples: under a loop delay of l samples the static part acting over
        # sample k-1 is the one computed floor(l) samples before it for the share 1 - f of
        # the sample and ceil(l) samples before for f, f = l - floor(l) (the command of the
        # sample before arrives f into it: core/delay.py)
        lag = assumed_delay(p) / self.dt
        self.lag, self.share = int(lag), lag - int(lag)
        self._static = deque(maxlen=self.lag + 2)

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
                self.learn(prev, now, valid, phi1, phi2, y)
            if isfinite(y) and len(self._static) >= self.lag + 1 + (self.share > 0.0):
                acting = self._static[-1 - self.lag]
                if self.share > 0.0:
                    acting += self.share * (self._static[-2 - self.lag] - acting)
                self.d += self.alpha * ((y - acting) - self.d)
            if k % self.n == 0 and k // self.n <= self.generations:
                window = self.close_window(k // self.n)
        mu_e, sigma_e = self.estimate() if self.static else (0.0, 0.0)
        u_s = self.law.static(mu_e, sigma_e, f_n, obs[X1DOT], t) if self.static else 0.0
        u = self.law.apply(u_s + self.d)
        self._last = (now, u)
        self._static.append(u_s)
        return Output(k, u, mu_e, sigma_e, learning, window, float("nan"))
