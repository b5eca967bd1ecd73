"""The node graph end to end, as a user runs it: scripts/run_case.sh case1, then the bag.

One run of the whole learning period (5,000 samples) serves every test in this module.
"""
import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml

from frictionga_ros.core import params
from frictionga_ros.analysis import runner

from conftest import differing, truth_differs

ROOT = Path(__file__).resolve().parent.parent
PER_SAMPLE = {"/clock": 5001, "/joint_states": 5001, "/contact_wrench": 5001,
              "/ground_truth/joint_states": 5001, "/ground_truth/contact_wrench": 5001,
              "/joint_command": 5000, "/friction_compensation": 5000, "/learner/candidate": 5000}


def test_graph_equals_the_library_bit_for_bit(case1_run):
    """Every number of summary.json (static_fit included) from the bag equals the in-process
    run's, and so do the per-sample t, x1, v and x1d (core.truth: one definition)."""
    s = json.loads((case1_run / "summary.json").read_text())
    lib = runner.run(params.load_case("case1", {"seed": 0}))
    assert len(s["generations"]) == 50
    assert differing(s, lib.summary()) == []
    assert truth_differs(case1_run / "bag", lib.trace) == []


def test_every_node_s_last_messages_were_acknowledged_before_any_peer_left(case1_run):
    """Each node waits at the end until its subscribers acknowledged what it published; a
    peer that left without acknowledging would keep it waiting until its flush's time ran out
    and it logged so. Every peer outlives its last message by two heartbeats (runtime's way
    out), so no node of a whole run logs it."""
    logs = {log.stem: log.read_text() for log in (case1_run / "logs").glob("*.log")}
    assert set(logs) == {"plant", "controller", "learner", "recorder", "zygote"}
    assert logs.pop("zygote") == ""  # the nodes' modules and kernels loaded without a word
    assert [n for n, text in logs.items() if "not acknowledged" in text] == []


def test_bag_through_an_independent_reader(case1_run):
    """mcap + mcap-ros2-support, not the code that wrote the bag."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    (mcap_file,) = (case1_run / "bag").glob("*.mcap")
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            assert summary.schemas[ch.schema_id].encoding == "ros2msg"
        stamps = {t: [] for t in PER_SAMPLE}
        for schema, channel, message, decoded in reader.iter_decoded_messages(
                topics=list(PER_SAMPLE)):
            st = decoded.clock if channel.topic == "/clock" else decoded.header.stamp
            stamps[channel.topic].append(st.sec * 1_000_000_000 + st.nanosec)
    for topic, n in PER_SAMPLE.items():
        ns = np.array(stamps[topic])
        assert len(ns) == n, topic
        assert ns[0] == 0 and np.all(np.diff(ns) == 2_000_000), topic


def test_metadata_agrees_with_the_mcap_and_carries_the_parameters(case1_run):
    from mcap.reader import make_reader
    meta = yaml.safe_load((case1_run / "bag" / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    (mcap_file,) = (case1_run / "bag").glob("*.mcap")
    with open(mcap_file, "rb") as f:
        summary = make_reader(f).get_summary()
    by_topic = {summary.channels[c].topic: n
                for c, n in summary.statistics.channel_message_counts.items()}
    for t in info["topics_with_message_count"]:
        name = t["topic_metadata"]["name"]
        assert by_topic.get(name, 0) == t["message_count"], name
        assert t["topic_metadata"]["offered_qos_profiles"], name
        assert t["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "reliable"
    custom = info["custom_data"]
    assert custom["frictionga.complete"] == "true"
    assert json.loads(custom["frictionga.params"])["mu"] == 0.5
    assert by_topic["/frictionga/parameters"] >= 3  # plant, learner, controller (+ recorder)


def test_run_case_writes_figures_and_summaries(case1_run):
    for f in ("summary.json", "summary.md", "figures/tracking.png", "figures/learning.png",
              "logs/plant.log", "logs/learner.log", "logs/controller.log", "logs/recorder.log"):
        assert (case1_run / f).is_file(), f
    for node in ("plant", "learner", "controller", "recorder"):
        assert "Traceback" not in (case1_run / "logs" / f"{node}.log").read_text()
    assert "run complete: 5000 samples" in (case1_run / "logs" / "plant.log").read_text()


def test_a_report_without_figures_has_the_same_summary(case1_run, tmp_path, capsys):
    """--no-figures (frictionga report, and frictionga run / run_case.sh, which the other
    graph tests use): summary.json and summary.md, no figures, the same numbers."""
    from frictionga_ros.cli import main
    out = tmp_path / "plain"
    assert main(["report", str(case1_run / "bag"), "--out", str(out), "--no-figures"]) == 0
    assert "and no figures" in capsys.readouterr().out
    assert not (out / "figures").exists() and "![" not in (out / "summary.md").read_text()
    assert differing(json.loads((out / "summary.json").read_text()),
                     json.loads((case1_run / "summary.json").read_text())) == []


def test_report_refuses_to_overwrite_nothing_on_bad_bags(tmp_path, case1_run):
    from frictionga_ros.cli import main
    out = tmp_path / "rep"
    assert main(["report", str(tmp_path), "--out", str(out)]) == 2  # not a bag
    assert not out.exists()


def test_the_bag_carries_the_robot_its_tf_diagnostics_and_log(case1_run):
    """robot_description (a URDF a parser loads), tf_static, tf at one per sample (the links
    where the model puts them), /diagnostics of every node, their /rosout lines: read with the
    independent mcap reader."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from urdf_parser_py.urdf import URDF
    (mcap_file,) = (case1_run / "bag").glob("*.mcap")
    got = {t: [] for t in ("/robot_description", "/tf_static", "/tf", "/diagnostics",
                           "/rosout", "/joint_states", "/ground_truth/task_position",
                           "/ground_truth/task_force")}
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, _m, decoded in reader.iter_decoded_messages(topics=list(got)):
            got[channel.topic].append(decoded)
    (desc,) = got["/robot_description"]
    robot = URDF.from_xml_string(desc.data)
    assert [j.name for j in robot.joints if j.type == "revolute"] == ["joint1", "joint2"]
    (static,) = got["/tf_static"]
    assert {(t.header.frame_id, t.child_frame_id) for t in static.transforms} == {
        ("world", "base_link"), ("world", "surface"), ("link2", "end_effector")}
    assert len(got["/tf"]) == 5001 == len(got["/joint_states"])
    p = params.load_case("case1", {"seed": 0})
    for tf, js in list(zip(got["/tf"], got["/joint_states"]))[::997]:
        a, b = tf.transforms[0].header.stamp, js.header.stamp
        assert (a.sec, a.nanosec) == (b.sec, b.nanosec)
        (l1,), (l2,) = [[t.transform for t in tf.transforms if t.child_frame_id == c]
                        for c in ("link1", "link2")]
        # rotations about y by q1, q2 (sin(q/2) in y): the joint angles of the joint state
        assert 2 * np.arctan2(l1.rotation.y, l1.rotation.w) == pytest.approx(js.position[0])
        assert 2 * np.arctan2(l2.rotation.y, l2.rotation.w) == pytest.approx(js.position[1])
        assert l2.translation.z == p.l1
    assert len(got["/ground_truth/task_position"]) == 5001 == len(got["/ground_truth/task_force"])
    last = got["/ground_truth/task_force"][-1].vector
    assert last.y == 10.0 and last.z == pytest.approx(last.x - 10.0)
    s = json.loads((case1_run / "summary.json").read_text())
    err = max(abs(m.vector.z) for m in got["/ground_truth/task_position"])
    assert err == pytest.approx(s["position_error_max"], rel=1e-6)
    names = {st.name for m in got["/diagnostics"] for st in m.status}
    assert names == {f"frictionga_ros: /{n}" for n in ("plant", "controller", "learner",
                                                         "recorder")}
    final = {st.name: st for m in got["/diagnostics"] for st in m.status}  # each node's last
    for n in ("plant", "controller", "learner"):
        st = final[f"frictionga_ros: /{n}"]
        assert st.level == 0 and dict((kv.key, kv.value) for kv in st.values)["state"] == \
            "finished", n
    lines = {(m.name, m.msg.split(":")[0]) for m in got["/rosout"]}
    assert ("plant", "run complete") in lines and ("controller", "run complete") in lines
    assert {m.name for m in got["/rosout"]} <= {"plant", "controller", "learner", "recorder"}


@pytest.mark.graph
def test_two_graphs_in_one_domain_under_two_namespaces_each_equal_to_the_library(tmp_path):
    """scripts/run_case.sh --namespace /a and --namespace /b at once in one ROS domain, with
    different seeds: each graph's result is its own in-process run's, bit for bit. /b's
    nodes are each an interpreter of their own (FRICTIONGA_FORK=0), /a's forked from the
    zygote: the two ways of starting a node give the same results."""
    from frictionga_ros.launch.procs import Domain
    dom = Domain()
    env = dom.env(dict(os.environ))
    runs = {}
    try:
        for ns, seed in (("/a", "1"), ("/b", "2")):
            runs[ns] = subprocess.Popen(
                [str(ROOT / "scripts" / "run_case.sh"), "--namespace", ns, "case1",
                 str(tmp_path / ns.strip("/")), seed, "--", "-p", "duration:=2.0"],
                env=dict(env, FRICTIONGA_FORK="0" if ns == "/b" else "1"),
                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        outs = {ns: proc.communicate(timeout=300)[0] for ns, proc in runs.items()}
    finally:
        for proc in runs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=30)
        dom.release()
    for ns, seed in (("/a", 1), ("/b", 2)):
        assert runs[ns].returncode == 0, outs[ns]
        assert f"in ROS domain {env['ROS_DOMAIN_ID']}, namespace {ns}" in outs[ns]
        out = tmp_path / ns.strip("/")
        s = json.loads((out / "summary.json").read_text())
        lib = runner.run(params.load_case("case1", {"seed": seed, "duration": 2.0}))
        assert len(s["generations"]) == 10
        assert s["generations"] == lib.history
        meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())
        info = meta["rosbag2_bagfile_information"]
        topics = {t["topic_metadata"]["name"] for t in info["topics_with_message_count"]}
        assert f"{ns}/joint_states" in topics and "/joint_states" not in topics
        assert info["custom_data"]["frictionga.namespace"] == ns
        assert "rejected" not in (out / "logs" / "plant.log").read_text().replace(
            "0 commands rejected", "")
        assert (out / "logs" / "zygote.log").exists() == (ns == "/a")


@pytest.mark.graph
def test_a_remapped_graph_records_and_reports_the_remapped_names(tmp_path):
    """Every node with the same remap (-r joint_states:=arm/joint_states): the recorder
    resolves it as rclpy does, records /arm/joint_states, and the report reads the run."""
    from conftest import node_logs, run_case
    out = tmp_path / "remapped"
    proc = run_case(["case1", out, "3", "--", "-p", "duration:=1.0",
                     "-r", "joint_states:=arm/joint_states"])
    assert proc.returncode == 0, proc.stdout + proc.stderr + node_logs(out)
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())
    info = meta["rosbag2_bagfile_information"]
    topics = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert topics["/arm/joint_states"] == 501 and "/joint_states" not in topics
    assert json.loads(info["custom_data"]["frictionga.topics"])["joint_states"] == \
        "/arm/joint_states"
    s = json.loads((out / "summary.json").read_text())
    lib = runner.run(params.load_case("case1", {"seed": 3, "duration": 1.0}))
    assert s["generations"] == lib.history
