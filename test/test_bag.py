"""Recording, playback and the report's handling of bags that are not what it needs."""
import shutil
import signal
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from frictionga_ros.bagfile import BagError
from frictionga_ros.core import params
from frictionga_ros.cli import main
from frictionga_ros.launch.procs import Procs, node_argv, start_graph
from conftest import statuses, wait_for


def bag_messages(bag, topics):
    from rosbags.highlevel import AnyReader
    with AnyReader([Path(bag)]) as r:
        conns = [c for c in r.connections if c.topic in topics]
        return [(c.topic, r.deserialize(raw, c.msgtype)) for c, _t, raw in r.messages(conns)]


def test_player_republishes_a_recorded_run(ros, case1_run, tmp_path):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from frictionga_ros.nodes import messages as msg
    from frictionga_ros import topics
    wanted = ["/joint_states", "/learner/best"]
    node = Node("player_listener")
    got = {t: [] for t in wanted}
    # KEEP_ALL: a reader that falls behind (the machine busy) keeps every sample rather than
    # replace the oldest of a full history
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    keep_all = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL)
    for t in wanted:
        node.create_subscription(msg.type_of(topics.row(t)), t, got[t].append, keep_all)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    env_dom = ros.domain
    with Procs(tmp_path, env_dom.env()) as procs:
        procs.domain.release()  # play in this process's domain
        procs.env = env_dom.env()
        procs.start("player", [node_argv("player", params.config_dir() / "case1.yaml")[0],
                               "--ros-args", "-p", f"bag:={case1_run / 'bag'}", "-p", "rate:=2.0",
                               "-p", "topics:=" + ",".join(wanted),
                               "-p", "wait_for_subscribers:=1"])
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and (len(got["/joint_states"]) < 5001
                                               or len(got["/learner/best"]) < 50):
            ex.spin_once(timeout_sec=0.05)
        status = procs.wait(30)
    node.destroy_node()
    assert status["player"] == 0, procs.log("player")
    want = bag_messages(case1_run / "bag", wanted)
    for t in wanted:
        rec = [m for topic, m in want if topic == t]
        assert len(got[t]) == len(rec), t
    for a, b in zip(got["/joint_states"], [m for t, m in want if t == "/joint_states"]):
        assert (a.header.stamp.sec, a.header.stamp.nanosec) == (b.header.stamp.sec,
                                                                 b.header.stamp.nanosec)
        assert list(a.position) == list(b.position)
    assert [list(m.data) for m in got["/learner/best"]] == \
        [list(m.data) for t, m in want if t == "/learner/best"]


@pytest.mark.graph
def test_sigint_to_the_recorder_leaves_a_readable_bag(tmp_path):
    from mcap.reader import make_reader
    cfg = params.config_dir() / "case1.yaml"
    bag = tmp_path / "bag"
    with Procs(tmp_path / "logs") as procs:
        # paced at real time, so that the run is under way for 4 s however fast the machine
        start_graph(procs, cfg, "real_time_factor:=1.0", "progress_period:=0.5",
                    "duration:=4.0", bag=bag)
        wait_for(lambda: "sample 1000 " in procs.log("plant"), 90, "the run to be under way")
        procs.signal("recorder", signal.SIGINT)
        status = procs.wait(60)
    expected = {"recorder": 0, "learner": 0, "controller": 0, "plant": 0}
    assert status == expected, statuses(status, expected, tmp_path / "logs")
    assert "Traceback" not in procs.log("recorder")
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["custom_data"]["frictionga.complete"] == "false"
    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        summary = make_reader(f).get_summary()
    by_topic = {summary.channels[c].topic: n
                for c, n in summary.statistics.channel_message_counts.items()}
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert 0 < counts["/joint_states"] < 2001  # fewer than the run's samples
    assert all(by_topic.get(t, 0) == n for t, n in counts.items())
    assert len(bag_messages(bag, ["/joint_states"])) == counts["/joint_states"]
    with pytest.raises(BagError, match="INCOMPLETE"):
        from frictionga_ros.analysis import report
        report.read(bag)


def _keep(out):
    out.mkdir()
    (out / "summary.json").write_text("keep me")


@pytest.mark.parametrize("kind", ["file", "empty_dir", "other_graph", "truncated", "no_metadata"])
def test_report_rejects_what_is_not_a_complete_bag(tmp_path, case1_run, capsys, kind):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    bag = tmp_path / "bag"
    if kind == "file":
        bag.write_text("not a bag")
    elif kind == "empty_dir":
        bag.mkdir()
    elif kind == "other_graph":
        store = get_typestore(Stores.ROS2_JAZZY)
        with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
            c = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
            w.write(c, 1, store.serialize_cdr(store.types["std_msgs/msg/String"](data="hi"),
                                              "std_msgs/msg/String"))
    else:
        shutil.copytree(case1_run / "bag", bag)
        (mcap_file,) = bag.glob("*.mcap")
        if kind == "truncated":
            data = mcap_file.read_bytes()
            mcap_file.write_bytes(data[: len(data) // 2])
        else:
            (bag / "metadata.yaml").unlink()
    out = tmp_path / "out"
    _keep(out)
    assert main(["report", str(bag), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    expected = {"file": "is not a rosbag2 bag folder", "empty_dir": "no metadata.yaml",
                "other_graph": "missing topics /joint_states", "truncated": "damaged",
                "no_metadata": "INCOMPLETE"}[kind]
    assert expected in err
    assert sorted(p.name for p in out.iterdir()) == ["summary.json"]
    assert (out / "summary.json").read_text() == "keep me"


def test_report_never_replaces_a_report_without_force(case1_run, tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["report", str(case1_run / "bag"), "--out", str(out)]) == 0
    before = (out / "summary.json").read_text()
    (out / "summary.json").write_text(before + " ")
    assert main(["report", str(case1_run / "bag"), "--out", str(out)]) == 2
    assert "holds a report already" in capsys.readouterr().err
    assert (out / "summary.json").read_text() == before + " "
    assert main(["report", str(case1_run / "bag"), "--out", str(out), "--force"]) == 0
    assert (out / "summary.json").read_text() == before


@pytest.mark.parametrize("rate", ["1.0"])
def test_a_plain_subscriber_gets_every_joint_state_at_the_recorded_pace_without_a_profile(
        case1_run, tmp_path, rate):
    """The README's playback, as a user runs it with no Fast DDS profile of any kind: the
    player loads its own writer settings (config/fastdds_writers.xml), so it keeps the
    recorded pace; asserted on counts, the pace logged (measured: see the README)."""
    import json
    import os
    import sys
    from frictionga_ros.launch.procs import executable
    env = {k: v for k, v in os.environ.items()
           if k not in ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")}
    listener = Path(__file__).resolve().parent.parent / "benchmarks" / "listener.py"
    with Procs(tmp_path, env) as procs:
        procs.start("listener", [sys.executable, str(listener), "/joint_states", "5001", "90"])
        procs.start("player", [executable("player"), "--ros-args", "-p",
                               f"bag:={case1_run / 'bag'}", "-p", f"rate:={rate}", "-p",
                               "topics:=joint_states,clock", "-p", "wait_for_subscribers:=1"])
        status = procs.wait(120)
    assert status == {"listener": 0, "player": 0}, procs.log("player") + procs.log("listener")
    got = json.loads(procs.log("listener").strip().splitlines()[-1])
    assert got["count"] == 5001, got
    span = got["last"] - got["first"]
    print(f"played the 10 s bag at rate {rate} in {span:.2f} s to a plain subscriber")
    assert "played 10002 messages" in procs.log("player")


def _play(case1_run, tmp_path, want, *settings, stop_after=False, timeout=90):
    """The player at rate 2 with ``settings`` to a plain listener of /joint_states that waits
    for ``want`` messages; with ``stop_after``, SIGINT to the player once the listener is done.
    (At rate 0 a Python listener falls behind the player and its KEEP_LAST history drops the
    oldest: 3,790 and 3,941 of 4,001 in 2 of 4 runs here; see the player's docstring.)"""
    import json
    import sys
    from frictionga_ros.launch.procs import executable
    listener = Path(__file__).resolve().parent.parent / "benchmarks" / "listener.py"
    with Procs(tmp_path) as procs:
        procs.start("listener", [sys.executable, str(listener), "/joint_states", str(want),
                                 str(timeout)])
        argv = [executable("player"), "--ros-args", "-p", f"bag:={case1_run / 'bag'}", "-p",
                "topics:=joint_states", "-p", "wait_for_subscribers:=1", "-p", "rate:=2.0"]
        for item in settings:
            argv += ["-p", item]
        procs.start("player", argv)
        if stop_after:
            procs.wait(120, ["listener"])
            procs.signal("player", signal.SIGINT)
        status = procs.wait(120)
        got = json.loads(procs.log("listener").strip().splitlines()[-1])
        return status, got, procs.log("player")


def test_the_player_starts_at_an_offset_and_loops(case1_run, tmp_path):
    status, got, log = _play(case1_run, tmp_path / "offset", 4001, "start_offset:=2.0")
    assert status == {"listener": 0, "player": 0} and got["count"] == 4001, log
    assert "played 4001 messages" in log
    status, got, log = _play(case1_run, tmp_path / "loop", 1503, "loop:=true",
                             "start_offset:=9.0", stop_after=True)
    assert got["count"] == 1503 and status["player"] == 0, log  # 501 a pass: 3 passes
    assert "Traceback" not in log
    # an offset beyond the bag: refused before anything is played (no listener needed)
    from frictionga_ros.launch.procs import executable
    with Procs(tmp_path / "beyond") as procs:
        procs.start("player", [executable("player"), "--ros-args", "-p",
                               f"bag:={case1_run / 'bag'}", "-p", "start_offset:=11.0"])
        status = procs.wait(60)
        log = procs.log("player")
    assert status == {"player": 2} and "parameter 'start_offset' = 11.0 s" in log, log


def test_a_bag_re_recorded_from_its_playback_reports_the_original_numbers(case1_run, tmp_path):
    """Every recorded topic played (at the recorded pace, which the recorder keeps up with as
    it does with the graph) into a recorder of its own, then `frictionga
    report` on the new bag: every number of summary.json equal to the original run's."""
    import json
    from frictionga_ros.launch.procs import executable
    from conftest import differing
    bag = tmp_path / "again"
    with Procs(tmp_path / "logs") as procs:
        procs.start("recorder", node_argv("recorder", params.config_dir() / "case1.yaml",
                                          f"path:={bag}", "wait_for:=learner,controller,recorder"))
        procs.start("player", [executable("player"), "--ros-args", "-p",
                               f"bag:={case1_run / 'bag'}", "-p", "rate:=1.0", "-p",
                               "wait_for_subscribers:=1", "-p", "wait_for_all_topics:=true"])
        status = procs.wait(120)
    assert status == {"recorder": 0, "player": 0}, statuses(status, {"recorder": 0, "player": 0},
                                                           tmp_path / "logs")
    assert main(["report", str(bag), "--out", str(tmp_path / "report")]) == 0
    again = json.loads((tmp_path / "report" / "summary.json").read_text())
    original = json.loads((case1_run / "summary.json").read_text())
    assert differing(again, original) == []


def _file_messages(path):
    """The Message records on disk of an MCAP file that may not be finished."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader
    with open(path, "rb") as f:
        out = []
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Message):
                    out.append(record)
        except Exception:  # noqa: BLE001 - the unfinished end of the file
            pass
        return out


def test_bag_writer_checkpoints_what_it_holds_and_closes_into_a_rosbag2_bag(tmp_path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, \
        QosReliability, QosTime
    from rosbags.typesys import Stores, get_typestore
    from frictionga_ros.bagfile import BagWriter, custom_data, metadata
    store = get_typestore(Stores.ROS2_JAZZY)
    string = store.types["std_msgs/msg/String"]
    never = QosTime(sec=9223372036, nsec=854775807)
    qos = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL,
              never, never, QosLiveliness.AUTOMATIC, never, False)
    w = BagWriter(tmp_path / "bag")
    w.set_custom_data("frictionga.samples", "150")
    w.open()
    cid = w.add_connection("/chatter", "std_msgs/msg/String", typestore=store,
                           offered_qos_profiles=[qos])
    for i in range(100):
        w.write(cid, 1000 + i, store.serialize_cdr(string(data=f"m{i}"), "std_msgs/msg/String"))
    mcap_file = tmp_path / "bag" / "bag.mcap"
    assert len(_file_messages(mcap_file)) == 0  # held in the writer's pending chunk
    w.checkpoint()
    on_disk = _file_messages(mcap_file)
    assert [m.log_time for m in on_disk] == list(range(1000, 1100))
    for i in range(100, 150):
        w.write(cid, 1000 + i, store.serialize_cdr(string(data=f"m{i}"), "std_msgs/msg/String"))
    w.close()
    with AnyReader([tmp_path / "bag"]) as r:
        (conn,) = r.connections
        assert conn.msgtype == "std_msgs/msg/String"
        assert conn.ext.offered_qos_profiles == [qos]
        got = [r.deserialize(raw, conn.msgtype).data for _c, _t, raw in r.messages()]
    assert got == [f"m{i}" for i in range(150)]
    info = metadata(tmp_path / "bag")
    assert info["message_count"] == 150 and info["duration"]["nanoseconds"] == 149
    assert info["topics_with_message_count"][0]["topic_metadata"]["type_description_hash"] \
        == store.hash_rihs01("std_msgs/msg/String")
    assert custom_data(tmp_path / "bag") == {"frictionga.samples": "150"}
    assert "&id" not in (tmp_path / "bag" / "metadata.yaml").read_text()
    with open(mcap_file, "rb") as f:  # the schema as ROS tools decode it (mcap-ros2-support)
        decoded = [m.data for _s, _c, _m, m in
                   make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    assert decoded == got


def test_reindex_keeps_every_channel_of_a_cut_bag_even_those_no_message_reached(tmp_path):
    """A recorder opens every channel at once; cut before some topic's first message (a full
    disk early in the run), the reindexed bag still declares that topic (0 messages), so the
    report's check of the graph's topics takes it."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    from frictionga_ros import topics
    from frictionga_ros.analysis import reindex, report
    from frictionga_ros.bagfile import BagWriter, custom_data, metadata
    store = get_typestore(Stores.ROS2_JAZZY)
    w = BagWriter(tmp_path / "bag")
    w.open()
    conns = {t.default: w.add_connection(t.default, t.type, typestore=store)
             for t in topics.RECORDED}
    header = store.types["std_msgs/msg/Header"](
        stamp=store.types["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id="")
    js = store.types["sensor_msgs/msg/JointState"](
        header=header, name=["joint1", "joint2"], position=np.array([0.1, 0.2]),
        velocity=np.zeros(2), effort=np.zeros(0))
    for k in range(5):
        w.write(conns[topics.TRUE_JOINT_STATES.default], k * 2_000_000,
                store.serialize_cdr(js, "sensor_msgs/msg/JointState"))
    w.checkpoint()
    w.stream.close()  # killed: no summary, no metadata.yaml
    info = reindex.reindex(tmp_path / "bag")
    assert info["messages"] == 5 and info["damaged"]
    assert info["topics"] == {t.default: 5 if t is topics.TRUE_JOINT_STATES else 0
                              for t in topics.RECORDED}
    declared = {e["topic_metadata"]["name"]: e["message_count"]
                for e in metadata(tmp_path / "bag")["topics_with_message_count"]}
    assert declared == info["topics"]
    with AnyReader([tmp_path / "bag"]) as r:
        assert {c.topic for c in r.connections} == set(declared)
    assert topics.recorded_names(custom_data(tmp_path / "bag")) == {
        t.name: t.default for t in topics.TABLE}
    # past the check of the graph's topics, to the next one (no node's parameter set here)
    with pytest.raises(report.BagError, match="the plant's parameters are not in the bag"):
        report.read(tmp_path / "bag", incomplete=True)


def test_the_stored_message_definitions_are_rosbags_own_for_every_type_of_the_graph():
    """The recorder's and the viewer's schemas come from bagfile.definitions (stored, so that
    no node builds rosbags' type store at its start): each is what rosbags' Jazzy store
    generates, definition and RIHS01 hash, for every type of the topic table."""
    from frictionga_ros import bagfile, topics
    types = {t.type for t in topics.TABLE}
    stored = bagfile.definitions()
    assert set(stored) == types, "make the file again: bagfile.write_definitions()"
    assert {t: list(d) for t, d in stored.items()} == bagfile.generated_definitions(types)
