"""``adaptive``: a certainty-equivalence adaptive friction compensator, the textbook anchor.

With u = phi . theta_e the closed loop of eqs 4 and 6 is

    M_t (e_ddot + g_v e_dot + g_e e) = u + f_t = phi . (theta_e - theta),
    phi = (|f_n| sgn(x1dot), x1dot),  theta = (mu, sigma),  e = x1 - x1d,

(phi is the compensation law's regressor, core/compensation.py: under another law than the
paper's, phi . theta_e is the u applied and the friction is phi . theta only while v_c = v)

a stable second-order error filter driven by the parameter error. With the filtered tracking
error s = e_dot + lambda e and 0 < lambda < g_v the map from the drive to s is strictly
positive real, so the gradient (Lyapunov) law

    theta_e_dot = -Gamma phi s                                    (Slotine & Li 1991, ch. 8)

with projection onto the box Omega makes V = e'Pe/2 + (theta_e - theta)' Gamma^-1 (.)/2
non-increasing (the positive M_t is absorbed in Gamma). It is integrated once per sample
(Euler, dt) from the measurement at k, before u(k) is built. theta_e converges to theta
only under persistent excitation, which the sinusoidal x1d gives; under noise it wanders
inside the box.
"""
from __future__ import annotations

from .learner import EDOT, X1DOT, E, EstimatingLearner


class Adaptive(EstimatingLearner):
    """theta_e_dot = -Gamma phi s with projection, see the module docstring."""

    def __init__(self, p):
        super().__init__(p)
        self.lam = float(p.adaptive_lambda)
        self.gamma = (float(p.adaptive_gamma_mu), float(p.adaptive_gamma_sigma))

    def update(self, k, prev, u, now) -> None:
        v, e, edot = now.obs[X1DOT], now.obs[E], now.obs[EDOT]
        f_n = now.f_n
        s = edot + self.lam * e
        phi1, phi2 = self.law.regressor(f_n, v, now.t)
        mu_e, sigma_e = self.theta
        self.theta = self.project(mu_e - self.dt * self.gamma[0] * phi1 * s,
                                  sigma_e - self.dt * self.gamma[1] * phi2 * s)
