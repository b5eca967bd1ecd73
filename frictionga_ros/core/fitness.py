"""The fitness of one candidate (mu_e, sigma_e): eqs 16-19.

The candidate applied over sample k is judged from the measurements at the start of sample
k+1. Two readings of eq 17's time indexes (docs/paper.md):

- ``paper``: E_t(k) = |M_t(k) ((v(k+1) - v(k))/dt - x1d_ddot(k+1) + g_v edot(k+1) + g_e e(k+1))|
  as printed (with its typos mended: g_e on e, x1d_ddot for x_ddot);
- ``held``: the errors at k, those the held torque of sample k was computed from, so that
  E_t(k) = |u(k) + f_t(k)| up to the finite difference (eq 14);
- ``residual`` (``ga_delayed`` only): E_t(k) = |u(k) - y|, y = -f_t the friction over the
  sample the candidate's torque acted on, reconstructed by eq 14 from the torque the plant
  reports it held (regression.friction_sample): what ``held`` means, without assuming that
  the torque was eqs 6-7 at the measured state (under a predictor it is not).

E_n = | |f_n(k+1)| - |f_n^d| | from the measured normal force (eq 18), and
F = 0.5 exp(-E_t/delta1) (1 + exp(-E_n/delta2)) (eq 19).
"""
from __future__ import annotations

from math import exp

from ._jit import jit


@jit
def fitness(m_t, v_prev, v, err, derr, a_d, f_n, dt, g_v, g_e, f_nd, delta1, delta2):
    """(F, E_t, E_n) of eqs 17-19.

    m_t: M_t at sample k (kg); v_prev, v: measured x1dot at k and k+1 (m/s); err, derr, a_d:
    the position error (m), its rate (m/s) and x1d_ddot (m/s^2) at the indexing's sample;
    f_n: the measured normal force at k+1 (N); f_nd: |f_n^d| (N).
    """
    e_t = abs(m_t * ((v - v_prev) / dt - a_d + g_v * derr + g_e * err))
    e_n = abs(abs(f_n) - f_nd)
    return score(e_t, e_n, delta1, delta2), e_t, e_n


@jit
def score(e_t, e_n, delta1, delta2):
    """F = 0.5 exp(-E_t/delta1) (1 + exp(-E_n/delta2)) (eq 19), E_t and E_n in N."""
    return 0.5 * exp(-e_t / delta1) * (1.0 + exp(-e_n / delta2))
