"""Faults: nodes killed mid-run, safety limits, two graphs at once."""
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from frictionga_ros.core import params
from frictionga_ros.analysis import replay, runner
from frictionga_ros.core.plant import SafetyStop
from frictionga_ros.launch.procs import Procs, node_argv, start_graph

from conftest import FSIZE, ROOT, case, node_logs, run_case_env, statuses, wait_for

RUN_CASE = str(ROOT / "scripts" / "run_case.sh")


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return not Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"


def start_run(out, *extra):
    return subprocess.Popen([RUN_CASE, "case1", str(out), "0", "--", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=run_case_env())


def pids(out):
    f = Path(out) / "logs" / "pids"
    return dict(line.split() for line in f.read_text().splitlines()) if f.exists() else {}


def plant_log(out):
    f = Path(out) / "logs" / "plant.log"
    return f.read_text() if f.exists() else ""


@pytest.mark.graph
@pytest.mark.parametrize("victim", ["plant", "controller", "learner", "recorder"])
def test_a_node_killed_mid_run(tmp_path, victim):
    out = tmp_path / "run"
    # progress lines every 0.5 s of simulated time show the run is under way
    proc = start_run(out, "-p", "progress_period:=0.5", "-p", "duration:=8.0")
    try:
        # the recorder: well into the run, so that its checkpoints have written samples
        mark = "sample 1000 " if victim == "recorder" else "sample 250 "
        wait_for(lambda: mark in plant_log(out), 90, "the run to start")
        os.kill(int(pids(out)[victim]), signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode != 0
    assert f"node '{victim}' failed first (exit status 137): killed by signal 9" in stderr, stderr
    assert not any(alive(int(p)) for p in pids(out).values())
    logs = {n: (out / "logs" / f"{n}.log").read_text() for n in pids(out)}
    assert not any("Traceback" in text for text in logs.values())
    every = "\n".join(f"--- {n}\n{text}" for n, text in logs.items())
    if victim in ("learner", "recorder"):  # the others ran to the end, then flushed: their
        # flush ended when the dead reader's participant lease did (the profiles' 8 s), not
        # after its whole 10 s
        assert not any("not acknowledged" in logs[n] for n in logs if n != victim), every
    if victim == "learner":
        assert "the learner is lost; running degraded" in logs["controller"], every
        assert "run complete: 4000 samples" in logs["plant"], every  # the plant went on
        # the deviation is in the bag and in the summary: not comparable
        from frictionga_ros.cli import main
        meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())
        dev = json.loads(meta["rosbag2_bagfile_information"]["custom_data"][
            "frictionga.deviations"])
        assert dev["/controller"]["degraded_samples"] > 0, dev
        assert main(["report", str(out / "bag"), "--out", str(tmp_path / "rep"),
                     "--incomplete"]) == 0
        s = json.loads((tmp_path / "rep" / "summary.json").read_text())
        assert s["comparable"] is False and s["deviations"] == dev
    elif victim == "recorder":
        assert "run complete: 4000 samples" in logs["plant"], every
        assert "learning complete" in logs["learner"], every
        report = subprocess.run([str(Path(os.sys.executable).parent / "frictionga"), "report",
                                 str(out / "bag"), "--out", str(tmp_path / "rep")],
                                capture_output=True, text=True, timeout=60)
        assert report.returncode == 2 and "INCOMPLETE" in report.stderr
        assert "frictionga reindex" in report.stderr
        check_reindexed(out / "bag", tmp_path / "rep")
    else:
        others = {"plant": ("controller", "learner"), "controller": ("plant", "learner")}[victim]
        for n in others:
            assert re.search(r"within [\d.]+ s", logs[n]), every




@pytest.mark.graph
def test_a_bag_whose_writes_fail_mid_run_is_one_clear_error_and_reindexes(tmp_path):
    """The recorder's disk full mid-run (simulated: a 1 MB file size limit on the recorder
    process): the recorder stops with one line naming the bag, the error and the way out
    (reindex); the run goes on without it; the bag, reindexed, opens and reports as
    incomplete."""
    cfg = params.config_dir() / "case1.yaml"
    bag = tmp_path / "bag"
    args = ("duration:=4.0", "wait_for:=learner,controller,recorder")
    with Procs(tmp_path) as procs:
        procs.start("recorder", [sys.executable, "-c", FSIZE, str(1_000_000)]
                    + node_argv("recorder", cfg, *args, f"path:={bag}"))
        for n in ("learner", "controller", "plant"):
            procs.start(n, node_argv(n, cfg, *args))
        status = procs.wait(120)
        logs = {n: procs.log(n) for n in status}
    expected = {"recorder": 1, "learner": 0, "controller": 0, "plant": 0}
    assert status == expected, statuses(status, expected, tmp_path)
    errors = [line for line in logs["recorder"].splitlines() if "[ERROR]" in line]
    assert any(f"cannot write the bag {bag}" in line and "File too large" in line
               and f"frictionga reindex {bag}" in line for line in errors), logs["recorder"]
    assert "Traceback" not in logs["recorder"], logs["recorder"]
    assert "run complete: 2000 samples" in logs["plant"]
    check_reindexed(bag, tmp_path / "rep", samples=2000)


@pytest.mark.graph
def test_a_restarted_learner_takes_over_again(tmp_path):
    cfg = params.config_dir() / "case1.yaml"
    args = ("duration:=15.0", "progress_period:=0.5", "real_time_factor:=1.0")
    with Procs(tmp_path) as procs:
        start_graph(procs, cfg, *args)
        wait_for(lambda: "sample 500 " in procs.log("plant"), 60, "the run to start")
        procs.signal("learner", signal.SIGKILL)
        wait_for(lambda: "running degraded" in procs.log("controller"), 30, "degraded mode")
        procs.start("learner2", node_argv("learner", cfg, *args))
        status = procs.wait(120, ["plant", "controller", "learner2"])
    expected = {"plant": 0, "controller": 0, "learner2": 0}
    assert status == expected, statuses(status, expected, tmp_path)
    assert "the learner answers again" in procs.log("controller")
    assert "learning complete" in procs.log("learner2")
    assert "run complete: 7500 samples" in procs.log("plant")


def test_over_compensation_trips_the_normal_force_limit():
    with pytest.raises(SafetyStop, match="exceeds max_normal_force = 200.0 N"):
        runner.run(case(mu_max=100.0, sigma_max=100.0))


def test_torque_limit_saturates_and_counts():
    r = runner.run(case(torque_limit=8.0, duration=1.0))
    assert r.saturations > 0
    assert np.nanmax(np.abs(r.trace["tau1"])) <= 8.0 and np.nanmax(np.abs(r.trace["tau2"])) <= 8.0


def test_the_controller_stops_safely_where_the_model_has_no_answer():
    from frictionga_ros.core.controller import Controller
    c = Controller(case())
    with pytest.raises(SafetyStop, match="no command for sample 5 .*division by zero"):
        c.command(5, 0.01, 0.68, 0.0, 0.0, 0.0, 0.0)  # the straight elbow: a singular arm
    with pytest.raises(SafetyStop, match="non-finite input to the controller at sample 6"):
        c.command(6, 0.012, 0.68, float("nan"), 0.0, 0.0, 0.0)


@pytest.mark.graph
def test_the_graph_stops_on_the_normal_force_limit(tmp_path):
    out = tmp_path / "run"
    proc = start_run(out, "-p", "mu_max:=100.0", "-p", "sigma_max:=100.0")
    try:
        # every node's way out is bounded (runtime: EXIT_GRACE, with the stacks in its log)
        _, stderr = proc.communicate(timeout=200)
    finally:
        if proc.poll() is None:
            proc.terminate()  # run_case.sh stops its nodes (and they die with it anyway)
            proc.communicate(timeout=30)
    assert proc.returncode == 1, stderr + node_logs(out)
    assert "node 'plant' failed first (exit status 3): " in stderr
    assert "safety stop: normal force" in stderr
    assert not any(alive(int(p)) for p in pids(out).values())
    # the bag of the stopped run replays in process as far as it went
    got = replay.replay(out / "bag")
    assert got["equal"] and not got["complete"] and 0 < got["samples"] < 4000, got


@pytest.mark.graph
def test_two_graphs_at_once_each_equal_their_library_run(tmp_path):
    runs = [("case2", "1"), ("case4", "2")]
    procs = [subprocess.Popen([RUN_CASE, name, str(tmp_path / name), seed, "--", "-p",
                               "duration:=4.0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=run_case_env()) for name, seed in runs]
    outs = [p.communicate(timeout=240) for p in procs]
    for (name, seed), p, (_, err) in zip(runs, procs, outs):
        assert p.returncode == 0, err
        s = json.loads((tmp_path / name / "summary.json").read_text())
        ref = runner.run(params.load_case(name, {"seed": int(seed), "duration": 4.0})).summary()
        assert s["generations"] == ref["generations"] and len(s["generations"]) == 20


def check_reindexed(bag, rep, samples=4000):
    """A bag its recorder did not close: reindexed, it opens with rosbags and with the mcap
    reader's index, and the report reads it as incomplete."""
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader
    from frictionga_ros.cli import main
    assert not (bag / "metadata.yaml").exists()
    assert main(["reindex", str(bag)]) == 0
    assert main(["reindex", str(bag)]) == 2  # closed now: refuses without --force
    with AnyReader([bag]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        summary = make_reader(f).get_summary()
    by_topic = {summary.channels[c].topic: n
                for c, n in summary.statistics.channel_message_counts.items()}
    # mcap's statistics count only the channels that have messages; reindex keeps them all
    assert by_topic == {t: n for t, n in counts.items() if n}
    # everything up to the last checkpoint (every 0.5 s of wall time)
    assert counts["/joint_states"] > 0 and counts["/ground_truth/joint_states"] > 0
    assert counts["/tf_static"] == 1 and counts["/robot_description"] == 1
    assert (bag / (mcap_file.name + ".unindexed")).is_file()
    assert main(["report", str(bag), "--out", str(rep)]) == 2  # incomplete: refused
    assert main(["report", str(bag), "--out", str(rep), "--incomplete"]) == 0
    s = json.loads((rep / "summary.json").read_text())
    assert s["complete"] is False and s["mu"] == 0.5 and 0 < s["samples"] < samples


@pytest.mark.graph
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP])
def test_every_node_exits_cleanly_on_a_signal_mid_run(tmp_path, sig):
    cfg = params.config_dir() / "case1.yaml"
    args = ("progress_period:=0.5",)
    with Procs(tmp_path) as procs:
        start_graph(procs, cfg, *args, bag=tmp_path / "bag")
        wait_for(lambda: "sample 500 " in procs.log("plant"), 60, "the run to start")
        for name in ("plant", "controller", "learner", "recorder"):
            procs.signal(name, sig)
        status = procs.wait(30)
        logs = {n: procs.log(n) for n in status}
    expected = {"recorder": 0, "learner": 0, "controller": 0, "plant": 0}
    assert status == expected, statuses(status, expected, tmp_path)
    for name, text in logs.items():
        assert "Traceback" not in text, name
        assert f"stopped by signal {signal.Signals(sig).name}" in text, name
    assert (tmp_path / "bag" / "metadata.yaml").is_file()


def paused_run(tmp_path, victim: str, pause: float, duration: float, *extra: str):
    """(exit statuses, logs) of a case-1 graph run of ``duration`` s whose ``victim`` gets
    SIGSTOP at sample 500 and SIGCONT ``pause`` wall seconds later. Every timeout is longer
    than the pause and the transport's recovery after it: a message whose sending the pause
    interrupted is resent on the writer's next heartbeat (Fast DDS: 3 s), so a pause of p s
    needs timeouts above p + 3 s. ``extra``: more NAME:=VALUE."""
    cfg = params.config_dir() / "case1.yaml"
    args = ("progress_period:=0.5", f"duration:={duration}", "command_timeout:=10.0", *extra)
    with Procs(tmp_path) as procs:
        start_graph(procs, cfg, *args, bag=tmp_path / "bag")
        wait_for(lambda: "sample 500 " in procs.log("plant"), 90, "the run to start")
        procs.signal(victim, signal.SIGSTOP)
        time.sleep(pause)  # the fault itself; nothing is asserted about time
        procs.signal(victim, signal.SIGCONT)
        status = procs.wait(120)
        return status, {n: procs.log(n) for n in status}


@pytest.mark.graph
@pytest.mark.parametrize("victim", ["controller", "plant", "learner", "recorder"])
def test_a_node_paused_for_3_s_gives_the_undisturbed_result_or_says_why_not(tmp_path, victim):
    """SIGSTOP for 3 s mid-run, then SIGCONT. The controller and the plant: the lock-step waits
    (every timeout is longer than the pause, and a paused controller does not take the
    learner for lost), so the run is the in-process run, bit for bit, with no deviation. Any
    node: either that, or the bag says why not (incomplete, or deviations recorded and the
    summary not comparable); never a complete, comparable bag with another result."""
    from frictionga_ros.cli import main
    # the plant: compensation_timeout longer than the pause too. A plant stopped between
    # sending one message to the controller and to the learner (a writer sends to each reader
    # in turn) leaves the learner without it for the whole pause; the controller, which has
    # it, cannot tell that from a lost learner and runs degraded after compensation_timeout
    extra = ("compensation_timeout:=10.0",) if victim == "plant" else ()
    status, logs = paused_run(tmp_path, victim, 3.0, 6.0, *extra)
    lib = runner.run(params.load_case("case1", {"seed": 0, "duration": 6.0}))
    if victim in ("controller", "plant"):
        expected = {"recorder": 0, "learner": 0, "controller": 0, "plant": 0}
        assert status == expected, statuses(status, expected, tmp_path)
        assert "running degraded" not in logs["controller"], logs["controller"]
    rep = tmp_path / "rep"
    assert main(["report", str(tmp_path / "bag"), "--out", str(rep), "--incomplete"]) == 0
    s = json.loads((rep / "summary.json").read_text())
    if s.get("complete", True) and s.get("comparable", True):
        assert s["generations"] == lib.history, victim
    else:
        assert victim in ("learner", "recorder"), (victim, s.get("deviations"))
    if victim in ("controller", "plant"):
        assert s["generations"] == lib.history and "deviations" not in s
    if victim == "learner":
        # the controller ran degraded while the learner was stopped, no faster than the graph
        # had run (unpaced, plant and controller alone outrun the recorder by more than its
        # history); the learner, run again, resyncs
        # (the loop went on without it) and answers to the end, or, where the degraded loop
        # reached the end first, ends on the plant's statement. Either way every node exits
        # 0, the bag is complete, and the deviation is in it and in the summary.
        # Or the controller itself did not run for a while during the learner's pause (a
        # loaded machine: its log says so): it then gives the learner RECOVERY more after its
        # own pause (a paused controller does not take the learner for lost), the learner came
        # back within it, and the run is the undisturbed one (its generations checked above)
        if "deviations" not in s and "did not run for" in logs["controller"]:
            expected = {"recorder": 0, "learner": 0, "controller": 0, "plant": 0}
            assert status == expected, statuses(status, expected, tmp_path)
        else:
            learner_left_behind(status, logs, s, tmp_path)


def learner_left_behind(status, logs, s, tmp_path) -> None:
    """What a run whose learner was stopped while the loop went on must show: every node
    exits 0, the bag complete (with what the learner states it published), the summary not
    comparable, the controller's degraded samples and the learner's skipped ones in it."""
    expected = {"recorder": 0, "learner": 0, "controller": 0, "plant": 0}
    assert status == expected, statuses(status, expected, tmp_path)
    assert "learning complete" in logs["learner"] or \
        "the run ended without this learner" in logs["learner"], logs["learner"]
    assert "complete" not in s and s["comparable"] is False, s  # (set when incomplete)
    dev = {node.lstrip("/"): d for node, d in s["deviations"].items()}
    assert dev["controller"]["degraded_samples"] > 0, dev
    if "the run ended without this learner" in logs["learner"]:
        assert dev["learner"]["skipped_samples"] > 0, dev


@pytest.mark.graph
def test_a_learner_stopped_longer_than_the_writers_history_ends_on_the_plants_statement(tmp_path):
    """SIGSTOP to the learner 1 s into a 10 s run, SIGCONT 4 s later: the degraded loop sends
    more samples than the writers keep (messages.DEPTH), which the stopped learner never
    took, so none may come after SIGCONT. Run again, the learner either resyncs and answers
    to the end, or ends on the plant's final counts (it ran its whole run) with the samples
    it never took counted as skipped: every node exits 0, the bag is complete and not
    comparable. The stop is well inside the participant lease (8 s, announced every second,
    config/fastdds_*.xml): a node silent beyond it is dropped by its peers (docs/faults.md)."""
    from frictionga_ros.cli import main
    status, logs = paused_run(tmp_path, "learner", 4.0, 10.0)
    rep = tmp_path / "rep"
    assert main(["report", str(tmp_path / "bag"), "--out", str(rep), "--incomplete"]) == 0
    s = json.loads((rep / "summary.json").read_text())
    learner_left_behind(status, logs, s, tmp_path)


@pytest.mark.graph
def test_the_hang_bound_ends_a_process_whose_executor_stops_running():
    """runtime.guard_the_run (HANG_LIMIT shortened to 1 s): a process whose heartbeat does not
    move the bound on in time (a hung executor) exits with
    status 1, "Timeout" and every thread's stack on stderr."""
    code = ("import time; from frictionga_ros.nodes import runtime; runtime.HANG_LIMIT = 1.0; "
            "runtime.guard_the_run(); time.sleep(30)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("Timeout (0:00:01)!"), proc.stderr
    assert 'File "<string>", line 1' in proc.stderr, proc.stderr


@pytest.mark.graph
def test_the_hang_bound_ends_a_process_stuck_in_c_with_the_gil_held():
    """runtime.bound: faulthandler's C thread ends the process even while the main thread is
    stuck in C holding the GIL (where no Python timer runs), at the bound set last."""
    code = ("import ctypes, threading, time; from frictionga_ros.nodes import runtime; "
            "runtime.bound(0.5); runtime.bound(1.5); "
            "threading.Timer(0.2, lambda: print('python timer', flush=True)).start(); "
            "ctypes.PyDLL(None).sleep(30)")  # PyDLL: the call keeps the GIL
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    # status 1 and the bound's header: the bound ended it (the sleep's end would be status 0)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("Timeout (0:00:01.500000)!"), proc.stderr
    assert "python timer" not in proc.stdout  # the GIL was held throughout


WAY_OUT = ("import ctypes, sys; from frictionga_ros.nodes import runtime; "
           "runtime.EXIT_GRACE = 2.0\n"
           "runtime.transport_profile()  # as every node's process does first\n"
           "class Node:\n"
           "    def on_exit(self): {on_exit}\n"
           "    def destroy_node(self): ctypes.PyDLL(None).sleep(30)\n"
           "print('the run', flush=False)\n"
           "runtime._way_out({status}, {{'node': Node()}})\n"
           "print('after the way out')\n")

def test_the_way_out_waits_the_heartbeat_period_of_the_profile_in_force(tmp_path):
    """How long a node outlives its last message (two heartbeats) is read from the Fast DDS
    profile in force: the shipped profiles' 100 ms, Fast DDS's own 3 s where none is in force,
    the file is unreadable or sets no default writer's period."""
    from frictionga_ros.nodes.process import DDS_HEARTBEAT, heartbeat_period
    assert heartbeat_period(str(ROOT / "config" / "fastdds_writers.xml")) == 0.1
    assert heartbeat_period(str(ROOT / "config" / "fastdds_loopback.xml")) == 0.1
    other = tmp_path / "other.xml"
    other.write_text('<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">'
                     '<data_writer profile_name="w" is_default_profile="true"><times>'
                     '<heartbeatPeriod><sec>1</sec><nanosec>500000000</nanosec>'
                     '</heartbeatPeriod></times></data_writer></profiles>')
    assert heartbeat_period(str(other)) == 1.5
    (tmp_path / "bad.xml").write_text("<profiles")
    assert DDS_HEARTBEAT == 3.0
    for none in ("", str(tmp_path / "missing.xml"), str(tmp_path / "bad.xml"),
                 str(ROOT / "package.xml")):
        assert heartbeat_period(none) == DDS_HEARTBEAT, none



@pytest.mark.graph
@pytest.mark.parametrize("status", [0, 3])
def test_the_way_out_closes_the_files_and_ends_with_the_runs_status(status):
    """runtime._way_out: on_exit (the node's files), what was printed flushed, then the process
    ends with the run's status; the node is never destroyed (rcl's node destruction is where
    Fast DDS's participant deletion can spin for good: here it would hang 30 s)."""
    code = WAY_OUT.format(on_exit="print('files closed')", status=status)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == status, proc.stderr
    assert proc.stdout == "the run\nfiles closed\n", proc.stdout
    assert proc.stderr == ""


@pytest.mark.graph
def test_a_way_out_hung_before_the_files_are_closed_ends_with_status_1_and_the_stacks(tmp_path):
    """runtime._way_out (EXIT_GRACE shortened to 2 s) whose node hangs in C, holding the GIL,
    in on_exit: status 1 after 2 s, with the stacks; the launcher names the phase from them."""
    from frictionga_ros.launch.procs import hung_phase
    code = WAY_OUT.format(on_exit="ctypes.PyDLL(None).sleep(30)", status=0)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("Timeout (0:00:02)!") and " in on_exit\n" in proc.stderr
    (tmp_path / "plant.log").write_text("[INFO] [1.0] [plant]: sample 0\n" + proc.stderr)
    assert hung_phase(tmp_path / "plant.log") == "its way out (closing its files) did not finish"
    (tmp_path / "plant.log").write_text("Timeout (0:02:00)!\nThread 0x1 (most recent call first):"
                                        "\n  File \"x.py\", line 3 in _spin\n")
    assert hung_phase(tmp_path / "plant.log") == "its executor did not run"


@pytest.mark.graph
@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGINT])
def test_a_signal_to_run_case_stops_every_node_and_closes_the_bag(tmp_path, sig):
    """SIGHUP (a lost terminal) or SIGINT to run_case.sh itself mid-run: it says so, exits
    128 + the signal, every node is gone, and the recorder closed its bag (metadata written,
    marked incomplete with the reason)."""
    out = tmp_path / "run"
    proc = start_run(out, "-p", "duration:=60.0")
    try:
        wait_for(lambda: "sample 0 " in plant_log(out) or proc.poll() is not None, 120,
                 "sample 0")
        assert proc.poll() is None, proc.communicate()[1]
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=30)
    assert proc.returncode == 128 + sig
    assert f"frictionga run: stopped by {signal.Signals(sig).name}; stopping every node" in stderr
    assert "Traceback" not in stderr
    assert not any(alive(int(p)) for p in pids(out).values())
    meta = yaml.safe_load((out / "bag" / "metadata.yaml").read_text())
    custom = meta["rosbag2_bagfile_information"]["custom_data"]
    assert custom["frictionga.complete"] == "false" and custom["frictionga.stopped"]
