"""Instrumental variables (regression_instruments reference): on hand-made regression data
with noise in the measured velocity, least squares is biased and the instruments are not;
through the closed loop, 10x the paper's noise."""
import math

import numpy as np

from frictionga_ros.analysis import runner
from frictionga_ros.core.regression import RLS

from conftest import case

MU, SIGMA, F_N = 0.5, 2.0, 10.0


def estimates(noise: float, seed: int = 0):
    """(least squares, instrumental variables) of (mu, sigma) from 20 s of samples of
    y = mu |f_n| sgn(v) + sigma v with v = x1d_dot (eq 23), the regressor measured with
    uniform noise of ``noise`` m/s on v (errors in variables; samples where |v| > 0.06
    m/s, so that no sign is the noise's), the instruments the reference's."""
    rng = np.random.default_rng(seed)
    ls = RLS(case(learner="rls", rls_p0=1e9))
    iv = RLS(case(learner="rls", rls_p0=1e9, regression_instruments="reference"))
    for k in range(10000):
        vd = 0.346 * 0.5 * math.sin(0.5 * k * 0.002)
        if abs(vd) < 0.06:
            continue
        y = MU * F_N * math.copysign(1.0, vd) + SIGMA * vd
        v = vd + noise * rng.uniform(-1.0, 1.0)
        phi1, phi2 = F_N * math.copysign(1.0, v), v
        ls.update_with(True, phi1, phi2, y)
        iv.update_iv(phi1, phi2, y, F_N * math.copysign(1.0, vd), vd)
    return ls.theta, iv.theta


def test_least_squares_is_biased_by_noise_in_the_velocity_and_the_instruments_are_not():
    for seed in (0, 1):
        (mu_ls, sigma_ls), (mu_iv, sigma_iv) = estimates(0.05, seed)
        # measured: least squares 0.511 / 1.195 and 0.511 / 1.189 (sigma pulled toward 0),
        # the instruments 0.4997 / 2.026 and 0.5003 / 1.975
        assert abs(sigma_ls - SIGMA) > 0.5 and abs(mu_ls - MU) > 0.008
        assert abs(sigma_iv - SIGMA) < 0.05 and abs(mu_iv - MU) < 0.002
    # without noise both are the truth
    (mu_ls, sigma_ls), (mu_iv, sigma_iv) = estimates(0.0)
    assert max(abs(mu_ls - MU), abs(mu_iv - MU), abs(sigma_ls - SIGMA),
               abs(sigma_iv - SIGMA)) < 1e-6


def test_through_the_loop_the_instruments_keep_sigma_under_ten_times_the_papers_noise():
    noisy = {"noise_x1": 0.01, "noise_x1dot": 0.05, "noise_f_n": 0.01, "duration": 20.0,
             "seed": 1}
    ls = runner.run(case("recommended", **noisy, regression_instruments="none")).summary()
    iv = runner.run(case("recommended", **noisy)).summary()
    assert ls["delta_sigma"] > 0.3  # measured: 1.0, sigma_e at the box's bound (least squares)
    assert iv["delta_sigma"] < 0.1 and iv["delta_mu"] < 0.005  # measured: 0.027, 0.0002
