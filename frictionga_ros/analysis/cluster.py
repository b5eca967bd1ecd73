"""A local Dask cluster for the sweeps (analysis/grid.py runs a grid on any cluster's
scheduler address): the tests and benchmarks start one as a user would."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
from pathlib import Path


class DaskCluster:
    """A Dask cluster on 127.0.0.1 as a user starts one: ``dask scheduler`` and ``workers``
    ``dask worker`` processes (one thread each, no nanny: a killed worker stays dead), on a
    free port; logs in ``logdir``. A context manager: every process killed on exit."""

    def __init__(self, workers: int, logdir: str | Path):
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
        from .grid import connect  # dask is imported only where a cluster is used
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
