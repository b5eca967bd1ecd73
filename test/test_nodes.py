"""The nodes' message handling, in process (callbacks called directly), and their start-up
checks of parameters (as separate processes)."""
import math
import subprocess
import time

import pytest

from frictionga_ros import cdr
from frictionga_ros.nodes import messages as msg
from frictionga_ros.launch.procs import Domain, executable

DT = 0.002
NAN = float("nan")


def capture(publisher):
    """What ``publisher`` is given, as messages (the lock-step streams are published as CDR
    bytes: read back with rclpy's own deserialisation)."""
    from rclpy.serialization import deserialize_message
    sent = []
    publisher.publish = lambda m: sent.append(
        deserialize_message(m, publisher.msg_type) if isinstance(m, bytes) else m)
    return sent


def good_state(k, q=(0.0, -math.pi / 3), qd=(0.0, 0.0)):
    return msg.encode_joint_state(k, DT, q, qd, (0.0, 0.0))


def test_plant_rejects_bad_torque_commands_and_never_applies_them(ros):
    from frictionga_ros.nodes import base
    from frictionga_ros.nodes.plant import PlantNode
    node = PlantNode()
    try:
        sent = capture(node.pub_js)
        bad = [cdr.JointStateCoder(["joint1", "joint2", "joint3"]).encode(0, (), (), (1, 2, 3)),
               msg.encode_joint_command(0, DT, NAN, 1.0),
               msg.encode_joint_command(0, DT, math.inf, 1.0),
               cdr.JointStateCoder(["joint1"]).encode(0, (), (), (1.0,)),
               msg.encode_joint_command(5, DT, 1.0, 1.0)]
        for m in bad:
            node.on_command(m)
        assert node.rejected == len(bad) and node.plant.k == 0 and sent == []
        node.on_command(msg.encode_joint_command(0, DT, 1.0, -1.0))
        assert node.plant.k == 1 and node.plant.tau == (1.0, -1.0)
        assert [msg.sample_of(m.header.stamp, DT) for m in sent] == [1]
        node.on_command(msg.encode_joint_command(0, DT, 1.0, -1.0))  # a repeat is not applied twice
        assert node.plant.k == 1 and node.duplicates == 1
        with pytest.raises(base.NodeExit) as stop:  # beyond the plant's own limit: status 3
            node.on_command(msg.encode_joint_command(1, DT, 9e5, 0.0))
        assert stop.value.status == 3 and "max_torque" in str(stop.value) and node.plant.k == 1
    finally:
        node.destroy_node()


def test_controller_rejects_non_finite_joint_states(ros):
    from frictionga_ros.nodes.controller import ControllerNode
    node = ControllerNode()
    try:
        node.handshake.started = True
        sent = capture(node.pub)
        node.on_joint_state(good_state(0, q=(NAN, 0.0)))
        node.on_joint_state(msg.encode_joint_state(0, DT, (0.0,), (0.0,), (0.0,)))
        bad_u = msg.encode_wrench(0, DT, math.inf, 0.0)
        node.on_u(bad_u)
        assert node.rejected == 3 and sent == []
        node.on_joint_state(good_state(0))
        node.on_u(msg.encode_wrench(0, DT, 1.0, 0.0))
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
        node.handshake.started = True
        sent = capture(node.pub_u)
        node.on_joint_state(good_state(0, qd=(math.inf, 0.0)))
        node.on_wrench(cdr.WrenchStampedCoder("world").encode(0, (0.0, -10.0, 0.0)))
        node.on_wrench(msg.encode_wrench(0, DT, 0.0, NAN))
        assert node.rejected == 3 and sent == []
        node.on_joint_state(good_state(0))
        node.on_wrench(msg.encode_wrench(0, DT, 0.0, -10.0))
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


@pytest.mark.parametrize("node,args,words", [
    ("plant", ["-p", "mu:=-1.0"],
     "parameter 'mu' = -1.0 is not accepted: it takes a number in [0.0, 10.0]"),
    ("learner", ["-p", "crossover_probability:=1.5"], "parameter 'crossover_probability'"),
    ("controller", ["-p", "population:=2.5"],
     "parameter 'population' = 2.5 is not accepted: it takes an integer"),
    ("plant", ["-p", "friction_model:=glue"], "parameter 'friction_model' = 'glue'"),
    ("learner", ["-p", "learner:=nn"], "parameter 'learner' = 'nn'"),
    ("plant", ["-p", "mu:=abc"], "parameter 'mu' = 'abc' is not accepted"),
    ("recorder", ["-p", "dt:=0.0"], "parameter 'dt' = 0.0 is not accepted"),
    ("plant", ["--params-file", "/nonexistent/case9.yaml"], "case9.yaml"),
    # a QoS override, by hand as through run_case.sh (test_outputs): the topic table's QoS
    ("plant", ["-p", "qos_overrides./joint_states.publisher.reliability:=best_effort"],
     "parameter 'qos_overrides./joint_states.publisher.reliability' is not accepted: the "
     "graph's QoS is its topic table's"),
])
@pytest.mark.graph
def test_bad_parameters_stop_the_node_with_a_clear_error(node, args, words):
    proc = run_node(node, *args)
    assert proc.returncode == 2, proc.stderr
    assert words in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout


@pytest.mark.graph
@pytest.mark.parametrize("value", ["abc", "0", "99"])
def test_a_bad_real_time_priority_stops_the_node_with_a_clear_error(value):
    """FRICTIONGA_SCHED_FIFO (process.real_time_scheduling) out of 1-98: exit 2, one line."""
    import os
    proc = subprocess.run([executable("plant")], capture_output=True, text=True, timeout=60,
                          env=dict(os.environ, FRICTIONGA_SCHED_FIFO=value))
    assert proc.returncode == 2, proc.stderr
    assert f"FRICTIONGA_SCHED_FIFO={value!r}: a SCHED_FIFO priority 1-98" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.graph
def test_a_node_without_peers_gives_up_and_says_what_it_waited_for():
    proc = run_node("controller", "-p", "startup_timeout:=1.0")
    assert proc.returncode == 1
    assert "gave up after 1 s waiting for 1 subscribers of /joint_command (the plant)" \
        in proc.stderr, proc.stderr


def test_a_fresh_inbox_starts_at_the_latest_complete_sample():
    from frictionga_ros.nodes.lockstep import Inbox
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


def test_a_paced_plant_counts_its_misses_and_the_stalls_they_come_in():
    """The paced plant's bookkeeping (real_time_factor > 0): misses are samples more than one
    period late, a stretch a run of consecutive misses (one stall and its catching up)."""
    from frictionga_ros.nodes.wallclock import Lateness
    late = Lateness(0.002)
    # on time, a 7 ms stall caught up over three samples, on time, one late sample, early
    for k, by in enumerate([-0.001, 0.0, 0.007, 0.005, 0.003, 0.0015, -0.002, 0.0021, 0.002,
                            -0.0005]):
        late.record(k, by)
    assert (late.misses, late.stretches) == (4, 2)
    assert (late.latest, late.latest_sample) == (0.007, 2)
    assert str(late) == ("4 samples late by more than one period (in 2 stretches), the latest "
                         "by 7.0 ms (sample 2)")


def test_learner_and_controller_never_receive_the_plants_friction_or_noise(ros, tmp_path):
    """Their declared parameters, read over their parameter services as `ros2 param list`
    does, although the case file (case 2) sets mu, sigma and every noise amplitude."""
    from rcl_interfaces.srv import GetParameters, ListParameters
    from rclpy.node import Node
    from frictionga_ros.launch.procs import Procs, node_argv
    from frictionga_ros.core import params
    hidden = {"mu", "sigma", "friction_model", "stribeck_c1", "stribeck_c2", "stribeck_c3",
              "position_variation", "position_wavelength", "noise_x1", "noise_x1dot",
              "noise_f_n", "noise_relative", "f_max_ratio", "stick_velocity"}
    client_node = Node("param_lister")
    names = {}
    try:
        with Procs(tmp_path, ros.domain.env()) as procs:
            procs.domain.release()
            procs.env = ros.domain.env()
            for node in ("learner", "controller", "plant"):
                extra = ("use_sim_time:=true",) if node == "plant" else ()
                procs.start(node, node_argv(node, params.config_dir() / "case2.yaml",
                                            "startup_timeout:=60.0", *extra))
            for node in ("learner", "controller", "plant"):
                cli = client_node.create_client(ListParameters, f"/{node}/list_parameters")
                assert cli.wait_for_service(timeout_sec=60.0), procs.log(node)
                future = call(client_node, cli, ListParameters.Request(), 30.0)
                names[node] = set(future.result().result.names)
            get = client_node.create_client(GetParameters, "/plant/get_parameters")
            assert get.wait_for_service(timeout_sec=30.0)
            future = call(client_node, get, GetParameters.Request(names=["use_sim_time"]), 30.0)
            sim_time = future.result().values[0].bool_value
            # only the plant, asked to, takes /clock: the nodes do not read their clocks. An
            # endpoint's node name comes with its participant's ros_discovery_info, which can
            # arrive after the endpoint itself (_NODE_NAME_UNKNOWN_ until then)
            deadline = time.monotonic() + 30.0
            while True:
                clock_takers = {i.node_name for i in
                                client_node.get_subscriptions_info_by_topic("/clock")}
                if "_NODE_NAME_UNKNOWN_" not in clock_takers or time.monotonic() > deadline:
                    break
                time.sleep(0.1)
    finally:
        client_node.destroy_node()
    assert sim_time is True  # use_sim_time is the user's: set on the command line, read back
    assert clock_takers == {"plant"}
    assert names["plant"] >= {"mu", "sigma", "noise_f_n"}  # the plant has them
    for node in ("learner", "controller"):
        assert names[node] and not names[node] & hidden, (node, names[node] & hidden)
        assert names[node] == {s.name for s in params.rows(node)} | {
            "use_sim_time", "start_type_description_service"}  # and rclpy's own


def call(node, client, request, timeout, resend=2.0):
    """The answered future of a service call, the request sent again every ``resend`` s until
    one is answered: a server can take a request before its response writer has matched the
    client's reader, and a response sent then is lost (rmw_fastrtps; the client's
    wait_for_service does not wait for that match)."""
    import time
    from rclpy.executors import SingleThreadedExecutor
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + timeout
    futures = []
    try:
        while time.monotonic() < deadline:
            futures.append(client.call_async(request))
            again = min(deadline, time.monotonic() + resend)
            while time.monotonic() < again and not any(f.done() for f in futures):
                ex.spin_once(timeout_sec=0.05)
            done = [f for f in futures if f.done()]
            if done:
                return done[0]
    finally:
        ex.remove_node(node)
    raise AssertionError(f"no answer from the parameter service in {timeout} s "
                         f"({len(futures)} requests)")


def test_the_recorder_expects_what_a_node_that_ran_its_whole_run_states_it_published():
    """completeness.expected_now: a whole run's counts, where a lock-step node that states it
    ran its whole run (/frictionga/counts: a learner that resynced published fewer, and may
    have closed fewer windows even without skipping a sample) gives its own count of each of
    its streams; a node stopped early, or a statement of another node's rows, changes
    nothing."""
    from types import SimpleNamespace

    from frictionga_ros import topics
    from frictionga_ros.core import params
    from frictionga_ros.nodes.completeness import Completeness
    p = params.load_case("case1", {"duration": 6.0})
    expected = topics.expected_counts(p)
    best = topics.BEST.name
    u, js = topics.COMPENSATION.name, topics.JOINT_STATES.name
    lock_step = {"/plant": "plant", "/controller": "controller", "/learner": "learner"}
    for stated, want in (
            ({"/learner": {"complete": True, "published": {best: 29, u: 3000}}},
             {best: 29, u: 3000}),
            ({"/learner": {"complete": False, "published": {best: 3, u: 600}}}, {}),
            ({"/learner": {"complete": True, "published": {js: 5}}}, {}),  # not its row
            ({"/plant": {"complete": True, "published": {js: expected[js]}}}, {})):
        ledger = Completeness(SimpleNamespace(parameters=p, lock_step=lock_step), None)
        ledger.stated = stated
        assert ledger.expected_now() == {**expected, **want}, stated


def _recorder_state(rejected: list, free: bool = False):
    """The completeness object of a recorder of a 6 s run of case 1, with what it reads of
    the recorder (Completeness.NODE_USES)."""
    from types import SimpleNamespace

    from frictionga_ros import topics
    from frictionga_ros.core import params
    from frictionga_ros.nodes.completeness import Completeness
    p = params.load_case("case1", {"duration": 6.0, "free_running": free}, node="recorder")
    # its logger keeps the warnings (status.reject's lines) and drops the errors
    logger = SimpleNamespace(warning=lambda line, **_: rejected.append(line),
                             error=lambda line: None)
    rec = SimpleNamespace(lock_step={"/plant": "plant", "/learner": "learner",
                                     "/controller": "controller"}, parameters=p,
                          names={t.name: t.default for t in topics.TABLE}, rejected=0,
                          once_a_second={}, topic_name=lambda row: row.name,
                          get_logger=lambda: logger)
    return Completeness(rec, None)


def _counts(**body):
    import json

    from rclpy.serialization import serialize_message

    from frictionga_ros.nodes import messages as msg
    return serialize_message(msg.String(data=json.dumps(body)))


def test_the_recorder_takes_final_counts_only_of_the_graphs_lock_step_nodes():
    """completeness.counts_of: a statement naming a node that is not one of the graph's
    lock-step nodes, or with counts that are not whole numbers, is not taken (and not
    recorded): only the three nodes' own statements decide completeness."""
    from frictionga_ros import topics
    rejected = []
    rec = _recorder_state(rejected)
    good = {"node": "/learner", "complete": True, "published": {topics.BEST.name: 29},
            "deviations": {"skipped_samples": 873}}
    assert rec.counts_of(_counts(**good))
    assert rec.stated["/learner"]["published"] == {topics.BEST.name: 29}
    for bad in ({**good, "node": "/zz/learner"}, {**good, "node": "/recorder"},
                {**good, "published": {topics.BEST.name: -1}}, {**good, "published": {topics.BEST.name: 2.5}},
                {**good, "complete": "yes"}, {"node": "/plant"}):
        assert not rec.counts_of(_counts(**bad)), bad
    assert len(rejected) == 6 and all(": not recorded" in w for w in rejected), rejected
    assert rec.node.rejected == 6
    assert list(rec.stated) == ["/learner"]


def test_an_end_of_run_statement_no_node_of_the_run_can_make_is_not_taken():
    """The attack of a stranger named plant: its statement of a shorter run, of counts beyond
    the run's, or a controller's shortfall without a deviation, is not taken (the bag waits
    for the run's own, and counts it as a deviation); a second, different statement for one
    node stops the recorder (status 4); free running, a controller may publish fewer."""
    import pytest

    from frictionga_ros import topics
    from frictionga_ros.nodes.runtime import NodeExit
    rejected = []
    rec = _recorder_state(rejected)
    s = rec.node.parameters.samples  # 3,000
    plant = {row: n for row, n in rec.expected.items()
             if topics.BY_NAME[row].publisher == "plant"}
    whole = {"node": "/plant", "complete": True, "published": plant, "deviations": {}}
    for bad in ({**whole, "published": {**plant, topics.JOINT_STATES.name: 1000}},  # shorter
                {**whole, "published": {**plant, topics.CLOCK.name: s + 2}},  # beyond
                {**whole, "published": {**plant, topics.JOINT_COMMAND.name: s}},  # not its row
                {"node": "/controller", "complete": True,
                 "published": {topics.JOINT_COMMAND.name: 100}, "deviations": {}}):
        assert not rec.counts_of(_counts(**bad)), bad
    assert rec.inconsistent == 4 and all("cannot be true" in w for w in rejected), rejected
    assert rec.counts_of(_counts(**whole))
    assert rec.counts_of(_counts(**whole))  # the same statement again: taken
    with pytest.raises(NodeExit) as stop:
        rec.counts_of(_counts(**{**whole, "deviations": {"x": 1}}))
    assert stop.value.status == 4 and "two different end-of-run statements" in str(stop.value)
    free = _recorder_state([], free=True)
    assert free.counts_of(_counts(
        node="/controller", complete=True, published={topics.JOINT_COMMAND.name: 2500},
        deviations={}))
