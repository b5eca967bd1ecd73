"""Loop delay: the torque computed from the measurement at t_k acts on the plant from its
arrival a_k = t_k + tau_k on, not over sample k itself (the paper's loop, and the lock-step
graph, have tau_k = 0).

The plant holds the newest command that has arrived (the highest k among those arrived; an
older one that arrives after a newer one has taken effect is dropped), the way a ros2_control
hardware interface holds its last command. Over sample j, [t_j, t_{j+1}), the held torque
changes at each arrival inside the sample, so the plant's step is split there into
segments, each integrated with its own torque (the old one before the arrival, the new one
after it). An arrival at or before t_j takes effect over the whole of sample j. Before the
first command arrives the plant holds (0, 0) N m, as it does at sample 0 without delay.

Times are integer nanoseconds (stamps name samples as k * dt_ns), so that the split of the
step is exact and the same in every path: the Plant, the batch engine and the lock-step
graph call these kernels. Where the delays come from (:class:`LoopDelay`):

- ``loop_delay`` (s) plus ``loop_delay_jitter`` (s) times a uniform draw on [0, 1) per
  command, from the generator [seed, 3] (so the jitter only lengthens the delay, and the same
  seed gives the same delays);
- or ``loop_delay_trace``: a file of one delay per command, in s (one number a line; ``nan``
  or a negative number: that command never arrives), read as given.

A command's record (:data:`SCHEDULE`) is its sample k, its arrival (ns), its torque and the
sample over which it first acted (-1: not yet, -2: dropped, superseded before acting).
"""
from __future__ import annotations

from math import ceil
from pathlib import Path

import numpy as np

from ._jit import jit
from .spec import ParameterError

#: fields of a command in flight (rows of the ring): sample k, arrival (ns), tau1, tau2 (N m),
#: the sample it first acted over (-1 not yet, -2 dropped); k = -1 marks a free row (float64
#: holds the integers exactly up to 2^53 ns, 104 days)
K, ARRIVAL, TAU1, TAU2, ACTED = range(5)
FREE, PENDING, DROPPED = -1.0, -1.0, -2.0


def dt_ns(dt: float) -> int:
    """The sample time in whole nanoseconds (stamps name samples by it)."""
    return int(round(dt * 1e9))


@jit
def schedule_put(ring, k, arrival, tau1, tau2):
    """Command k, arriving at ``arrival`` ns, into the ring of commands in flight (its row
    k % len(ring)); returns the sample of the command it overwrote that was still in flight
    (-1: none), so that the caller can refuse a ring too short."""
    row = ring[k % ring.shape[0]]
    lost = -1
    if row[K] >= 0.0 and row[ACTED] == PENDING:
        lost = int(row[K])
    row[K], row[ARRIVAL], row[TAU1], row[TAU2], row[ACTED] = k, arrival, tau1, tau2, PENDING
    return lost


@jit
def schedule_segments(ring, held, j, step, seg, done):
    """The torques over sample j: fills ``seg`` rows (duration ns, tau1, tau2) in time order
    and returns their number and that of ``done``'s rows. ``held`` = [k, tau1, tau2] of the
    command in effect at t_j (k = -1: none), updated to the one in effect at t_{j+1}; ``step``
    = dt in ns. The commands whose arrival falls before t_{j+1} leave the ring (their rows
    freed) into ``done``'s rows (k, arrival ns, the sample they first acted over: j, or
    DROPPED), in arrival order."""
    start = j * step
    end = start + step
    n_done = 0
    # the due commands' rows in arrival order (then by k): a few a sample, a selection sort
    for i in range(ring.shape[0]):
        if ring[i, K] >= 0.0 and ring[i, ACTED] == PENDING and ring[i, ARRIVAL] < end:
            done[n_done, 0] = i
            n_done += 1
    for a in range(n_done):
        best = a
        for b in range(a + 1, n_done):
            rb, rbest = ring[done[b, 0]], ring[done[best, 0]]
            if rb[ARRIVAL] < rbest[ARRIVAL] or (rb[ARRIVAL] == rbest[ARRIVAL] and rb[K] < rbest[K]):
                best = b
        done[a, 0], done[best, 0] = done[best, 0], done[a, 0]
    n = 0
    t = start
    for a in range(n_done):
        r = ring[done[a, 0]]
        if r[K] <= held[0]:
            r[ACTED] = DROPPED
        else:
            at = max(r[ARRIVAL], float(start))
            if at > t:
                seg[n, 0], seg[n, 1], seg[n, 2] = at - t, held[1], held[2]
                n += 1
                t = at
            held[0], held[1], held[2] = r[K], r[TAU1], r[TAU2]
            r[ACTED] = j
        done[a, 0], done[a, 1], done[a, 2] = int(r[K]), int(r[ARRIVAL]), int(r[ACTED])
        r[K] = FREE
    seg[n, 0], seg[n, 1], seg[n, 2] = end - t, held[1], held[2]
    return n + 1, n_done


class LoopDelay:
    """The delay of each command of a run, in ns (see the module docstring)."""

    BLOCK = 1024  # commands of jitter drawn at once (the same stream as one draw a command)

    def __init__(self, p):
        self.step = dt_ns(p.dt)
        self.base = int(round(p.loop_delay * 1e9))
        self.jitter = float(p.loop_delay_jitter)
        self.trace = read_trace(p.loop_delay_trace) if p.loop_delay_trace else None
        if self.trace is not None and len(self.trace) < p.samples:
            raise ParameterError(f"parameter 'loop_delay_trace' = {p.loop_delay_trace!r} holds "
                                 f"{len(self.trace)} delays, fewer than the run's {p.samples} "
                                 f"commands")
        self._rng = np.random.default_rng([p.seed, 3])
        self._xi, self._base = [], 0

    @property
    def zero(self) -> bool:
        """Every command arrives at its own sample's start (the paper's loop)."""
        return self.trace is None and self.base == 0 and self.jitter == 0.0

    @property
    def longest(self) -> int:
        """The longest delay any command can have, ns."""
        if self.trace is not None:
            ok = self.trace[self.trace >= 0]
            return int(ok.max()) if len(ok) else 0
        return self.base + int(ceil(self.jitter * 1e9))

    def __call__(self, k: int) -> int:
        """Command k's delay in ns (-1: it never arrives)."""
        if self.trace is not None:
            return int(self.trace[k])
        if self.jitter == 0.0:
            return self.base
        while k >= self._base + len(self._xi):
            self._base += len(self._xi)
            self._xi = self._rng.random(self.BLOCK).tolist()
        return self.base + int(round(self.jitter * 1e9 * self._xi[k - self._base]))

    def all(self, samples: int) -> np.ndarray:
        """The delays of commands 0..samples-1 in ns (int64), as calls would give them."""
        return np.array([self(k) for k in range(samples)], dtype=np.int64)


def read_trace(path: str | Path) -> np.ndarray:
    """The delays of a ``loop_delay_trace`` file in ns (int64; -1: never arrives)."""
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise ParameterError(f"parameter 'loop_delay_trace' = {str(path)!r} cannot be read "
                             f"({type(exc).__name__}: {exc})") from None
    values = []
    for n, line in enumerate(text.splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            x = float(line)
        except ValueError:
            raise ParameterError(f"parameter 'loop_delay_trace' = {str(path)!r}: line {n} "
                                 f"({line!r}) is not a delay in s") from None
        if x > 1.0 or x == float("inf"):
            raise ParameterError(f"parameter 'loop_delay_trace' = {str(path)!r}: line {n} "
                                 f"gives a delay of {x} s, beyond 1 s")
        values.append(-1 if not x >= 0.0 else int(round(x * 1e9)))
    return np.array(values, dtype=np.int64)


def write_trace(path: str | Path, delays_ns) -> None:
    """A ``loop_delay_trace`` file of the delays in ns (-1: never arrived)."""
    lines = ["# loop delay of each command k, s (nan: it never arrived)"]
    lines += ["nan" if d < 0 else repr(int(d) / 1e9) for d in delays_ns]
    Path(path).write_text("\n".join(lines) + "\n")


class Schedule:
    """The commands in flight to one plant and the one it holds (module docstring), over the
    kernels :func:`schedule_put` and :func:`schedule_segments`."""

    def __init__(self, dt: float, longest_ns: int):
        self.step = dt_ns(dt)
        rows = longest_ns // self.step + 3  # every command that can be in flight at once
        self.ring = np.full((rows, 5), FREE)
        self.held = np.array([-1.0, 0.0, 0.0])
        self._seg = np.zeros((rows + 1, 3))
        self._done = np.zeros((rows, 3), dtype=np.int64)
        self.record: list[tuple[int, int, int]] = []  # (k, delay ns, acted: sample or -2)

    def put(self, k: int, arrival_ns: int, tau1: float, tau2: float) -> None:
        lost = schedule_put(self.ring, k, float(arrival_ns), tau1, tau2)
        if lost >= 0:
            raise ValueError(f"command {lost} still in flight when command {k} came: the "
                             f"schedule holds {len(self.ring)} commands")

    def segments(self, j: int) -> list[tuple[int, float, float]]:
        """(duration ns, tau1, tau2) of each part of sample j, in time order."""
        n, n_done = schedule_segments(self.ring, self.held, j, self.step, self._seg, self._done)
        for k, arrival, acted in self._done[:n_done].tolist():
            self.record.append((k, arrival - k * self.step, acted))
        return [(int(s[0]), float(s[1]), float(s[2])) for s in self._seg[:n]]

    def in_flight(self) -> list[tuple[int, int]]:
        """(k, delay ns) of the commands that have not acted yet, by k."""
        rows = [r for r in self.ring if r[K] >= 0.0 and r[ACTED] == PENDING]
        return sorted((int(r[K]), int(r[ARRIVAL]) - int(r[K]) * self.step) for r in rows)


def assumed_delay(p) -> float:
    """The loop delay in s that the controller and the learner assume (``assumed_delay``; -1:
    the mean of the simulated one, loop_delay + loop_delay_jitter / 2)."""
    if p.assumed_delay >= 0.0:
        return float(p.assumed_delay)
    return float(p.loop_delay) + 0.5 * float(p.loop_delay_jitter)


def fates(delays_ns, samples: int, dt: float) -> np.ndarray:
    """The sample over which each command first acted (-2: dropped, superseded before acting;
    -1: it never arrived, or not before the run's end) from the commands' delays in ns (-1:
    never arrived), the plant's rule replayed without the physics."""
    delays_ns = np.asarray(delays_ns, dtype=np.int64)
    arrived = delays_ns[delays_ns >= 0]
    sched = Schedule(dt, int(arrived.max()) if len(arrived) else 0)
    for j in range(samples):
        if j < len(delays_ns) and delays_ns[j] >= 0:
            sched.put(j, j * sched.step + int(delays_ns[j]), 0.0, 0.0)
        sched.segments(j)
    out = np.full(len(delays_ns), -1, dtype=np.int64)
    for k, _, acted in sched.record:
        out[k] = acted
    return out


def measures(delays_ns, samples: int, dt: float) -> dict:
    """The loop delay of a run (summary.json's ``loop_delay``) from its commands' delays in ns
    (-1: never arrived): how many arrived; p50, p99, max and mean of their delays in s; the
    samples over which no new command took effect (held: the plant applied the command it
    already held); the commands dropped (an older one arriving after a newer one acted)."""
    delays_ns = np.asarray(delays_ns, dtype=np.int64)[:samples]
    got = delays_ns[delays_ns >= 0] * 1e-9
    acted = fates(delays_ns, samples, dt)
    new = np.zeros(samples, dtype=bool)
    new[acted[acted >= 0]] = True
    nan = float("nan")
    return {"commands": int(len(got)),
            "p50": float(np.percentile(got, 50)) if len(got) else nan,
            "p99": float(np.percentile(got, 99)) if len(got) else nan,
            "max": float(got.max()) if len(got) else nan,
            "mean": float(got.mean()) if len(got) else nan,
            "held_samples": int(samples - new.sum()),
            "dropped": int((acted == -2).sum())}
