"""The sensors a robot has, beside the paper's noise model (case 2: uniform noise on x1, x1dot
and f_n, relative to the value or absolute with ``noise_relative`` false).

- Joint encoders (``encoder_counts`` per revolution, 0: off): each measured joint angle is
  the true one rounded to the nearest count, 2 pi / encoder_counts rad; the joint velocity is
  what a drive computes from the counts, their difference over the sample, low-pass filtered
  at ``encoder_velocity_cutoff`` Hz (first order, alpha = 1 - exp(-2 pi f_c dt); 0: the raw
  difference). The measured joint state is then the encoders' (the x1 and x1dot noise of
  case 2 does not apply to it), and at sample 0 the velocity is 0 (no count before it).
- The force sensor's bias ``f_n_bias`` (N) and its slow drift ``f_n_drift`` (N/s), added to
  the measured normal force (with its noise_f_n noise) at time t: f_n + bias + drift t.

Every one is off by default, so that the paper's cases are measured as before, bit for bit.
"""
from __future__ import annotations

from math import exp, pi


class Sensors:
    """The joint encoders and the force sensor's bias and drift of a parameter set."""

    def __init__(self, p):
        self.counts = int(p.encoder_counts)
        self.resolution = 2.0 * pi / self.counts if self.counts else 0.0  # rad a count
        cutoff = float(p.encoder_velocity_cutoff)
        self.alpha = 1.0 - exp(-2.0 * pi * cutoff * float(p.dt)) if cutoff > 0.0 else 1.0
        self.bias, self.drift = float(p.f_n_bias), float(p.f_n_drift)
        self.dt = float(p.dt)
        self._counted = None  # the joint angles counted at the previous sample, rad
        self._velocity = (0.0, 0.0)  # the filtered joint velocities, rad/s

    @classmethod
    def of(cls, p) -> Sensors | None:
        """The sensors of a parameter set, or None where every one is off (the measurement
        is then case 2's alone)."""
        sensors = cls(p)
        return sensors if sensors.active else None

    @property
    def encoders(self) -> bool:
        return self.counts > 0

    @property
    def active(self) -> bool:
        return self.encoders or self.bias != 0.0 or self.drift != 0.0

    def count(self, q: float) -> float:
        """A joint angle as the encoder reads it: rounded to the nearest count, rad."""
        return round(q / self.resolution) * self.resolution

    def joints(self, q1: float, q2: float) -> tuple[float, float, float, float]:
        """The encoders' joint state (q1, q2, qd1, qd2) of the true angles q1, q2 (rad) at
        the next sample: the counted angles and their filtered difference."""
        c1, c2 = self.count(q1), self.count(q2)
        if self._counted is not None:
            raw1 = (c1 - self._counted[0]) / self.dt
            raw2 = (c2 - self._counted[1]) / self.dt
            v1, v2 = self._velocity
            self._velocity = (v1 + self.alpha * (raw1 - v1), v2 + self.alpha * (raw2 - v2))
        self._counted = (c1, c2)
        return c1, c2, self._velocity[0], self._velocity[1]

    def force(self, f_n: float, t: float) -> float:
        """The force sensor's normal force from the noisy f_n (N) at time t (s)."""
        return f_n + self.bias + self.drift * t

    def sense(self, seen: tuple, true_joints: tuple, t: float) -> tuple:
        """The measurement (q1, q2, qd1, qd2, f_n) a plant made of its state (``seen``: the
        case-2 model's, ``true_joints``: the true q1, q2, qd1, qd2) through these sensors."""
        q1, q2, qd1, qd2, f_n = seen
        if self.encoders:
            q1, q2, qd1, qd2 = self.joints(true_joints[0], true_joints[1])
        return q1, q2, qd1, qd2, self.force(f_n, t)
