"""The plant's wall clock: the deadlines of a paced or free-running plant (:class:`Lateness`)
and, free running, the thread that advances the physics on wall time and the commands as they
arrive (:class:`FreeClock`; plant.py's docstring has the loop as hardware runs it)."""
from __future__ import annotations

import threading
import time

from .. import topics
from . import status


class Lateness:
    """A paced plant's deadlines: the samples published more than one ``period`` (s) after
    their wall-clock due time t0 + k dt / pace (misses), the runs of consecutive misses
    (stretches: one stall, and the samples that catch up after it, make one), the latest."""

    def __init__(self, period: float):
        self.period = period
        self.misses = self.stretches = 0
        self.latest, self.latest_sample = 0.0, 0  # s, and the sample it was
        self._was_late = False

    def record(self, k: int, late_by: float) -> None:
        """Sample k published ``late_by`` s after its due time (negative: it waited)."""
        if late_by > self.latest:
            self.latest, self.latest_sample = late_by, k
        late = late_by > self.period
        if late:
            self.misses += 1
            self.stretches += not self._was_late
        self._was_late = late

    def __str__(self) -> str:
        return (f"{self.misses} samples late by more than one period (in {self.stretches} "
                f"stretches), the latest by {self.latest * 1e3:.1f} ms (sample "
                f"{self.latest_sample})")


class FreeClock:
    """A free-running plant's clock (``plant.free_clock``): a thread of its own that, at the
    end of each sample (a sleep to its wall time, more precise than an executor's timer),
    advances over every sample whose end has passed, each one's lateness (from its end to its
    publication) kept; and the commands, each acting from its wall-clock arrival. The thread
    and the executor's callbacks take turns (``lock``). It uses of its node only NODE_USES."""

    #: what the clock uses of the plant node: the core plant, the run's length and
    #: parameters, its status, lateness and duplicate count, its step and command, and the
    #: guard of callbacks (an exception in the thread is the node's failure)
    NODE_USES = ("plant", "samples", "parameters", "status", "lateness", "duplicates",
                 "advance", "give", "guarded")

    def __init__(self, node):
        self.node = node
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self.loop, name="plant clock", daemon=True)
        self.stopped = threading.Event()
        self.t0_ns = 0  # monotonic ns of sample 0
        self.last_command = -1  # the newest command's sample
        self.commanded_at = time.monotonic()  # when it came (wall s): a silent controller

    def start(self, t0_ns: int) -> None:
        """Sample 0 was published at ``t0_ns``: the clock runs from there."""
        self.t0_ns, self.commanded_at = t0_ns, time.monotonic()
        self.thread.start()

    def loop(self) -> None:
        node, plant = self.node, self.node.plant
        while not self.stopped.is_set() and node.status is None and plant.k < node.samples:
            ahead = self.t0_ns + (plant.k + 1) * plant.step_ns - time.monotonic_ns()
            if ahead > 0 and self.stopped.wait(ahead * 1e-9):
                return
            with self.lock:
                if not self.stopped.is_set():
                    node.guarded(self.catch_up)()

    def catch_up(self) -> None:
        """Advance over every sample whose end has passed, each one's lateness recorded."""
        node, plant = self.node, self.node.plant
        while node.status is None and plant.k < node.samples:
            late = time.monotonic_ns() - self.t0_ns - (plant.k + 1) * plant.step_ns
            if late < 0:
                return
            node.lateness.record(plant.k + 1, late * 1e-9)
            node.advance()

    def command(self, k: int, tau1: float, tau2: float) -> None:
        """Command k acts from now on (its arrival, simulated time); an older or repeated one
        is a duplicate (the newer one holds)."""
        node, plant = self.node, self.node.plant
        with self.lock:
            if k <= self.last_command:
                node.duplicates += 1
                return
            if k > plant.k:
                return status.reject(node, topics.JOINT_COMMAND, f"command for sample {k}, "
                                                                 f"not measured yet (at {plant.k})")
            if node.status is not None:
                return
            self.last_command, self.commanded_at = k, time.monotonic()
            arrival = time.monotonic_ns() - self.t0_ns
            if node.parameters.free_running_apply == "cycle":  # from the next sample's start
                arrival = -(-arrival // plant.step_ns) * plant.step_ns
            node.give(k, tau1, tau2, arrival)

    def stop(self) -> None:
        """The thread ends (within a second) and the plant advances no more."""
        self.stopped.set()
        if self.thread.is_alive() and self.thread is not threading.current_thread():
            self.thread.join(timeout=1.0)
