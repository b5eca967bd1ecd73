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

from ..core._jit import jit
from ..core.compensation import CompensationLaw
from ..core.controller import Controller, computed_torque, control_record, saturate
from ..core.sensors import Sensors
from ..core.delay import LoopDelay, dt_ns, schedule_put, schedule_segments
from ..core.friction import compensation
from ..core.ga import SimpleGA
from ..core.learner import X1DOT, judge, observe
from ..core.model import robot_record, surface_joint_state
from ..core.plant import (
    PLANT,
    SafetyStop,
    initial_x1,
    integrate_sample,
    integrate_segments,
    measurement,
    plant_record,
    surface_acceleration,
)
from ..core.truth import desired_path, sample_times, task_path
from . import summary

# the state of each run between samples: the plant's, the last measurement and its observation
STATE = np.dtype([(f, np.float64) for f in (
    "x1", "v", "f_t", "f_n", "q1", "q2", "qd1", "qd2", "f_n_measured",
    "obs_v", "obs_e", "obs_edot", "obs_a_d", "obs_m_t", "stopped")])
# what the learner's arithmetic needs, shared by the runs of a batch
LEARN = np.dtype([("dt", np.float64), ("g_v", np.float64), ("g_e", np.float64),
                  ("f_nd", np.float64), ("delta1", np.float64), ("delta2", np.float64),
                  ("errors_at_k", np.bool_), ("amplitude", np.float64), ("omega", np.float64)])


@jit
def _generation(st, k0, mu_e, sigma_e, xi, arms, ctrl, lp, substeps,
                limit, bounds, q_true, fn_true, ft_true, u_applied, fit, sats, sched):
    """Apply candidate j of each run at sample k0 + j (j < N), judging each at the next sample.

    st: (B,) records of STATE, the measurement and observation of sample k0 already in them;
    arms: (B,) PLANT records (each run's friction); ctrl: the CONTROL record; lp: LEARN;
    bounds: the plant's safety limits (max_torque, max_normal_force, max_speed, l1 + l2): a
    run that crosses one stops there, as the Plant's safety stop does. q_true (B, S+1, 4):
    the true joint state of each sample, as Plant.true_joint_state gives it; u_applied (B,
    S+1): the u of each sample. ``sched``: the loop delay (core/delay.py), None without;
    else (delays (B, S) ns, rings (B, rows, 5), held (B, 3), seg, done, dt in ns).
    """
    n_runs, n = mu_e.shape
    dt = lp.dt
    for b in range(n_runs):
        arm = arms[b]
        r = st[b]
        for j in range(n):
            k = k0 + j
            if r.stopped != 0.0:
                fit[b, j] = 0.0
                continue
            t = k * dt
            prev = (r.obs_v, r.obs_e, r.obs_edot, r.obs_a_d, r.obs_m_t)
            u = compensation(mu_e[b, j], sigma_e[b, j], r.f_n_measured, prev[X1DOT])
            u_applied[b, k] = u
            tau1, tau2 = computed_torque(r.q1, r.q2, r.qd1, r.qd2, t, u, ctrl)
            tau1, tau2, sat = saturate(tau1, tau2, limit)
            sats[b] += sat
            if max(abs(tau1), abs(tau2)) > bounds[0]:
                r.stopped = k + 1.0
                fit[b, j] = 0.0
                continue
            if sched is None:
                x1, v, f_t, f_n = integrate_sample(r.x1, r.v, tau1, tau2, dt, substeps, arm)
            else:
                delays, rings, held, seg, done, step = sched
                if delays[b, k] >= 0:
                    schedule_put(rings[b], k, float(k * step + delays[b, k]), tau1, tau2)
                parts = schedule_segments(rings[b], held[b], k, step, seg, done)[0]
                x1, v, _, f_t, f_n, _, _ = integrate_segments(r.x1, r.v, 0.0, seg, parts, dt,
                                                              step, substeps, False, arm)
            if not (abs(f_n) <= bounds[1] and abs(v) <= bounds[2] and abs(x1) < bounds[3]):
                r.stopped = k + 1.0
                fit[b, j] = 0.0
                continue
            r.x1, r.v, r.f_t, r.f_n = x1, v, f_t, f_n
            q_true[b, k + 1, 0], q_true[b, k + 1, 1], q_true[b, k + 1, 2], q_true[b, k + 1, 3] = \
                surface_joint_state(x1, v, arm)
            fn_true[b, k + 1], ft_true[b, k + 1] = f_n, f_t
            q1, q2, qd1, qd2, f_nm = measurement(x1, v, f_n, xi[b, k + 1, 0], xi[b, k + 1, 1],
                                                 xi[b, k + 1, 2], arm)
            now = observe(q1, q2, qd1, qd2, (k + 1) * dt, lp.amplitude, lp.omega, arm)
            fit[b, j] = judge(prev, now, f_nm, dt, lp.g_v, lp.g_e, lp.f_nd, lp.delta1, lp.delta2,
                              lp.errors_at_k)
            r.q1, r.q2, r.qd1, r.qd2, r.f_n_measured = q1, q2, qd1, qd2, f_nm
            r.obs_v, r.obs_e, r.obs_edot, r.obs_a_d, r.obs_m_t = now


#: what the runs of one batch share (the shape of its arrays, the controller, the sensors);
#: everything else (friction, the GA's settings, seeds) may differ from run to run
SHARED = ("population", "generations", "dt", "substeps", "duration", "compensation", "learner",
          "l1", "l2", "m1", "m2", "gravity", "surface_x2", "g_v", "g_e", "h_error",
          "noise_x1", "noise_x1dot", "noise_f_n", "noise_relative", "torque_limit",
          "max_normal_force", "max_torque", "max_speed", "fitness_indexing", "delta1", "delta2",
          "f_n_desired", "x1d_amplitude", "x1d_omega", "q2_initial")


def batchable(p) -> bool:
    """Whether the batch engine runs ``p``: a learning period (duration 0) of the paper's GA
    on the native plant, without LuGre friction (whose bristle state the batch has not), under
    the paper's compensation law without safeguards, the controller without its predictor
    (any loop delay) and no sensor model beside case 2's noise (core/sensors.py)."""
    return (p.duration == 0.0 and p.compensation == "learner" and p.learner == "ga"
            and p.engine == "native" and p.friction_model != "lugre"
            and CompensationLaw(p).plain and Controller(p).predictor is None
            and Sensors.of(p) is None)


def batch_key(p) -> tuple:
    """Runs with equal keys may share one batch."""
    return tuple(getattr(p, f) for f in SHARED)


def run_batch(plist: list, stops: str = "raise", traces: list | None = None) -> list[dict]:
    """Summaries (summary.json schema) of the runs of ``plist``, in order; with ``traces``
    (a list), each run's true t, x1, v, x1d, f_n, f_t (arrays over samples 0..S) appended.

    ``stops``: a run that crosses a safety limit raises SafetyStop ("raise"), or ("record")
    gets a summary with ``stopped`` (the sample) and its reason, the rest of the batch
    going on."""
    t_start = time.perf_counter()
    _check_batch(plist)
    p0 = plist[0]
    n, gens = p0.population, p0.generations
    ctrl = control_record(p0)
    bounds = np.array([p0.max_torque, p0.max_normal_force, p0.max_speed, p0.l1 + p0.l2])
    lp = np.array([(p0.dt, p0.g_v, p0.g_e, p0.f_n_desired, p0.delta1, p0.delta2,
                    p0.fitness_indexing == "held", p0.x1d_amplitude, p0.x1d_omega)],
                  dtype=LEARN)[0]
    arms = np.array([plant_record(p) for p in plist], dtype=PLANT)
    gas = [SimpleGA.from_params(p, np.random.default_rng([p.seed, 2])) for p in plist]
    # the plant's noise stream, drawn as the Plant draws it: 3 numbers per measurement
    xi = np.array([np.random.default_rng([p.seed, 1]).uniform(-1.0, 1.0, (n * gens + 1, 3))
                   for p in plist])
    st, paths = _initial_states(plist, arms, xi, n * gens)
    sats = np.zeros(len(plist), dtype=np.int64)
    fit = np.zeros((len(plist), n))
    sched, delays = _schedules(plist, n * gens)
    for g in range(gens):
        mu_e = np.array([ga.mu for ga in gas])
        sigma_e = np.array([ga.sigma for ga in gas])
        _generation(st, g * n, mu_e, sigma_e, xi, arms, ctrl, lp, p0.substeps, p0.torque_limit,
                    bounds, paths["q"], paths["f_n"], paths["f_t"], paths["u"], fit, sats, sched)
        for b, ga in enumerate(gas):
            ga.tell_generation(fit[b])
    wall = (time.perf_counter() - t_start) / len(plist)
    paths["delay"] = np.where(delays >= 0, delays * 1e-9, np.nan)
    return _summaries(plist, st, gas, paths, wall, stops, traces)


def _schedules(plist: list, samples: int) -> tuple:
    """The batch's loop delay: (the kernel's ``sched``, or None when no run has a delay; each
    run's delays of commands 0..samples-1 in ns, -1: never arrives)."""
    loops = [LoopDelay(p) for p in plist]
    delays = np.array([d.all(samples) for d in loops], dtype=np.int64)
    if all(d.zero for d in loops):
        return None, delays
    step = dt_ns(plist[0].dt)
    rows = max(d.longest for d in loops) // step + 3
    return (delays, np.full((len(plist), rows, 5), -1.0),
            np.tile(np.array([-1.0, 0.0, 0.0]), (len(plist), 1)), np.zeros((rows + 1, 3)),
            np.zeros((rows, 3), dtype=np.int64), step), delays


def _check_batch(plist: list) -> None:
    """ValueError unless every run is batchable and shares SHARED with the first."""
    p0 = plist[0]
    for p in plist:
        if not batchable(p):
            raise ValueError("the batch engine runs learning periods (duration 0) of the paper's "
                             "learner ga on the native plant")
        for f in SHARED:
            if getattr(p, f) != getattr(p0, f):
                raise ValueError(f"runs of one batch must share '{f}'")


def _initial_states(plist: list, arms, xi, samples: int) -> tuple[np.ndarray, dict]:
    """Each run's state at sample 0 (STATE) and its true paths over samples 0..S, filled at
    sample 0: joint state ``q``, ``f_n``, ``f_t``, and the compensation ``u`` (nan)."""
    n_runs = len(plist)
    st = np.zeros(n_runs, dtype=STATE)
    paths = {"q": np.zeros((n_runs, samples + 1, 4)), "f_n": np.zeros((n_runs, samples + 1)),
             "f_t": np.zeros((n_runs, samples + 1)),
             "u": np.full((n_runs, samples + 1), np.nan)}
    for b, p in enumerate(plist):
        x1 = initial_x1(p)
        _, f_t, f_n = surface_acceleration(x1, 0.0, 0.0, 0.0, arms[b], arms[b])
        paths["q"][b, 0] = surface_joint_state(x1, 0.0, arms[b])
        paths["f_n"][b, 0], paths["f_t"][b, 0] = f_n, f_t
        q1, q2, qd1, qd2, f_nm = measurement(x1, 0.0, f_n, xi[b, 0, 0], xi[b, 0, 1], xi[b, 0, 2],
                                             arms[b])
        obs = observe(q1, q2, qd1, qd2, 0.0, p.x1d_amplitude, p.x1d_omega, arms[b])
        st[b] = (x1, 0.0, f_t, f_n, q1, q2, qd1, qd2, f_nm) + tuple(obs) + (0.0,)
    return st, paths


def _summaries(plist: list, st, gas, paths: dict, wall: float, stops: str,
               traces: list | None) -> list[dict]:
    """The summary of each run of the batch (see run_batch)."""
    p0 = plist[0]
    samples = p0.population * p0.generations
    t = sample_times(samples, p0.dt)
    x1d, x1d_dot = desired_path(t, p0.x1d_amplitude, p0.x1d_omega)[:2]
    out = []
    for b, p in enumerate(plist):
        if st[b]["stopped"]:
            why = (f"run with mu = {p.mu}, sigma = {p.sigma}, seed {p.seed}: a safety limit "
                   f"crossed at sample {int(st[b]['stopped'])} (torque, normal force, speed or "
                   f"reach)")
            if stops == "raise":
                raise SafetyStop(why)
            out.append(summary.stopped(p.as_dict(), int(st[b]["stopped"]), why, wall))
            if traces is not None:
                traces.append(None)
            continue
        x1, v = task_path(paths["q"][b], robot_record(p))
        if traces is not None:
            traces.append({"t": t, "x1": x1, "v": v, "x1d": x1d, "f_n": paths["f_n"][b],
                           "f_t": paths["f_t"][b]})
        out.append(summary.summarize(p.as_dict(), [h.as_dict() for h in gas[b].history], x1,
                                     x1d, paths["f_n"][b], wall, samples, v=v,
                                     f_t=paths["f_t"][b], x1d_dot=x1d_dot, u=paths["u"][b],
                                     delays=paths["delay"][b]))
    return out
