"""The launcher's nodes forked from the zygote (nodes/zygote.py, launch/procs.py): each ends
with its own status and log, as a node in an interpreter of its own does; what the zygote
cannot start as that node would start (another program, an environment that changes what is
imported, FRICTIONGA_FORK=0) is started as it is. That forked nodes give the results of
separate interpreters bit for bit: test_graph's two namespaces."""
import os
import signal
import subprocess

import pytest
from conftest import wait_for

from frictionga_ros.launch import launcher
from frictionga_ros.launch.forked import LOST, Forked, Zygote
from frictionga_ros.launch.procs import Procs, executable, exit_status

pytestmark = pytest.mark.graph


def test_a_forked_node_has_its_own_status_log_and_signals(tmp_path):
    with Procs(tmp_path) as procs:
        helped = procs.start("help", [executable("plant"), "--help"])
        assert isinstance(helped, Forked)
        assert helped.wait(60) == 0
        assert "usage: plant" in procs.log("help")
        bad = procs.start("bad", [executable("controller"), "--ros-args", "-p", "durration:=1.0"])
        assert bad.wait(60) == 2
        assert "unknown parameter 'durration' (did you mean duration?)" in procs.log("bad")
        waiting = procs.start("waiting", [executable("plant"), "--ros-args",
                                          "-p", "startup_timeout:=60.0"])
        assert waiting.poll() is None
        assert procs.running() == ["waiting"]
        # called by its node's name, as ps and pkill show it (prctl PR_SET_NAME)
        wait_for(lambda: open(f"/proc/{waiting.pid}/comm").read().strip() == "plant", 30,
                 "the forked plant to be called plant")
        zygote = procs.zygote.proc
        os.kill(waiting.pid, signal.SIGKILL)
        assert exit_status(waiting.wait(30)) == 128 + signal.SIGKILL
        again = procs.start("again", [executable("plant"), "--ros-args",
                                      "-p", "startup_timeout:=60.0"])
        assert again.poll() is None  # waiting for its peers, as the with-block ends
    assert again.returncode is not None  # ended by stop_all, not left behind
    assert zygote.poll() is not None and procs.zygote is None


def test_what_the_zygote_cannot_start_as_it_is_gets_an_interpreter_of_its_own(tmp_path):
    with Procs(tmp_path / "other") as procs:
        assert isinstance(procs.start("echo", ["/bin/echo", "hi"]), subprocess.Popen)
        assert procs.procs["echo"].wait(30) == 0 and procs.zygote is None
    with Procs(tmp_path / "off", dict(os.environ, FRICTIONGA_FORK="0")) as procs:
        assert isinstance(procs.start("help", [executable("plant"), "--help"]), subprocess.Popen)
        assert procs.procs["help"].wait(60) == 0 and procs.zygote is None
    with Procs(tmp_path / "imports") as procs:
        assert isinstance(procs.start("help", [executable("plant"), "--help"]), Forked)
        procs.env["NUMBA_DISABLE_JIT"] = "1"
        assert isinstance(procs.start("cold", [executable("plant"), "--help"]),
                          subprocess.Popen)
        assert [procs.procs[n].wait(60) for n in ("help", "cold")] == [0, 0]
        assert "usage: plant" in procs.log("cold")


def test_a_zygote_that_cannot_load_leaves_the_nodes_to_start_on_their_own(tmp_path):
    """A zygote whose imports fail (here: rosbags, which the recorder imports, hidden by a
    module of the same name that raises) says why in its log; the node is then started as
    it is and fails as it fails on its own (the plant imports rosbags too), in its own log."""
    (tmp_path / "hidden" / "rosbags").mkdir(parents=True)
    (tmp_path / "hidden" / "rosbags" / "__init__.py").write_text(
        "raise ImportError('hidden for the test')\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "hidden"))
    with Procs(tmp_path / "logs", env) as procs:
        p = procs.start("help", [executable("plant"), "--help"])
        assert isinstance(p, subprocess.Popen)
        assert "hidden for the test" in procs.log("zygote")
        assert p.wait(60) == 1 and "hidden for the test" in procs.log("help")


def catches(pid: int, sig: int) -> bool:
    """Whether process ``pid`` has a handler of its own for ``sig`` (/proc: SigCgt)."""
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) >> (sig - 1) & 1)
    return False


def test_a_zygote_started_before_its_run_folder_is_known_logs_there_all_it_said(tmp_path):
    """`frictionga run` starts its zygote first (forked.early) and names its log once the run
    is checked: what it wrote before (here a line of a sitecustomize module, at its
    interpreter's start) is in the run's zygote.log, for a zygote that loads and for one
    that cannot (its why); a run refused before any node starts ends its zygote at once."""
    (tmp_path / "site").mkdir()
    (tmp_path / "site" / "sitecustomize.py").write_text(
        "import sys\nsys.stderr.write('said before its log was named\\n')\n")
    env = dict(os.environ, PYTHONPATH=str(tmp_path / "site"))
    with Procs(tmp_path / "loads", env, zygote=Zygote(env)) as procs:
        p = procs.start("help", [executable("plant"), "--help"])
        assert isinstance(p, Forked) and p.wait(60) == 0
        wait_for(lambda: "said before its log was named" in procs.log("zygote"), 30,
                 "the zygote's first words in its log")
    (tmp_path / "site" / "rosbags").mkdir()
    (tmp_path / "site" / "rosbags" / "__init__.py").write_text(
        "raise ImportError('hidden for the test')\n")
    with Procs(tmp_path / "fails", env, zygote=Zygote(env)) as procs:
        p = procs.start("help", [executable("plant"), "--help"])
        assert isinstance(p, subprocess.Popen) and p.wait(60) == 1
        log = procs.log("zygote")
        assert "said before its log was named" in log and "hidden for the test" in log
    refused = Zygote(dict(os.environ))
    assert launcher.main(["case1", str(tmp_path / "run"), "--", "-p", "durration:=1.0"],
                         zygote=refused) == 2
    assert refused.proc.poll() is not None and not (tmp_path / "run").exists()


def test_a_killed_zygote_takes_its_nodes_with_it_and_their_ends_are_seen(tmp_path):
    """Under the launcher (FRICTIONGA_DIE_WITH_PARENT=1) a node dies with its zygote as with
    the launcher: the zygote SIGKILLed, the waiting node gets SIGTERM and ends; Procs sees
    the end, its status lost with the zygote (LOST)."""
    env = dict(os.environ, FRICTIONGA_DIE_WITH_PARENT="1")
    with Procs(tmp_path, env) as procs:
        node = procs.start("plant", [executable("plant"), "--ros-args",
                                     "-p", "startup_timeout:=60.0"])
        assert isinstance(node, Forked) and node.poll() is None
        wait_for(lambda: catches(node.pid, signal.SIGTERM), 60, "the plant's signal handlers")
        procs.zygote.proc.kill()
        assert node.wait(30) == LOST
        assert procs.running() == []
    assert "stopped by signal SIGTERM" in procs.log("plant")


def test_a_node_forked_as_its_zygote_dies_dies_with_it(tmp_path):
    """A node whose zygote is gone before the node has started to watch it (here: killed
    as soon as the fork is made) still ends: it asks to die with the zygote's pid as the one
    it was forked by, at once after the fork."""
    env = dict(os.environ, FRICTIONGA_DIE_WITH_PARENT="1")
    with Procs(tmp_path, env) as procs:
        node = procs.start("plant", [executable("plant"), "--ros-args",
                                     "-p", "startup_timeout:=60.0"])
        procs.zygote.proc.kill()
        assert node.wait(30) == LOST
