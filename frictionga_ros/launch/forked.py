"""The nodes of a run forked from the zygote (nodes/zygote.py), which imports the node
modules and loads their kernels once: :class:`Zygote` is that process as seen from here (its
requests and answers, one JSON object a line), :class:`Forked` one node forked from it, with
the methods of subprocess.Popen that :class:`~frictionga_ros.launch.procs.Procs` and its
callers use. No ROS import: the zygote is a process.
"""
from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ..core import params

#: the node executables started by forking nodes/zygote.py (FRICTIONGA_FORK=0: none)
FORKED = ("plant", "controller", "learner", "recorder", "player")
#: environment variables read when modules are imported: a node whose own differ from the
#: zygote's is started as a process of its own
IMPORT_ENV = ("PYTHON", "NUMBA_", "LD_", "FRICTIONGA_FORK")


#: the status of a forked node whose zygote ended before it (its status went with it)
LOST = 1


class Forked:
    """A node forked by the zygote, with the Popen methods Procs and its callers use."""

    def __init__(self, zygote: "Zygote", pid: int):
        self.zygote, self.pid, self.returncode = zygote, pid, None

    def poll(self) -> int | None:
        if self.returncode is None:
            self.zygote.pump(0.0)
        if self.returncode is None and self.zygote.gone:
            # the zygote ended before the node (killed): the node, no longer its child, is
            # reaped by the system; its status went with the zygote
            try:
                os.kill(self.pid, 0)
            except ProcessLookupError:
                self.returncode = LOST
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.poll() is None:
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                raise subprocess.TimeoutExpired(f"node {self.pid}", timeout)
            self.zygote.pump(0.05 if left is None else min(0.05, left))
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.poll() is None:
            try:
                os.kill(self.pid, sig)
            except ProcessLookupError:
                pass

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


class Zygote:
    """nodes/zygote.py as a process (its stderr to ``log``): the node modules imported and
    the kernels loaded once, each node then forked from it (:meth:`start`). ``ok`` is False
    when it could not load them within ``startup_timeout``'s default (the why in its log);
    it is asked for on first use, so that the zygote loads while its caller goes on.
    ``log`` None: the zygote's stderr is kept until :meth:`log_to` names its log (a zygote
    started before the run's folder is known, :func:`early`)."""

    def __init__(self, env: dict, log: Path | None = None):
        self.env = dict(env)
        # until log_to: a temporary file, kept open here too, for what a zygote that never
        # took its log wrote (close copies it)
        self._kept = tempfile.TemporaryFile() if log is None else None
        self._log: Path | None = log
        err = open(log, "ab") if log is not None else self._kept
        try:
            self.proc = subprocess.Popen([sys.executable, "-m", "frictionga_ros.nodes.zygote"],
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=err, env=env, start_new_session=True)
        finally:
            if log is not None:
                err.close()
        self.buffer = b""
        self.gone = False  # its output ended: it has ended, or is ending
        self.nodes: dict[int, Forked] = {}
        self.answers: list[dict] = []
        self._ok: bool | None = None  # its ready, once asked for

    @property
    def ok(self) -> bool:
        """Whether the zygote loaded (waited for on the first call)."""
        if self._ok is None:
            ready = self._next(float(params.SPECS["startup_timeout"].default))
            self._ok = bool(ready and ready.get("ready"))
            if not self._ok:
                self.close()
        return self._ok

    def log_to(self, log: Path) -> None:
        """The zygote's stderr, what it wrote so far and what it writes from now on, in
        ``log`` (it takes the request once it has loaded; close copies what a zygote that
        did not load wrote); nothing where it writes there already."""
        if self._log == log:
            return
        self._log = log
        self._send({"log": str(log)})

    def _send(self, request: dict) -> bool:
        try:
            self.proc.stdin.write((json.dumps(request) + "\n").encode())
            self.proc.stdin.flush()
            return True
        except (BrokenPipeError, ValueError):
            return False

    def _messages(self, timeout: float) -> list[dict]:
        """The zygote's messages that came within ``timeout`` s (none: as soon as one has)."""
        got = []
        if self.gone:
            time.sleep(timeout)
            return got
        out = self.proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        while True:
            ready, _, _ = select.select([out], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                break
            chunk = os.read(out, 65536)
            if not chunk:
                self.gone = True
                break
            self.buffer += chunk
            while b"\n" in self.buffer:
                line, self.buffer = self.buffer.split(b"\n", 1)
                got.append(json.loads(line))
            if got:
                break
        return got

    def pump(self, timeout: float) -> None:
        """Take the zygote's messages of ``timeout`` s: the ends of its nodes."""
        for message in self._messages(timeout):
            self._take(message)

    def _take(self, message: dict) -> None:
        if "exit" in message:
            node = self.nodes.get(message["exit"])
            if node is not None:
                node.returncode = message["status"]
        else:
            self.answers.append(message)

    def _next(self, timeout: float) -> dict | None:
        """The zygote's next answer (not an end of a node) within ``timeout`` s."""
        deadline = time.monotonic() + timeout
        while not self.answers and time.monotonic() < deadline and not self.gone:
            self.pump(max(0.0, deadline - time.monotonic()))
        return self.answers.pop(0) if self.answers else None

    def fits(self, env: dict) -> bool:
        """Whether a node with ``env`` would import as the zygote did."""
        def relevant(e):
            return {k: v for k, v in e.items() if k.startswith(IMPORT_ENV)}
        return self.ok and self.proc.poll() is None and relevant(env) == relevant(self.env)

    def start(self, argv: list[str], env: dict, log: Path) -> Forked | None:
        """Fork the node of ``argv``; None if the zygote cannot."""
        if not self._send({"argv": argv, "env": env, "log": str(log), "cwd": os.getcwd()}):
            return None
        answer = self._next(float(params.SPECS["startup_timeout"].default))
        if not answer or "pid" not in answer:
            return None
        node = self.nodes[answer["pid"]] = Forked(self, answer["pid"])
        return node

    def discard(self) -> None:
        """A zygote that no node was forked from, ended at once (a run refused)."""
        if not self.nodes and self.proc.poll() is None:
            self.proc.kill()
        self.close(grace=5.0)

    def close(self, grace: float = 3.0) -> None:
        """Its input closed: it ends once its nodes have (killed after ``grace`` s)."""
        try:
            self.proc.stdin.close()
        except (BrokenPipeError, ValueError):
            pass
        try:
            self.proc.wait(grace)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
        self.gone = True
        self.proc.stdout.close()
        if self._kept is not None:
            if self._ok is False and self._log is not None:  # it never took its log
                self._kept.seek(0)
                with open(self._log, "ab") as log:
                    log.write(self._kept.read())
            self._kept.close()
            self._kept = None


def early() -> Zygote | None:
    """A zygote started at once, from the launcher's environment (what it imports with is
    the same; :meth:`Zygote.fits` checks), while the launcher imports and checks the run;
    None with FRICTIONGA_FORK=0 or where it cannot start."""
    if os.environ.get("FRICTIONGA_FORK", "1") == "0":
        return None
    try:
        return Zygote(dict(os.environ, FRICTIONGA_DIE_WITH_PARENT="1"))
    except OSError:
        return None
