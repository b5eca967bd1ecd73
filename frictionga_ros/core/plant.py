"""The plant: the arm with its end effector on the rigid surface x2 = l, with friction.

On the surface the arm has one degree of freedom, so the plant integrates the sliding
coordinate x1 and its velocity v directly (the constraint x2 = l then holds exactly) and
recovers the joint state by inverse kinematics. Eqs 4-5 give, for a held joint torque tau,

    M_t x1ddot + H_t = T_t + f_t,      M_n x1ddot + H_n = T_n + f_n,

with f_t the friction of section 3.1, which depends on |f_n| and so on x1ddot itself:
:func:`surface_acceleration` solves the pair exactly. The torque is held constant over each
sample (zero-order hold) and the state is advanced by ``substeps`` RK4 steps; under a loop
delay (core/delay.py) each command is held from its arrival, and a sample in which one
arrives is integrated in parts (:func:`integrate_segments`).
"""
from __future__ import annotations

from dataclasses import dataclass
from math import ceil, isfinite, sqrt

import numpy as np

from ._jit import jit, record, record_array
from .commanded import Commanded, SafetyStop  # noqa: F401 - SafetyStop: the plant's error
from .delay import LoopDelay, Schedule, dt_ns
from .sensors import Sensors
from .friction import FRICTION, friction_record, lugre_force, lugre_zdot, sliding_parts
from .model import (
    ROBOT,
    cartesian_force,
    constrained_terms,
    robot_record,
    surface_joint_state,
)
from .params import ParameterError


@jit
def _slide(s, absv, x1, a_t, b_t, a_n, b_n, fp):
    """x1ddot and f_n while sliding in direction s: solve a_t x + b_t = f_t(|a_n x + b_n|)."""
    c, r = sliding_parts(absv, x1, fp)
    for p in (-1.0, 1.0):  # the sign of f_n; on this arm the reaction is along -x2
        den = a_t + s * c * p * a_n
        if den != 0.0:
            acc = -(b_t + s * (c * p * b_n + r)) / den
            f_n = a_n * acc + b_n
            if p * f_n >= 0.0:
                return acc, -s * (c * abs(f_n) + r), f_n
    acc = -b_t / a_t  # no consistent sign (cannot happen for c |M_n| < M_t): frictionless
    return acc, 0.0, a_n * acc + b_n


@jit
def contact(x1, v, tau1, tau2, robot, fp):
    """(x1ddot, f_t, f_n, stuck) on the surface at (x1, v) under joint torque (tau1, tau2).

    Sliding: eqs 4-5 with eqs 11-13. Inside the stick band |v| < stick_velocity (Karnopp),
    eq 10: the end effector sticks (``stuck``: x1ddot = 0, f_t cancels the applied force)
    while that force is at most f_max = f_max_ratio c |f_n|, and slides the way it is pushed
    otherwise. The caller sets v = 0 while it sticks (:func:`integrate_sample`).
    """
    q1, q2, qd1, qd2 = surface_joint_state(x1, v, robot)
    m_t, m_n, h_t, h_n, j11, j12, j21, j22 = constrained_terms(q1, q2, qd1, qd2, robot)
    t_t, t_n = cartesian_force(tau1, tau2, j11, j12, j21, j22)
    b_t, b_n = h_t - t_t, h_n - t_n  # so that M_t a + b_t = f_t and f_n = M_n a + b_n
    if abs(v) >= fp.stick_velocity:
        acc, f_t, f_n = _slide(1.0 if v > 0.0 else -1.0, abs(v), x1, m_t, b_t, m_n, b_n, fp)
        return acc, f_t, f_n, False
    c, r = sliding_parts(abs(v), x1, fp)
    if abs(b_t) <= fp.f_max_ratio * c * abs(b_n):
        return 0.0, b_t, b_n, True
    acc, f_t, f_n = _slide(1.0 if b_t < 0.0 else -1.0, abs(v), x1, m_t, b_t, m_n, b_n, fp)
    return acc, f_t, f_n, False


@jit
def surface_acceleration(x1, v, tau1, tau2, robot, fp):
    """(x1ddot, f_t, f_n) of :func:`contact`."""
    robot, fp = record(robot), record(fp)
    acc, f_t, f_n, _ = contact(x1, v, tau1, tau2, robot, fp)
    return acc, f_t, f_n


@jit
def integrate_sample(x1, v, tau1, tau2, dt, substeps, arm):
    """Advance (x1, v) over one sample of dt s with the torque held; returns (x1, v, f_t, f_n)
    at the end of the sample, the forces evaluated there with the same held torque.

    Stick (eq 10): at the start of a substep inside the stick band, an end effector that the
    applied force cannot break loose is at rest, v = 0 exactly, until that force exceeds
    f_max; a substep whose velocity changes sign ends at v = 0, so that every reversal is
    checked against static friction.
    """
    robot = fp = arm  # one record (PLANT) holds the robot's and the surface's fields
    h = dt / substeps
    for _ in range(substeps):
        if abs(v) < fp.stick_velocity and contact(x1, 0.0, tau1, tau2, robot, fp)[3]:
            v = 0.0
            continue
        a1 = surface_acceleration(x1, v, tau1, tau2, robot, fp)[0]
        a2 = surface_acceleration(x1 + 0.5 * h * v, v + 0.5 * h * a1, tau1, tau2, robot, fp)[0]
        v2 = v + 0.5 * h * a1
        v3 = v + 0.5 * h * a2
        a3 = surface_acceleration(x1 + 0.5 * h * v2, v3, tau1, tau2, robot, fp)[0]
        v4 = v + h * a3
        a4 = surface_acceleration(x1 + h * v3, v4, tau1, tau2, robot, fp)[0]
        x1 = x1 + h * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0
        v_new = v + h * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0
        v = 0.0 if v * v_new < 0.0 else v_new
    _, f_t, f_n = surface_acceleration(x1, v, tau1, tau2, robot, fp)
    return x1, v, f_t, f_n


@jit
def lugre_contact(x1, v, z, tau1, tau2, robot, fp):
    """(x1ddot, f_t, f_n) with LuGre friction: f_t = lugre_force(v, z) is known from the state,
    so eq 4 gives x1ddot and eq 5 f_n directly."""
    robot, fp = record(robot), record(fp)
    q1, q2, qd1, qd2 = surface_joint_state(x1, v, robot)
    m_t, m_n, h_t, h_n, j11, j12, j21, j22 = constrained_terms(q1, q2, qd1, qd2, robot)
    t_t, t_n = cartesian_force(tau1, tau2, j11, j12, j21, j22)
    f_t = lugre_force(v, z, fp)
    acc = (f_t - (h_t - t_t)) / m_t
    return acc, f_t, m_n * acc + h_n - t_n


@jit
def _lugre_rk4(x1, v, z, tau1, tau2, h, arm):
    """One RK4 step of h s of (x1, v, z) with LuGre friction, the torque held."""
    a1 = lugre_contact(x1, v, z, tau1, tau2, arm, arm)[0]
    k1 = lugre_zdot(v, z, arm)
    v2, z2 = v + 0.5 * h * a1, z + 0.5 * h * k1
    a2 = lugre_contact(x1 + 0.5 * h * v, v2, z2, tau1, tau2, arm, arm)[0]
    k2 = lugre_zdot(v2, z2, arm)
    v3, z3 = v + 0.5 * h * a2, z + 0.5 * h * k2
    a3 = lugre_contact(x1 + 0.5 * h * v2, v3, z3, tau1, tau2, arm, arm)[0]
    k3 = lugre_zdot(v3, z3, arm)
    v4, z4 = v + h * a3, z + h * k3
    a4 = lugre_contact(x1 + h * v3, v4, z4, tau1, tau2, arm, arm)[0]
    k4 = lugre_zdot(v4, z4, arm)
    return (x1 + h * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0,
            v + h * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0,
            z + h * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0)


@jit
def integrate_lugre(x1, v, z, tau1, tau2, dt, substeps, arm):
    """Advance (x1, v, z) over one sample with LuGre friction (RK4 on the three states, the
    torque held); returns (x1, v, z, f_t, f_n) at the end of the sample.

    The bristle state relaxes at the rate sigma0 |v| / g(v) (17,000 1/s at Fc = 1 N and
    0.17 m/s), beyond RK4's stability at 0.5 ms: each of the ``substeps`` is cut into as many
    equal steps as keep that rate (with twice the |v| at the start of the substep, g at its
    smallest) times the step below 1.5; at most 1,000."""
    arm = record(arm)
    hs = dt / substeps
    g_min = min(arm.lugre_fc, arm.lugre_fs)
    for _ in range(substeps):
        cut = max(1, min(1000, int(ceil(hs * arm.lugre_sigma0 * 2.0 * abs(v) / (1.5 * g_min)))))
        h = hs / cut
        for _ in range(cut):
            x1, v, z = _lugre_rk4(x1, v, z, tau1, tau2, h, arm)
    _, f_t, f_n = lugre_contact(x1, v, z, tau1, tau2, arm, arm)
    return x1, v, z, f_t, f_n


@jit
def integrate_segments(x1, v, z, seg, n, dt, step, substeps, lugre, arm):
    """Advance (x1, v, z) over one sample made of n parts (``seg`` rows: duration ns, tau1,
    tau2; core/delay.py), each integrated with its own held torque: (x1, v, z, f_t, f_n,
    tau1, tau2) at the end of the sample, the forces with the last part's torque, (tau1,
    tau2) the torque's mean over the sample. A part of the whole sample (step ns) is
    :func:`integrate_sample` (or :func:`integrate_lugre`) with dt and ``substeps`` exactly; a
    shorter one gets ceil(substeps * its share) RK4 steps of equal length."""
    arm = record(arm)
    f_t = f_n = 0.0
    m1 = m2 = 0.0
    for i in range(n):
        dur, tau1, tau2 = seg[i, 0], seg[i, 1], seg[i, 2]
        if dur == step:
            h, m = dt, substeps
        else:
            h = dt * (dur / step)
            m = max(1, int(ceil(substeps * dur / step)))
        if lugre:
            x1, v, z, f_t, f_n = integrate_lugre(x1, v, z, tau1, tau2, h, m, arm)
        else:
            x1, v, f_t, f_n = integrate_sample(x1, v, tau1, tau2, h, m, arm)
        m1 += tau1 * dur
        m2 += tau2 * dur
    if n == 1:
        return x1, v, z, f_t, f_n, seg[0, 1], seg[0, 2]
    return x1, v, z, f_t, f_n, m1 / step, m2 / step


NOISE = [("noise_x1", np.float64), ("noise_x1dot", np.float64), ("noise_f_n", np.float64),
         ("noise_relative", np.bool_)]
# the plant's record: the robot, its surface and its sensors, one kernel argument (a record
# crosses from Python at a cost, so the plant passes one, not three: _jit.record_array)
PLANT = np.dtype(ROBOT.descr + FRICTION.descr + NOISE)


def plant_record(p):
    """The robot, friction and sensor noise of a Params as the record the kernels take."""
    r = np.zeros(1, dtype=PLANT).view(np.recarray)[0]
    for src in (robot_record(p), friction_record(p)):
        for name in src.dtype.names:
            r[name] = src[name]
    r["noise_x1"], r["noise_x1dot"], r["noise_f_n"] = p.noise_x1, p.noise_x1dot, p.noise_f_n
    r["noise_relative"] = p.noise_relative
    return r


@jit
def measurement(x1, v, f_n, xi0, xi1, xi2, arm):
    """What the sensors report of the true (x1, v, f_n): joint state (q1, q2, qd1, qd2) and
    f_n, each of x1, x1dot, f_n with its amplitude (arm.noise_x1, ...) times xi, xi uniform
    on [-1, 1] (case 2), relative to the value when arm.noise_relative (``arm``: PLANT)."""
    arm = record(arm)
    s0, s1, s2 = (abs(x1), abs(v), abs(f_n)) if arm.noise_relative else (1.0, 1.0, 1.0)
    x1m = x1 + arm.noise_x1 * s0 * xi0
    vm = v + arm.noise_x1dot * s1 * xi1
    q1, q2, qd1, qd2 = surface_joint_state(x1m, vm, arm)
    return q1, q2, qd1, qd2, f_n + arm.noise_f_n * s2 * xi2


@jit
def advance(x1, v, tau1, tau2, dt, substeps, xi0, xi1, xi2, arm):
    """:func:`integrate_sample`, then the :func:`measurement` of the new state with noise
    (xi0, xi1, xi2), in one call: (x1, v, f_t, f_n, q1, q2, qd1, qd2, f_n measured)."""
    arm = record(arm)
    x1, v, f_t, f_n = integrate_sample(x1, v, tau1, tau2, dt, substeps, arm)
    q1, q2, qd1, qd2, f_nm = measurement(x1, v, f_n, xi0, xi1, xi2, arm)
    return x1, v, f_t, f_n, q1, q2, qd1, qd2, f_nm


def warm_up(p) -> None:
    """Compile (or load from numba's cache) the plant's kernels, changing no state: a node
    calls this before the lock-step, so that no sample waits for the compiler."""
    arm = plant_record(p)
    x1 = initial_x1(p)
    advance(x1, 0.0, 0.0, 0.0, float(p.dt), 1, 0.0, 0.0, 0.0, arm)
    measurement(x1, 0.0, -1.0, 0.0, 0.0, 0.0, arm)
    surface_acceleration(x1, 0.0, 0.0, 0.0, arm, arm)
    if p.friction_model == "lugre":
        integrate_lugre(x1, 0.0, 0.0, 0.0, 0.0, float(p.dt), 1, arm)
    if not LoopDelay(p).zero or getattr(p, "free_running", False):
        seg = np.array([[dt_ns(p.dt), 0.0, 0.0]])
        integrate_segments(x1, 0.0, 0.0, seg, 1, float(p.dt), dt_ns(p.dt), 1,
                           p.friction_model == "lugre", arm)
        Schedule(p.dt, 0).segments(0)


def initial_x1(p) -> float:
    """x1 at rest on the surface with elbow angle q2_initial (Table III: -0.346 m), in m."""
    r2 = p.l1 ** 2 + p.l2 ** 2 + 2.0 * p.l1 * p.l2 * np.cos(p.q2_initial)
    if r2 < p.surface_x2 ** 2:
        raise ParameterError(f"parameter 'q2_initial' = {p.q2_initial} cannot reach the surface "
                             f"x2 = {p.surface_x2}")
    return -sqrt(r2 - p.surface_x2 ** 2)


@dataclass(frozen=True)
class Measurement:
    """What the sensors report at sample k: joint state and normal force, possibly noisy."""
    k: int
    t: float  # s
    q1: float  # rad
    q2: float
    qd1: float  # rad/s
    qd2: float
    f_n: float  # N, x2 component of the reaction on the end effector (about -10 N)
    tau1: float = 0.0  # N m, the joint torque held over the previous sample (its mean)
    tau2: float = 0.0


class NoiseStream:
    """The run's measurement noise: row k of uniform(-1, 1, (S, 3)) from the generator
    [seed, 1], drawn in blocks (the same stream as one draw a sample); every plant reads it."""

    BLOCK = 1024  # samples of noise drawn at once

    def __init__(self, seed: int):
        self.rng = np.random.default_rng([seed, 1])
        self._xi, self._base = [], 0

    def __call__(self, k: int) -> list[float]:
        while k >= self._base + len(self._xi):
            self._base += len(self._xi)
            self._xi = self.rng.uniform(-1.0, 1.0, (self.BLOCK, 3)).tolist()
        return self._xi[k - self._base]


class Plant(Commanded):
    """The simulated arm on the surface, stepped one sample at a time (see module docstring)."""

    def __init__(self, p, free: bool = False):
        self.p = p
        self.arm = record_array(plant_record(p))
        self.robot = self.arm  # the model kernels read the robot's fields of it
        self.dt, self.substeps = float(p.dt), int(p.substeps)
        self._noise = NoiseStream(p.seed)
        self._seen = None  # the measurement of sample k, once made
        self.k = 0
        self.x1, self.v = initial_x1(p), 0.0
        self.lugre = p.friction_model == "lugre"
        self.z = 0.0  # LuGre's bristle deflection in m (at rest, relaxed)
        if self.lugre:
            _, self.f_t, self.f_n = lugre_contact(self.x1, self.v, self.z, 0.0, 0.0, self.arm,
                                                  self.arm)
        else:
            _, self.f_t, self.f_n = surface_acceleration(self.x1, self.v, 0.0, 0.0, self.arm,
                                                         self.arm)
        self.init_commands(p, free)
        self.sensors = Sensors.of(p)

    def true_joint_state(self) -> tuple[float, float, float, float]:
        """The joint state of the true (x1, v), without noise: (q1, q2, qd1, qd2)."""
        return surface_joint_state(self.x1, self.v, self.robot)

    def measure(self) -> Measurement:
        """The sensors at sample k: x1, x1dot and f_n with uniform zero-mean noise (case 2),
        three numbers of the run's noise stream per sample."""
        if self._seen is None:
            xi = self._noise(self.k)
            self._seen = measurement(self.x1, self.v, self.f_n, xi[0], xi[1], xi[2], self.arm)
            if self.sensors is not None:
                self._seen = self.sensors.sense(self._seen, self.true_joint_state(), self.t)
        q1, q2, qd1, qd2, f_n = self._seen
        return Measurement(self.k, self.t, q1, q2, qd1, qd2, f_n, *self.tau)

    def advance(self) -> None:
        """Advance over sample k to k+1 with the torques held over it (:meth:`parts`) and
        measure. The plant is the last safety layer: a state beyond its bounds (|f_n| >
        max_normal_force, |v| > max_speed, x1 out of reach) or a failed integration is a
        SafetyStop, never another exception; nothing of the step is applied then."""
        p = self.p
        if self.sensors is not None and self._seen is None:
            self.measure()  # the sensors see every sample, sample 0 too
        xi = self._noise(self.k + 1)
        z = self.z
        held = self.held() if self.schedule is None and not self.lugre else None
        seg = self.parts() if held is None else None
        try:
            if held is not None:  # the paper's loop: one torque over the sample, one call
                state = advance(self.x1, self.v, held[0], held[1], self.dt, self.substeps,
                                xi[0], xi[1], xi[2], self.arm)
                mean = held
            else:
                x1, v, z, f_t, f_n, m1, m2 = integrate_segments(
                    self.x1, self.v, self.z, seg, len(seg), self.dt, self.step_ns,
                    self.substeps, self.lugre, self.arm)
                state = (x1, v, f_t, f_n) + measurement(x1, v, f_n, xi[0], xi[1], xi[2],
                                                        self.arm)
                mean = (m1, m2)
        except ArithmeticError as exc:
            raise SafetyStop(f"the integration failed at sample {self.k} ({exc}): stopped") \
                from None
        x1, v, f_t, f_n = state[:4]
        if not (isfinite(x1) and isfinite(v) and isfinite(z)):
            raise SafetyStop(f"the integration failed at sample {self.k} (non-finite state): "
                             f"stopped")
        if not abs(f_n) <= p.max_normal_force:
            raise SafetyStop(f"normal force |f_n| = {abs(f_n):.1f} N exceeds "
                             f"max_normal_force = {p.max_normal_force} N at sample {self.k + 1} "
                             f"(t = {(self.k + 1) * self.dt:.3f} s)")
        if not (abs(v) <= p.max_speed and abs(x1) < p.l1 + p.l2):
            raise SafetyStop(f"end effector at x1 = {x1:.4g} m, v = {v:.4g} m/s beyond max_speed "
                             f"= {p.max_speed} m/s or the reach l1 + l2 at sample {self.k + 1}")
        self.tau = (float(mean[0]), float(mean[1]))
        self.x1, self.v, self.f_t, self.f_n, self.z = x1, v, f_t, f_n, z
        self._seen = tuple(state[4:])
        self.k += 1
        if self.sensors is not None:
            self._seen = self.sensors.sense(self._seen, self.true_joint_state(), self.t)
