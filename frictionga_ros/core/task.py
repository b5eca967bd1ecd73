"""The task of section 4: the desired motion along the surface (eq 23) and normal force (eq 24)."""
from __future__ import annotations

from math import cos, sin

from ._jit import jit


@jit
def desired_motion(t, amplitude, omega):
    """(x1d, x1d_dot, x1d_ddot) in m, m/s, m/s^2 at time t s: x1d = -A cos(omega t) (eq 23)."""
    return (-amplitude * cos(omega * t), amplitude * omega * sin(omega * t),
            amplitude * omega * omega * cos(omega * t))


def desired_reaction(f_n_desired: float) -> float:
    """f_n^d of eq 7 as the x2 component of the reaction on the end effector, in N.

    Pressing |f_n^d| onto the surface x2 = l, which lies along +x2, the surface pushes back
    along -x2 (docs/paper.md: f is the reaction on the end effector).
    """
    return -f_n_desired
