"""The outer loop: the friction learners, and the paper's on-line genetic learner of section 3.2.

Every learner has one interface (:class:`FrictionLearner`): at each sample k it receives the
measured joint state and normal force and answers with the compensation force u(k) of its
current (mu_e, sigma_e) under the compensation law (core/compensation.py; the paper's:
u = mu_e |f_n(k)| sgn(x1dot(k)) + sigma_e x1dot(k)); once per
window of N samples (a GA generation, 0.2 s) it reports an estimate, the paper's "best-fit
value"; after the learning period of N * N_gen samples (eq 20) it holds its last estimate.
The parameter ``learner`` picks one (:func:`frictionga_ros.core.registry.make_learner`):

- ``ga`` (:class:`PaperGA`): the paper's, as printed: one candidate per sample, judged on the
  next sample by eqs 16-19;
- ``ga_regression`` (:class:`frictionga_ros.core.regression.RegressionGA`), ``rls``
  (:class:`frictionga_ros.core.regression.RLS`): the friction force reconstructed from every sample
  (eq 14), a GA and recursive least squares on it;
- ``adaptive`` (:class:`frictionga_ros.core.adaptive.Adaptive`): a Lyapunov adaptive law on the
  tracking error;
- ``rls_extended`` (:class:`frictionga_ros.core.regression.ExtendedRLS`): rls over a richer
  model (a Stribeck term, position harmonics of both coefficients);
- ``dob``, ``rls_dob`` (:class:`frictionga_ros.core.observer.ResidualObserver`): a disturbance
  observer on the friction residual of eq 14, alone or beside rls's static model.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import isfinite

import numpy as np

from ._jit import jit, record, record_array
from .compensation import CompensationLaw
from .fitness import fitness
from .ga import Best, SimpleGA
from .model import constrained_terms, robot_record, task_state
from .task import desired_motion

#: what the learner needs of a measurement at time t, in this order (the positions of
#: :func:`observe`'s tuple; a tuple, not a named one, because it crosses between Python and
#: the compiled kernels every sample, where a plain tuple is cheapest): the surface velocity
#: x1dot (m/s), the tracking error e = x1 - x1d (m) and its rate edot (m/s), the desired
#: acceleration x1d_ddot (m/s^2) and the constrained inertia M_t (kg, eq 13)
X1DOT, E, EDOT, X1D_DDOT, M_T = range(5)


@jit
def observe(q1, q2, qd1, qd2, t, amplitude, omega, robot):
    """What the learner needs of a measurement at time t: (x1dot, e, edot, x1d_ddot, M_t)."""
    robot = record(robot)
    x1, _, v, _ = task_state(q1, q2, qd1, qd2, robot)
    x1d, vd, a_d = desired_motion(t, amplitude, omega)
    return v, x1 - x1d, v - vd, a_d, constrained_terms(q1, q2, qd1, qd2, robot)[0]


@jit
def judge(prev, now, f_n, dt, g_v, g_e, f_nd, delta1, delta2, errors_at_k):
    """F of the candidate applied at the sample k of ``prev``, seen at the sample k+1 of
    ``now`` (both as observe returns them); ``errors_at_k`` takes eq 17's errors at k (those
    the torque held over sample k was computed from), else at k+1 (the paper's)."""
    then = prev if errors_at_k else now
    return fitness(prev[M_T], prev[X1DOT], now[X1DOT], then[E], then[EDOT], then[X1D_DDOT], f_n, dt,
                   g_v, g_e, f_nd, delta1, delta2)[0]


@dataclass(frozen=True)
class Output:
    """The learner's answer to sample k."""
    k: int
    u: float  # N
    mu_e: float
    sigma_e: float
    learning: bool  # (mu_e, sigma_e) is a candidate under test, not the best kept
    generation: Best | None  # set at the sample that completed a generation (window)
    fitness: float  # F of the candidate judged at this sample (nan if none)


class FrictionLearner:
    """What every learner has: see the module docstring. ``history`` holds one estimate per
    completed window, ``best`` the latest."""

    history: list[Best]

    def __init__(self, p):
        self.p = p
        self.robot = record_array(robot_record(p))
        self.enabled = p.compensation == "learner"
        self.dt = float(p.dt)
        self.law = CompensationLaw(p)

    @property
    def best(self) -> Best | None:
        return self.history[-1] if self.history else None

    def observe(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
                f_n: float) -> tuple:
        """observe() of a measurement; ValueError for one the learner cannot use."""
        values = (t, q1, q2, qd1, qd2, f_n)
        if not all(isfinite(x) for x in values):
            raise ValueError(f"non-finite measurement at sample {k}: t, q1, q2, qd1, qd2, f_n = "
                             f"{values}")
        p = self.p
        now = observe(q1, q2, qd1, qd2, t, p.x1d_amplitude, p.x1d_omega, self.robot)
        worst_u = p.mu_max * abs(f_n) + p.sigma_max * abs(now[X1DOT])
        if not (all(isfinite(x) for x in now) and isfinite(worst_u)):
            raise ValueError(f"measurement at sample {k} gives a non-finite model state "
                             f"(x1dot, e, edot, x1d_ddot, M_t) = {now}: refused")
        return now

    def step(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
             f_n: float, effort: tuple = (0.0, 0.0)) -> Output:
        raise NotImplementedError

    def describe_model(self) -> str:
        """The learner's whole model, where it has more than (mu_e, sigma_e); else ""."""
        return ""

    def resync(self) -> None:
        """The loop went on without this learner's last answer (the learner node was paused
        or starved and the controller ran degraded): what it applied at the last sample is not
        judged; the next step starts afresh from its sample."""
        self._prev = None

    def warm_up(self) -> None:
        """Compile (or load from numba's cache) every kernel the learner calls, changing no
        state: a node calls this before the lock-step, so that no sample waits for it."""
        observe(0.0, -1.0, 0.0, 0.0, 0.0, 0.3, 0.5, self.robot)
        self.law.warm_up()


class EstimatingLearner(FrictionLearner):
    """A learner that refines one estimate theta = (mu_e, sigma_e) from sample to sample and
    applies it: :meth:`update` sees the measurements of samples k-1 and k (:class:`Seen`) and
    u(k-1); the estimate at the end of each window of N samples is its "best-fit value"."""

    def __init__(self, p):
        super().__init__(p)
        self.n, self.generations = int(p.population), int(p.generations)
        self.box = (float(p.mu_min), float(p.mu_max), float(p.sigma_min), float(p.sigma_max))
        self.theta = self.project(0.0, 0.0)
        self.history = []
        self._prev = None  # (Seen, u) of the previous sample while learning

    def project(self, mu_e: float, sigma_e: float) -> tuple[float, float]:
        """(mu_e, sigma_e) clipped to the search box Omega."""
        lo_mu, hi_mu, lo_s, hi_s = self.box
        return min(hi_mu, max(lo_mu, mu_e)), min(hi_s, max(lo_s, sigma_e))

    def update(self, k: int, prev: "Seen", u: float, now: "Seen") -> None:
        raise NotImplementedError

    def compensate(self, mu_e: float, sigma_e: float, now: "Seen", t: float) -> float:
        """u(k) of the estimate under the compensation law, at the measurement ``now``."""
        return self.law(mu_e, sigma_e, now.f_n, now.obs[X1DOT], t)

    def estimate(self) -> tuple[float, float]:
        """The (mu_e, sigma_e) applied now."""
        return self.project(*self.theta)

    def standard_errors(self) -> tuple[float, float]:
        """(se_mu, se_sigma) of the estimate, for a learner that states them; else nan."""
        return float("nan"), float("nan")

    def close_window(self, gen: int) -> Best:
        """The estimate of window ``gen`` (from 1) with its standard errors, appended to the
        history."""
        mu_e, sigma_e = self.estimate()
        self.history.append(Best(gen, mu_e, sigma_e, float("nan"), *self.standard_errors()))
        return self.history[-1]

    def seen(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
             f_n: float, effort: tuple = (0.0, 0.0)) -> "Seen | Output":
        """The measurement of sample k as a :class:`Seen`, or the Output of a learner that is
        off (compensation none: u = 0)."""
        obs = self.observe(k, t, q1, q2, qd1, qd2, f_n)
        if not self.enabled:
            return Output(k, 0.0, 0.0, 0.0, False, None, float("nan"))
        return Seen(t, q1, q2, qd1, qd2, f_n, obs, float(effort[0]), float(effort[1]))

    def step(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
             f_n: float, effort: tuple = (0.0, 0.0)) -> Output:
        now = self.seen(k, t, q1, q2, qd1, qd2, f_n, effort)
        if isinstance(now, Output):
            return now
        window = None
        if self._prev is not None:
            seen, u = self._prev
            self.update(k, seen, u, now)
            if k % self.n == 0:
                window = self.close_window(k // self.n)
        learning = k < self.n * self.generations
        mu_e, sigma_e = self.estimate()
        u = self.compensate(mu_e, sigma_e, now, t)
        self._prev = (now, u) if learning else None
        return Output(k, u, mu_e, sigma_e, learning, window, float("nan"))


@dataclass(frozen=True)
class Seen:
    """A measurement as a learner keeps it: time (s), joint state (rad, rad/s), measured f_n
    (N), its observation (observe: x1dot, e, edot, x1d_ddot, M_t at X1DOT ... M_T) and the
    joint torque the plant reports it held over the sample before (N m, its mean)."""
    t: float
    q1: float
    q2: float
    qd1: float
    qd2: float
    f_n: float
    obs: tuple
    tau1: float = 0.0
    tau2: float = 0.0


class PaperGA(FrictionLearner):
    """The paper's learner: one GA individual per sample, see the module docstring."""

    def __init__(self, p, rng: np.random.Generator | None = None):
        super().__init__(p)
        self.ga = SimpleGA.from_params(p, rng if rng is not None else np.random.default_rng(
            [p.seed, 2]))
        self.errors_at_k = p.fitness_indexing == "held"  # eq 17's errors at k, not k+1
        self._prev = None  # the observation at the sample of the pending candidate
        self.final = (0.0, 0.0)  # (mu_e, sigma_e) kept once learning is over

    @property
    def history(self) -> list[Best]:
        return self.ga.history

    def resync(self) -> None:
        """As FrictionLearner.resync; the candidate that was never judged is tried again."""
        if self._prev is not None:
            self.ga.unask()
        self._prev = None

    def warm_up(self) -> None:
        super().warm_up()
        now = observe(0.0, -1.0, 0.0, 0.0, 0.0, 0.3, 0.5, self.robot)
        judge(now, now, -10.0, 0.002, 50.0, 50.0, 10.0, 1.0, 0.01, False)

    def step(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
             f_n: float, effort: tuple = (0.0, 0.0)) -> Output:
        now = self.observe(k, t, q1, q2, qd1, qd2, f_n)
        p = self.p
        if not self.enabled:
            return Output(k, 0.0, 0.0, 0.0, False, None, float("nan"))
        score = float("nan")
        if self._prev is not None:
            score = judge(self._prev, now, f_n, self.dt, p.g_v, p.g_e, p.f_n_desired, p.delta1,
                          p.delta2, self.errors_at_k)
        if not (self._prev is None or isfinite(score)):
            raise ValueError(f"measurement at sample {k} gives a non-finite fitness: refused")
        best = None
        if self._prev is not None:
            best = self.ga.tell(score)
            self._prev = None
            if self.ga.done:
                self.final = (best.mu, best.sigma)
        learning = not self.ga.done
        if learning:
            mu_e, sigma_e = self.ga.ask()
            self._prev = now
        else:
            mu_e, sigma_e = self.final
        return Output(k, self.law(mu_e, sigma_e, f_n, now[X1DOT], t), mu_e, sigma_e, learning, best,
                      score)



class Fixed(EstimatingLearner):
    """A reference, not a learner: applies a given (mu_e, sigma_e) from sample 0 under the
    compensation law (``frictionga compare``'s "true parameters": the true pair, what any
    learner under that law can reach at best); no windows."""

    def __init__(self, p, mu_e: float, sigma_e: float):
        super().__init__(p)
        self.theta = (float(mu_e), float(sigma_e))

    def project(self, mu_e: float, sigma_e: float) -> tuple[float, float]:
        return mu_e, sigma_e

    def update(self, k, prev, u, now) -> None:
        pass

    def close_window(self, gen: int) -> Best:
        return None
