"""The compiler of the numeric kernels: numba, cached on disk.

Set ``NUMBA_DISABLE_JIT=1`` to run every kernel as plain Python (for a debugger); the results
are the same to rounding.
"""
import warnings

from numba import njit
from numba.core.errors import NumbaExperimentalFeatureWarning

jit = njit(cache=True, nogil=True)

# The kernels take records (numpy structured scalars) with named fields; the plant's and the
# controller's records extend the robot's (the same fields first, at the same offsets), and
# numba then compiles the model's kernels once for the robot's fields and says so.
warnings.filterwarnings("ignore", category=NumbaExperimentalFeatureWarning,
                        message=r".*considered a subtype of Record")
