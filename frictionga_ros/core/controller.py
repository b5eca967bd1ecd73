"""The inner loop: the modified computed-torque law of eqs 6-7 with the compensation input u,
and its Smith predictor for a loop delay (``predictor``: smith).

With a loop delay tau (core/delay.py) the torque computed from the measurement at t_k acts
from t_k + tau on, when the arm has moved on. The predictor (O. J. M. Smith 1957, in the
state-predictor form that suits the double integrator the linearised loop is) computes the
torque for the state expected at t_k + tau instead: from the measured (x1, x1dot) it
integrates the controller's own model of the arm on the surface (eq 4: M_t, T_t and its
(1 + h_error) H_t, the friction taken as cancelled by u) under each command in flight, over
the time it will act, assuming each acts from its own t_i + tau on (:func:`predict`). The
torque is then eqs 6-7 at the predicted state and at t_k + tau. Model error, noise and
friction not cancelled make the prediction err; the measured state corrects it one delay
later.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import isfinite

import numpy as np

from ._jit import jit, record, record_array
from .commanded import SafetyStop
from .delay import assumed_delay, dt_ns
from .friction import compensation
from .model import (
    ROBOT,
    cartesian_force,
    constrained_terms,
    joint_torque,
    robot_record,
    surface_joint_state,
    task_state,
)
from .task import desired_motion, desired_reaction


@jit
def computed_torque(q1, q2, qd1, qd2, t, u, ctrl):
    """Joint torque (tau1, tau2) in N m from the measured joint state at time t and u in N.

    T_t = M_t (x1d_ddot - g_v edot - g_e e) + H_t + u                      (eq 6)
    T_n = M_n (x1d_ddot - g_v edot - g_e e) + H_n - f_n^d                  (eq 7)
    tau = J^T T                                                             (eq 2)

    ``ctrl`` is the controller's record (:data:`CONTROL`): the robot's fields and g_v, g_e,
    f_nd (f_n^d, N), h_error, amplitude and omega of x1d; the controller's model of H is off
    by the factor (1 + h_error) (case 4).
    """
    robot = gains = ctrl
    g_v, g_e, f_nd, h_error = gains.g_v, gains.g_e, gains.f_nd, gains.h_error
    amplitude, omega = gains.amplitude, gains.omega
    x1, _, v, _ = task_state(q1, q2, qd1, qd2, robot)
    x1d, vd, ad = desired_motion(t, amplitude, omega)
    m_t, m_n, h_t, h_n, j11, j12, j21, j22 = constrained_terms(q1, q2, qd1, qd2, robot)
    command = ad - g_v * (v - vd) - g_e * (x1 - x1d)
    t_t = m_t * command + (1.0 + h_error) * h_t + u
    t_n = m_n * command + (1.0 + h_error) * h_n - f_nd
    return joint_torque(t_t, t_n, j11, j12, j21, j22)


@jit
def saturate(tau1, tau2, limit):
    """(tau1, tau2, saturated): each torque clipped to [-limit, limit] N m (non-finite: 0)."""
    if abs(tau1) <= limit and abs(tau2) <= limit:
        return tau1, tau2, False
    t1 = min(limit, max(-limit, tau1)) if tau1 == tau1 else 0.0
    t2 = min(limit, max(-limit, tau2)) if tau2 == tau2 else 0.0
    return t1, t2, True


@jit
def torque_command(q1, q2, qd1, qd2, t, u, ctrl, limit):
    """(tau1, tau2, saturated): :func:`computed_torque` then :func:`saturate`, in one call."""
    ctrl = record(ctrl)
    tau1, tau2 = computed_torque(q1, q2, qd1, qd2, t, u, ctrl)
    return saturate(tau1, tau2, limit)


@jit
def model_acceleration(x1, v, tau1, tau2, u, ctrl):
    """x1ddot in m/s^2 of the controller's model of the arm on the surface at (x1, v) under
    the joint torque (tau1, tau2), with friction -u (the compensation u cancelling it): eq 4
    with M_t, T_t and its (1 + h_error) H_t."""
    q1, q2, qd1, qd2 = surface_joint_state(x1, v, ctrl)
    m_t, _, h_t, _, j11, j12, j21, j22 = constrained_terms(q1, q2, qd1, qd2, ctrl)
    t_t = cartesian_force(tau1, tau2, j11, j12, j21, j22)[0]
    return (t_t - (1.0 + ctrl.h_error) * h_t - u) / m_t


@jit
def predict(x1, v, k, step, delay, ks, flight, ctrl):
    """(x1, v) expected at t_k + delay (ns) from (x1, v) measured at t_k: each command i in
    flight (``ks``: their samples, -1 free; ``flight`` rows: tau1, tau2, u) acts from
    t_i + delay until the next command's t + delay, integrated with :func:`model_acceleration`
    by one RK4 step per part; before the first command the arm is held by none (no torque)."""
    ctrl = record(ctrl)
    t = k * step
    end = t + delay
    i = (t - delay) // step  # the command in effect at t_k (floor, for negatives too)
    while t < end:
        nxt = min(end, (i + 1) * step + delay)
        tau1 = tau2 = u = 0.0
        best = -1
        for r in range(ks.shape[0]):  # the newest command given up to i
            if best < ks[r] <= i:
                best = ks[r]
                tau1, tau2, u = flight[r, 0], flight[r, 1], flight[r, 2]
        h = (nxt - t) * 1e-9
        a1 = model_acceleration(x1, v, tau1, tau2, u, ctrl)
        v2 = v + 0.5 * h * a1
        a2 = model_acceleration(x1 + 0.5 * h * v, v2, tau1, tau2, u, ctrl)
        v3 = v + 0.5 * h * a2
        a3 = model_acceleration(x1 + 0.5 * h * v2, v3, tau1, tau2, u, ctrl)
        v4 = v + h * a3
        a4 = model_acceleration(x1 + h * v3, v4, tau1, tau2, u, ctrl)
        x1 = x1 + h * (v + 2.0 * v2 + 2.0 * v3 + v4) / 6.0
        v = v + h * (a1 + 2.0 * a2 + 2.0 * a3 + a4) / 6.0
        t = nxt
        i += 1
    return x1, v


GAINS = [("g_v", np.float64), ("g_e", np.float64), ("f_nd", np.float64),
         ("h_error", np.float64), ("amplitude", np.float64), ("omega", np.float64)]
CONTROL = np.dtype(ROBOT.descr + GAINS)  # one kernel argument: the robot and the gains


def control_record(p, h_error: float | None = None):
    """The ``ctrl`` record of :func:`computed_torque` from a Params; ``h_error`` instead of
    p.h_error where the caller has its own model (a learner's is the nominal one, 0)."""
    h = p.h_error if h_error is None else h_error
    return np.array([tuple(robot_record(p)) + (p.g_v, p.g_e, desired_reaction(p.f_n_desired),
                                               h, p.x1d_amplitude, p.x1d_omega)],
                    dtype=CONTROL).view(np.recarray)[0]


def warm_up(p) -> None:
    """Compile (or load from numba's cache) the controller's kernels and those of its degraded
    mode, changing no state (no command is counted)."""
    ctrl = control_record(p)
    v = task_state(0.0, -1.0, 0.0, 0.0, ctrl)[2]
    torque_command(0.0, -1.0, 0.0, 0.0, 0.0, compensation(0.0, 0.0, -1.0, v), ctrl,
                   float(p.torque_limit))
    if p.predictor == "smith":
        pred = Predictor(p.dt, 0.004, record_array(ctrl))
        pred.state(0, 0.0, -1.0, 0.0, 0.0)
        pred.keep(0, 0.0, 0.0, 0.0)


@dataclass
class Command:
    """A torque command answering sample k; ``saturated`` when the limit cut it."""
    k: int
    tau1: float
    tau2: float
    saturated: bool


class Predictor:
    """The Smith predictor of the module docstring over a delay of ``delay`` s."""

    def __init__(self, dt: float, delay: float, ctrl):
        self.step, self.delay = dt_ns(dt), int(round(delay * 1e9))
        rows = -(-self.delay // self.step) + 2  # the commands that can be in flight
        self.ks = np.full(rows, -1, dtype=np.int64)
        self.flight = np.zeros((rows, 3))
        self.ctrl = ctrl

    def state(self, k: int, q1: float, q2: float, qd1: float, qd2: float) -> tuple:
        """The joint state (q1, q2, qd1, qd2) and time (s) at which command k will act."""
        x1, _, v, _ = task_state(q1, q2, qd1, qd2, self.ctrl)
        x1, v = predict(x1, v, k, self.step, self.delay, self.ks, self.flight, self.ctrl)
        return surface_joint_state(x1, v, self.ctrl) + ((k * self.step + self.delay) * 1e-9,)

    def keep(self, k: int, tau1: float, tau2: float, u: float) -> None:
        """Command k (its torque, N m, and the compensation u in it, N) is in flight."""
        r = k % len(self.ks)
        self.ks[r] = k
        self.flight[r] = (tau1, tau2, u)


class Controller:
    """Eqs 6-7 over a measured joint state and the compensation u, with a torque limit and,
    with ``predictor`` smith and a delay to predict over, the Smith predictor."""

    def __init__(self, p):
        self.ctrl = record_array(control_record(p))
        self.robot = self.ctrl
        self.limit = float(p.torque_limit)
        self.saturations = 0
        lead = assumed_delay(p) if p.predictor == "smith" else 0.0
        self.predictor = Predictor(p.dt, lead, self.ctrl) if lead > 0.0 else None

    def command(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
                u: float) -> Command:
        """The torques answering sample k (eqs 6-7); SafetyStop where there are none: a
        non-finite input, or a state at which the model's arithmetic fails (an arm driven
        to a singular configuration, where the plant's own integration fails too)."""
        values = (t, q1, q2, qd1, qd2, u)
        if not all(isfinite(x) for x in values):
            raise SafetyStop(f"non-finite input to the controller at sample {k}: "
                             f"t, q1, q2, qd1, qd2, u = {values}")
        try:
            if self.predictor is not None:
                q1, q2, qd1, qd2, t = self.predictor.state(k, q1, q2, qd1, qd2)
            tau1, tau2, sat = torque_command(q1, q2, qd1, qd2, t, u, self.ctrl, self.limit)
        except ArithmeticError as exc:
            raise SafetyStop(f"the controller has no command for sample {k} ({exc}) at the "
                             f"measured q1, q2, qd1, qd2 = {values[1:5]}") from None
        if self.predictor is not None:
            self.predictor.keep(k, tau1, tau2, u)
        self.saturations += sat
        return Command(k, tau1, tau2, sat)
