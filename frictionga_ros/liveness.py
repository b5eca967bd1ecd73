"""What silence means, for every node of the graph, decided here: the liveness policy.

A node says what it waits for now (``silences()``: a list of :class:`Silence`, each a limit in
wall seconds from a moment, and what follows when nothing came by then); its watchdog tick
(nodes/runtime.py, its steady timer every ``spin_timeout``) asks :class:`Liveness` which has
run out, and the first that has decides. Each time limit of the node layer and the launcher
is named once, here or in the parameter table; docs/faults.md ("Time limits") has them in one
table, with the situation each decides and what follows.

DDS tells a node of its peers through matched events (nodes/handshake.py, nodes/guard.py),
not through this clock: a peer's silence is what a clock decides. This module is ROS-free
(the launcher imports it too).
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

#: wall seconds: a watchdog tick this much later than due means the node itself did not run
PAUSE = 0.5
#: wall seconds the transport may take to deliver again what a pause interrupted: a reliable
#: writer resends on its next heartbeat (Fast DDS's default period 3 s; the project's profile
#: sets 0.1 s, a user's may not)
RECOVERY = 3.0
#: wall seconds the executor may go without running the node's 1 Hz heartbeat before the
#: process is taken as hung (nodes/runtime.py, bound: every thread's Python stack to the log,
#: status 1, even when the executor is stuck in C with the GIL held); a node stopped
#: (SIGSTOP) for longer than this exits as hung when it resumes
HANG_LIMIT = 120.0
#: wall seconds the end-of-run flush may take beyond its own wait, and the way out (closing
#: the node's files) in all, before the process is ended as hung
EXIT_GRACE = 20.0


class NodeExit(Exception):
    """Stop the node with this status and one line saying why (nodes/runtime.py ends the
    process with it)."""

    def __init__(self, status: int, why: str):
        super().__init__(why)
        self.status = status
        self.logged = False  # the line is in the node's log already

    @classmethod
    def later(cls, status: int, why: str) -> Callable[[], None]:
        """A Silence's consequence: when called, the node stops with ``status`` and ``why``."""
        def stop():
            raise cls(status, why)
        return stop

    @classmethod
    def logged_by(cls, logger, status: int, why: str) -> NodeExit:
        """A NodeExit whose line is logged now, as an error, by ``logger`` (a node's: its
        console and /rosout); raise what it returns."""
        logger.error(why)
        exc = cls(status, why)
        exc.logged = True
        return exc


@dataclass
class Silence:
    """A wait of a node: nothing came for ``limit`` wall seconds since ``since`` (monotonic;
    None: the node's last progress), then ``then()`` (which may raise NodeExit)."""

    limit: float
    then: Callable[[], None]
    since: float | None = None


class Liveness:
    """A node's clock of silence: its last progress (a peer answered), its watchdog's last
    tick (its own pauses), and which of its waits has run out."""

    def __init__(self):
        self.last_progress = time.monotonic()
        self.last_tick: float | None = None
        self.pauses = 0

    def progress(self) -> None:
        """A peer answered: the waits from the last progress start again."""
        self.last_progress = time.monotonic()

    def tick(self) -> float:
        """The watchdog's tick: 0, or how long the node did not run (a gap over PAUSE), after
        which every wait starts again."""
        now = time.monotonic()
        gap, self.last_tick = now - (self.last_tick or now), now
        if gap <= PAUSE:
            return 0.0
        self.pauses += 1
        self.last_progress = now
        return gap

    def expire(self, silences: list[Silence]) -> None:
        """The first of ``silences`` whose limit has passed: its consequence."""
        now = time.monotonic()
        for s in silences:
            if now - (self.last_progress if s.since is None else s.since) > s.limit:
                s.then()
                return
