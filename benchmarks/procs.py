"""Starting node processes without launch: a private ROS domain, logs, timeouts, cleanup.

Used by the benchmarks and the tests (scripts/run_case.sh does the same in bash, with the
same domain locks, so runs of either kind never share a domain). :func:`start_graph` is the
graph's start-up sequence, written once for both.
"""
from __future__ import annotations

import fcntl
import os
import random
import signal
import subprocess
import time
from pathlib import Path


class Domain:
    """A ROS_DOMAIN_ID held through a lock file for as long as this object lives."""

    def __init__(self):
        self.fd = None
        for d in random.sample(range(1, 201), 200):
            path = f"/tmp/frictionga-domain-{d}.lock"
            fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                # the holder removes the file at release: a lock on a removed file is no lock
                if os.fstat(fd).st_ino != os.stat(path).st_ino:
                    raise OSError("removed meanwhile")
            except OSError:
                os.close(fd)
                continue
            self.fd, self.id, self.path = fd, d, path
            return
        raise RuntimeError("no free ROS domain id")

    def env(self, base: dict | None = None) -> dict:
        env = dict(os.environ if base is None else base)
        env["ROS_DOMAIN_ID"] = str(self.id)
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        return env

    def release(self) -> None:
        """Remove the lock file (still held, so no other run holds it) and let go."""
        if self.fd is not None:
            try:
                os.unlink(self.path)
            except OSError:
                pass
            os.close(self.fd)
            self.fd = None


class Procs:
    """Processes started in one domain; all of them are ended on exit of the with-block."""

    def __init__(self, logdir: str | Path, env: dict | None = None):
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self.domain = Domain()
        self.env = self.domain.env(env)
        self.procs: dict[str, subprocess.Popen] = {}

    def __enter__(self) -> "Procs":
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()
        self.domain.release()

    def start(self, name: str, argv: list[str]) -> subprocess.Popen:
        log = open(self.logdir / f"{name}.log", "wb")
        p = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT, env=self.env,
                             stdin=subprocess.DEVNULL, start_new_session=True)
        log.close()
        self.procs[name] = p
        return p

    def log(self, name: str) -> str:
        return (self.logdir / f"{name}.log").read_text(errors="replace")

    def wait(self, timeout: float, names: list[str] | None = None) -> dict[str, int | None]:
        """Exit statuses once all (or ``names``) ended, or None for those still running at
        the timeout."""
        names = list(self.procs) if names is None else names
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(self.procs[n].poll() is not None for n in names):
                break
            time.sleep(0.05)
        return {n: self.procs[n].poll() for n in names}

    def signal(self, name: str, sig: int) -> None:
        p = self.procs[name]
        if p.poll() is None:
            os.killpg(p.pid, sig)

    def stop_all(self, grace: float = 3.0) -> None:
        for name in self.procs:
            self.signal(name, signal.SIGTERM)
        deadline = time.monotonic() + grace
        for p in self.procs.values():
            try:
                p.wait(max(0.01, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for p in self.procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)


def executable(name: str) -> str:
    """A console script of this package: beside the running interpreter, else on PATH."""
    import shutil
    import sys
    here = Path(sys.executable).parent / name
    found = str(here) if here.exists() else shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"no '{name}' executable beside {sys.executable} or on PATH")
    return found


def node_argv(node: str, params_file: str | Path, *args: str) -> list[str]:
    """argv of a node executable with a params file and ``-p name:=value`` items."""
    argv = [executable(node), "--ros-args", "--params-file", str(params_file)]
    for a in args:
        argv += ["-p", a]
    return argv


def start_graph(procs: Procs, params_file: str | Path, *args: str, bag: str | Path | None = None,
                learner: str = "learner") -> None:
    """Start the graph as scripts/run_case.sh does: the recorder first (with ``bag``), then
    learner, controller and the plant, which waits for all of them. ``args`` are
    ``name:=value`` items for every node; ``learner`` names the learner's process."""
    args += (f"wait_for:=learner,controller{',recorder' if bag is not None else ''}",)
    if bag is not None:
        procs.start("recorder", node_argv("recorder", params_file, *args, f"path:={bag}"))
    procs.start(learner, node_argv("learner", params_file, *args))
    procs.start("controller", node_argv("controller", params_file, *args))
    procs.start("plant", node_argv("plant", params_file, *args))


class DaskCluster:
    """A Dask cluster on 127.0.0.1 as a user starts one: ``dask scheduler`` and ``workers``
    ``dask worker`` processes (one thread each, no nanny: a killed worker stays dead), on a
    free port; logs in ``logdir``. A context manager: every process killed on exit."""

    def __init__(self, workers: int, logdir: str | Path):
        import socket
        import sys
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.address = f"tcp://127.0.0.1:{port}"
        self.dask = str(Path(sys.executable).parent / "dask")
        self.logdir = Path(logdir)
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs = []
        self._start("scheduler", ["scheduler", "--host", "127.0.0.1", "--port", str(port),
                                  "--no-dashboard"])
        for i in range(1, workers + 1):
            self._start(f"w{i}", ["worker", self.address, "--name", f"w{i}", "--nthreads", "1",
                                  "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"])
        self.workers = workers

    def _start(self, name: str, args: list[str]) -> None:
        self.logdir.mkdir(parents=True, exist_ok=True)
        log = open(self.logdir / f"dask-{name}.log", "w")
        self._logs.append(log)
        self.procs[name] = subprocess.Popen([self.dask, *args], stdout=log,
                                            stderr=subprocess.STDOUT, start_new_session=True)

    def wait(self, timeout: float = 120.0) -> "DaskCluster":
        """Until every worker has registered with the scheduler."""
        from frictionga_ros.analysis.grid import connect
        client = connect(self.address, timeout=timeout)
        try:
            client.wait_for_workers(self.workers, timeout=timeout)
        finally:
            client.close()
        return self

    def kill(self, name: str) -> int:
        """SIGKILL one process (a worker: w1, w2, ...); its exit status."""
        p = self.procs[name]
        os.killpg(p.pid, signal.SIGKILL)
        return p.wait(timeout=30)

    def close(self) -> None:
        for p in self.procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(timeout=30)
        for log in self._logs:
            log.close()

    def __enter__(self) -> "DaskCluster":
        try:
            return self.wait()
        except BaseException:
            self.close()
            raise

    def __exit__(self, *exc) -> None:
        self.close()
