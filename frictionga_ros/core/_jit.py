"""The compiler of the numeric kernels: numba, cached on disk.

Set ``NUMBA_DISABLE_JIT=1`` to run every kernel as plain Python (for a debugger); the results
are the same to rounding.
"""
from numba import njit

jit = njit(cache=True, nogil=True)
