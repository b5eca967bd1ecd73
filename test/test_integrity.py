"""The truth of a run comes only from the graph's own nodes (each attack as a hostile user on
this machine would try it, then: the run stopped with one clear error, or its numbers equal
the clean run's and what was not the graph's is counted in its deviations); a sweep store
takes only its own grid's parts; bad input is one line naming what is wrong."""
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from frictionga_ros.launch.procs import Domain, Procs, node_argv
from conftest import (FSIZE, ROOT, differing, node_logs, run_case, run_case_env, statuses,
                      until_up, wait_for)

RUN_CASE = str(ROOT / "scripts" / "run_case.sh")

#: a foreign node: publishes PAYLOAD on TOPIC (a row of the topic table) with the row's type
#: and QoS every PERIOD s (0: once, latched rows keep it) for SECONDS s; PAYLOAD is JSON: a
#: string for std_msgs/String, {"raw": hex} for serialized bytes, else a diagnostics status
FORGER = """
import json, sys, time, rclpy
from rclpy.node import Node
from std_msgs.msg import String
from frictionga_ros import topics
from frictionga_ros.nodes import messages as msg
row, payload, period, seconds = topics.row(sys.argv[1]), json.loads(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4])
rclpy.init()
node = Node(sys.argv[5])
pub = node.create_publisher(msg.type_of(row), row.name, msg.qos(row))
if isinstance(payload, str):
    m = String(data=payload)
elif "raw" in payload:
    m = bytes.fromhex(payload["raw"])
else:
    m = msg.diagnostics(0, 0.002, payload["name"], "frictionga_arm", "ok", "finished",
                        payload["values"])
pub.publish(m)
print("intruder up", flush=True)
end = time.monotonic() + seconds
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=period or 0.1)
    if period:
        pub.publish(m)
rclpy.shutdown()
"""


def forger(topic: str, payload, period: float = 0.0, seconds: float = 120.0,
           name: str = "forger") -> list[str]:
    return [sys.executable, "-c", FORGER, topic, json.dumps(payload), str(period), str(seconds),
            name]


def run_beside(tmp_path, cmds, *node_args, first=True, timeout=240):
    """run_case.sh case1 OUT 0 in a ROS domain of its own with the foreign ``cmds`` started
    first (each up before the graph), or (``first`` False) once the plant has sent sample
    0; (run_case's CompletedProcess, the foreign processes' outputs)."""
    dom = Domain()
    env = dom.env(run_case_env())
    out = tmp_path / "run"
    extras = []

    def start_all():
        for cmd in cmds:
            e = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                 text=True)
            extras.append(e)
            said = until_up(e)
            assert said.endswith("intruder up\n"), said
    graph = None
    try:
        if first:
            start_all()
        graph = subprocess.Popen([RUN_CASE, "case1", str(out), "0", "--", *node_args], env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if not first:
            plant = out / "logs" / "plant.log"
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and graph.poll() is None and not (
                    plant.exists() and "sample 0 " in plant.read_text()):
                time.sleep(0.05)
            start_all()
        stdout, stderr = graph.communicate(timeout=timeout)
    finally:
        if graph is not None and graph.poll() is None:
            graph.kill()
        for e in extras:
            e.kill()
        outs = [e.communicate(timeout=30)[0] for e in extras]
        dom.release()
    return subprocess.CompletedProcess(graph.args, graph.returncode, stdout, stderr), outs


def custom_data(bag) -> dict:
    meta = yaml.safe_load((Path(bag) / "metadata.yaml").read_text())
    return meta["rosbag2_bagfile_information"]["custom_data"]


def assert_no_complete_bag(out):
    if (out / "bag" / "metadata.yaml").exists():
        custom = custom_data(out / "bag")
        assert custom["frictionga.complete"] == "false", custom
        assert custom.get("frictionga.stopped"), custom


def every_message_decodes(bag) -> dict[str, int]:
    """Messages per topic of ``bag``, each deserialized by rosbags (AssertionError if not)."""
    from rosbags.highlevel import AnyReader
    counts = {}
    with AnyReader([Path(bag)]) as reader:
        for conn, _, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


# 1. forged parameter sets ------------------------------------------------------------------

@pytest.mark.parametrize("forged", [
    {"node": "/zz/plant", "params": {"mu": 0.9, "sigma": 3.0}},  # another namespace's plant
    {"node": "/plant", "params": {"l1": 0.55}},  # the graph's plant itself
])
@pytest.mark.graph
def test_a_forged_parameter_set_there_before_the_graph_stops_the_run(tmp_path, forged):
    proc, _ = run_beside(tmp_path, [forger("frictionga/parameters", json.dumps(forged))],
                         "-p", "duration:=4.0")
    out = tmp_path / "run"
    assert proc.returncode != 0, proc.stderr + node_logs(out)
    assert "publishes on /frictionga/parameters (node /forger)" in proc.stderr, \
        proc.stderr + node_logs(out)
    assert "Traceback" not in proc.stderr
    assert not (out / "summary.json").exists()
    assert_no_complete_bag(out)


@pytest.mark.graph
def test_a_forged_parameter_set_sent_mid_run_stops_the_run(tmp_path):
    forged = {"node": "/plant", "params": {"mu": 0.9, "sigma": 3.0}}
    proc, _ = run_beside(tmp_path, [forger("frictionga/parameters", json.dumps(forged))],
                         "-p", "duration:=20.0", first=False)
    out = tmp_path / "run"
    assert proc.returncode != 0, proc.stderr + node_logs(out)
    assert re.search(r"publishes on /frictionga/parameters \(node /forger\)|two different "
                     r"parameter sets for /plant", proc.stderr), proc.stderr + node_logs(out)
    assert not (out / "summary.json").exists()
    assert_no_complete_bag(out)


def test_the_run_parameters_are_the_graph_plants_own():
    from frictionga_ros.core import params
    base = params.load_case("case1").as_dict()
    forged = {"/zz/plant": {"mu": 0.9, "sigma": 3.0}, "/plantx": {"mu": 0.8},
              "/plant": {"mu": 0.5, "sigma": 1.0}}
    run = params.run_from_nodes(forged, base)
    assert (run["mu"], run["sigma"]) == (0.5, 1.0)
    assert params.run_from_nodes(forged, base, "/zz")["mu"] == 0.9  # the /zz graph's own plant


# 1b. forged end-of-run statements ----------------------------------------------------------

def forged_counts(samples: int) -> list[dict]:
    """The statements of the attack: the three lock-step nodes' whole runs of ``samples``
    samples, the plant's as from /plant."""
    n = samples
    return [{"node": "/plant", "complete": True,
             "published": {"joint_states": n + 1, "contact_wrench": n + 1, "clock": n + 1,
                           "ground_truth/joint_states": n + 1,
                           "ground_truth/contact_wrench": n + 1, "plant/loop_delay": 0},
             "deviations": {}},
            {"node": "/controller", "complete": True, "published": {"joint_command": n},
             "deviations": {}},
            {"node": "/learner", "complete": True,
             "published": {"friction_compensation": n, "learner/candidate": n,
                           "learner/best": n // 100}, "deviations": {}}]


@pytest.mark.parametrize("name,first", [("plant", True), ("plant", False), ("player", True),
                                        ("player", False)])
@pytest.mark.graph
def test_forged_end_of_run_counts_do_not_shorten_a_run(tmp_path, name, first):
    """A stranger named plant (or player) states a 1,000-sample run before the graph starts
    or while it runs, for a run of 3,000: the run ends with its own numbers, or stops with a
    clear error, or says it is not comparable; never a shorter run passed off as whole."""
    cmds = [forger("frictionga/counts", json.dumps(s), name=name) for s in forged_counts(1000)]
    proc, _ = run_beside(tmp_path, cmds, "-p", "duration:=6.0", first=first)
    out = tmp_path / "run"
    assert "Traceback" not in proc.stderr
    if proc.returncode != 0:
        assert re.search(r"two different end-of-run statements|publishes on|FAILED: node",
                         proc.stderr), proc.stderr + node_logs(out)
        assert not (out / "summary.json").exists()
        return
    from frictionga_ros.analysis import runner
    from frictionga_ros.core import params
    s = json.loads((out / "summary.json").read_text())
    assert s["samples"] == 3000, proc.stdout
    ref = runner.run(params.load_case("case1", {"seed": 0, "duration": 6.0})).summary()
    if s.get("comparable") is False:
        assert s["deviations"], s
    else:
        assert differing(s, ref) == []


# 2. forged diagnostics ----------------------------------------------------------------------

@pytest.mark.graph
def test_forged_diagnostics_are_not_recorded_and_make_the_run_not_comparable(tmp_path):
    status = {"name": "frictionga_ros: /controller",
              "values": {"state": "finished", "degraded_samples": "0"}}
    proc, _ = run_beside(tmp_path, [forger("diagnostics", status, period=0.005)],
                         "-p", "duration:=4.0")
    out = tmp_path / "run"
    assert proc.returncode == 0, proc.stderr + node_logs(out)
    s = json.loads((out / "summary.json").read_text())
    assert s["comparable"] is False and s["deviations"]["not_recorded"]["/diagnostics"] > 0, s
    assert json.loads(custom_data(out / "bag")["frictionga.foreign_publishers"]) == {
        "/diagnostics": ["/forger"]}
    # nothing the forger sent is in the bag: every status there is a graph node's
    from rosbags.highlevel import AnyReader
    with AnyReader([out / "bag"]) as reader:
        conns = [c for c in reader.connections if c.topic == "/diagnostics"]
        names = {st.name for c, _, raw in reader.messages(connections=conns)
                 for st in reader.deserialize(raw, c.msgtype).status}
        assert names <= {f"frictionga_ros: /{n}" for n in
                         ("plant", "controller", "learner", "recorder")}, names
    from frictionga_ros.analysis import runner
    from frictionga_ros.core import params
    ref = runner.run(params.load_case("case1", {"seed": 0, "duration": 4.0})).summary()
    assert not differing(ref, s, ["delta_mu", "delta_sigma", "position_error_max",
                                  "generations"]), (ref, s)


# 3. foreign publishers of the per-sample streams ---------------------------------------------

@pytest.mark.graph
@pytest.mark.parametrize("name", ["forger", "player"])
def test_a_foreign_joint_states_publisher_there_first_gets_nothing_into_the_bag(tmp_path, name):
    """A stranger publishing /joint_states before the graph starts, as /forger or as /player
    (a graph node only in a run that plays a bag, and this one plays none)."""
    garbage = {"raw": (b"\x00\x01\x00\x00" + bytes(range(56))).hex()}  # 60 bytes, no JointState
    proc, _ = run_beside(tmp_path, [forger("joint_states", garbage, period=0.01, name=name)],
                         "-p", "duration:=4.0")
    out = tmp_path / "run"
    assert proc.returncode != 0, proc.stderr + node_logs(out)
    assert re.search(r"(a publisher of /joint_states that is not the graph's /plant appeared "
                     rf"\(node /{name}\)|a second publisher of /joint_states appeared)",
                     proc.stderr), proc.stderr + node_logs(out)
    assert not (out / "summary.json").exists()
    assert_no_complete_bag(out)
    if (out / "bag" / "metadata.yaml").exists():
        # what was recorded before the stop is the plant's alone: it decodes, and its stamps
        # are the samples 0, 1, 2, ... (a DDS reader takes nothing from a writer it has not
        # discovered; the forger's messages are neither decodable nor on the sample grid)
        counts = every_message_decodes(out / "bag")
        from rosbags.highlevel import AnyReader
        with AnyReader([out / "bag"]) as reader:
            conns = [c for c in reader.connections if c.topic == "/joint_states"]
            stamps = [t for _, t, _ in reader.messages(connections=conns)]
        assert stamps == [k * 2_000_000 for k in range(len(stamps))], counts
        assert counts.get("/tf", 0) == len(stamps), counts


@pytest.mark.graph
def test_a_foreign_node_does_not_replace_a_paused_learner(tmp_path):
    """The learner SIGSTOPped mid-run (its endpoints linger), then a foreign node publishes
    u = 50 N on /friction_compensation: the controller stops on it rather than take it as
    the learner's replacement."""
    from frictionga_ros.core import params
    cfg = params.config_dir() / "case1.yaml"
    args = ("duration:=30.0", "wait_for:=learner,controller,recorder")
    from frictionga_ros.nodes import messages as msg
    u = {"raw": msg.encode_wrench(0, 0.002, 50.0, 0.0).hex()}
    with Procs(tmp_path) as procs:
        procs.start("recorder", node_argv("recorder", cfg, *args, f"path:={tmp_path / 'bag'}"))
        for n in ("learner", "controller", "plant"):
            procs.start(n, node_argv(n, cfg, *args))
        wait_for(lambda: "sample 0 " in procs.log("plant"), 120, "sample 0")
        procs.signal("learner", signal.SIGSTOP)
        # a second of silence, longer than REPLACE_AFTER, so that the forger is judged as a
        # replacement; had the stream not begun or the forger come sooner, it is a second
        # publisher: status 4 either way, whatever the machine's speed
        time.sleep(1.0)
        procs.start("forger", forger("friction_compensation", u, period=0.002))
        status = procs.wait(60, ["controller"])
        procs.signal("learner", signal.SIGCONT)
        status = procs.wait(60, ["controller", "plant", "recorder"])
        logs = {n: procs.log(n) for n in ("controller", "plant", "recorder", "learner")}
    assert status["controller"] == 4, statuses(status, {"controller": 4}, tmp_path)
    # named once discovery has identified it; or stopped before that, as "a node not
    # identified yet"
    assert re.search(r"a (second )?publisher of /friction_compensation .*appeared.*"
                     r"(/forger|a node not identified yet)", logs["controller"]), logs["controller"]
    assert "replaces its lost publisher" not in logs["controller"], logs["controller"]
    assert "run complete" not in logs["plant"]


def test_the_recorder_writes_only_what_decodes():
    from frictionga_ros import cdr
    from frictionga_ros.nodes import messages as msg
    good = {"sensor_msgs/msg/JointState": msg.encode_joint_state(3, 0.002, (0.1, 0.2),
                                                                 (0.0, 0.0), (1.0, 2.0)),
            "geometry_msgs/msg/WrenchStamped": msg.encode_wrench(3, 0.002, 1.0, 2.0),
            "geometry_msgs/msg/Vector3Stamped": msg.encode_candidate(3, 0.002, 0.5, 1.0, 0.2),
            "rosgraph_msgs/msg/Clock": msg.encode_clock(3, 0.002)}
    from rclpy.serialization import serialize_message
    good["std_msgs/msg/Float64MultiArray"] = serialize_message(msg.best(1, 0.5, 1.0, 0.2))
    for kind, data in good.items():
        cdr.check(kind, data)
        for cut in (len(data) - 9, len(data) // 2, 11):  # truncated anywhere: refused
            with pytest.raises(cdr.CdrError):
                cdr.check(kind, data[:cut])


# 4. the sweep store -------------------------------------------------------------------------

def _grid(tmp_path, name, *extra):
    from frictionga_ros import cli
    return cli.main(["sweep", "grid", "--out", str(tmp_path / name), "--set", "mu=0.4,0.5",
                     "--set", "population=4", "--set", "generations=1", "--no-progress",
                     "--workers", "1", *extra])


def test_a_store_refuses_parts_of_another_grid_copies_and_damage(tmp_path, capsys):
    assert _grid(tmp_path, "a") == 0
    from frictionga_ros import cli
    assert cli.main(["sweep", "grid", "--out", str(tmp_path / "b"), "--set", "mu=0.6",
                     "--set", "population=4", "--set", "generations=1", "--no-progress",
                     "--workers", "1"]) == 0
    a_runs, b_runs = tmp_path / "a" / "runs", tmp_path / "b" / "runs"
    (b_part,) = sorted(b_runs.glob("part-*"))
    capsys.readouterr()

    def refused(what):
        assert _grid(tmp_path, "a") == 2, what
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "Traceback" not in err, err
        return err

    shutil.copy(b_part, a_runs / "part-99999999999999999999-other.parquet")  # another grid's
    assert "part-99999999999999999999-other.parquet is a part of another grid" in refused("other")
    (a_runs / "part-99999999999999999999-other.parquet").unlink()
    a_part = sorted(a_runs.glob("part-*"))[0]
    shutil.copy(a_part, a_runs / "part-99999999999999999999-copy.parquet")  # a copy
    assert "part-99999999999999999999-copy.parquet repeats run" in refused("copy")
    (a_runs / "part-99999999999999999999-copy.parquet").unlink()
    data = a_part.read_bytes()
    a_part.write_bytes(data[: len(data) // 2])  # truncated
    assert f"{a_part} cannot be read as a part of the store" in refused("truncated")
    a_part.write_bytes(data)
    meta = tmp_path / "a" / "sweep.json"
    spec = json.loads(meta.read_text())
    spec["dims"][1]["values"] = [[6]]  # population 6: edited by hand
    meta.write_text(json.dumps(spec))
    assert "was edited after the sweep wrote it" in refused("edited")


def test_a_grid_beyond_its_size_limit_is_refused_before_it_takes_memory(tmp_path, capsys):
    from frictionga_ros import cli
    for ranges in (["--range", "mu=0:1:100000000"],
                   ["--range", "mu=0.1:0.9:1000", "--range", "sigma=0.1:1:1000"]):
        assert cli.main(["sweep", "grid", "--out", str(tmp_path / "g"), *ranges,
                         "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert "more than --max-runs 200,000" in err and "GB of parameter sets" in err, err
        assert not (tmp_path / "g").exists()


# 5. a plant that never starts -----------------------------------------------------------------

@pytest.mark.graph
def test_the_recorder_gives_up_when_the_plant_dies_before_sample_0(tmp_path):
    from frictionga_ros.core import params
    cfg = params.config_dir() / "case1.yaml"
    # startup_timeout also bounds the nodes' own start-up (the recorder gives up when the
    # learner's publishers have not matched by then): 8 s, not less, for a loaded machine,
    # where a node's start-up takes more than 3 s
    args = ("duration:=4.0", "startup_timeout:=8.0")
    with Procs(tmp_path) as procs:
        procs.start("recorder", node_argv("recorder", cfg, *args, f"path:={tmp_path / 'bag'}",
                                          "wait_for:=learner,controller,recorder"))
        for n in ("learner", "controller"):
            procs.start(n, node_argv(n, cfg, *args, "wait_for:=learner,controller,recorder"))
        # a plant waiting for a peer that never comes: its endpoints match, no sample comes
        procs.start("plant", node_argv("plant", cfg, *args, "startup_timeout:=120.0",
                                       "wait_for:=learner,controller,recorder,ghost"))
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and "recording to" not in procs.log("recorder"):
            time.sleep(0.05)
        procs.signal("plant", signal.SIGKILL)
        status = procs.wait(60, ["recorder"])
        log = procs.log("recorder")
    assert status == {"recorder": 1}, statuses(status, {"recorder": 1}, tmp_path)
    assert "no sample came within 16 s of the recorder being ready" in log, log
    assert custom_data(tmp_path / "bag")["frictionga.complete"] == "false"


# 6. misspelt parameters --------------------------------------------------------------------

@pytest.mark.graph
def test_a_misspelt_parameter_on_the_command_line_is_refused(tmp_path):
    proc = run_case(["case1", tmp_path / "run", "0", "--", "-p", "durration:=2.0"])
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip() == ("frictionga run: unknown parameter 'durration' (did you mean "
                                   "duration?): not a parameter of the graph ('frictionga "
                                   "params' lists them)"), proc.stderr
    assert not (tmp_path / "run").exists()  # refused before any node started
    # a node started by hand (ros2 run) refuses it too
    from frictionga_ros.launch.procs import executable
    node = subprocess.run([executable("plant"), "--ros-args", "-p", "durration:=2.0"],
                          capture_output=True, text=True, timeout=60, env=Domain().env())
    assert node.returncode == 2, node.stdout + node.stderr
    assert "unknown parameter 'durration' (did you mean duration?)" in node.stderr
    assert "Traceback" not in node.stderr


@pytest.mark.graph
def test_a_seed_that_is_not_a_number_is_named(tmp_path):
    proc = run_case(["case1", tmp_path / "run", "abc"])
    assert proc.returncode == 2
    assert proc.stderr.strip() == "frictionga run: SEED 'abc' is not a whole number", proc.stderr


# 8. clear errors, nothing left behind -----------------------------------------------------------

def test_reindex_on_a_full_disk_is_one_line_and_leaves_nothing_behind(tmp_path, case1_run):
    from frictionga_ros.launch.procs import executable
    bag = tmp_path / "bag"
    shutil.copytree(case1_run / "bag", bag)
    (bag / "metadata.yaml").unlink()  # as a killed recorder leaves it
    before = {p.name: p.read_bytes() for p in bag.iterdir()}
    proc = subprocess.run([sys.executable, "-c", FSIZE, "200000", executable("frictionga"),
                           "reindex", str(bag)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"cannot reindex {bag}" in lines[0] and \
        "nothing was changed" in lines[0], proc.stderr
    assert sorted(os.listdir(tmp_path)) == ["bag"]  # no .bag.reindex
    assert {p.name: p.read_bytes() for p in bag.iterdir()} == before


@pytest.mark.graph
def test_run_case_removes_its_domain_lock(tmp_path):
    proc = run_case(["case1", tmp_path / "run", "0", "--", "-p", "duration:=0.5"])
    assert proc.returncode == 0, proc.stderr
    domain = re.search(r"in ROS domain (\d+)", proc.stderr).group(1)
    assert not Path(f"/tmp/frictionga-domain-{domain}.lock").exists()
    d = Domain()
    path = Path(f"/tmp/frictionga-domain-{d.id}.lock")
    assert path.exists()
    d.release()
    assert not path.exists()
