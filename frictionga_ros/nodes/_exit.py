"""A way out that needs no Python: a C thread that ends the process after a delay.

The nodes' way out (executor, node and rcl teardown) was caught hanging in C with the GIL
held: a plant, its run complete and every output acknowledged, stuck in rclpy's
``destroy_node`` (rcl's node fini) until the hang guard fired (a suite run, session 7). A
Python timer cannot fire then (it needs the GIL), and faulthandler's exit is always status 1,
which turned a complete run into a failed one. :func:`exit_later` starts a POSIX thread that
runs a numba ``cfunc`` (compiled, no GIL): it sleeps, writes one line to stderr and calls
``_exit`` with the status held in a buffer that the caller may change until then.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np
from numba import carray, cfunc, config, types

from ..core._mjc import (  # calls of C addresses from numba (one intrinsic)
    _pointer_to,
    ccall,
)

_int64s = _pointer_to(types.int64, ctypes.c_int64)
#: slots of the buffer the thread reads: the addresses of libc's sleep, write and _exit, the
#: seconds to sleep, the exit status, the message's address and length
SLEEP, WRITE, EXIT, SECONDS, STATUS, MESSAGE, LENGTH = range(7)


@cfunc(types.int64(types.int64), cache=True)
def _exit_after(arg):  # a pthread start routine: void *(*)(void *), the same registers
    a = carray(_int64s(arg), 7)
    ccall(a[SLEEP], (np.int32(a[SECONDS]),))
    ccall(a[WRITE], (np.int32(2), a[MESSAGE], a[LENGTH]))
    ccall(a[EXIT], (np.int32(a[STATUS]),))
    return 0


class ExitLater:
    """The process ends with ``status`` (changeable through :meth:`set_status`) ``seconds``
    after construction, whatever the Python threads do, unless it ended before; ``message``
    (a line) goes to stderr first. Without compiled code (NUMBA_DISABLE_JIT) it does nothing
    (``started`` False)."""

    def __init__(self, seconds: float, status: int, message: str):
        self.started = False
        if config.DISABLE_JIT:
            return
        libc = ctypes.CDLL(None, use_errno=True)
        self._message = (message.rstrip("\n") + "\n").encode()
        addr = [ctypes.cast(getattr(libc, f), ctypes.c_void_p).value
                for f in ("sleep", "write", "_exit")]
        self._buf = np.array(addr + [max(1, math.ceil(seconds)), status,  # (slot order above)
                                     ctypes.cast(self._message, ctypes.c_void_p).value,
                                     len(self._message)], dtype=np.int64)
        self._thread = ctypes.c_ulong()
        err = libc.pthread_create(ctypes.byref(self._thread), None,
                                  ctypes.c_void_p(_exit_after.address),
                                  ctypes.c_void_p(self._buf.ctypes.data))
        self.started = err == 0

    def set_status(self, status: int, message: str) -> None:
        """From now on, end with ``status`` and say ``message``."""
        if self.started:
            text = (message.rstrip("\n") + "\n").encode()
            self._buf[MESSAGE:LENGTH + 1] = (ctypes.cast(text, ctypes.c_void_p).value, len(text))
            self._buf[STATUS] = status
            self._message = text  # the old one is no longer read
