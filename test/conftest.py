import os
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

from frictionga_ros.core import params
from frictionga_ros.launch.procs import Domain


#: fixtures that start the graph or rclpy: a test that uses one is a graph test
GRAPH_FIXTURES = {"case1_run", "ros"}


#: fixtures that start a graph once for several tests: under pytest-xdist (scripts/test.sh,
#: --dist loadgroup) the tests that share one go to one worker, so that it starts once
SHARED_RUNS = ("case1_run", "live")


#: the modules whose tests take longest (a scratch install, Dask clusters, killed and paused
#: nodes, the live view), run first: in parallel workers the short ones then fill the end,
#: rather than one long test running alone while the other worker idles
FIRST = ("test_extras.py", "test_grid.py", "test_faults.py", "test_viewer.py", "test_bag.py",
         "test_integrity.py")


def pytest_collection_modifyitems(items):
    quick = os.environ.get("FRICTIONGA_QUICK") == "1"  # scripts/test.sh --quick
    # a stable sort: each module's tests stay together and in their order
    items.sort(key=lambda item: FIRST.index(item.path.name) if item.path.name in FIRST
               else len(FIRST))
    for item in items:
        names = set(getattr(item, "fixturenames", ()))
        if GRAPH_FIXTURES & names:
            item.add_marker(pytest.mark.graph)
        for shared in SHARED_RUNS:
            if shared in names:
                item.add_marker(pytest.mark.xdist_group(shared))
        if quick and item.get_closest_marker("slow"):
            item.add_marker(pytest.mark.skip(reason="slow: scripts/test.sh --quick skips it"))


def _started_by_the_project() -> bool:
    """Whether the process being started is the project's (the nearest caller outside the
    standard library is in this checkout), not a library's own helper (glfw, imported with
    mujoco, asks a subprocess for its version)."""
    stdlib = sysconfig.get_paths()["stdlib"]
    frame = sys._getframe(2)
    while frame is not None:
        name = frame.f_code.co_filename
        if not name.startswith(stdlib) and not name.startswith("<"):
            return name.startswith(str(ROOT)) and "site-packages" not in name
        frame = frame.f_back
    return False


@pytest.fixture(autouse=True)
def _graph_marker_is_right(request, monkeypatch):
    """A test not marked ``graph`` whose code starts a process fails at once, naming the
    marker: ``-m "not graph"`` then runs only tests that start none."""
    if request.node.get_closest_marker("graph"):
        return
    import multiprocessing.process
    popen_init, process_start = subprocess.Popen.__init__, multiprocessing.process.BaseProcess.start

    def refuse(real):
        def call(*a, **k):
            if _started_by_the_project():
                raise AssertionError(f"{request.node.nodeid} starts a process: mark it "
                                     f"@pytest.mark.graph")
            return real(*a, **k)
        return call

    monkeypatch.setattr(subprocess.Popen, "__init__", refuse(popen_init))
    monkeypatch.setattr(multiprocessing.process.BaseProcess, "start", refuse(process_start))


def run_case_env() -> dict:
    """The environment for scripts/run_case.sh: without the ROS_DOMAIN_ID the session's
    in-process ROS fixture sets, so that each run picks a free domain of its own (run_case.sh
    honours a ROS_DOMAIN_ID already set)."""
    return {k: v for k, v in os.environ.items() if k != "ROS_DOMAIN_ID"}


@pytest.fixture
def case1():
    return params.load_case("case1")


def case(name="case1", **over):
    return params.load_case(name, over)


#: what differs between two runs of the same parameters by nature: how long they took, what
#: made them (summary.json's "versions" is the same within one environment, compared anyway)
NOT_RESULTS = ("wall_s",)


def truth_differs(bag, trace) -> list[str]:
    """The per-sample truths (t, x1, v, f_n, f_t, x1d) of the report of ``bag`` that are not
    equal element by element to the in-process ``trace``'s (runner.Run.trace)."""
    import numpy as np
    from frictionga_ros.analysis import report
    from frictionga_ros.core.truth import desired_path
    rec = report.read(bag)
    p = rec.params
    mine = {"t": rec.t, "x1": rec.x1, "v": rec.v, "f_n": rec.f_n, "f_t": rec.f_t,
            "x1d": desired_path(rec.t, p["x1d_amplitude"], p["x1d_omega"])[0]}
    return [k for k, a in mine.items() if not np.array_equal(a, trace[k])]


def differing(a: dict, b: dict, keys=None) -> list[str]:
    """The keys of summary ``b`` (or ``keys``) whose values differ from ``a``'s, floats
    compared exactly (their repr round-trips; NaN equals NaN)."""
    import json
    keys = [k for k in (keys or b) if k not in NOT_RESULTS]
    return [k for k in keys if json.dumps(a.get(k), sort_keys=True)
            != json.dumps(b.get(k), sort_keys=True)]


@pytest.fixture(scope="session")
def case1_run(tmp_path_factory):
    """scripts/run_case.sh case1 OUT 0, as a user runs it: the graph with the recorder, and
    the report from the bag. Shared by every test that looks at a recorded run."""
    out = tmp_path_factory.mktemp("graph") / "case1"
    proc = run_case(["case1", str(out), "0"], figures=True)
    assert proc.returncode == 0, proc.stdout + proc.stderr + node_logs(out)
    return out


#: run_case.sh's own time limit in the tests (s): below the subprocess timeout, so that a run
#: that hangs is stopped by run_case.sh, which names the nodes still running and has each
#: write its Python stacks to its log (node_logs shows them)
RUN_LIMIT = 240


def run_case(args, timeout=RUN_LIMIT + 60, env=None, figures=False, **kw):
    """scripts/run_case.sh ARGS, its output captured, bounded by its own time limit; with
    --no-figures unless ``figures`` (the figures cost a second of a run and are checked on
    case1_run's)."""
    env = dict(run_case_env() if env is None else env)
    env.setdefault("FRICTIONGA_RUN_TIMEOUT", str(RUN_LIMIT))
    flags = [] if figures else ["--no-figures"]
    return subprocess.run([str(ROOT / "scripts" / "run_case.sh"), *flags, *map(str, args)],
                          capture_output=True, text=True, timeout=timeout, env=env, **kw)


def node_logs(out, lines=60) -> str:
    """The last ``lines`` lines of every node log of the run in ``out``, for a failure message."""
    return log_tails(sorted((Path(out) / "logs").glob("*.log")), lines)


def log_tails(logs, lines=60) -> str:
    """The last ``lines`` lines of each log file, headed by its name: a failure message as a
    string (pytest shows a string whole; a dict of logs it cuts to one line)."""
    text = ""
    for log in logs:
        tail = Path(log).read_text(errors="replace").splitlines()[-lines:]
        text += f"\n--- {Path(log).name} (last {len(tail)} lines) ---\n" + "\n".join(tail)
    return text


def statuses(status: dict, expected: dict, logdir, lines=60) -> str:
    """A failure message for exit statuses other than ``expected``: both, then the log tails
    of the nodes whose status differs (their names first), then those of the others."""
    odd = [n for n in status if status.get(n) != expected.get(n)]
    rest = [n for n in status if n not in odd]
    return (f"exit statuses {status}, expected {expected}; differing: {odd}"
            + log_tails([Path(logdir) / f"{n}.log" for n in odd + rest], lines))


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


#: runs ``argv`` with writes limited to LIMIT bytes a file: a write beyond fails (EFBIG, as a
#: full disk fails with ENOSPC: an OSError from the same write calls), SIGXFSZ ignored
FSIZE = ("import os, resource, signal, sys; signal.signal(signal.SIGXFSZ, signal.SIG_IGN); "
         "n = int(sys.argv[1]); resource.setrlimit(resource.RLIMIT_FSIZE, (n, n)); "
         "os.execv(sys.argv[2], sys.argv[2:])")


def wait_for(pred, timeout, what):
    """Poll ``pred`` until it holds; AssertionError naming ``what`` after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


def until_up(proc, timeout: float = 60.0, up: str = "intruder up") -> str:
    """What a started helper process wrote to its stdout up to and including its line
    ``up`` (Fast DDS may log a line of its own first, e.g. a shared-memory port it could not
    lock), or up to its end or ``timeout`` s; the rest stays for its communicate()."""
    import queue
    import threading
    lines: queue.Queue = queue.Queue()

    def read():
        for line in proc.stdout:
            lines.put(line)
            if up in line:
                break
        lines.put(None)
    threading.Thread(target=read, daemon=True).start()
    said, deadline = "", time.monotonic() + timeout
    while True:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            return said
        if line is None:
            return said
        said += line
        if up in line:
            return said
