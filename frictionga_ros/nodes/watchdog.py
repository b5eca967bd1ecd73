"""The one bound on a node's process: a watchdog thread in C that ends the process.

A node arms it with a deadline, a status and a line (:meth:`Watchdog.arm`): during the run the
1 Hz heartbeat re-arms it (runtime.HANG_LIMIT, status 1: the executor stopped running), the
end-of-run flush and the way out arm it (runtime.EXIT_GRACE; the way out again with the run's
status and runtime.DESTROY_GRACE once the node's files are closed, since a hang after that
loses nothing). When a deadline passes, every thread's Python stack goes to stderr
(faulthandler, half a second before), then the line, then ``_exit(status)``.

Why C: a node's way out can hang in rclpy's ``destroy_node`` with the GIL held, where no Python
timer runs (rcl's node destruction deletes the DDS participant, and Fast DDS 2.14 spins there
for good when a discovery callback is in flight: docs/faults.md); faulthandler can write the
stacks from its own C thread then, but its exit is always status 1, which would turn a complete
run into a failed one. The watchdog is a POSIX thread running a numba ``cfunc`` (compiled, no
GIL): every 0.1 s it reads CLOCK_MONOTONIC and the deadline from a buffer that Python writes,
and calls libc's ``write`` and ``_exit`` by address. Without compiled code (NUMBA_DISABLE_JIT)
faulthandler's own exit bounds the process instead (status 1 always).
"""
from __future__ import annotations

import ctypes
import faulthandler
import time

import numpy as np
from numba import carray, cfunc, config, types

from ..core._ccall import ccall, pointer_to  # calls of C addresses from numba

_int64s = pointer_to(types.int64, ctypes.c_int64)
#: slots of the buffer the thread reads: the addresses of libc's usleep, clock_gettime,
#: write and _exit; the deadline (CLOCK_MONOTONIC ns, 0: disarmed), the exit status, the
#: line's address and length; a struct timespec (seconds, nanoseconds) clock_gettime fills
USLEEP, CLOCK, WRITE, EXIT, DEADLINE, STATUS, MESSAGE, LENGTH, TV_SEC, TV_NSEC = range(10)
SLOTS = 10
LINE_BYTES = 512  # the line's room after the slots
CLOCK_MONOTONIC = 1  # Linux; what Python's time.monotonic reads
TICK_US = 100_000  # how often the thread looks at the clock
STACKS_AHEAD = 0.5  # s: the stacks are written this long before the process ends


@cfunc(types.int64(types.int64), cache=True)
def _watch(arg):  # a pthread start routine: void *(*)(void *), the same registers
    a = carray(_int64s(arg), SLOTS)
    while True:
        ccall(a[USLEEP], (np.int32(TICK_US),))
        ccall(a[CLOCK], (np.int32(CLOCK_MONOTONIC), arg + 8 * TV_SEC))
        if a[DEADLINE] > 0 and a[TV_SEC] * 1_000_000_000 + a[TV_NSEC] >= a[DEADLINE]:
            ccall(a[WRITE], (np.int32(2), a[MESSAGE], a[LENGTH]))
            ccall(a[EXIT], (np.int32(a[STATUS]),))
    return 0


class Watchdog:
    """One per process (:func:`watchdog`): :meth:`arm` sets when it ends the process, with
    which status and line; a later :meth:`arm` replaces the earlier one."""

    def __init__(self):
        self.started = False
        self._line = b""
        if config.DISABLE_JIT:
            return
        libc = ctypes.CDLL(None, use_errno=True)
        libc.calloc.restype = ctypes.c_void_p
        # the thread's memory comes from calloc and is never freed: Python's own objects may
        # be gone during the interpreter's teardown, which the watchdog still bounds
        block = libc.calloc(SLOTS * 8 + LINE_BYTES, 1)
        if not block:
            return
        self._buf = np.ctypeslib.as_array((ctypes.c_int64 * SLOTS).from_address(block))
        self._text = block + SLOTS * 8
        self._buf[:4] = [ctypes.cast(getattr(libc, f), ctypes.c_void_p).value
                         for f in ("usleep", "clock_gettime", "write", "_exit")]
        self._buf[MESSAGE] = self._text
        thread = ctypes.c_ulong()
        self.started = libc.pthread_create(ctypes.byref(thread), None,
                                           ctypes.c_void_p(_watch.address),
                                           ctypes.c_void_p(block)) == 0

    def arm(self, seconds: float, status: int, line: str) -> None:
        """End the process ``seconds`` from now with ``status``, the stacks and then ``line``
        on stderr, unless armed again before."""
        faulthandler.dump_traceback_later(max(0.05, seconds - STACKS_AHEAD),
                                          exit=not self.started)
        if not self.started:
            return
        text = line.rstrip("\n").encode()[:LINE_BYTES - 1] + b"\n"
        if text != self._line:
            self._buf[DEADLINE] = 0  # the thread does not fire while the line changes
            ctypes.memmove(self._text, text, len(text))
            self._buf[LENGTH] = len(text)
            self._line = text
        self._buf[STATUS] = status
        self._buf[DEADLINE] = time.monotonic_ns() + int(seconds * 1e9)


_WATCHDOG: list[Watchdog] = []


def watchdog() -> Watchdog:
    """The process's watchdog (started at the first call)."""
    if not _WATCHDOG:
        _WATCHDOG.append(Watchdog())
    return _WATCHDOG[0]
