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
    when it could not load them within ``startup_timeout``'s default (the why in its log)."""

    def __init__(self, env: dict, log: Path):
        self.env = dict(env)
        with open(log, "ab") as err:
            self.proc = subprocess.Popen([sys.executable, "-m", "frictionga_ros.nodes.zygote"],
                                         stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                         stderr=err, env=env, start_new_session=True)
        self.buffer = b""
        self.gone = False  # its output ended: it has ended, or is ending
        self.nodes: dict[int, Forked] = {}
        self.answers: list[dict] = []
        ready = self._next(float(params.SPECS["startup_timeout"].default))
        self.ok = bool(ready and ready.get("ready"))
        if not self.ok:
            self.close()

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
        request = {"argv": argv, "env": env, "log": str(log), "cwd": os.getcwd()}
        try:
            self.proc.stdin.write((json.dumps(request) + "\n").encode())
            self.proc.stdin.flush()
        except (BrokenPipeError, ValueError):
            return None
        answer = self._next(float(params.SPECS["startup_timeout"].default))
        if not answer or "pid" not in answer:
            return None
        node = self.nodes[answer["pid"]] = Forked(self, answer["pid"])
        return node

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
