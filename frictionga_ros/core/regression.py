"""Learners on the friction force reconstructed from every sample: ``rls`` and ``ga_regression``.

Over sample k the controller held the joint torque tau(k) of eqs 6-7, computed from the
measurement at k and u(k); the plant obeyed M_t x1ddot + H_t = T_t + f_t (eq 4) with
T_t = (J^-T tau)_t. So, with the mean acceleration over the sample measured as
(x1dot(k+1) - x1dot(k)) / dt and M_t, T_t - H_t averaged over both ends of the sample,

    y(k) = -f_t(k) = mean(T_t - H_t) - mean(M_t) (x1dot(k+1) - x1dot(k)) / dt        (eq 14)

the friction the compensation should have cancelled (the learner recomputes tau(k) with the
controller's law and the nominal model), and by eq 12
y(k) = mu |f_n| sgn(v) + sigma v = phi(k) . (mu, sigma), a linear regression on

    phi(k) = (|f_n(k+1)| sgn(vbar), vbar),     vbar = (x1dot(k) + x1dot(k+1)) / 2.

Which normal force and velocity, and why: the torque is held over sample k, so the normal
force during it is the one measured at its end, f_n(k+1), not f_n(k), which was produced by
the torque of sample k-1 (with f_n(k) the sigma estimate was measured off
by 0.5 to 100); the viscous force acts with the mean velocity over the sample. Samples whose
velocity is below ``regression_v_min`` at either end or changes sign are left out: there the
end effector sticks or breaks away, and static friction (eq 10) is not phi . (mu, sigma)
(the residual was seen off by up to 4.7 N there).

The learners know the controller's gains g_v, g_e and the robot model; none of them knows the
plant's friction, its noise, or the controller's model error of case 4.
"""
from __future__ import annotations

from math import isfinite

import numpy as np

from ._jit import jit, record, record_array
from .controller import computed_torque, control_record
from .ga import Best, SimpleGA
from .learner import X1DOT, E, EstimatingLearner
from .model import cartesian_force, constrained_terms, task_state
from .task import desired_motion
from .uncertainty import Sandwich


@jit
def friction_sample(t0, q1, q2, qd1, qd2, u, r1, r2, rd1, rd2, f_n, dt, v_min, ctrl, tau1,
                    tau2, measured):
    """(valid, phi1, phi2, y) of the regression above for sample k: the measured joint state
    at k (q, qd at time t0) and at k+1 (r, rd), u = u(k), f_n = the measured f_n(k+1).

    The torque held over the sample is the controller's (eqs 6-7 with the nominal model,
    ``ctrl`` as controller.control_record with h_error = 0), or, ``measured``, (tau1, tau2):
    the plant's report of what it held (its mean over the sample: under a loop delay not the
    command of sample k, under prediction not eqs 6-7 at the measurement); the plant's M_t
    and T_t - H_t are
    taken as the mean of their values at both ends of the sample, so that the regression
    carries no error of first order in dt (with the values at k alone, Table IV's median
    delta_sigma was 0.055, with the mean 0.006: H_t and J move with the arm, a force
    proportional to the velocity)."""
    ctrl = record(ctrl)
    robot = ctrl
    if not measured:
        tau1, tau2 = computed_torque(q1, q2, qd1, qd2, t0, u, ctrl)
    m0, _, h0, _, j11, j12, j21, j22 = constrained_terms(q1, q2, qd1, qd2, robot)
    t_0 = cartesian_force(tau1, tau2, j11, j12, j21, j22)[0]
    v0 = task_state(q1, q2, qd1, qd2, robot)[2]
    m1, _, h1, _, j11, j12, j21, j22 = constrained_terms(r1, r2, rd1, rd2, robot)
    t_1 = cartesian_force(tau1, tau2, j11, j12, j21, j22)[0]
    v1 = task_state(r1, r2, rd1, rd2, robot)[2]
    f_t = 0.5 * (m0 + m1) * (v1 - v0) / dt - 0.5 * ((t_0 - h0) + (t_1 - h1))
    vbar = 0.5 * (v0 + v1)
    valid = abs(v0) >= v_min and abs(v1) >= v_min and v0 * v1 > 0.0
    s = 1.0 if vbar > 0.0 else -1.0
    return valid, abs(f_n) * s, vbar, -f_t


class _Regression(EstimatingLearner):
    """The regression data of every sample (module docstring)."""

    def __init__(self, p):
        super().__init__(p)
        # the learner's model of H is the nominal one (the controller's error of case 4 unknown)
        self.ctrl = record_array(control_record(p, h_error=0.0))
        self.measured = p.learner_torque == "measured"
        self.iv = p.regression_instruments == "reference"
        self.sandwich = None  # the estimate's covariance (core/uncertainty.py), if stated

    def instrument(self, prev, now) -> tuple[bool, float, float, float]:
        """(ok, z1, z2, zbar) of the instruments of the sample from ``prev`` to ``now``
        (regression_instruments reference): the regressor of the reference motion, z =
        (|f_n^d| sgn(zbar), zbar) with zbar the mean of x1d_dot at both ends (eq 23), which
        the measurement noise does not touch; ``ok`` when the reference moves at least
        regression_v_min at both ends, the same way (a gate the noise does not decide)."""
        p = self.p
        vd0 = desired_motion(prev.t, p.x1d_amplitude, p.x1d_omega)[1]
        vd1 = desired_motion(now.t, p.x1d_amplitude, p.x1d_omega)[1]
        zbar = 0.5 * (vd0 + vd1)
        ok = abs(vd0) >= p.regression_v_min and abs(vd1) >= p.regression_v_min and vd0 * vd1 > 0.0
        return ok, p.f_n_desired * (1.0 if zbar > 0.0 else -1.0), zbar, zbar

    def warm_up(self) -> None:
        super().warm_up()
        friction_sample(0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, -10.0, self.dt, 0.01,
                        self.ctrl, 0.0, 0.0, self.measured)
        if self.sandwich is not None:
            self.sandwich.warm_up()

    def standard_errors(self) -> tuple[float, float]:
        """(se_mu, se_sigma) of the sandwich at the current estimate (nan before
        uncertainty.MIN_SAMPLES regression samples)."""
        if self.sandwich is None:
            return float("nan"), float("nan")
        return self.sandwich.standard_errors(self.coefficients())

    def coefficients(self):
        """Every coefficient the regression estimates (theta of the sandwich)."""
        return self.theta

    def sample(self, prev, u: float, now):
        """The regression sample from ``prev`` to ``now`` (Seen), u(k) applied at prev; the
        torque held in between is ``now``'s report of it under learner_torque measured
        (ValueError for a measurement without one)."""
        if self.measured and not (isfinite(now.tau1) and isfinite(now.tau2)):
            raise ValueError(f"learner_torque measured: the joint state at t = {now.t:.3f} s "
                             f"reports no torque held (effort {now.tau1}, {now.tau2})")
        return friction_sample(
            prev.t, prev.q1, prev.q2, prev.qd1, prev.qd2, u, now.q1, now.q2, now.qd1, now.qd2,
            now.f_n, self.dt, self.p.regression_v_min, self.ctrl, now.tau1, now.tau2,
            self.measured)


class RLS(_Regression):
    """Recursive least squares with forgetting factor lambda on y = phi . (mu, sigma):

        K = P phi / (lambda + phi' P phi),  theta += K (y - phi' theta),
        P = (P - K phi' P) / lambda,        P(0) = rls_p0 I, theta(0) = (0, 0).

    The applied estimate is theta clipped to the search box; its standard errors are the
    sandwich's of every sample taken (core/uncertainty.py), instruments z or phi itself."""

    def __init__(self, p):
        super().__init__(p)
        self.lam = float(p.rls_forgetting)
        self.sandwich = Sandwich(2, self.lam)
        self.P = [float(p.rls_p0), 0.0, float(p.rls_p0)]  # P11, P12, P22
        self.Piv = [float(p.rls_p0), 0.0, 0.0, float(p.rls_p0)]  # P11, P12, P21, P22 (IV)
        self.theta = (0.0, 0.0)

    def update(self, k, prev, u, now) -> None:
        self.learn(prev, now, *self.sample(prev, u, now))

    def learn(self, prev, now, valid: bool, phi1: float, phi2: float, y: float) -> None:
        """One regression sample into the estimate: least squares (:meth:`update_with`), or,
        with regression_instruments reference, instrumental variables (:meth:`update_iv`),
        gated on the reference's motion and a measured velocity of its sign."""
        if not self.iv:
            return self.update_with(valid, phi1, phi2, y)
        ok, z1, z2, zbar = self.instrument(prev, now)
        if ok and phi2 * zbar > 0.0:
            self.update_iv(phi1, phi2, y, z1, z2)
        else:
            self.sandwich.skip()

    def update_iv(self, phi1: float, phi2: float, y: float, z1: float, z2: float) -> None:
        """The instrumental-variable RLS step (IDIM-IV's recursive form; Gautier, Janot and
        Vandanjon) with the instruments z: K = P z / (lambda + phi' P z), theta += K (y -
        phi' theta), P = (P - K phi' P) / lambda. Least squares on a regressor with noise in
        it (the measured velocity and its sign) is biased toward a smaller viscous
        coefficient; with z uncorrelated with the noise and correlated with phi the
        estimate is not. P is not symmetric: all four entries are kept."""
        p11, p12, p21, p22 = self.Piv
        lam = self.lam
        g1, g2 = p11 * z1 + p12 * z2, p21 * z1 + p22 * z2  # P z
        den = lam + phi1 * g1 + phi2 * g2
        k1, k2 = g1 / den, g2 / den
        h1, h2 = phi1 * p11 + phi2 * p21, phi1 * p12 + phi2 * p22  # phi' P
        th1, th2 = self.theta
        err = y - (th1 * phi1 + th2 * phi2)
        self.theta = (th1 + k1 * err, th2 + k2 * err)
        self.Piv = [(p11 - k1 * h1) / lam, (p12 - k1 * h2) / lam, (p21 - k2 * h1) / lam,
                    (p22 - k2 * h2) / lam]
        self.sandwich.add((z1, z2), (phi1, phi2), y)

    def update_with(self, valid: bool, phi1: float, phi2: float, y: float) -> None:
        """The RLS step on one regression sample (skipped unless ``valid``)."""
        if not valid:
            self.sandwich.skip()
            return
        p11, p12, p22 = self.P
        lam = self.lam
        g1, g2 = p11 * phi1 + p12 * phi2, p12 * phi1 + p22 * phi2  # P phi
        den = lam + phi1 * g1 + phi2 * g2
        k1, k2 = g1 / den, g2 / den
        th1, th2 = self.theta
        err = y - (th1 * phi1 + th2 * phi2)
        self.theta = (th1 + k1 * err, th2 + k2 * err)
        self.P = [(p11 - k1 * g1) / lam, (p12 - k1 * g2) / lam, (p22 - k2 * g2) / lam]
        self.sandwich.add((phi1, phi2), (phi1, phi2), y)


class RegressionGA(_Regression):
    """A GA that stays a GA, judged soundly: each generation (N samples) is judged at its end,
    every individual at once, by the rms residual of the friction regression over every
    regression sample recorded so far,

        J(theta) = sqrt(mean_k (y(k) - phi(k) . theta)^2),   F = exp(-J / delta1),

    computed from running sums (A = sum phi phi', b = sum phi y, c = sum y^2), so the cost does
    not grow with the record. Selection by tournaments of two (``rga_selection``), elitism
    (``rga_elitism``), mutation at ``rga_mutation_probability``; the paper's crossover, coding
    and box. The candidates are
    judged on the record, not applied: u is built from the best of the latest generation
    (u = 0 before the first), so the search does not disturb the arm."""

    def __init__(self, p, rng: np.random.Generator | None = None):
        super().__init__(p)
        self.ga = SimpleGA(p.population, p.generations, p.bits_mu, p.bits_sigma,
                           (p.mu_min, p.mu_max, p.sigma_min, p.sigma_max),
                           p.crossover_probability, p.rga_mutation_probability, p.rga_elitism,
                           rng if rng is not None else np.random.default_rng([p.seed, 2]),
                           selection=p.rga_selection)
        self.sums = np.zeros(6)  # A11, A12, A22, b1, b2, c
        self.count = 0

    def update(self, k, prev, u, now) -> None:
        valid, phi1, phi2, y = self.sample(prev, u, now)
        if valid:
            self.sums += (phi1 * phi1, phi1 * phi2, phi2 * phi2, phi1 * y, phi2 * y, y * y)
            self.count += 1

    def residual(self, mu_e: np.ndarray, sigma_e: np.ndarray) -> np.ndarray:
        """J of each (mu_e, sigma_e) over the record, in N (inf before any sample)."""
        if self.count == 0:
            return np.full(np.shape(mu_e), np.inf)
        a11, a12, a22, b1, b2, c = self.sums
        sq = (c - 2.0 * (mu_e * b1 + sigma_e * b2) + mu_e * mu_e * a11
              + 2.0 * mu_e * sigma_e * a12 + sigma_e * sigma_e * a22) / self.count
        return np.sqrt(np.maximum(sq, 0.0))

    def close_window(self, gen: int) -> Best:
        ga = self.ga
        fit = np.exp(-self.residual(ga.mu, ga.sigma) / self.p.delta1)
        best = ga.tell_generation(fit)
        self.theta = (best.mu, best.sigma)
        self.history.append(best)
        return best


class ExtendedRLS(_Regression):
    """``rls_extended``: recursive least squares over a richer friction model than eq 12,

        y = theta . phi,  phi = (|f_n| s, vbar, s exp(-(vbar/v_s)^2),
                                 |f_n| s sin(2 pi x/lam), |f_n| s cos(2 pi x/lam),
                                 vbar sin(2 pi x/lam), vbar cos(2 pi x/lam)),

    s = sgn(vbar), x the mean position x1 over the sample: Coulomb and viscous friction
    (theta_1 = mu, theta_2 = sigma), a Stribeck term of amplitude theta_3 in N (v_s =
    ``extended_stribeck_velocity``, the Gaussian form of Canudas de Wit et al. 1995) and the
    first harmonic of a variation of both coefficients with position (wavelength lam =
    ``extended_wavelength``). The same regression samples as rls (regression_v_min), the same
    forgetting factor and initial covariance. The applied u is the model at the compensation
    law's velocity v_c (core/compensation.py), its coefficients projected onto the box
    (:meth:`compensate`). The estimate per sample and per window is (theta_1,
    theta_2), clipped to the box; :meth:`describe_model` names all seven."""

    NAMES = ("mu", "sigma", "stribeck_N", "mu_sin", "mu_cos", "sigma_sin", "sigma_cos")

    def __init__(self, p):
        super().__init__(p)
        self.lam = float(p.rls_forgetting)
        self.v_s = float(p.extended_stribeck_velocity)
        self.k_x = 2.0 * np.pi / float(p.extended_wavelength)
        self.P = np.eye(7) * float(p.rls_p0)
        self.full = np.zeros(7)
        self.sandwich = Sandwich(7, self.lam)
        self.theta = (0.0, 0.0)

    def regressors(self, f_n: float, v: float, x: float) -> np.ndarray:
        """phi of the class docstring at velocity v (m/s), position x (m), normal force f_n."""
        s = 0.0 if v == 0.0 else (1.0 if v > 0.0 else -1.0)
        c = abs(f_n) * s
        sn, cs = np.sin(self.k_x * x), np.cos(self.k_x * x)
        return np.array([c, v, s * np.exp(-(v / self.v_s) ** 2), c * sn, c * cs, v * sn, v * cs])

    def update(self, k, prev, u, now) -> None:
        valid, phi1, phi2, y = self.sample(prev, u, now)
        xd = 0.5 * (self.law_x1d(prev.t) + self.law_x1d(now.t))
        if self.iv:  # instruments: the regressors of the reference (x1d, x1d_dot, |f_n^d|)
            ok, _, _, zbar = self.instrument(prev, now)
            if not (ok and phi2 * zbar > 0.0):
                self.sandwich.skip()
                return
            z = self.regressors(self.p.f_n_desired, zbar, xd)
        elif not valid:
            self.sandwich.skip()
            return
        x = 0.5 * (prev.obs[E] + now.obs[E]) + xd
        phi = self.regressors(now.f_n, phi2, x)
        if not self.iv:
            z = phi
        g = self.P @ z  # least squares (z = phi) or instrumental variables, as RLS.update_iv
        gain = g / (self.lam + phi @ g)
        self.full = self.full + gain * (y - phi @ self.full)
        self.P = (self.P - np.outer(gain, phi @ self.P if self.iv else g)) / self.lam
        self.theta = (float(self.full[0]), float(self.full[1]))
        self.sandwich.add(z, phi, y)

    def coefficients(self):
        return self.full

    def law_x1d(self, t: float) -> float:
        """x1d at t (eq 23), m: with the error e of the observation, the measured x1 = e + x1d."""
        return desired_motion(t, self.p.x1d_amplitude, self.p.x1d_omega)[0]

    def compensate(self, mu_e: float, sigma_e: float, now, t: float) -> float:
        """u of the whole model under the law at the measurement ``now``: the coefficients at
        the measured x1 (mu and sigma with their harmonics) clipped to the box Omega and the
        Stribeck amplitude to [0, mu_max |f_n|], so that a model not yet identified (the
        harmonics are not, before the arm has moved along x1) cannot push harder than the
        box allows."""
        law, th = self.law, self.full
        f_n, v = now.f_n, now.obs[X1DOT]
        x = now.obs[E] + self.law_x1d(t)
        sn, cs = np.sin(self.k_x * x), np.cos(self.k_x * x)
        mu_x, sigma_x = self.project(th[0] + th[3] * sn + th[4] * cs,
                                     th[1] + th[5] * sn + th[6] * cs)
        amplitude = min(max(float(th[2]), 0.0), self.box[1] * abs(f_n))
        vc = law.regressor(f_n, v, t)[1]
        s = 0.0 if vc == 0.0 else (1.0 if vc > 0.0 else -1.0)
        return law.apply(law.static(float(mu_x), float(sigma_x), f_n, v, t)
                         + amplitude * s * float(np.exp(-(vc / self.v_s) ** 2)))

    def describe_model(self) -> str:
        return ", ".join(f"{n} = {x:.4g}" for n, x in zip(self.NAMES, self.full))
