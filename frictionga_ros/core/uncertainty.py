"""The estimate's uncertainty, on line: the covariance of a least-squares or instrumental-
variable estimate under the noise structure of the friction regression.

The regression learners (core/regression.py) estimate theta from y(k) = phi(k)' theta + e(k)
with instruments z(k) (z = phi: least squares; the reference's regressor: IV): theta =
A^-1 sum z y, A = sum z phi' (up to the prior P(0) of RLS, which fades as 1 / k). Its error
is A^-1 sum z e, so Cov(theta) = A^-1 Omega A^-T with Omega = Var(sum z e).

Omega is not the textbook sum z z' e^2 (nor a kernel (Newey-West) or block estimate of it):
y of eq 14 holds the acceleration, the difference of two measured velocities over one sample,
so the residual is mostly a differenced noise, e(k) = d(k+1) - d(k) + eta(k), whose sum
telescopes. Those estimates then see a large e^2 and miss the cancellation: on Table IV's
runs of rls_dob with instruments they stated standard errors 2 to 30 times the spread of the
errors (docs/learners.md). Here the residual is modelled as that: d white of variance s_d^2, eta white of
variance s_eta^2, both estimated from the residual's autocovariances at the current theta,

    gamma_0 = mean e(k)^2 = 2 s_d^2 + s_eta^2,   gamma_1 = mean e(k) e(k-1) = -s_d^2,

and then, by summation by parts (z = 0 outside the samples taken, so each start, end and gap
of the record is a jump of z),

    Omega = s_d^2 sum_k (z(k) - z(k-1)) (z(k) - z(k-1))' + s_eta^2 sum_k z(k) z(k)'.

gamma_0 and gamma_1 at the current theta come from running sums of b b' and b(k) b(k-1)',
b = (y, phi), so the cost per sample does not grow with the record. Under a forgetting factor
lambda each sum is weighted as the estimate is (lambda^(n-k), squared in Omega).

The interval is theta_i +- z_(1+level)/2 se_i, se_i = sqrt(Cov_ii), level =
``interval_level``. It states the noise's error only: a bias of the model (friction that is
not eq 12, a force sensor's bias, least squares' errors in variables) is not in it, and
``frictionga compare --noise`` measures how often the intervals cover the truth.
"""
from __future__ import annotations

from math import isfinite, nan, sqrt
from statistics import NormalDist

import numpy as np

from ._jit import jit

#: regression samples before the covariance is stated (fewer: se = nan)
MIN_SAMPLES = 50


@jit
def _add(sums, prev, taken, z, phi, y, lam):
    """One sample into the running sums (``sums``: A, B0, B1, Zd, Zz, K flattened, see
    Sandwich); ``prev`` holds the previous sample's (b, z), ``taken`` whether it was taken
    (0: the sample before was skipped or there was none)."""
    n = len(z)
    nb = n + 1
    lam2 = lam * lam
    o_a, o_b0 = 0, n * n
    o_b1 = o_b0 + nb * nb
    o_zd = o_b1 + nb * nb
    o_zz = o_zd + n * n
    o_k = o_zz + n * n
    b = np.empty(nb)
    b[0] = y
    for i in range(n):
        b[1 + i] = phi[i]
    for i in range(n):
        for j in range(n):
            sums[o_a + i * n + j] = lam * sums[o_a + i * n + j] + z[i] * phi[j]
            zi = z[i] - (prev[nb + i] if taken else 0.0)
            zj = z[j] - (prev[nb + j] if taken else 0.0)
            dz = zi * zj
            if not taken:  # the previous run of samples ended: its last z jumps to 0
                dz += prev[nb + i] * prev[nb + j]
            sums[o_zd + i * n + j] = lam2 * sums[o_zd + i * n + j] + dz
            sums[o_zz + i * n + j] = lam2 * sums[o_zz + i * n + j] + z[i] * z[j]
    for i in range(nb):
        for j in range(nb):
            sums[o_b0 + i * nb + j] = lam * sums[o_b0 + i * nb + j] + b[i] * b[j]
            if taken:
                sums[o_b1 + i * nb + j] = lam * sums[o_b1 + i * nb + j] + b[i] * prev[j]
            else:
                sums[o_b1 + i * nb + j] = lam * sums[o_b1 + i * nb + j]
    sums[o_k] = lam * sums[o_k] + 1.0
    sums[o_k + 1] = lam * sums[o_k + 1] + (1.0 if taken else 0.0)
    for i in range(nb):
        prev[i] = b[i]
    for i in range(n):
        prev[nb + i] = z[i]


class Sandwich:
    """The covariance of an n-parameter estimate under the module docstring's residual
    model, one regression sample at a time; :meth:`skip` for a sample not taken."""

    def __init__(self, n: int, forgetting: float = 1.0):
        self.n, self.lam = int(n), float(forgetting)
        nb = self.n + 1
        # A (n n), B0 (nb nb), B1 (nb nb), Zd (n n), Zz (n n), K, K1 (the pairs in B1)
        self.sums = np.zeros(3 * self.n * self.n + 2 * nb * nb + 2)
        self.prev = np.zeros(nb + self.n)  # the previous sample's b and z
        self.taken = False  # whether the previous sample was taken
        self.count = 0

    def add(self, z, phi, y: float) -> None:
        """A sample taken: its instruments z (phi itself for least squares), regressor phi
        and y (tuples of floats or arrays of n)."""
        _add(self.sums, self.prev, self.taken, z, phi, float(y), self.lam)
        self.taken = True
        self.count += 1

    def skip(self) -> None:
        """A sample not taken: the run of consecutive samples ends (its z jumps to 0)."""
        self.taken = False

    def warm_up(self) -> None:
        """Compile the kernel for tuples and arrays, changing no state."""
        s = Sandwich(self.n, self.lam)
        s.add(tuple([1.0] * self.n), tuple([1.0] * self.n), 0.0)
        s.add(np.ones(self.n), np.ones(self.n), 0.0)

    def _parts(self):
        n, nb = self.n, self.n + 1
        s = self.sums
        a = s[: n * n].reshape(n, n)
        b0 = s[n * n: n * n + nb * nb].reshape(nb, nb)
        b1 = s[n * n + nb * nb: n * n + 2 * nb * nb].reshape(nb, nb)
        o = n * n + 2 * nb * nb
        zd = s[o: o + n * n].reshape(n, n)
        zz = s[o + n * n: o + 2 * n * n].reshape(n, n)
        return a, b0, b1, zd, zz, s[-2], s[-1]

    def noise(self, theta) -> tuple[float, float]:
        """(s_d^2, s_eta^2) of the residual at ``theta`` (module docstring), N^2."""
        _, b0, b1, _, _, k, k1 = self._parts()
        u = np.concatenate([[1.0], -np.asarray(theta, dtype=float)])
        g0 = float(u @ b0 @ u) / k
        g1 = float(u @ (0.5 * (b1 + b1.T)) @ u) / k1 if k1 > 0 else 0.0
        return max(-g1, 0.0), max(g0 + 2.0 * g1, 0.0)

    def covariance(self, theta) -> np.ndarray | None:
        """Cov(theta) of the estimate ``theta`` (its n coefficients), or None before
        MIN_SAMPLES samples or while A is singular."""
        if self.count < MIN_SAMPLES:
            return None
        a, _, _, zd, zz, _, _ = self._parts()
        s_d, s_eta = self.noise(theta)
        last = self.prev[self.n + 1:]
        jumps = zd + (np.outer(last, last) if self.taken else 0.0)  # the record's end
        omega = s_d * jumps + s_eta * zz
        try:
            a_inv = np.linalg.inv(a)
        except np.linalg.LinAlgError:
            return None
        cov = a_inv @ omega @ a_inv.T
        return cov if np.all(np.isfinite(cov)) else None

    def standard_errors(self, theta, first: int = 2) -> tuple[float, ...]:
        """sqrt(Cov_ii) of the first ``first`` parameters (nan where not stated)."""
        cov = self.covariance(theta)
        if cov is None:
            return (nan,) * first
        return tuple(sqrt(max(float(cov[i, i]), 0.0)) for i in range(first))


def interval(value: float, se: float, level: float) -> tuple[float, float]:
    """The interval value +- z se at ``level`` (interval_level), z the normal quantile of
    (1 + level) / 2; (nan, nan) where se is not stated."""
    if not isfinite(se):
        return nan, nan
    z = NormalDist().inv_cdf(0.5 + 0.5 * float(level))
    return value - z * se, value + z * se
