"""The nodes' message handling, in process (callbacks called directly), and their start-up
checks of parameters (as separate processes)."""
import math
import subprocess

import pytest

from frictionga_ros.nodes import messages as msg
from benchmarks.procs import Domain, executable

DT = 0.002
NAN = float("nan")


def capture(publisher):
    sent = []
    publisher.publish = sent.append
    return sent


def good_state(k, q=(0.0, -math.pi / 3), qd=(0.0, 0.0)):
    return msg.joint_state(k, DT, q, qd, (0.0, 0.0))


def test_plant_rejects_bad_torque_commands_and_never_applies_them(ros):
    from frictionga_ros.nodes.plant import PlantNode
    node = PlantNode()
    try:
        node.sent = ("x",)
        sent = capture(node.pub_js)
        bad = [msg.JointState(name=["joint1", "joint2", "joint3"], effort=[1.0, 2.0, 3.0]),
               msg.joint_command(0, DT, NAN, 1.0), msg.joint_command(0, DT, math.inf, 1.0),
               msg.JointState(name=["joint1"], effort=[1.0]), msg.joint_command(5, DT, 1.0, 1.0)]
        bad[0].header.stamp = msg.stamp(0, DT)
        for m in bad:
            node.on_command(m)
        assert node.rejected == len(bad) and node.plant.k == 0 and sent == []
        node.on_command(msg.joint_command(0, DT, 1.0, -1.0))
        assert node.plant.k == 1 and node.plant.tau == (1.0, -1.0)
        assert [msg.sample_of(m.header.stamp, DT) for m in sent] == [1]
        node.on_command(msg.joint_command(0, DT, 1.0, -1.0))  # a repeat is not applied twice
        assert node.plant.k == 1 and node.duplicates == 1
    finally:
        node.destroy_node()


def test_controller_rejects_non_finite_joint_states(ros):
    from frictionga_ros.nodes.controller import ControllerNode
    node = ControllerNode()
    try:
        node.started = True
        sent = capture(node.pub)
        node.on_joint_state(good_state(0, q=(NAN, 0.0)))
        node.on_joint_state(msg.joint_state(0, DT, (0.0,), (0.0,), (0.0,)))
        bad_u = msg.wrench(0, DT, math.inf, 0.0)
        node.on_u(bad_u)
        assert node.rejected == 3 and sent == []
        node.on_joint_state(good_state(0))
        node.on_u(msg.wrench(0, DT, 1.0, 0.0))
        assert len(sent) == 1
        (tau1, tau2) = sent[0].effort
        assert math.isfinite(tau1) and math.isfinite(tau2)
        assert msg.sample_of(sent[0].header.stamp, DT) == 0
    finally:
        node.destroy_node()


def test_learner_rejects_bad_measurements(ros):
    from frictionga_ros.nodes.learner import LearnerNode
    node = LearnerNode()
    try:
        node.started = True
        sent = capture(node.pub_u)
        node.on_joint_state(good_state(0, qd=(math.inf, 0.0)))
        w = msg.wrench(0, DT, 0.0, -10.0)
        w.header.frame_id = "world"
        node.on_wrench(w)
        node.on_wrench(msg.wrench(0, DT, 0.0, NAN))
        assert node.rejected == 3 and sent == []
        node.on_joint_state(good_state(0))
        node.on_wrench(msg.wrench(0, DT, 0.0, -10.0))
        assert len(sent) == 1 and math.isfinite(sent[0].wrench.force.x)
    finally:
        node.destroy_node()


def run_node(node, *args, timeout=60):
    dom = Domain()
    try:
        return subprocess.run([executable(node), "--ros-args", *args], capture_output=True,
                              text=True, timeout=timeout, env=dom.env())
    finally:
        dom.release()


@pytest.mark.parametrize("args,words", [
    (["-p", "mu:=-1.0"], "parameter 'mu' = -1.0 is not accepted: it takes a number in [0.0, 10.0]"),
    (["-p", "crossover_probability:=1.5"], "parameter 'crossover_probability'"),
    (["-p", "population:=2.5"], "parameter 'population' = 2.5 is not accepted: it takes an integer"),
    (["-p", "friction_model:=glue"], "parameter 'friction_model' = 'glue'"),
    (["-p", "dt:=0.0"], "parameter 'dt' = 0.0 is not accepted"),
    (["--params-file", "/nonexistent/case9.yaml"], "case9.yaml"),
])
def test_bad_parameters_stop_the_node_with_a_clear_error(args, words):
    proc = run_node("plant", *args)
    assert proc.returncode == 2, proc.stderr
    assert words in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


def test_a_node_without_peers_gives_up_and_says_what_it_waited_for():
    proc = run_node("controller", "-p", "startup_timeout:=1.0")
    assert proc.returncode == 1
    assert "waiting for a subscriber of /joint_command (the plant)" in proc.stderr


def test_a_fresh_inbox_starts_at_the_latest_complete_sample():
    from frictionga_ros.nodes.base import Inbox
    box = Inbox(("js", "fn"), next_k=None)
    box.put("js", 6, "a")
    box.put("js", 7, "b")  # its wrench was lost
    box.put("fn", 6, "v")
    box.put("js", 8, "c")
    assert box.has("js", "fn") and box.next_k == 6  # the only complete one so far
    box = Inbox(("js", "fn"), next_k=None)
    for k in (6, 7, 8):
        box.put("js", k, "x")
        box.put("fn", k, "y")
    assert box.has("js", "fn") and box.next_k == 8 and 7 not in box.items["js"]
    assert box.put("js", 3, "old") is not None  # behind, once started
