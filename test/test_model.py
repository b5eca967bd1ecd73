"""The robot model (eqs 1-5, 21-22) against independent finite differences."""
import math

import numpy as np
import pytest

from frictionga_ros.core import model as M
from frictionga_ros.core.plant import initial_x1

from conftest import case

P1 = case()
ROBOT = M.robot_record(P1)
L1, L2, M1, M2, G = P1.l1, P1.l2, P1.m1, P1.m2, P1.gravity


def points(q):
    """Positions of the two point masses, from geometry alone."""
    e = np.array([L1 * np.sin(q[0]), L1 * np.cos(q[0])])
    return e, e + np.array([L2 * np.sin(q[0] + q[1]), L2 * np.cos(q[0] + q[1])])


def lagrangian(q, qd, h=1e-20):
    """Kinetic minus potential energy; velocities by complex-step differentiation."""
    v1, v2 = (np.imag(p) / h for p in points(q + 1j * h * qd))
    p1, p2 = points(q)
    return 0.5 * M1 * v1 @ v1 + 0.5 * M2 * v2 @ v2 - G * (M1 * p1[1] + M2 * p2[1])


def grad(f, x, h=1e-5):
    out = np.zeros(2)
    for i in range(2):
        d = np.zeros(2)
        d[i] = h
        out[i] = (f(x + d) - f(x - d)) / (2 * h)
    return out


def trajectory_states(n=25):
    """Joint states along the desired motion on the surface (eq 23), sliding at its speed."""
    x0 = initial_x1(P1)
    for t in np.linspace(0.0, 4 * math.pi, n):
        x1 = -P1.x1d_amplitude * math.cos(0.5 * t)
        v = P1.x1d_amplitude * 0.5 * math.sin(0.5 * t)
        yield M.surface_joint_state(max(x1, x0), v, ROBOT)


def test_inverse_kinematics_round_trips_forward_kinematics():
    rng = np.random.default_rng(3)
    worst = 0.0
    for q1, q2 in zip(rng.uniform(-1.5, 1.5, 500), rng.uniform(-2.9, -0.05, 500)):
        x1, x2 = M.forward_kinematics(q1, q2, ROBOT)
        r1, r2 = M.inverse_kinematics(x1, x2, ROBOT)
        worst = max(worst, abs(r1 - q1), abs(r2 - q2))
    assert worst < 1e-12, worst


def test_initial_state_is_table_iii():
    x1 = initial_x1(P1)
    q1, q2, qd1, qd2 = M.surface_joint_state(x1, 0.0, ROBOT)
    assert x1 == pytest.approx(-0.346, abs=5e-4)
    assert q1 == pytest.approx(0.0, abs=1e-12) and q2 == pytest.approx(-math.pi / 3, abs=1e-12)
    assert M.forward_kinematics(q1, q2, ROBOT)[1] == pytest.approx(0.7, abs=1e-15)


def test_inertia_symmetric_positive_definite_along_trajectory():
    for q1, q2, qd1, qd2 in trajectory_states():
        m11, m12, m22 = M.inertia(q2, ROBOT)
        eig = np.linalg.eigvalsh(np.array([[m11, m12], [m12, m22]]))
        assert eig.min() > 0.0


def test_joint_model_satisfies_euler_lagrange():
    """M qdd + H equals d/dt dL/dqd - dL/dq, from the energy of the point masses."""
    rng = np.random.default_rng(0)
    for q1, q2, qd1, qd2 in trajectory_states():
        q, qd = np.array([q1, q2]), np.array([qd1, qd2]) + rng.normal(0, 0.5, 2)
        qdd = rng.normal(0, 2, 2)
        h = 1e-4
        dl_dqd = lambda qq, vv: grad(lambda w: lagrangian(qq, w), vv)
        ddt = (dl_dqd(q + qd * h + 0.5 * qdd * h * h, qd + qdd * h)
               - dl_dqd(q - qd * h + 0.5 * qdd * h * h, qd - qdd * h)) / (2 * h)
        lhs = ddt - grad(lambda w: lagrangian(w, qd), q)
        m11, m12, m22 = M.inertia(q[1], ROBOT)
        h1, h2 = M.bias(q[0], q[1], qd[0], qd[1], ROBOT)
        rhs = np.array([m11 * qdd[0] + m12 * qdd[1] + h1, m12 * qdd[0] + m22 * qdd[1] + h2])
        assert np.allclose(lhs, rhs, rtol=1e-4, atol=1e-4), (lhs, rhs)


def test_constrained_terms_agree_with_joint_model():
    """M_t, M_n, H_t, H_n (eqs 3-5) reproduce the force the joint model needs for a motion
    on the surface, with the Cartesian acceleration taken by finite differences."""
    rng = np.random.default_rng(1)
    for q1, q2, qd1, qd2 in trajectory_states():
        q, qd = np.array([q1, q2]), np.array([qd1, qd2])
        j11, j12, j21, j22 = M.jacobian(q1, q2, ROBOT)
        J = np.array([[j11, j12], [j21, j22]])
        a = rng.normal(0, 1)  # sliding acceleration; x2ddot = 0 on the surface
        # Jdot qdot by finite differences of the forward kinematics along q + qd t
        h = 1e-4
        fk = lambda qq: np.array(M.forward_kinematics(qq[0], qq[1], ROBOT))
        jdqd = (fk(q + qd * h) - 2 * fk(q) + fk(q - qd * h)) / h ** 2
        assert np.allclose(jdqd, M.jacobian_dot_qdot(q1, q2, qd1, qd2, ROBOT), atol=1e-6)
        qdd = np.linalg.solve(J, np.array([a, 0.0]) - jdqd)
        tau = rng.normal(0, 10, 2)
        m11, m12, m22 = M.inertia(q2, ROBOT)
        hh = np.array(M.bias(q1, q2, qd1, qd2, ROBOT))
        f = np.linalg.solve(J.T, np.array([[m11, m12], [m12, m22]]) @ qdd + hh - tau)
        m_t, m_n, h_t, h_n, *_ = M.constrained_terms(q1, q2, qd1, qd2, ROBOT)
        t_t, t_n = M.cartesian_force(tau[0], tau[1], j11, j12, j21, j22)
        assert m_t * a + h_t - t_t == pytest.approx(f[0], rel=1e-5, abs=1e-6)
        assert m_n * a + h_n - t_n == pytest.approx(f[1], rel=1e-5, abs=1e-6)
        assert np.allclose(M.joint_torque(t_t, t_n, j11, j12, j21, j22), tau, atol=1e-12)
