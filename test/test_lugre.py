"""LuGre friction in the native plant (issue 15): the model against its known steady-state
(Stribeck) curve and its presliding stiffness, and every learner run against it unchanged."""
import math

import pytest

from frictionga_ros.analysis import batch, runner
from frictionga_ros.core import params
from frictionga_ros.core.friction import friction_record, lugre_force, lugre_g, lugre_zdot

from conftest import case


def _fp(**over):
    return friction_record(case(friction_model="lugre", **over))


def _settle(v, fp, t_end, h=1e-5):
    """z after t_end s at constant velocity v, from z = 0 (RK4 steps of h s)."""
    z = 0.0
    for _ in range(int(t_end / h)):
        k1 = lugre_zdot(v, z, fp)
        k2 = lugre_zdot(v, z + 0.5 * h * k1, fp)
        k3 = lugre_zdot(v, z + 0.5 * h * k2, fp)
        k4 = lugre_zdot(v, z + h * k3, fp)
        z += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6
    return z


@pytest.mark.parametrize("v", [-0.17, -0.01, -0.001, 0.0005, 0.001, 0.003, 0.05, 0.17])
def test_at_constant_velocity_lugre_settles_on_its_stribeck_curve(v):
    """Steady state (dz/dt = 0): f = -(sgn(v) g(v) + sigma2 v), g(v) = Fc + (Fs - Fc)
    exp(-(v/vs)^2): 7.5 N at rest, 5 N beyond a few vs, plus the viscous part."""
    fp = _fp()
    tau = lugre_g(abs(v), fp) / (fp["lugre_sigma0"] * abs(v))  # the bristles' time constant
    z = _settle(v, fp, 30 * tau)
    expected = -(math.copysign(lugre_g(abs(v), fp), v) + fp["lugre_sigma2"] * v)
    assert lugre_force(v, z, fp) == pytest.approx(expected, rel=1e-6)
    assert abs(lugre_zdot(v, z, fp)) < 1e-9 * abs(v) + 1e-12


def test_the_curve_has_its_static_and_coulomb_levels():
    fp = _fp()
    assert lugre_g(0.0, fp) == pytest.approx(7.5)
    assert lugre_g(0.01, fp) == pytest.approx(5.0, abs=1e-9)  # exp(-100)


def test_presliding_is_a_spring_of_stiffness_sigma0():
    """A slow displacement x(t) = A (1 - cos t), A = 0.1 um, far below Fs / sigma0 = 75 um:
    the bristles follow it (z = x to 0.2 %), and at the turning point (v = 0) the force is
    -sigma0 x."""
    fp = _fp()
    a, h, z = 1e-7, 1e-4, 0.0
    steps = int(math.pi / h)
    for i in range(steps):
        t = i * h
        v = lambda s: a * math.sin(s)  # noqa: E731
        k1 = lugre_zdot(v(t), z, fp)
        k2 = lugre_zdot(v(t + h / 2), z + h / 2 * k1, fp)
        k3 = lugre_zdot(v(t + h / 2), z + h / 2 * k2, fp)
        k4 = lugre_zdot(v(t + h), z + h * k3, fp)
        z += h * (k1 + 2 * k2 + 2 * k3 + k4) / 6
    x = a * (1 - math.cos(steps * h))
    assert z == pytest.approx(x, rel=2e-3)
    stiffness = -lugre_force(a * math.sin(steps * h), z, fp) / x
    assert stiffness == pytest.approx(fp["lugre_sigma0"], rel=2e-3)


@pytest.mark.parametrize("learner", params.LEARNERS)
def test_every_learner_runs_against_lugre_unchanged(learner):
    """Case 1 on a LuGre surface (Fc = 5 N = mu |f_n^d|, sigma2 = 2): each learner's best fit
    is finite and the run completes; the regression learners find the equivalent
    (mu, sigma) = (Fc / 10 N, sigma2) (measured: rls 0.4999 / 2.017, ga_regression
    0.4989 / 2.069; the paper's GA 0.4967 / 2.168; adaptive 0.5134 / 1.109)."""
    s = runner.run(case(friction_model="lugre", learner=learner)).summary()
    best = s["generations"][-1]
    assert math.isfinite(best["mu"]) and math.isfinite(best["sigma"])
    if learner in ("rls", "ga_regression"):
        assert abs(best["mu"] - 0.5) < 0.01 and abs(best["sigma"] - 2.0) < 0.2


def test_lugre_runs_one_by_one_and_not_on_mujoco():
    p = case(friction_model="lugre")
    assert not batch.batchable(p)
    with pytest.raises(params.ParameterError, match="not available with engine mujoco"):
        case(friction_model="lugre", engine="mujoco")
