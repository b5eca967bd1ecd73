"""Node processes without ROS 2 launch: a private ROS domain (a lock file per domain id, so
that runs on one machine never share one), the transport profile, the graph's start order,
logs, cleanup (no process left behind). Used
by ``frictionga run`` (:mod:`frictionga_ros.launch.launcher`), the tests and the benchmarks. No ROS
import: the nodes are processes.
"""
from __future__ import annotations

import fcntl
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from ..core import params
from .forked import FORKED, Forked, Zygote

#: ROS domain ids the lock files hand out (1..200; 0 is ROS's default, left to the user)
DOMAINS = range(1, 201)
LOCK = "/tmp/frictionga-domain-{}.lock"
#: the lock-step graph's nodes in start order (the plant last: it waits for the others)
GRAPH = ("recorder", "learner", "controller", "plant")


class LaunchError(Exception):
    """The run cannot start or did not finish; ``status`` is the launcher's exit status."""

    def __init__(self, status: int, why: str):
        super().__init__(why)
        self.status = status


class Domain:
    """A ROS_DOMAIN_ID held through a lock file for as long as this object lives."""

    def __init__(self):
        self.fd = None
        for d in random.sample(DOMAINS, len(DOMAINS)):
            path = LOCK.format(d)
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
        raise LaunchError(1, "no free ROS domain id")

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


def loopback_env(env: dict) -> dict:
    """Fast DDS on the loopback interface only, without shared memory
    (config/fastdds_loopback.xml: nothing bound on other interfaces, nothing left in /dev/shm
    by a killed node), with discovery range SUBNET so that rmw_fastrtps keeps the profile's
    transports (LOCALHOST adds sockets on 0.0.0.0, measured). A profile file of the user's
    own (FASTRTPS_DEFAULT_PROFILES_FILE) is honoured, with range LOCALHOST."""
    env = dict(env)
    if env.get("FASTRTPS_DEFAULT_PROFILES_FILE"):
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    else:
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(params.config_dir() / "fastdds_loopback.xml")
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    return env


def exit_status(returncode: int) -> int:
    """A process's exit status as a shell reports it (128 + N when signal N ended it)."""
    return 128 - returncode if returncode < 0 else returncode


def first_error(log: Path) -> str:
    """The first error line of a node's log, without its level and time stamp."""
    try:
        for line in log.read_text(errors="replace").splitlines():
            if re.search(r"error|ERROR|^Timeout \(", line):
                return re.sub(r"^\[[A-Z]*\] \[[0-9.]*\] ", "", line)
    except OSError:
        pass
    return ""


#: where a node was when its hang bound ended it (runtime.bound: the first of these functions
#: in its stacks), and what that means
HUNG_IN = (("_way_out", "its way out (closing its files) did not finish"),
           ("_flush_at_exit", "its end-of-run flush did not finish"))


def hung_phase(log: Path) -> str:
    """What a node ended by its hang bound was doing: the phase its stacks (faulthandler's,
    after "Timeout (...)!") are in."""
    try:
        text = log.read_text(errors="replace")
    except OSError:
        text = ""
    stacks = text[text.rfind("Timeout ("):]  # no other thread of a node runs these
    for function, what in HUNG_IN:
        if f" in {function}\n" in stacks:
            return what
    return "its executor did not run"


class Procs:
    """Processes started in one ROS domain, each logging to ``logdir/NAME.log``; all of
    them are ended on exit of the with-block. ``env`` with ROS_DOMAIN_ID set and
    ``own_domain=False`` runs them in that domain; else in a free one of this machine.
    ``zygote``: one started already (forked.early), to fork the nodes from."""

    def __init__(self, logdir: str | Path, env: dict | None = None, own_domain: bool = True,
                 zygote: Zygote | None = None):
        self.logdir = Path(logdir)
        self.logdir.mkdir(parents=True, exist_ok=True)
        self.domain = Domain() if own_domain else None
        self.env = self.domain.env(env) if self.domain else dict(env or os.environ)
        self.procs: dict[str, subprocess.Popen | Forked] = {}
        self.zygote = zygote

    def __enter__(self) -> "Procs":
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()
        if self.domain:
            self.domain.release()

    def start(self, name: str, argv: list[str]) -> subprocess.Popen | Forked:
        """``argv`` as a process of its own session (``signal`` reaches its children too),
        stdout and stderr to its log; its pid appended to ``logdir/pids``. A node executable
        of this package (:data:`FORKED`) is forked from the zygote, started with the first;
        any other program, or with FRICTIONGA_FORK=0, is started as it is."""
        log = self.logdir / f"{name}.log"
        p = self._fork(argv, log) if self._forkable(argv) else None
        if p is None:
            with open(log, "wb") as out:
                p = subprocess.Popen(argv, stdout=out, stderr=subprocess.STDOUT, env=self.env,
                                     stdin=subprocess.DEVNULL, start_new_session=True)
        with open(self.logdir / "pids", "a") as pids:
            pids.write(f"{name} {p.pid}\n")
        self.procs[name] = p
        return p

    def _forkable(self, argv: list[str]) -> bool:
        name = Path(argv[0]).name if argv else ""
        if self.env.get("FRICTIONGA_FORK", "1") == "0" or name not in FORKED:
            return False
        try:
            return argv[0] == executable(name)
        except FileNotFoundError:
            return False

    def _fork(self, argv: list[str], log: Path) -> Forked | None:
        """The node forked from the zygote (started now if none runs), or None where it
        cannot be."""
        if self.zygote is None:
            self.zygote = Zygote(self.env, self.logdir / "zygote.log")
        self.zygote.log_to(self.logdir / "zygote.log")  # one started early: from now on
        if not self.zygote.fits(self.env):
            return None
        open(log, "wb").close()
        return self.zygote.start(argv, self.env, log)

    def log(self, name: str) -> str:
        return (self.logdir / f"{name}.log").read_text(errors="replace")

    def running(self) -> list[str]:
        return [n for n, p in self.procs.items() if p.poll() is None]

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
            try:
                os.killpg(p.pid, sig)
            except ProcessLookupError:
                pass

    def stop_all(self, grace: float = 3.0) -> None:
        """SIGTERM to every process (each node closes what it wrote), SIGKILL to those still
        running ``grace`` s later."""
        for name in self.procs:
            self.signal(name, signal.SIGTERM)
        deadline = time.monotonic() + grace
        for p in self.procs.values():
            try:
                p.wait(max(0.01, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                pass
        for name, p in self.procs.items():
            if p.poll() is None:
                self.signal(name, signal.SIGKILL)
                p.wait(5)
        if self.zygote is not None:
            self.zygote.close(grace)
            self.zygote = None


def executable(name: str) -> str:
    """A console script of this package: beside the running interpreter, else on PATH."""
    here = Path(sys.executable).parent / name
    found = str(here) if here.exists() else shutil.which(name)
    if found is None:
        raise FileNotFoundError(f"no '{name}' executable beside {sys.executable} or on PATH")
    return found


def node_argv(node: str, params_file: str | Path | None, *args: str,
              ros_args: tuple[str, ...] | list[str] = ()) -> list[str]:
    """argv of a node executable with a params file (None: none), ``-p name:=value`` for
    each of ``args`` and then ``ros_args`` as they are (``-r __ns:=/a``, ``-p x:=1``)."""
    argv = [executable(node), "--ros-args"]
    if params_file is not None:
        argv += ["--params-file", str(params_file)]
    for a in args:
        argv += ["-p", a]
    return argv + list(ros_args)


def yaml_string(text: str) -> str:
    """``text`` as a single-quoted YAML scalar (a '#' or ':' in a path read as text)."""
    return "'" + text.replace("'", "''") + "'"


def start_graph(procs: Procs, params_file: str | Path, *args: str, bag: str | Path | None = None,
                learner: str = "learner", ros_args: tuple[str, ...] | list[str] = ()) -> None:
    """Start the graph: the recorder first (when ``bag`` is given), then learner,
    controller and the plant, which waits for all of them. ``args`` are ``name:=value``
    items for every node and ``ros_args`` further --ros-args items; ``learner`` names the
    learner's process."""
    args += (f"wait_for:=learner,controller{',recorder' if bag is not None else ''}",)
    if bag is not None:
        procs.start("recorder", node_argv("recorder", params_file, *args,
                                          f"path:={yaml_string(str(bag))}", ros_args=ros_args))
    for node in GRAPH[1:]:
        procs.start(learner if node == "learner" else node,
                    node_argv(node, params_file, *args, ros_args=ros_args))
