"""MuJoCo's C functions called from the numba kernels (mujoco_plant.py), so that a sample is
one compiled call and not a dozen Python ones.

The mujoco package loads libmujoco; its functions' addresses (ctypes) and those of the model,
the data and the data's fixed buffers (numpy views) are passed to the kernels as integers,
and _ccall.ccall calls an address with the C signature its arguments give.

A call by address has no type check: a C function whose signature changed in another MuJoCo
release would corrupt memory rather than fail. So the calls are made only for the MuJoCo
releases they were written and tested against (:data:`TESTED`, checked by
:func:`compiled_calls`); with any other, the plant makes the same calls through the mujoco
package's bindings, which check their arguments (the same C functions: the same numbers).
"""
from __future__ import annotations

import ctypes
import glob
import os

import numpy as np


#: the MuJoCo releases (mj_versionString) whose C signatures of :data:`FUNCTIONS` the kernels
#: were written and tested against: mj_getState(m, d, double*, int), mj_applyFT(m, d, double*,
#: double*, double*, int, double*), mj_forwardSkip(m, d, int, int), mj_implicit(m, d),
#: mj_step(m, d), mj_forward(m, d)
TESTED = ("4.0.1", "4.1.0")

#: the C functions the kernels call, in the order of their slots in :func:`functions`
FUNCTIONS = ("mj_getState", "mj_applyFT", "mj_forwardSkip", "mj_implicit", "mj_step",
             "mj_forward")




def _library(mujoco) -> ctypes.CDLL:
    """libmujoco as the mujoco package loaded it (dlopen of the same file: the same copy)."""
    here = os.path.dirname(mujoco.__file__)
    found = sorted(glob.glob(os.path.join(here, "libmujoco.so*"))
                   + glob.glob(os.path.join(here, "libmujoco*.dylib")))
    if not found:
        raise ImportError(f"libmujoco not found beside the mujoco package in {here}")
    return ctypes.CDLL(found[0])


def compiled_calls(mujoco) -> tuple[bool, str]:
    """Whether the kernels may call this MuJoCo's C functions by address, and why not: the
    loaded library's version must be one of :data:`TESTED`."""
    loaded = str(mujoco.mj_versionString())
    if loaded in TESTED:
        return True, ""
    return False, (f"MuJoCo {loaded} is loaded; the compiled sample's C calls were written and "
                   f"tested for MuJoCo {', '.join(TESTED)}: the plant calls MuJoCo through its "
                   f"Python bindings instead (the same numbers, slower); install one of those "
                   f"(scripts/env.sh installs the lock file's) for the compiled sample")


def functions(mujoco) -> list[int]:
    """The addresses of :data:`FUNCTIONS` in libmujoco."""
    lib = _library(mujoco)
    return [ctypes.cast(getattr(lib, name), ctypes.c_void_p).value for name in FUNCTIONS]


def address(a: np.ndarray) -> int:
    """The address of a C-contiguous numpy array's first element."""
    if not a.flags.c_contiguous:
        raise ValueError("a kernel's buffer must be C-contiguous")
    return int(a.ctypes.data)
