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
  Under a loop delay (core/delay.py) a command takes effect at the MuJoCo step nearest its
  arrival (with one step a sample: at a sample's start), MuJoCo's time step being fixed.
- Measured: the joint state from MuJoCo's qpos and qvel; f_n the x2 component of the contact
  force on the end effector (MuJoCo's contact sensor, world frame, after the last step of the
  sample; 0 without contact).
  Noise (case 2), as in the native plant, on x1, x1dot and f_n: the joint state moves by
  J^-1 (dx1, 0) and J^-1 (dv, 0), the first-order equivalent of the native plant's exact
  re-projection onto the surface.
- True values for the ground-truth topics and the summary: x1 and v of the end effector, f_t
  the friction along x1 on it (contact tangential force plus the viscous force), f_n.

A sample is one compiled call (:func:`_sample`): the kernel calls MuJoCo's C functions by
address (_mjc.py), so that the Python around a dozen binding calls is gone. That is done only
for the MuJoCo releases the calls were tested against (_mjc.TESTED); with another release the
plant makes the same calls through the mujoco bindings (:meth:`MujocoPlant._sample_bindings`,
the same numbers) and says so once (``calls``: "compiled" or "bindings").

Friction models other than coulomb_viscous and none are refused with engine mujoco (the
Stribeck and position-dependent terms would have to be explicit forces near v = 0).
"""
from __future__ import annotations

import warnings
from math import isfinite

import numpy as np
from numba import carray

from . import _mjc
from .extras import need
from ._jit import jit, record, record_array
from ._ccall import ccall, doubles, ints
from .description import END, TIP_RADIUS, mjcf
from .model import jacobian, surface_joint_state, task_state
from .plant import Commanded, Measurement, NoiseStream, SafetyStop, initial_x1, plant_record
from .sensors import Sensors


def _mujoco():
    return need("mujoco")


# slots of the kernels' address table (MujocoPlant._table): the model, the data, the C
# functions of _mjc.FUNCTIONS, the data's buffers, and the plant's own buffers
M, D, GET_STATE, APPLY_FT, FORWARD_SKIP, IMPLICIT, STEP, FORWARD = range(8)
QPOS, QVEL, QACC, CTRL, APPLIED, SITE, SENSOR, SAVED, WRENCH, WARNING = range(8, 18)


@jit
def _observe(a, sigma, xi0, xi1, xi2, arm):
    """The true and the measured state of the data at a.D (``a``: the address table):
    (x1, x2, v, vz, f_n, f_t, q1, q2, qd1, qd2, f_n) the last five measured, with the
    noise (xi0, xi1, xi2) of plant.measurement (``arm``: plant.PLANT)."""
    arm = record(arm)
    qpos, qvel = carray(doubles(a[QPOS]), 2), carray(doubles(a[QVEL]), 2)
    q1, q2, qd1, qd2 = qpos[0], qpos[1], qvel[0], qvel[1]
    # the end effector's task state by eqs 21-22 from MuJoCo's joint state (equal to MuJoCo's
    # site position up to rounding; so that a report that computes x1 from the recorded true
    # joint state gives the in-process numbers bit for bit)
    x1, x2, v, vz = task_state(q1, q2, qd1, qd2, arm)
    # the contact sensor: (found, force on the plane by the tip, world frame), N
    s = carray(doubles(a[SENSOR]), 4)
    f_n, f_t = 0.0, 0.0
    if s[0] > 0.0:
        f_n = -s[3]
        f_t = -s[1] - sigma * v
    # the sensors (case 2): the joint state moves by J^-1 (dx1, 0) and J^-1 (dv, 0), the
    # first-order equivalent of the native plant's exact re-projection onto the surface
    s0, s1, s2 = (abs(x1), abs(v), abs(f_n)) if arm.noise_relative else (1.0, 1.0, 1.0)
    dx, dv = arm.noise_x1 * s0 * xi0, arm.noise_x1dot * s1 * xi1
    m1, m2, md1, md2 = q1, q2, qd1, qd2
    if dx != 0.0 or dv != 0.0:
        j11, j12, j21, j22 = jacobian(q1, q2, arm)
        det = j11 * j22 - j12 * j21
        m1, m2 = q1 + dx * j22 / det, q2 - dx * j21 / det
        md1, md2 = qd1 + dv * j22 / det, qd2 - dv * j21 / det
    return x1, x2, v, vz, f_n, f_t, m1, m2, md1, md2, f_n + arm.noise_f_n * s2 * xi2


@jit
def steps_of(seg, n, substeps, step):
    """The MuJoCo steps of each part of a sample (``seg`` rows: duration ns, tau1, tau2),
    in place of the durations: each part's end rounded to the nearest of the sample's
    ``substeps`` steps (a part may get none)."""
    done, t = 0, 0.0
    for i in range(n):
        t += seg[i, 0]
        end = substeps if i == n - 1 else min(substeps, int(round(substeps * t / step)))
        seg[i, 0] = end - done
        done = end
    return seg


@jit
def _sample(a, spec, stage, seg, n, body, sigma, v, f_n, xi0, xi1, xi2, arm):
    """Hold each part's torque (``seg`` rows: MuJoCo steps, tau1, tau2 N m) over its steps
    of one sample: the state saved (``spec``), the viscous force -sigma v at the contact
    point (from the state at the start of the sample, held as the torque is), the MuJoCo
    steps, mj_forward; then :func:`_observe` with the acceleration and MuJoCo's
    bad-acceleration warnings: (..._observe, qa1, qa2, warnings)."""
    arm = record(arm)
    m, d = a[M], a[D]
    ccall(a[GET_STATE], (m, d, a[SAVED], np.int32(spec)))
    ctrl, applied = carray(doubles(a[CTRL]), 2), carray(doubles(a[APPLIED]), 2)
    first = 0
    while first < n - 1 and seg[first, 0] == 0.0:
        first += 1
    ctrl[0], ctrl[1] = seg[first, 1], seg[first, 2]
    applied[0], applied[1] = 0.0, 0.0
    if sigma != 0.0 and f_n != 0.0:
        w, site = carray(doubles(a[WRENCH]), 9), carray(doubles(a[SITE]), 3)
        w[:] = 0.0
        w[0] = -sigma * v  # the force; w[3:6] the torque; w[6:9] the point, on the tip
        w[6], w[7], w[8] = site[0], site[1], site[2] + TIP_RADIUS
        ccall(a[APPLY_FT], (m, d, a[WRENCH], a[WRENCH] + 24, a[WRENCH] + 48, np.int32(body),
                            a[APPLIED]))
    # The first of the sample's MuJoCo steps is mj_step's own two halves, its position and
    # velocity stages taken from the mj_forward that ended the last sample (the same state,
    # so the same numbers): mj_forwardSkip recomputes from the actuation on (the new ctrl and
    # applied force), mj_implicit integrates (implicitfast).
    ccall(a[FORWARD_SKIP], (m, d, np.int32(stage), np.int32(1)))
    ccall(a[IMPLICIT], (m, d))
    left = int(seg[first, 0]) - 1
    for i in range(first, n):
        if i > first:
            left = int(seg[i, 0])
            if left:
                ctrl[0], ctrl[1] = seg[i, 1], seg[i, 2]
        for _ in range(left):
            ccall(a[STEP], (m, d))
    ccall(a[FORWARD], (m, d))  # contacts and their forces at the end of the sample
    qacc = carray(doubles(a[QACC]), 2)
    warnings = carray(ints(a[WARNING]), 1)[0]
    return _observe(a, sigma, xi0, xi1, xi2, arm) + (qacc[0], qacc[1], warnings)


class MujocoPlant(Commanded):
    """The arm on the surface in MuJoCo, stepped one sample at a time; the interface of
    plant.Plant (measure, command, advance, step, k, t, x1, v, f_t, f_n, tau,
    true_joint_state)."""

    def __init__(self, p, free: bool = False):
        mj = _mujoco()  # (params.validate refuses the friction models it cannot apply)
        self.mj = mj
        self.p = p
        self.arm = record_array(plant_record(p))
        self.robot = self.arm
        self.dt, self.substeps = float(p.dt), int(p.mujoco_substeps)
        self.model = mj.MjModel.from_xml_string(mjcf(p))
        self.data = d = mj.MjData(self.model)
        self.sigma = float(p.sigma) if p.friction_model != "none" else 0.0
        site = mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_SITE, END)
        self._body = int(self.model.geom_bodyid[mj.mj_name2id(self.model, mj.mjtObj.mjOBJ_GEOM,
                                                              "tip")])
        self._spec = int(mj.mjtState.mjSTATE_INTEGRATION)
        self._stage = int(mj.mjtStage.mjSTAGE_VEL)
        # the buffers the kernels read and write, held as long as the plant (MjData's arrays
        # are views of memory fixed for the data's life)
        self._saved = np.zeros(mj.mj_stateSize(self.model, self._spec))
        self._wrench = np.zeros(9)
        self._site_xpos = d.site_xpos[site]
        warning = d.warning.number  # int32 counts, a strided view of mjData's warning table
        compiled, why = _mjc.compiled_calls(mj)
        self.calls = "compiled" if compiled else "bindings"
        if not compiled:
            warnings.warn(why, RuntimeWarning, stacklevel=2)
        a = _mjc.address
        self._table = np.array(
            [self.model._address, d._address,
             *(_mjc.functions(mj) if compiled else [0] * len(_mjc.FUNCTIONS)),
             a(d.qpos), a(d.qvel), a(d.qacc), a(d.ctrl), a(d.qfrc_applied),
             a(self._site_xpos), a(d.sensordata), a(self._saved), a(self._wrench),
             warning.ctypes.data + warning.strides[0] * int(mj.mjtWarning.mjWARN_BADQACC)],
            dtype=np.int64)
        self._max_torque, self._max_f_n = float(p.max_torque), float(p.max_normal_force)
        self._max_speed, self._reach = float(p.max_speed), float(p.l1 + p.l2)
        self._noise = NoiseStream(p.seed)
        self.k = 0
        q1, q2, _, _ = surface_joint_state(initial_x1(p), 0.0, self.robot)
        d.qpos[:] = (q1, q2)
        d.qvel[:] = 0.0
        mj.mj_forward(self.model, d)
        self.init_commands(p, free)
        self.sensors = Sensors.of(p)
        self._observe()

    # -- the state -------------------------------------------------------------------------

    def _observe(self) -> None:
        """The true state and the measurement of sample k from the data as it is."""
        xi = self._noise(self.k)
        self._set(_observe(self._table, self.sigma, xi[0], xi[1], xi[2], self.arm), self.k)

    def _set(self, out, k: int) -> None:
        """The true state and the measurement of sample k (through the sensors, if any)."""
        self.x1, self.x2, self.v, self.vz, self.f_n, self.f_t = out[:6]
        self._seen = out[6:11]
        if self.sensors is not None:
            self._seen = self.sensors.sense(self._seen, self.true_joint_state(), k * self.dt)

    def true_joint_state(self) -> tuple[float, float, float, float]:
        q1, q2 = self.data.qpos.tolist()
        qd1, qd2 = self.data.qvel.tolist()
        return q1, q2, qd1, qd2

    # -- sensors ---------------------------------------------------------------------------

    def measure(self) -> Measurement:
        q1, q2, qd1, qd2, f_n = self._seen
        return Measurement(self.k, self.t, q1, q2, qd1, qd2, f_n, *self.tau)

    # -- one sample ------------------------------------------------------------------------

    def _sample_bindings(self, seg, xi) -> tuple:
        """:func:`_sample` through the mujoco package's bindings: the same C functions in the
        same order with the same arguments, for a MuJoCo the compiled calls were not tested
        against."""
        mj, m, d = self.mj, self.model, self.data
        mj.mj_getState(m, d, self._saved, self._spec)
        first = next((i for i in range(len(seg) - 1) if seg[i, 0]), len(seg) - 1)
        d.ctrl[:] = (seg[first, 1], seg[first, 2])
        d.qfrc_applied[:] = 0.0
        if self.sigma != 0.0 and self.f_n != 0.0:
            w, site = self._wrench, self._site_xpos
            w[:] = 0.0
            w[0] = -self.sigma * self.v
            w[6], w[7], w[8] = site[0], site[1], site[2] + TIP_RADIUS
            mj.mj_applyFT(m, d, w[0:3], w[3:6], w[6:9], self._body, d.qfrc_applied)
        mj.mj_forwardSkip(m, d, self._stage, 1)
        mj.mj_implicit(m, d)
        for i in range(first, len(seg)):
            left = int(seg[i, 0]) - (i == first)
            if i > first and left:
                d.ctrl[:] = (seg[i, 1], seg[i, 2])
            for _ in range(left):
                mj.mj_step(m, d)
        mj.mj_forward(m, d)
        warnings = int(d.warning[int(mj.mjtWarning.mjWARN_BADQACC)].number)
        return _observe(self._table, self.sigma, xi[0], xi[1], xi[2], self.arm) + (
            float(d.qacc[0]), float(d.qacc[1]), warnings)

    def advance(self) -> None:
        """Hold each command over its part of sample k (:meth:`Commanded.parts`, rounded to
        ``mujoco_substeps`` MuJoCo steps), each step with the viscous force at the contact
        point; the safety limits of plant.Plant.advance."""
        p = self.p
        xi = self._noise(self.k + 1)
        seg = self.parts()
        steps_of(seg, len(seg), self.substeps, self.step_ns)
        if self.calls == "compiled":
            out = _sample(self._table, self._spec, self._stage, seg, len(seg), self._body,
                          self.sigma, self.v, self.f_n, xi[0], xi[1], xi[2], self.arm)
        else:
            out = self._sample_bindings(seg, xi)
        x1, _, v, _, f_n = out[:5]
        qa1, qa2, warnings = out[11:]
        bad = ""
        if (warnings and self.substeps > 1) or not (isfinite(qa1) and isfinite(qa2)
                                                    and isfinite(x1) and isfinite(v)):
            bad = f"the MuJoCo integration failed at sample {self.k}"
        elif not abs(f_n) <= self._max_f_n:
            bad = (f"normal force |f_n| = {abs(f_n):.1f} N exceeds max_normal_force = "
                   f"{p.max_normal_force} N at sample {self.k + 1} "
                   f"(t = {(self.k + 1) * self.dt:.3f} s)")
        elif not (abs(v) <= self._max_speed and abs(x1) < self._reach):
            bad = (f"end effector at x1 = {x1:.4g} m, v = {v:.4g} m/s beyond "
                   f"max_speed = {p.max_speed} m/s or the reach l1 + l2 at sample {self.k + 1}")
        if bad:
            self.mj.mj_setState(self.model, self.data, self._saved, self._spec)
            self.mj.mj_forward(self.model, self.data)
            self._observe()
            raise SafetyStop(bad + ": stopped")
        self._set(out, self.k + 1)
        if len(seg) == 1:
            self.tau = (float(seg[0, 1]), float(seg[0, 2]))
        else:
            w = seg[:, 0] / self.substeps
            self.tau = (float(w @ seg[:, 1]), float(w @ seg[:, 2]))
        self.k += 1
