"""The compiler of the numeric kernels: numba, cached on disk.

Set ``NUMBA_DISABLE_JIT=1`` to run every kernel as plain Python (for a debugger); the results
are the same to rounding.
"""
import warnings

import numpy as np
from numba import njit, types
from numba.core.errors import NumbaExperimentalFeatureWarning
from numba.extending import overload

jit = njit(cache=True, nogil=True)

# The kernels take records (numpy structured scalars) with named fields; the plant's and the
# controller's records extend the robot's (the same fields first, at the same offsets), and
# numba then compiles the model's kernels once for the robot's fields and says so.
warnings.filterwarnings("ignore", category=NumbaExperimentalFeatureWarning,
                        message=r".*considered a subtype of Record")


# A record passed from Python costs numba about 1.8 us a call to take (a numpy.record 0.7 us),
# a one-element array of it 0.2-0.4 us (measured on a kernel that returns one field). The
# objects that call kernels once a sample hold their records as such arrays (record_array), and the
# kernels they call take either (record): a sample of the in-process run pays for three
# records less.

def record_array(rec):
    """The record ``rec`` as the one-element array that a kernel takes faster."""
    out = np.empty(1, dtype=rec.dtype)
    out[0] = rec
    return out


def record(r):
    """The record a kernel was given: ``r`` itself, or the element of :func:`record_array`'s array
    (as Python, with NUMBA_DISABLE_JIT: a numpy.record, whose fields are attributes)."""
    return r.view(np.recarray)[0] if isinstance(r, np.ndarray) else r


@overload(record, jit_options={"cache": True})
def _record(r):
    if isinstance(r, types.Array):
        return lambda r: r[0]
    return lambda r: r
