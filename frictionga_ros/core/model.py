"""The two-link planar arm of section 4: kinematics, joint-space and constrained Cartesian dynamics.

This is the only robot model of the project: the plant, the controller and the learner all
call these functions. Point masses m1, m2 sit at the distal ends of links of lengths l1, l2
(docs/paper.md); angles are measured from the x2 axis (eqs 21-22); gravity acts
along -x2. Units: m, kg, rad, s, N, N m.

The functions are compiled with numba (``NUMBA_DISABLE_JIT=1`` runs them as plain Python) and
take the robot as a record with named fields ``robot.l1, .l2, .m1, .m2, .g, .surface_x2`` (a
numpy structured scalar of dtype :data:`ROBOT`, see :func:`robot_record`), so that one scalar
kernel serves one run and a batch of runs alike.
"""
from __future__ import annotations

from math import acos, atan2, cos, sin

import numpy as np

from ._jit import jit, record

ROBOT = np.dtype([("l1", np.float64), ("l2", np.float64), ("m1", np.float64),
                  ("m2", np.float64), ("g", np.float64), ("surface_x2", np.float64)])


def robot_record(p):
    """The robot of a Params as the record the kernels take (m, kg, m/s^2)."""
    return np.array([(p.l1, p.l2, p.m1, p.m2, p.gravity, p.surface_x2)], dtype=ROBOT).view(np.recarray)[0]


@jit
def forward_kinematics(q1, q2, robot):
    """End-effector position (x1, x2) in m, eqs 21-22."""
    robot = record(robot)
    l1, l2 = robot.l1, robot.l2
    return l1 * sin(q1) + l2 * sin(q1 + q2), l1 * cos(q1) + l2 * cos(q1 + q2)


@jit
def inverse_kinematics(x1, x2, robot):
    """Joint angles (q1, q2) in rad reaching (x1, x2), on the elbow branch q2 < 0."""
    l1, l2 = robot.l1, robot.l2
    c2 = (x1 * x1 + x2 * x2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    c2 = min(1.0, max(-1.0, c2))
    q2 = -acos(c2)
    q1 = atan2(x1, x2) - atan2(l2 * sin(q2), l1 + l2 * cos(q2))
    return q1, q2


@jit
def jacobian(q1, q2, robot):
    """J = d(x1, x2)/d(q1, q2) as (J11, J12, J21, J22)."""
    l1, l2 = robot.l1, robot.l2
    c1, s1, c12, s12 = cos(q1), sin(q1), cos(q1 + q2), sin(q1 + q2)
    return l1 * c1 + l2 * c12, l2 * c12, -l1 * s1 - l2 * s12, -l2 * s12


@jit
def jacobian_dot_qdot(q1, q2, qd1, qd2, robot):
    """Jdot qdot, the velocity-product part of the end-effector acceleration, in m/s^2."""
    l1, l2 = robot.l1, robot.l2
    c1, s1, c12, s12 = cos(q1), sin(q1), cos(q1 + q2), sin(q1 + q2)
    w12 = qd1 + qd2
    return (-l1 * s1 * qd1 * qd1 - l2 * s12 * w12 * w12,
            -l1 * c1 * qd1 * qd1 - l2 * c12 * w12 * w12)


@jit
def inertia(q2, robot):
    """Joint-space inertia matrix script-M(q) of eq 1 as (M11, M12, M22), in kg m^2."""
    l1, l2, m1, m2 = robot.l1, robot.l2, robot.m1, robot.m2
    c2 = cos(q2)
    m22 = m2 * l2 * l2
    m12 = m22 + m2 * l1 * l2 * c2
    m11 = (m1 + m2) * l1 * l1 + m22 + 2.0 * m2 * l1 * l2 * c2
    return m11, m12, m22


@jit
def bias(q1, q2, qd1, qd2, robot):
    """script-H(q, qdot) of eq 1: Coriolis, centripetal and gravity torques, in N m."""
    l1, l2, m1, m2, g = robot.l1, robot.l2, robot.m1, robot.m2, robot.g
    k = m2 * l1 * l2 * sin(q2)
    s1, s12 = sin(q1), sin(q1 + q2)
    # potential m g x2 with x2 from eq 22, so dV/dq enters with a minus sign
    h1 = -k * (2.0 * qd1 * qd2 + qd2 * qd2) - g * ((m1 + m2) * l1 * s1 + m2 * l2 * s12)
    h2 = k * qd1 * qd1 - g * m2 * l2 * s12
    return h1, h2


@jit
def surface_joint_state(x1, v, robot):
    """Joint state (q1, q2, qd1, qd2) of the end effector at (x1, surface_x2) sliding at v m/s."""
    robot = record(robot)
    q1, q2 = inverse_kinematics(x1, robot.surface_x2, robot)
    j11, j12, j21, j22 = jacobian(q1, q2, robot)
    det = j11 * j22 - j12 * j21
    return q1, q2, v * j22 / det, -v * j21 / det


@jit
def task_state(q1, q2, qd1, qd2, robot):
    """(x1, x2, x1dot, x2dot) of the end effector from a joint state."""
    robot = record(robot)
    x1, x2 = forward_kinematics(q1, q2, robot)
    j11, j12, j21, j22 = jacobian(q1, q2, robot)
    return x1, x2, j11 * qd1 + j12 * qd2, j21 * qd1 + j22 * qd2


@jit
def constrained_terms(q1, q2, qd1, qd2, robot):
    """M_t, M_n, H_t, H_n of eqs 3-5 and the Jacobian, from the joint model.

    M(X) = J^-T M J^-1 and H = J^-T (script-H - M J^-1 Jdot qdot) (eq 2, with the mass matrix
    the printed eq 2 omits); with x2ddot = 0 on the surface only the first column of M(X)
    matters: M_t = M(X)[0, 0], M_n = M(X)[1, 0]. Returns (M_t, M_n, H_t, H_n, J11, J12, J21, J22).
    """
    m11, m12, m22 = inertia(q2, robot)
    h1, h2 = bias(q1, q2, qd1, qd2, robot)
    j11, j12, j21, j22 = jacobian(q1, q2, robot)
    a1, a2 = jacobian_dot_qdot(q1, q2, qd1, qd2, robot)
    det = j11 * j22 - j12 * j21
    # w = J^-1 e1, the joint acceleration per unit x1ddot
    w1, w2 = j22 / det, -j21 / det
    mw1, mw2 = m11 * w1 + m12 * w2, m12 * w1 + m22 * w2
    m_t = (j22 * mw1 - j21 * mw2) / det
    m_n = (-j12 * mw1 + j11 * mw2) / det
    # r = J^-1 Jdot qdot
    r1, r2 = (j22 * a1 - j12 * a2) / det, (-j21 * a1 + j11 * a2) / det
    b1 = h1 - (m11 * r1 + m12 * r2)
    b2 = h2 - (m12 * r1 + m22 * r2)
    h_t = (j22 * b1 - j21 * b2) / det
    h_n = (-j12 * b1 + j11 * b2) / det
    return m_t, m_n, h_t, h_n, j11, j12, j21, j22


@jit
def cartesian_force(tau1, tau2, j11, j12, j21, j22):
    """T = J^-T tau (eq 2): the joint torque as an end-effector force (T_t, T_n) in N."""
    det = j11 * j22 - j12 * j21
    return (j22 * tau1 - j21 * tau2) / det, (-j12 * tau1 + j11 * tau2) / det


@jit
def joint_torque(t_t, t_n, j11, j12, j21, j22):
    """tau = J^T T: the end-effector force (T_t, T_n) as joint torques in N m."""
    return j11 * t_t + j21 * t_n, j12 * t_t + j22 * t_n
