"""The plant and the inner loop: tracking without friction, with friction, with ideal
compensation, and static friction (eq 10)."""
import numpy as np
import pytest

from frictionga_ros.core import model as M
from frictionga_ros.analysis import runner
from frictionga_ros.core.friction import friction_record, sliding_friction, compensation
from frictionga_ros.core.plant import Plant, SafetyStop, integrate_sample, initial_x1, plant_record

from conftest import case


def test_frictionless_tracking_over_ten_seconds():
    run = runner.run(case(friction_model="none", compensation="none"))
    s = run.summary()
    assert s["samples"] == 5000
    assert s["position_error_max"] < 1e-3
    assert s["force_error_max"] < 0.05


def test_case1_friction_without_compensation_deviates_by_centimetres():
    s = runner.run(case("no_compensation")).summary()
    assert s["position_error_max"] > 0.01  # measured: 45 mm, see the README


def test_ideal_compensation_tracks_as_well_as_frictionless():
    ideal = runner.run(case(), oracle=True).summary()
    free = runner.run(case(friction_model="none", compensation="none")).summary()
    assert ideal["position_error_max"] < 1e-3
    assert ideal["position_error_rms"] < 1.5 * free["position_error_rms"]


def test_constraint_holds_exactly():
    p = case()
    plant = Plant(p)
    for k in range(200):
        m = plant.measure()
        x2 = M.forward_kinematics(m.q1, m.q2, plant.robot)[1]
        assert abs(x2 - p.surface_x2) < 1e-9
        plant.step(0.5, -0.3)


def _push(p, along):
    """Joint torque that presses 10 N on the surface at rest and pushes `along` N tangentially."""
    robot, x1 = M.robot_record(p), initial_x1(p)
    q1, q2, qd1, qd2 = M.surface_joint_state(x1, 0.0, robot)
    m_t, m_n, h_t, h_n, *j = M.constrained_terms(q1, q2, qd1, qd2, robot)
    return robot, x1, M.joint_torque(h_t + along, h_n + 10.0, *j)


@pytest.mark.parametrize("along", [-4.9, -1.0, 0.0, 2.5, 4.9])
def test_static_friction_holds_below_f_max(along):
    p = case()  # mu = 0.5, |f_n| = 10 N: f_max = 5 N
    robot, x1, tau = _push(p, along)
    x, v, f_t, f_n = integrate_sample(x1, 0.0, tau[0], tau[1], 0.002, 4, plant_record(p))
    assert (x, v) == (x1, 0.0)
    assert f_n == pytest.approx(-10.0, abs=1e-9)
    assert f_t == pytest.approx(-along, abs=1e-9)


@pytest.mark.parametrize("along", [-5.5, 5.5, 20.0])
def test_slides_above_f_max_in_the_pushed_direction(along):
    p = case()
    robot, x1, tau = _push(p, along)
    x, v, f_t, f_n = integrate_sample(x1, 0.0, tau[0], tau[1], 0.002, 4, plant_record(p))
    assert np.sign(x - x1) == np.sign(along) and np.sign(v) == np.sign(along)
    assert abs(f_t) == pytest.approx(0.5 * abs(f_n) + 2.0 * abs(v), rel=1e-9)


def test_sliding_friction_signs_and_compensation_cancel():
    p = case()
    fp = friction_record(p)
    for v in (-0.1, -1e-3, 1e-3, 0.17):
        f_t = sliding_friction(v, -10.0, 0.0, fp)
        assert np.sign(f_t) == -np.sign(v)
        assert f_t == pytest.approx(-np.sign(v) * 5.0 - 2.0 * v)
        assert compensation(0.5, 2.0, -10.0, v) == pytest.approx(-f_t)


def test_stribeck_and_position_dependent_models():
    p = case("case3")
    fp = friction_record(p)
    # near zero velocity the Stribeck term adds c1 = 1 N
    assert abs(sliding_friction(1e-6, -10.0, 0.0, fp)) == pytest.approx(6.0, abs=1e-3)
    assert abs(sliding_friction(0.1, -10.0, 0.0, fp)) == pytest.approx(5.2, abs=1e-3)
    p5 = case("case5")
    fp5 = friction_record(p5)
    quarter = p5.position_wavelength / 4
    assert abs(sliding_friction(0.1, -10.0, quarter, fp5)) == pytest.approx(5.2 * 1.05)
    assert abs(sliding_friction(0.1, -10.0, -quarter, fp5)) == pytest.approx(5.2 * 0.95)


def test_measurement_noise_is_bounded_and_seeded():
    p = case("case2")
    a, b = Plant(p), Plant(p)
    robot = a.robot
    for _ in range(50):
        ma, mb = a.measure(), b.measure()
        assert ma == mb
        x1m = M.forward_kinematics(ma.q1, ma.q2, robot)[0]
        assert abs(x1m - a.x1) <= p.noise_x1 * abs(a.x1) + 1e-15
        assert abs(ma.f_n - a.f_n) <= p.noise_f_n * abs(a.f_n) + 1e-15
        a.step(1.0, 1.0)
        b.step(1.0, 1.0)


def test_plant_refuses_non_finite_torque_and_stops_on_excess_force():
    plant = Plant(case())
    with pytest.raises(ValueError, match="non-finite torque"):
        plant.step(float("nan"), 0.0)
    plant = Plant(case(max_normal_force=5.0))
    with pytest.raises(SafetyStop, match="max_normal_force"):
        plant.step(0.0, 50.0)


@pytest.mark.parametrize("tau", [(9e5, 0.0), (0.0, -2000.0)])
def test_the_plant_is_the_last_safety_layer(tau):
    """Whatever torque it receives, the plant answers with a safety stop, never another
    exception, and applies nothing of it (9e5 N m once crashed the integrator)."""
    plant = Plant(case())
    with pytest.raises(SafetyStop, match="beyond max_torque = 1000.0 N m at sample 0"):
        plant.step(*tau)
    assert plant.k == 0 and plant.tau == (0.0, 0.0)
    lax = Plant(case(max_torque=1e6))  # past its own limit: the state bounds stop it
    with pytest.raises(SafetyStop):
        for _ in range(100):
            lax.step(*tau)
