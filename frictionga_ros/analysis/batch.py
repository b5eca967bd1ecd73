"""Many learning runs at once, for sweeps (Table IV): the closed loop of runner.py compiled
over a batch of runs, one generation at a time.

The physics and the learner's arithmetic are the kernels the objects use (measurement,
observe, judge, compensation, computed_torque, saturate, integrate_sample), in the same order
with the same random numbers, so each run equals ``frictionga sim`` with its parameters bit
for bit (tested). Only the GA's breeding stays in Python (SimpleGA.tell_generation), once per
generation per run. Runs of the learning period (duration 0) with the paper's learner ``ga`` only.
"""
from __future__ import annotations

import time

import numpy as np

from . import summary as S
from ..core._jit import jit
from ..core.controller import computed_torque, gains_array, saturate
from ..core.friction import compensation, friction_array
from ..core.ga import SimpleGA
from ..core.learner import judge, observe
from ..core.model import robot_array
from ..core.plant import SafetyStop, initial_x1, integrate_sample, measurement, surface_acceleration
from ..core.task import desired_motion

# per-run state columns
X1, V, FT, FN, Q1, Q2, QD1, QD2, FNM, OV, OE, OED, OAD, OMT, STOPPED = range(15)


@jit
def _generation(st, k0, mu_e, sigma_e, xi, fps, robot, gains, lp, noise, relative, substeps,
                limit, max_fn, x1_true, fn_true, fit, sats):
    """Apply candidate j of each run at sample k0 + j (j < N), judging each at the next sample.

    st: (B, 15) state, the measurement and observation of sample k0 already in it.
    lp = [dt, g_v, g_e, |f_n^d|, delta1, delta2, held, amplitude, omega].
    """
    n_runs, n = mu_e.shape
    dt = lp[0]
    for b in range(n_runs):
        fp = fps[b]
        for j in range(n):
            k = k0 + j
            if st[b, STOPPED] != 0.0:
                fit[b, j] = 0.0
                continue
            t = k * dt
            prev = (st[b, OV], st[b, OE], st[b, OED], st[b, OAD], st[b, OMT])
            u = compensation(mu_e[b, j], sigma_e[b, j], st[b, FNM], prev[0])
            tau1, tau2 = computed_torque(st[b, Q1], st[b, Q2], st[b, QD1], st[b, QD2], t, u,
                                         robot, gains)
            tau1, tau2, sat = saturate(tau1, tau2, limit)
            sats[b] += sat
            x1, v, f_t, f_n = integrate_sample(st[b, X1], st[b, V], tau1, tau2, dt, substeps,
                                               robot, fp)
            st[b, X1], st[b, V], st[b, FT], st[b, FN] = x1, v, f_t, f_n
            x1_true[b, k + 1], fn_true[b, k + 1] = x1, f_n
            if not abs(f_n) <= max_fn:
                st[b, STOPPED] = k + 1.0
                fit[b, j] = 0.0
                continue
            q1, q2, qd1, qd2, f_nm = measurement(x1, v, f_n, xi[b, k + 1, 0], xi[b, k + 1, 1],
                                                 xi[b, k + 1, 2], noise, relative, robot)
            now = observe(q1, q2, qd1, qd2, (k + 1) * dt, lp[7], lp[8], robot)
            fit[b, j] = judge(prev, now, f_nm, dt, lp[1], lp[2], lp[3], lp[4], lp[5],
                              lp[6] != 0.0)
            st[b, Q1], st[b, Q2], st[b, QD1], st[b, QD2], st[b, FNM] = q1, q2, qd1, qd2, f_nm
            st[b, OV], st[b, OE], st[b, OED], st[b, OAD], st[b, OMT] = now


def run_batch(plist: list) -> list[dict]:
    """Summaries (summary.json schema) of the runs of ``plist``, in order."""
    t_start = time.perf_counter()
    p0 = plist[0]
    fixed = ("population", "generations", "dt", "substeps", "duration", "compensation", "learner")
    for p in plist:
        if p.duration != 0.0 or p.compensation != "learner" or p.learner != "ga":
            raise ValueError("the batch engine runs learning periods (duration 0, the paper's learner ga)")
        if any(getattr(p, f) != getattr(p0, f) for f in fixed):
            raise ValueError("a batch shares " + ", ".join(fixed))
        for f in ("l1", "l2", "m1", "m2", "gravity", "surface_x2", "g_v", "g_e", "h_error",
                  "noise_x1", "noise_x1dot", "noise_f_n", "noise_relative", "torque_limit",
                  "max_normal_force", "fitness_indexing", "delta1", "delta2", "f_n_desired",
                  "x1d_amplitude", "x1d_omega", "q2_initial"):
            if getattr(p, f) != getattr(p0, f):
                raise ValueError(f"runs of one batch must share '{f}'")
    n_runs, n, gens = len(plist), p0.population, p0.generations
    samples = n * gens
    robot, gains = robot_array(p0), gains_array(p0)
    lp = np.array([p0.dt, p0.g_v, p0.g_e, p0.f_n_desired, p0.delta1, p0.delta2,
                   float(p0.fitness_indexing == "held"), p0.x1d_amplitude, p0.x1d_omega])
    noise = np.array([p0.noise_x1, p0.noise_x1dot, p0.noise_f_n])
    fps = np.array([friction_array(p) for p in plist])
    gas = [SimpleGA.from_params(p, np.random.default_rng([p.seed, 2])) for p in plist]
    # the plant's noise stream, drawn as the Plant draws it: 3 numbers per measurement
    xi = np.array([np.random.default_rng([p.seed, 1]).uniform(-1.0, 1.0, (samples + 1, 3))
                   for p in plist])
    st = np.zeros((n_runs, 15))
    x1_true = np.zeros((n_runs, samples + 1))
    fn_true = np.zeros((n_runs, samples + 1))
    for b, p in enumerate(plist):
        x1 = initial_x1(p)
        _, f_t, f_n = surface_acceleration(x1, 0.0, 0.0, 0.0, robot, fps[b])
        st[b, X1], st[b, V], st[b, FT], st[b, FN] = x1, 0.0, f_t, f_n
        x1_true[b, 0], fn_true[b, 0] = x1, f_n
        q1, q2, qd1, qd2, f_nm = measurement(x1, 0.0, f_n, xi[b, 0, 0], xi[b, 0, 1], xi[b, 0, 2],
                                             noise, p.noise_relative, robot)
        st[b, Q1:FNM + 1] = q1, q2, qd1, qd2, f_nm
        st[b, OV:OMT + 1] = observe(q1, q2, qd1, qd2, 0.0, p.x1d_amplitude, p.x1d_omega, robot)
    sats = np.zeros(n_runs, dtype=np.int64)
    fit = np.zeros((n_runs, n))
    for g in range(gens):
        mu_e = np.array([ga.mu for ga in gas])
        sigma_e = np.array([ga.sigma for ga in gas])
        _generation(st, g * n, mu_e, sigma_e, xi, fps, robot, gains, lp, noise,
                    p0.noise_relative, p0.substeps, p0.torque_limit, p0.max_normal_force,
                    x1_true, fn_true, fit, sats)
        for b, ga in enumerate(gas):
            ga.tell_generation(fit[b])
    wall = (time.perf_counter() - t_start) / n_runs
    t = np.arange(samples + 1) * p0.dt
    x1d = np.array([desired_motion(ti, p0.x1d_amplitude, p0.x1d_omega)[0] for ti in t])
    out = []
    for b, p in enumerate(plist):
        if st[b, STOPPED]:
            raise SafetyStop(f"run with mu = {p.mu}, sigma = {p.sigma}, seed {p.seed}: normal "
                             f"force beyond max_normal_force at sample {int(st[b, STOPPED])}")
        out.append(S.summarize(p.as_dict(), [h.as_dict() for h in gas[b].history], x1_true[b],
                               x1d, fn_true[b], wall, samples))
    return out
