"""The node graph end to end, as a user runs it: scripts/run_case.sh case1, then the bag.

One run of the whole learning period (5,000 samples) serves every test in this module.
"""
import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from frictionga_ros.core import params as P
from frictionga_ros.analysis import runner

ROOT = Path(__file__).resolve().parent.parent
PER_SAMPLE = {"/clock": 5001, "/joint_states": 5001, "/contact_wrench": 5001,
              "/ground_truth/joint_states": 5001, "/ground_truth/contact_wrench": 5001,
              "/joint_command": 5000, "/friction_compensation": 5000, "/learner/candidate": 5000}


def test_graph_equals_the_library_bit_for_bit(case1_run):
    s = json.loads((case1_run / "summary.json").read_text())
    lib = runner.run(P.load_case("case1", {"seed": 0}))
    assert len(s["generations"]) == 50
    assert s["generations"] == lib.history  # floats compared exactly
    ref = lib.summary()
    for key in ("delta_mu", "delta_sigma"):
        assert s[key] == ref[key]
    for key in ("position_error_max", "force_error_max", "position_error_rms"):
        assert s[key] == pytest.approx(ref[key], rel=1e-9)
    assert s["params"] == ref["params"]  # the run's parameters, as the nodes declared them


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


def test_report_refuses_to_overwrite_nothing_on_bad_bags(tmp_path, case1_run):
    from frictionga_ros.cli import main
    out = tmp_path / "rep"
    assert main(["report", str(tmp_path), "--out", str(out)]) == 2  # not a bag
    assert not out.exists()
