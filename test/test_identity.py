"""The graph knows its peers: a second publisher of a lock-step stream (a duplicate learner,
a foreign node commanding the plant, a second graph in the same domain and namespace) stops
the run with one clear error, and never exits 0 with a changed result."""
import json
import os
import re
import subprocess
import sys
import time

import pytest
import yaml

from frictionga_ros.launch.procs import Domain
from conftest import ROOT, run_case_env, until_up

RUN_CASE = str(ROOT / "scripts" / "run_case.sh")
FOREIGN = """
import sys, time, rclpy
from rclpy.node import Node
from frictionga_ros import topics
from frictionga_ros.nodes import messages as msg
rclpy.init()
node = Node("intruder")
pub = node.create_publisher(msg.JointState, topics.JOINT_COMMAND.name, msg.STREAM_QOS)
print("intruder up", flush=True)
end = time.monotonic() + float(sys.argv[1])
k = 0
while time.monotonic() < end:
    pub.publish(msg.encode_joint_command(k, 0.002, 0.0, 0.0))
    k += 1
    rclpy.spin_once(node, timeout_sec=0.002)
rclpy.shutdown()
"""


# Simulated seconds of the runs an intruder must stop: a stopped run ends at once, and a run
# long enough that discovery (which may take seconds under load: DDS repeats its
# announcements) surely identifies the intruder while it goes on: a graph may run 2,000
# samples in under 2 s, before a duplicate's publisher is discovered (nothing of it is taken
# then: a DDS reader takes nothing from an undiscovered writer, but the test is about the stop).
LONG_RUN = "30.0"


def run_with(tmp_path, extra_cmds, *node_args):
    """run_case.sh case1 (LONG_RUN simulated seconds) in a domain of its own, with
    ``extra_cmds`` started in the same domain first, each up (the intruder's publisher, a
    node's participant); (run_case's exit status, its stderr, the extra processes' outputs)."""
    dom = Domain()
    env = dom.env(run_case_env())
    extras = [subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                               text=True, cwd=tmp_path) for cmd in extra_cmds]
    try:
        for e, cmd in zip(extras, extra_cmds):
            if "-c" in cmd:  # the intruder: wait until its publisher exists (or it failed)
                said = until_up(e)
                assert "intruder up" in said, said
            else:  # a node: wait until its DDS participant is up (it holds UDP sockets); its
                # endpoints follow (it logs nothing before its peers are there)
                deadline = time.monotonic() + 60
                while time.monotonic() < deadline and e.poll() is None and \
                        not _udp_addresses(e.pid):
                    time.sleep(0.2)
                assert e.poll() is None, e.stdout.read()
        proc = subprocess.run([RUN_CASE, "case1", str(tmp_path / "run"), "0", "--",
                               "-p", f"duration:={LONG_RUN}", *node_args], env=env,
                              capture_output=True, text=True, timeout=240)
    finally:
        for e in extras:
            e.kill()
        outs = [e.communicate(timeout=30)[0] for e in extras]
        dom.release()
    return proc.returncode, proc.stderr, outs


def assert_no_complete_bag(tmp_path, run="run"):
    """No bag, or one marked incomplete with the reason it stopped."""
    path = tmp_path / run / "bag" / "metadata.yaml"
    if path.exists():
        custom = yaml.safe_load(path.read_text())["rosbag2_bagfile_information"]["custom_data"]
        assert custom["frictionga.complete"] == "false"
        assert custom.get("frictionga.stopped")


@pytest.mark.graph
def test_a_duplicate_learner_stops_the_run(tmp_path):
    learner = [str(ROOT / ".venv" / "bin" / "learner") if (ROOT / ".venv/bin/learner").exists()
               else "learner", "--ros-args", "--params-file", str(ROOT / "config/case1.yaml"),
               "-p", f"duration:={LONG_RUN}", "-p", "startup_timeout:=60.0"]
    rc, err, _ = run_with(tmp_path, [learner])
    print(err)
    assert rc != 0, err
    # whichever of the learner's three streams a node matched first; the second learner is
    # named once discovery has identified its node
    assert re.search(r"a second publisher of /(friction_compensation|learner/candidate|"
                     r"learner/best) appeared \(publishers: .*/learner", err), err
    assert not (tmp_path / "run" / "summary.json").exists()
    assert_no_complete_bag(tmp_path)


@pytest.mark.graph
def test_a_foreign_node_commanding_the_plant_stops_the_run_before_a_command_is_applied(
        tmp_path):
    rc, err, outs = run_with(tmp_path, [[sys.executable, "-c", FOREIGN, "60"]])
    assert rc != 0, err
    # the intruder is named once discovery has identified its node
    # the intruder alone (before the controller) or beside it
    assert re.search(r"a publisher of /joint_command that is not the graph's /controller "
                     r"appeared \(node /intruder\)|a second publisher of /joint_command "
                     r"appeared \(publishers: ", err), err
    assert not (tmp_path / "run" / "summary.json").exists()
    assert_no_complete_bag(tmp_path)
    plant = (tmp_path / "run" / "logs" / "plant.log").read_text()
    # the plant either stopped on the intruder or never started: no sample was advanced on
    # a forged command (the plant logs "run complete" only at the end)
    assert "run complete" not in plant


@pytest.mark.graph
def test_two_graphs_in_one_domain_and_namespace_stop_with_a_clear_error(tmp_path):
    dom = Domain()
    env = dom.env(run_case_env())
    try:
        procs = [subprocess.Popen([RUN_CASE, "case1", str(tmp_path / n), "0", "--", "-p",
                                   f"duration:={LONG_RUN}"], env=env, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for n in ("a", "b")]
        outs = [p.communicate(timeout=240) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
        dom.release()
    # the graph whose node sees the other's publisher first stops; the other one stops too,
    # unless the first was gone before it had discovered it (a slow start-up): that one then
    # ran alone, and its result must be the clean run's. Or that one took the first one's
    # samples before discovery had shown it both publishers of a stream (both nodes are
    # /plant), then found its own plant behind them: it fails, with no summary and no
    # complete bag, never a result
    stopped = [p.returncode != 0 for p in procs]
    assert any(stopped), [err for _, err in outs]
    assert any("a second publisher of" in err for _, err in outs), [err for _, err in outs]
    for n, p, (_, err) in zip(("a", "b"), procs, outs):
        if p.returncode != 0:
            assert "a second publisher of" in err or "FAILED: node" in err, err
            assert not (tmp_path / n / "summary.json").exists(), err
            assert_no_complete_bag(tmp_path, n)
        else:
            from frictionga_ros.analysis import runner
            from frictionga_ros.core import params
            s = json.loads((tmp_path / n / "summary.json").read_text())
            ref = runner.run(params.load_case("case1", {"seed": 0, "duration": float(LONG_RUN)})).summary()
            # its numbers the clean run's; a latched message of the other graph's nodes that
            # reached its recorder first is not recorded, and the run says so
            assert s["generations"] == ref["generations"], err
            assert set(s.get("deviations", {})) <= {"not_recorded"}, s["deviations"]


def _udp_addresses(pid: int) -> set[str]:
    """Local addresses of the UDP sockets a process holds (from /proc, no tools needed)."""
    import socket
    import struct
    inodes = set()
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            link = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = set()
    with open(f"/proc/{pid}/net/udp") as f:
        for line in f.readlines()[1:]:
            cols = line.split()
            if cols[9] in inodes:
                host = socket.inet_ntoa(struct.pack("<I", int(cols[1].split(":")[0], 16)))
                out.add(host)
    return out


def _shm_files(pid: int) -> set[str]:
    """The Fast DDS files in /dev/shm a process maps or holds open (the shared-memory
    transport's segments and port files: what a killed node would leave behind; lttng's
    wait files, which every process of this user shares, are not Fast DDS's)."""
    held = set()
    with open(f"/proc/{pid}/maps") as f:
        held |= {line.split()[-1] for line in f if "/dev/shm/fastrtps" in line
                 or "/dev/shm/sem.fastrtps" in line}
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
        except OSError:
            continue
        if "fastrtps" in target and target.startswith("/dev/shm/"):
            held.add(target)
    return held


@pytest.mark.graph
def test_run_case_binds_fast_dds_to_the_loopback_and_leaves_nothing_in_dev_shm(tmp_path):
    """Each node's sockets are on the loopback, and no node maps or holds a file in /dev/shm
    (looked at in each node's /proc, so that another process on the machine using shared
    memory meanwhile, a test beside this one, does not count)."""
    import time
    out = tmp_path / "run"
    shm: dict[str, set] = {}
    proc = subprocess.Popen([RUN_CASE, "case1", str(out), "0", "--", "-p", "duration:=3.0",
                             "-p", "real_time_factor:=1.0"], env=run_case_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen = {}
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and len(seen) < 4:
            pids = out / "logs" / "pids"
            plant = out / "logs" / "plant.log"
            if pids.exists() and plant.exists() and "sample" in plant.read_text() + "sample":
                for line in pids.read_text().split("\n"):
                    if line.strip():
                        name, pid = line.split()
                        try:
                            addrs = _udp_addresses(int(pid))
                            held = _shm_files(int(pid))
                        except OSError:
                            continue
                        shm.setdefault(name, set()).update(held)
                        if addrs:
                            seen[name] = addrs
            time.sleep(0.2)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, err
    assert set(seen) == {"plant", "controller", "learner", "recorder"}, seen
    for name, addrs in seen.items():
        # the loopback, and the discovery multicast group joined on it
        assert addrs <= {"127.0.0.1", "239.255.0.1"}, (name, addrs)
    assert set(shm) >= set(seen) and not any(shm.values()), shm
