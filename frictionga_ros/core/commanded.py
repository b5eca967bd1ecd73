"""What every plant does with its commands: each arrives at its time (core/delay.py) and is
held from then on; and the error a plant stops the run with."""
from __future__ import annotations

from math import isfinite

import numpy as np

from .delay import LoopDelay, Schedule, dt_ns


class SafetyStop(RuntimeError):
    """The plant stopped the run because a safety limit was crossed."""


class Commanded:
    """What every plant does with its commands (plant.Plant, mujoco_plant.MujocoPlant): each
    arrives at its time and is held from then on (core/delay.py); :meth:`parts` gives the
    torques over the current sample. ``free``: the arrivals are the caller's (:meth:`command`
    with ``arrival_ns``: a free-running plant, or the replay of one) rather than the run's
    loop delay, up to ``FREE_LONGEST`` ns late."""

    FREE_LONGEST = 1_000_000_000  # ns: a command answering a measurement older is refused

    def init_commands(self, p, free: bool) -> None:
        self.step_ns = dt_ns(p.dt)
        self.tau = (0.0, 0.0)  # the torque held before the first command
        self.delay = LoopDelay(p)
        self.free = free
        self.schedule = None if self.delay.zero and not free else Schedule(
            p.dt, self.FREE_LONGEST if free else self.delay.longest)
        self._next = None  # without delay: the command for sample k, once given
        self.record: list[tuple[int, int, int]] = []  # (k, delay ns, sample it acted over)

    @property
    def t(self) -> float:
        return self.k * self.dt

    def step(self, tau1: float, tau2: float) -> None:
        """The command of sample k (:meth:`command`, arriving after the run's loop delay),
        then sample k (:meth:`advance`)."""
        self.command(self.k, tau1, tau2)
        self.advance()

    def command(self, k: int, tau1: float, tau2: float, arrival_ns: int | None = None) -> int:
        """Joint torque (tau1, tau2) N m computed from the measurement of sample k, arriving at
        ``arrival_ns`` (simulated time, ns; default t_k plus the run's loop delay of command
        k, core/delay.py; never before t_k) and held from then on; returns its delay in ns
        (-1: it never arrives). A non-finite torque is a ValueError, one beyond max_torque a
        SafetyStop; nothing of it is applied then."""
        if not (isfinite(tau1) and isfinite(tau2)):
            raise ValueError(f"non-finite torque ({tau1}, {tau2}) refused at sample {k}")
        p = self.p
        if max(abs(tau1), abs(tau2)) > p.max_torque:
            raise SafetyStop(f"torque command ({tau1:.6g}, {tau2:.6g}) N m beyond max_torque = "
                             f"{p.max_torque} N m at sample {k} (t = {k * self.dt:.3f} s)")
        tau1, tau2 = float(tau1), float(tau2)
        if self.schedule is None:
            if k != self.k:
                raise ValueError(f"command for sample {k} while at sample {self.k}")
            self._next = (tau1, tau2)
            return 0
        if arrival_ns is None:
            delay = self.delay(k)
            if delay < 0:  # this command never arrives (a trace says so)
                return -1
            arrival_ns = k * self.step_ns + delay
        arrival_ns = max(int(arrival_ns), k * self.step_ns)
        self.schedule.put(k, arrival_ns, tau1, tau2)
        return arrival_ns - k * self.step_ns

    def held(self) -> tuple[float, float]:
        """Without delay: the command of sample k, held over the whole of it (recorded)."""
        if self._next is None:
            raise ValueError(f"no command for sample {self.k}")
        self.record.append((self.k, 0, self.k))
        held, self._next = self._next, None
        return held

    def parts(self) -> np.ndarray:
        """The torques over sample k, rows (duration ns, tau1, tau2) in time order (one row
        of the whole sample without delay); what became of the commands goes to the record."""
        if self.schedule is None:
            tau1, tau2 = self.held()
            return np.array([[float(self.step_ns), tau1, tau2]])
        parts = self.schedule.segments(self.k)
        self.record.extend(self.schedule.record)
        self.schedule.record.clear()
        return np.array(parts, dtype=np.float64)

    def take_record(self) -> list[tuple[int, int, int]]:
        """What became of each command since the last call: (k, its delay in ns, the sample
        it first acted over, or -2: dropped, an older command arriving after a newer one
        took effect), in the order the plant took them."""
        out, self.record = self.record, []
        return out

    def in_flight(self) -> list[tuple[int, int]]:
        """(k, delay ns) of the commands given that have not acted yet."""
        if self.schedule is None:
            return [(self.k, 0)] if self._next is not None else []
        return self.schedule.in_flight()
