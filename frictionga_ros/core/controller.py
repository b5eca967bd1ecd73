"""The inner loop: the modified computed-torque law of eqs 6-7 with the compensation input u."""
from __future__ import annotations

from dataclasses import dataclass
from math import isfinite

import numpy as np

from ._jit import jit, record, record_array
from .friction import compensation
from .model import ROBOT, constrained_terms, joint_torque, robot_record, task_state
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


@dataclass
class Command:
    """A torque command answering sample k; ``saturated`` when the limit cut it."""
    k: int
    tau1: float
    tau2: float
    saturated: bool


class Controller:
    """Eqs 6-7 over a measured joint state and the compensation u, with a torque limit."""

    def __init__(self, p):
        self.ctrl = record_array(control_record(p))
        self.robot = self.ctrl
        self.limit = float(p.torque_limit)
        self.saturations = 0

    def command(self, k: int, t: float, q1: float, q2: float, qd1: float, qd2: float,
                u: float) -> Command:
        values = (t, q1, q2, qd1, qd2, u)
        if not all(isfinite(x) for x in values):
            raise ValueError(f"non-finite input to the controller at sample {k}: "
                             f"t, q1, q2, qd1, qd2, u = {values}")
        tau1, tau2, sat = torque_command(q1, q2, qd1, qd2, t, u, self.ctrl, self.limit)
        self.saturations += sat
        return Command(k, tau1, tau2, sat)
