"""A second, independent plant: the arm and the surface simulated by MuJoCo (``engine: mujoco``).

The native plant (plant.py) integrates the constrained dynamics with the same robot model the
controller uses. This one does not share it: MuJoCo integrates the two-joint arm of
:func:`description.mjcf` (generated from the same parameter table) with its own contact
model, so the end effector presses on the plane through a soft contact (it may sink in or
lift off a little: measured, see docs) and slides with MuJoCo's contact friction.

- Coulomb part: MuJoCo's contact friction, coefficient mu, elliptic cone by default (the
  Coulomb cone itself; the pyramidal cone approximates it by facets); impratio 10 makes the
  friction constraint stiffer than the normal one, so that a sticking contact creeps less.
- Viscous part: -sigma v applied at the contact point as an external force (MuJoCo has no
  viscous contact friction), v the end effector's velocity along x1 at the start of the
  sample, held over the sample as the torque is (explicit), while in contact.
- The torque is held over the sample (the motors' ctrl) for ``mujoco_substeps`` MuJoCo steps
  of dt / mujoco_substeps each (the implicitfast integrator, the Newton solver); 1 by default.
- Measured: the joint state from MuJoCo's qpos and qvel; f_n the x2 component of the contact
  force on the end effector (MuJoCo's, the last step of the sample; 0 without contact).
  Noise (case 2), as in the native plant, on x1, x1dot and f_n: the joint state moves by
  J^-1 (dx1, 0) and J^-1 (dv, 0), the first-order equivalent of the native plant's exact
  re-projection onto the surface.
- True values for the ground-truth topics and the summary: x1 and v of the end effector, f_t
  the friction along x1 on it (contact tangential force plus the viscous force), f_n.

Friction models other than coulomb_viscous and none are refused with engine mujoco (the
Stribeck and position-dependent terms would have to be explicit forces near v = 0).
"""
from __future__ import annotations

from math import isfinite

import numpy as np

from .description import END, TIP_RADIUS, mjcf
from .model import jacobian, robot_record, surface_joint_state, task_state
from .params import ParameterError
from .plant import Measurement, NoiseStream, SafetyStop, initial_x1


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise ParameterError("parameter 'engine' = 'mujoco' needs the mujoco package "
                             "(pip install mujoco)") from None
    return mujoco


class MujocoPlant:
    """The arm on the surface in MuJoCo, stepped one sample at a time; the interface of
    plant.Plant (measure, step, k, t, x1, v, f_t, f_n, tau, true_joint_state)."""

    def __init__(self, p):
        mj = _mujoco()  # (params.validate refuses the friction models it cannot apply)
        self.mj = mj
        self.p = p
        self.robot = robot_record(p)
        self.dt, self.substeps = float(p.dt), int(p.mujoco_substeps)
        self.model = mj.MjModel.from_xml_string(mjcf(p))
        self.data = mj.MjData(self.model)
        self.sigma = p.sigma if p.friction_model != "none" else 0.0
        self._site = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_SITE, END)
        self._tip = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_GEOM, "tip")
        self._body = self.model.geom_bodyid[self._tip]
        self._force6 = np.zeros(6)
        self._force, self._torque, self._point = np.zeros(3), np.zeros(3), np.zeros(3)
        # the buffers MuJoCo writes into, held once (MjData's arrays are views of fixed memory)
        d = self.data
        self._qpos, self._qvel, self._qacc, self._ctrl = d.qpos, d.qvel, d.qacc, d.ctrl
        self._applied, self._site_xpos = d.qfrc_applied, d.site_xpos[self._site]
        self._state_spec = mj.mjtState.mjSTATE_INTEGRATION
        self._saved = np.zeros(mj.mj_stateSize(self.model, self._state_spec))
        self._frame = None
        self._after_velocity = mj.mjtStage.mjSTAGE_VEL
        self._badqacc = mj.mjtWarning.mjWARN_BADQACC
        self._max_torque, self._max_f_n = float(p.max_torque), float(p.max_normal_force)
        self._max_speed, self._reach = float(p.max_speed), float(p.l1 + p.l2)
        self._noise = NoiseStream(p.seed)
        self._seen = None
        self.k = 0
        x1 = initial_x1(p)
        q1, q2, _, _ = surface_joint_state(x1, 0.0, self.robot)
        self.data.qpos[:] = (q1, q2)
        self.data.qvel[:] = 0.0
        mj.mj_forward(self.model, self.data)
        self.tau = (0.0, 0.0)
        self._read()

    # -- the state -------------------------------------------------------------------------

    @property
    def t(self) -> float:
        return self.k * self.dt

    def _contact(self) -> tuple[float, float]:
        """(f_x, f_z) of the contact on the end effector, world frame, N ((0, 0) without
        contact). The one contact pair gives at most one contact; its frame is the plane's
        (a fixed normal, tangents made from it), read once, at the first contact."""
        d = self.data
        if d.ncon == 0:
            return 0.0, 0.0
        if self._frame is None:
            c = d.contact
            sign = -1.0 if int(c.geom1[0]) == self._tip else 1.0  # geom1's force on geom2
            r = c.frame[0].tolist()  # the frame's rows (normal, tangent 1, tangent 2), world
            self._frame = (sign * r[0], sign * r[3], sign * r[6],
                           sign * r[2], sign * r[5], sign * r[8])
        self.mj.mj_contactForce(self.model, d, 0, self._force6)
        f0, f1, f2 = self._force6[:3].tolist()
        a0, a1, a2, b0, b1, b2 = self._frame
        return a0 * f0 + a1 * f1 + a2 * f2, b0 * f0 + b1 * f1 + b2 * f2

    def _read(self) -> None:
        # the end effector's task state by eqs 21-22 from MuJoCo's joint state (equal to
        # MuJoCo's site position up to rounding; so that a report that computes x1 from the
        # recorded true joint state gives the in-process numbers bit for bit)
        self.x1, self.x2, self.v, self.vz = task_state(*self.true_joint_state(), self.robot)
        fx, fz = self._contact()
        self.f_n = fz
        self.f_t = fx - self.sigma * self.v if fz != 0.0 else 0.0

    def true_joint_state(self) -> tuple[float, float, float, float]:
        q1, q2 = self._qpos.tolist()
        qd1, qd2 = self._qvel.tolist()
        return q1, q2, qd1, qd2

    # -- sensors ---------------------------------------------------------------------------

    def _measure(self, xi) -> tuple:
        p = self.p
        q1, q2, qd1, qd2 = self.true_joint_state()
        s0, s1, s2 = ((abs(self.x1), abs(self.v), abs(self.f_n)) if p.noise_relative
                      else (1.0, 1.0, 1.0))
        dx, dv = p.noise_x1 * s0 * xi[0], p.noise_x1dot * s1 * xi[1]
        if dx or dv:
            j11, j12, j21, j22 = jacobian(q1, q2, self.robot)
            det = j11 * j22 - j12 * j21
            q1, q2 = q1 + dx * j22 / det, q2 - dx * j21 / det
            qd1, qd2 = qd1 + dv * j22 / det, qd2 - dv * j21 / det
        return q1, q2, qd1, qd2, self.f_n + p.noise_f_n * s2 * xi[2]

    def measure(self) -> Measurement:
        if self._seen is None:
            self._seen = self._measure(self._noise(self.k))
        q1, q2, qd1, qd2, f_n = self._seen
        return Measurement(self.k, self.t, q1, q2, qd1, qd2, f_n)

    # -- one sample ------------------------------------------------------------------------

    def step(self, tau1: float, tau2: float) -> None:
        """Hold (tau1, tau2) N m over sample k: ``mujoco_substeps`` MuJoCo steps, each with the
        viscous force at the contact point; the safety limits of plant.Plant.step."""
        if not (isfinite(tau1) and isfinite(tau2)):
            raise ValueError(f"non-finite torque ({tau1}, {tau2}) refused at sample {self.k}")
        p, mj, m, d = self.p, self.mj, self.model, self.data
        if max(abs(tau1), abs(tau2)) > self._max_torque:
            raise SafetyStop(f"torque command ({tau1:.6g}, {tau2:.6g}) N m beyond max_torque = "
                             f"{p.max_torque} N m at sample {self.k} (t = {self.t:.3f} s)")
        mj.mj_getState(m, d, self._saved, self._state_spec)
        self._ctrl[0], self._ctrl[1] = tau1, tau2
        # the viscous force -sigma v at the contact point, from the state at the start of the
        # sample, held over the sample as the torque is
        self._applied.fill(0.0)
        if self.sigma and self.f_n != 0.0:
            self._force[0] = -self.sigma * self.v
            self._point[:] = self._site_xpos
            self._point[2] += TIP_RADIUS
            mj.mj_applyFT(m, d, self._force, self._torque, self._point, self._body,
                          self._applied)
        # The first of the sample's MuJoCo steps is mj_step's own two halves, its position and
        # velocity stages taken from the mj_forward that ended the last sample (the same state,
        # so the same numbers): mj_forwardSkip recomputes from the actuation on (the new ctrl
        # and applied force), mj_implicit integrates (implicitfast).
        mj.mj_forwardSkip(m, d, self._after_velocity, 1)
        mj.mj_implicit(m, d)
        if self.substeps > 1:
            mj.mj_step(m, d, nstep=self.substeps - 1)
        mj.mj_forward(m, d)  # contacts and their forces at the end of the sample
        warn = d.warning[self._badqacc].number if self.substeps > 1 else 0
        self._read()
        qa1, qa2 = self._qacc.tolist()
        bad = ""
        if warn or not (isfinite(qa1) and isfinite(qa2) and isfinite(self.x1)
                        and isfinite(self.v)):
            bad = f"the MuJoCo integration failed at sample {self.k}"
        elif not abs(self.f_n) <= self._max_f_n:
            bad = (f"normal force |f_n| = {abs(self.f_n):.1f} N exceeds max_normal_force = "
                   f"{p.max_normal_force} N at sample {self.k + 1} "
                   f"(t = {(self.k + 1) * self.dt:.3f} s)")
        elif not (abs(self.v) <= self._max_speed and abs(self.x1) < self._reach):
            bad = (f"end effector at x1 = {self.x1:.4g} m, v = {self.v:.4g} m/s beyond "
                   f"max_speed = {p.max_speed} m/s or the reach l1 + l2 at sample {self.k + 1}")
        if bad:
            mj.mj_setState(m, d, self._saved, self._state_spec)
            mj.mj_forward(m, d)
            self._read()
            raise SafetyStop(bad + ": stopped")
        self.tau = (float(tau1), float(tau2))
        self.k += 1
        self._seen = self._measure(self._noise(self.k))
