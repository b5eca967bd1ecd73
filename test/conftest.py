import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # benchmarks/ (procs) lives in the source tree, not the package

from frictionga_ros.core import params as P
from benchmarks.procs import Domain


def run_case_env() -> dict:
    """The environment for scripts/run_case.sh: without the ROS_DOMAIN_ID the session's
    in-process ROS fixture sets, so that each run picks a free domain of its own (run_case.sh
    honours a ROS_DOMAIN_ID already set)."""
    return {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}


@pytest.fixture
def case1():
    return P.load_case("case1")


def case(name="case1", **over):
    return P.load_case(name, over)


@pytest.fixture(scope="session")
def case1_run(tmp_path_factory):
    """scripts/run_case.sh case1 OUT 0, as a user runs it: the graph with the recorder, and
    the report from the bag. Shared by every test that looks at a recorded run."""
    out = tmp_path_factory.mktemp("graph") / "case1"
    proc = subprocess.run([str(ROOT / "scripts" / "run_case.sh"), "case1", str(out), "0"],
                          capture_output=True, text=True, timeout=300, env=run_case_env())
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return out


@pytest.fixture(scope="session")
def ros():
    """rclpy in this process, in a ROS domain of its own (``ros.domain``)."""
    import rclpy
    dom = Domain()
    old = {k: os.environ.get(k) for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE")}
    os.environ.update(dom.env({}))
    rclpy.init(args=[])
    rclpy.domain = dom
    yield rclpy
    rclpy.shutdown()
    for k, v in old.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v
    dom.release()


def wait_for(pred, timeout, what):
    """Poll ``pred`` until it holds; AssertionError naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")
