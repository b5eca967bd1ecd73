"""The arm for 3D tools: the URDF from the parameter table (what a URDF parser reads of it), its
TF against the model's kinematics, the shipped URDF and Foxglove layout."""
import json
import re

import numpy as np
import pytest

from conftest import ROOT, case
from frictionga_ros import topics
from frictionga_ros.core import description as D
from frictionga_ros.core.model import forward_kinematics, inverse_kinematics, robot_record


def rotate(q, v):
    """v rotated by the unit quaternion q = (x, y, z, w)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    v = np.asarray(v, float)
    return v + 2.0 * np.cross(u, np.cross(u, v) + w * v)


def compose(chain, frames):
    """Position and rotation of ``frames[-1]`` in ``frames[0]`` along (parent, child, t, q)."""
    by_child = {c: (p, np.array(t), q) for p, c, t, q in chain}
    pos = np.zeros(3)
    for child in reversed(frames[1:]):
        parent, t, q = by_child[child]
        pos = rotate(q, pos) + t
    return pos


def test_the_urdf_is_what_a_parser_reads_two_revolute_joints_of_the_table_s_lengths():
    from urdf_parser_py.urdf import URDF
    p = case("case1", l1=0.55, l2=0.35, m1=2.5, m2=1.5)
    robot = URDF.from_xml_string(D.urdf(p))
    joints = {j.name: j for j in robot.joints}
    revolute = [j.name for j in robot.joints if j.type == "revolute"]
    assert revolute == ["joint1", "joint2"]
    assert joints["joint2"].origin.xyz == [0.0, 0.0, 0.55]
    assert joints["end_effector_fixed"].origin.xyz == [0.0, 0.0, 0.35]
    assert list(joints["joint1"].axis) == [0.0, 1.0, 0.0]
    assert joints["joint1"].limit.effort == p.max_torque
    links = {link.name: link for link in robot.links}
    assert links["link1"].inertial.mass == 2.5 and links["link2"].inertial.mass == 1.5
    assert joints["world_to_surface"].origin.xyz == [0.0, 0.0, p.surface_x2]
    assert {"world", "base_link", "link1", "link2", "end_effector", "surface"} <= set(links)


@pytest.mark.parametrize("x1", [-0.346, 0.0, 0.2])
def test_tf_puts_the_end_effector_where_the_model_does_x1_along_x_x2_up(x1):
    p = case("case1")
    robot = robot_record(p)
    q1, q2 = inverse_kinematics(x1, p.surface_x2, robot)
    chain = D.static_transforms(p) + D.link_transforms(q1, q2, p)
    ee = compose(chain, ["base_link", "link1", "link2", "end_effector"])
    fx1, fx2 = forward_kinematics(q1, q2, robot)
    assert ee == pytest.approx([fx1, 0.0, fx2], abs=1e-12)
    assert ee[2] == pytest.approx(p.surface_x2, abs=1e-9)  # on the surface: z = l
    # the surface frame: origin at z = l, its y (the wrench's f_n axis) along world z
    (_, _, t, q), = [c for c in D.static_transforms(p) if c[1] == "surface"]
    assert t == (0.0, 0.0, p.surface_x2)
    assert rotate(q, [0, 1, 0]) == pytest.approx([0, 0, 1], abs=1e-12)
    assert rotate(q, [1, 0, 0]) == pytest.approx([1, 0, 0], abs=1e-12)


def test_the_shipped_urdf_is_the_generated_one():
    """config/frictionga_arm.urdf cannot drift from the table: `frictionga urdf` writes it."""
    assert (ROOT / "config" / "frictionga_arm.urdf").read_text() == D.urdf(case("case1"))


def test_the_foxglove_layout_reads_topics_of_the_table():
    layout = json.loads((ROOT / "config" / "foxglove_layout.json").read_text())
    text = json.dumps(layout)
    used = set(re.findall(r'"(/[a-z_/]+?)(?:\.|")', text))
    names = {t.default for t in topics.TABLE}
    assert used and used <= names, used - names
    assert {"/robot_description", "/ground_truth/task_position", "/ground_truth/task_force",
            "/learner/best"} <= used
    panels = set(layout["configById"])
    placed = set(re.findall(r'"([A-Za-z0-9]+![a-z0-9]+)"', json.dumps(layout["layout"])))
    assert placed == panels
