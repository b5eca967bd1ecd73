"""What a run reports as its truth, defined once for every path that reports it.

The in-process runner, the batch engine, the bag report and the recorder's task-space topics
all compute the sample times, the end effector's true x1 and v and the desired x1d with the
functions of this module, from the same float64 inputs (the plant's true joint state, which
the bag carries exactly in /ground_truth/joint_states, and the sample index k). So a run
through the node graph and the same run in one process report the same numbers by
construction, whatever the plant (native or MuJoCo) and whatever rounding a plant's own
kernels do inside a sample:

- sample k is at t = k * dt s (the stamp of every message of sample k is k * dt in integer
  nanoseconds, :func:`sample_index` reads k back);
- x1 and v (m, m/s) are eqs 21-22 and the Jacobian of eq 2 applied to the true joint state
  (:func:`task_path`);
- x1d (m) is eq 23 at t (:func:`desired_path`).
"""
from __future__ import annotations

import numpy as np

from ._jit import jit, record
from .model import task_state
from .task import desired_motion


def sample_times(samples: int, dt: float) -> np.ndarray:
    """t = k * dt in s for k = 0..samples."""
    return np.arange(samples + 1) * float(dt)


def stamp_ns(k: int, dt: float) -> int:
    """The stamp of sample k in integer nanoseconds (k * dt, dt rounded to the nanosecond)."""
    return int(k) * round(float(dt) * 1e9)


def sample_index(ns: int, dt: float) -> int:
    """The sample k of a stamp in integer nanoseconds; ValueError for one that names none."""
    step = round(float(dt) * 1e9)
    k, rest = divmod(int(ns), step)
    if rest:
        raise ValueError(f"stamp {ns} ns is not a multiple of the sample time {step} ns")
    return k


@jit
def _task_path(q1, q2, qd1, qd2, robot, x1, v):
    robot = record(robot)
    for i in range(q1.shape[0]):
        s = task_state(q1[i], q2[i], qd1[i], qd2[i], robot)
        x1[i], v[i] = s[0], s[2]


def task_path(q, robot) -> tuple[np.ndarray, np.ndarray]:
    """(x1, v) in m and m/s of the true joint states ``q`` (an (n, 4) array of q1, q2, qd1,
    qd2 in rad and rad/s), by eqs 21-22 and the Jacobian; ``robot`` a model.robot_record (or
    a record that extends it)."""
    q = np.ascontiguousarray(np.asarray(q, dtype=np.float64).reshape(-1, 4))
    x1, v = np.empty(len(q)), np.empty(len(q))
    cols = [np.ascontiguousarray(q[:, i]) for i in range(4)]
    _task_path(*cols, robot, x1, v)
    return x1, v


@jit
def _desired_path(t, amplitude, omega, out):
    for i in range(t.shape[0]):
        d = desired_motion(t[i], amplitude, omega)
        out[0, i], out[1, i], out[2, i] = d[0], d[1], d[2]


def desired_path(t, amplitude: float, omega: float) -> np.ndarray:
    """(x1d, x1d_dot, x1d_ddot) of eq 23 at the times ``t`` (s): a (3, n) array in m, m/s,
    m/s^2."""
    t = np.ascontiguousarray(np.asarray(t, dtype=np.float64).reshape(-1))
    out = np.empty((3, len(t)))
    _desired_path(t, float(amplitude), float(omega), out)
    return out
