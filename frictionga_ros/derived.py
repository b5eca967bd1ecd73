"""The topics the recorder derives from what it recorded and writes into the bag itself, in
one place: /tf_static once, the links' /tf of each /joint_states (the URDF's kinematics,
core.description), and the task-space position and force of each ground-truth sample (x1 and
x1d as the report computes them, core.truth). ROS-free: CDR bytes in, CDR bytes out."""
from __future__ import annotations

from types import SimpleNamespace

from . import cdr, topics
from .core import description, params
from .core.model import robot_record
from .core.truth import desired_path, sample_index, task_path

#: the run's parameters the derived topics need: the plant's geometry, the controller's task
ROBOT = ("l1", "l2", "m1", "m2", "gravity", "surface_x2", "x1d_amplitude", "x1d_omega",
         "f_n_desired")


def robot_of(controller: dict, plant: dict):
    """The run's ROBOT values from the controller's and the plant's parameter sets (the
    plant's win where both have one), or None while one of them is missing."""
    values = {**controller, **plant}
    return SimpleNamespace(**values) if all(k in values for k in ROBOT) else None


def warm_up() -> None:
    """Compile (or load from numba's cache) the kernels, so that no message waits for them."""
    task_path([(0.1, -1.0, 0.0, 0.0)], robot_record(params.validate({})))
    desired_path([0.0], 0.3, 0.5)


def joint_positions(data: bytes) -> tuple[float, float]:
    """(q1, q2) of a JointState's CDR; NaN for a message that is not one of two joints."""
    try:
        pos = cdr.JOINT_STATE.decode(data)[4]
    except cdr.CdrError:
        pos = ()
    return (pos[0], pos[1]) if len(pos) == 2 else (float("nan"), float("nan"))


def normal_force(data: bytes) -> float:
    """force.y of a WrenchStamped's CDR (f_n); NaN for a message that is not one."""
    try:
        return cdr.WRENCH.decode(data)[3][1]
    except cdr.CdrError:
        return float("nan")


class Derived:
    """What is pending to be derived, and the derivation once the run's geometry is known."""

    def __init__(self, dt: float):
        self.dt = dt
        self.tf: list[tuple[int, float, float]] = []  # (stamp ns, q1, q2) of /joint_states
        self.task: list[tuple[topics.Topic, int, float]] = []  # ground truth x1 or f_n
        self.kinematics = None  # the robot's record, once the geometry is known

    def __bool__(self) -> bool:
        return bool(self.tf or self.task)

    def recorded(self, row: topics.Topic, ns: int, data: bytes) -> None:
        """A message the recorder wrote: keep what derives from it."""
        if row is topics.JOINT_STATES:
            self.tf.append((ns, *joint_positions(data)))
        elif row is topics.TRUE_JOINT_STATES:
            self.task.append((topics.TASK_POSITION, ns, joint_positions(data)))
        elif row is topics.TRUE_WRENCH:
            self.task.append((topics.TASK_FORCE, ns, normal_force(data)))

    def take(self, robot) -> list[tuple[topics.Topic, int, bytes]]:
        """(row, stamp ns, CDR) of everything derived since the last call, /tf_static first
        on the first call; nothing while ``robot`` (the run's ROBOT values) is None."""
        if robot is None:
            return []
        out = []
        if self.kinematics is None:
            out.append((topics.TF_STATIC, 0,
                        cdr.tf_message(0, description.static_transforms(robot))))
            self.kinematics = robot_record(robot)
        pending, self.tf = self.tf, []
        out += [(topics.TF, ns, cdr.tf_message(ns, description.link_transforms(q1, q2, robot)))
                for ns, q1, q2 in pending]
        pending, self.task = self.task, []
        at = [i for i, (row, _, _) in enumerate(pending) if row is topics.TASK_POSITION]
        x1 = task_path([(*pending[i][2], 0.0, 0.0) for i in at], self.kinematics)[0]
        x1d = desired_path([sample_index(pending[i][1], self.dt) * self.dt for i in at],
                           robot.x1d_amplitude, robot.x1d_omega)[0]
        position = {i: (float(a), float(b), float(a - b)) for i, a, b in zip(at, x1, x1d)}
        for i, (row, ns, value) in enumerate(pending):
            vec = position[i] if row is topics.TASK_POSITION else (
                abs(value), robot.f_n_desired, abs(value) - robot.f_n_desired)
            out.append((row, ns, cdr.VECTOR3.encode(ns, vec)))
        return out
