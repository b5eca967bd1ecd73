"""The compensation law: how a friction estimate (mu_e, sigma_e) becomes the force u fed into
T_t (eq 6), the same for every learner (parameter ``compensation_law``).

The paper builds u from the measured sliding velocity, u = mu_e |f_n| sgn(v) + sigma_e v
(section 3.1, friction.compensation). At a velocity reversal v = 0, so u = 0 while static
friction holds the arm, and the arm sticks until the tracking error builds the breakaway
force. The field compensates on the reference velocity instead (Armstrong-Helouvry, Dupont &
Canudas de Wit 1994; docs/compensation.md). With the compensation velocity v_c:

- ``measured``: v_c = v, the paper's law (bit for bit friction.compensation);
- ``desired``: v_c = x1d_dot (eq 23), model-based feedforward on the reference;
- ``blend``: v_c = (1 - beta) v + beta x1d_dot, beta = ``compensation_blend`` in [0, 1]
  (0: measured, 1: desired, each exactly; sot-torque-control's blended velocity);
- ``smooth``: the blend's v_c with sgn replaced by tanh(v_c / v_eps), v_eps =
  ``compensation_smoothing`` in m/s (a smoothed sign against chatter at v_c = 0);

u = mu_e |f_n| s(v_c) + sigma_e v_c in N (s = sgn, or tanh for ``smooth``), with |f_n| the
measured normal force. Under a loop delay u acts ``assumed_delay`` s after it is computed
(core/delay.py), so x1d_dot is taken at that time, t + assumed_delay. Two safeguards apply to every law, each off at 0: |u| at most
``compensation_cap`` N, and |u(k) - u(k-1)| at most ``compensation_slew`` * dt N (a slew
limit, N/s).
"""
from __future__ import annotations

from math import isfinite, tanh

from ._jit import jit
from .delay import assumed_delay
from .friction import compensation
from .params import LAWS
from .task import desired_motion

MEASURED, DESIRED, BLEND, SMOOTH = range(4)


@jit
def law_velocity(law, v, vd, beta):
    """v_c in m/s of the law (an index of LAWS) from the measured v and the desired vd."""
    if law == MEASURED:
        return v
    if law == DESIRED:
        return vd
    return (1.0 - beta) * v + beta * vd


@jit
def regressor(law, f_n, v, vd, beta, v_eps):
    """(phi1, phi2) with u = mu_e phi1 + sigma_e phi2 before the safeguards: phi1 =
    |f_n| s(v_c) in N, phi2 = v_c in m/s."""
    vc = law_velocity(law, v, vd, beta)
    if law == SMOOTH:
        s = tanh(vc / v_eps)
    else:
        s = 0.0 if vc == 0.0 else (1.0 if vc > 0.0 else -1.0)
    return abs(f_n) * s, vc


@jit
def _limit(u, cap, slew_step, u_prev):
    """u (N) within the cap and the slew step from u_prev (each off at 0; u_prev nan: none)."""
    if cap > 0.0:
        u = min(cap, max(-cap, u))
    if slew_step > 0.0 and u_prev == u_prev:
        u = min(u_prev + slew_step, max(u_prev - slew_step, u))
    return u


@jit
def law_force(law, mu_e, sigma_e, f_n, v, vd, beta, v_eps, cap, slew_step, u_prev):
    """u in N of the module docstring; ``slew_step`` = compensation_slew * dt (N, 0: none),
    ``u_prev`` the u of the previous sample (nan: none)."""
    if law == MEASURED:
        u = compensation(mu_e, sigma_e, f_n, v)
    else:
        phi1, phi2 = regressor(law, f_n, v, vd, beta, v_eps)
        u = mu_e * phi1 + sigma_e * phi2
    return _limit(u, cap, slew_step, u_prev)


class CompensationLaw:
    """The law of a parameter set: call it with (mu_e, sigma_e, measured f_n, measured v,
    time t) once per sample, in sample order; it keeps the last u for the slew limit."""

    def __init__(self, p):
        self.law = LAWS.index(p.compensation_law)
        self.beta = float(p.compensation_blend)
        self.v_eps = float(p.compensation_smoothing)
        self.cap = float(p.compensation_cap)
        self.slew_step = float(p.compensation_slew) * float(p.dt)
        self.amplitude, self.omega = float(p.x1d_amplitude), float(p.x1d_omega)
        self.lead = assumed_delay(p)  # s from computing u to its acting
        self.u_prev = float("nan")

    @property
    def plain(self) -> bool:
        """Whether this is the paper's law as printed (measured, no safeguard)."""
        return self.law == MEASURED and self.cap == 0.0 and self.slew_step == 0.0

    def desired_velocity(self, t: float) -> float:
        """x1d_dot (eq 23, m/s) when a u computed at t s acts: at t + assumed_delay."""
        return desired_motion(t + self.lead, self.amplitude, self.omega)[1]

    def regressor(self, f_n: float, v: float, t: float) -> tuple[float, float]:
        """(phi1, phi2) of :func:`regressor` at time t."""
        return regressor(self.law, f_n, v, self.desired_velocity(t), self.beta, self.v_eps)

    def __call__(self, mu_e: float, sigma_e: float, f_n: float, v: float, t: float) -> float:
        """u in N, the safeguards applied (the u of this sample)."""
        return self.apply(self.static(mu_e, sigma_e, f_n, v, t))

    def static(self, mu_e: float, sigma_e: float, f_n: float, v: float, t: float) -> float:
        """The law's u in N before the safeguards (no state changed)."""
        return law_force(self.law, mu_e, sigma_e, f_n, v, self.desired_velocity(t), self.beta,
                         self.v_eps, 0.0, 0.0, float("nan"))

    def apply(self, u: float) -> float:
        """The safeguards applied to a u (N) built otherwise, as the u of this sample."""
        u = _limit(u, self.cap, self.slew_step, self.u_prev)
        self.u_prev = u if isfinite(u) else float("nan")
        return u

    def warm_up(self) -> None:
        """Compile (or load) the kernels, changing no state."""
        for law in range(len(LAWS)):
            law_force(law, 0.5, 2.0, -10.0, 0.01, 0.02, 0.5, 0.01, 0.0, 0.0, float("nan"))
        _limit(1.0, 0.0, 0.0, float("nan"))
        desired_motion(0.0, self.amplitude, self.omega)
