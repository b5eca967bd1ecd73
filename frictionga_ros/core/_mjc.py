"""MuJoCo's C functions called from the numba kernels (mujoco_plant.py), so that a sample is
one compiled call and not a dozen Python ones.

The mujoco package loads libmujoco; its functions' addresses (ctypes) and those of the model,
the data and the data's fixed buffers (numpy views) are passed to the kernels as integers,
and :func:`ccall` calls an address with the C signature its arguments give (a pointer passed
as a 64-bit integer: the same register on the x86-64 and AArch64 C conventions). Nothing is
baked into the compiled code, so numba's disk cache stays valid from one process to the next.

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
from llvmlite import ir
from numba import config, types
from numba.extending import intrinsic

#: the MuJoCo releases (mj_versionString) whose C signatures of :data:`FUNCTIONS` the kernels
#: were written and tested against: mj_getState(m, d, double*, int), mj_applyFT(m, d, double*,
#: double*, double*, int, double*), mj_forwardSkip(m, d, int, int), mj_implicit(m, d),
#: mj_step(m, d), mj_forward(m, d)
TESTED = ("4.0.1", "4.1.0")

#: the C functions the kernels call, in the order of their slots in :func:`functions`
FUNCTIONS = ("mj_getState", "mj_applyFT", "mj_forwardSkip", "mj_implicit", "mj_step",
             "mj_forward")


@intrinsic
def ccall(typingctx, address, args):
    """Call the C function at ``address`` (int64) with the tuple ``args`` (int64 for a
    pointer or a size, int32 for a C int, float64 for a double); it returns nothing."""
    if not isinstance(address, types.Integer) or not isinstance(args, types.BaseTuple):
        return None

    def codegen(context, builder, signature, llargs):
        fnty = ir.FunctionType(ir.VoidType(), [context.get_value_type(t) for t in args.types])
        fn = builder.inttoptr(llargs[0], fnty.as_pointer())
        builder.call(fn, [builder.extract_value(llargs[1], i) for i in range(len(args))])
        return context.get_dummy_value()

    return types.void(address, args), codegen


def _pointer_to(item, ctype):
    """An intrinsic taking an address (int64) to a pointer to ``item`` (a numba type), for
    numba.carray; as Python (NUMBA_DISABLE_JIT), the ctypes pointer to ``ctype``."""
    if config.DISABLE_JIT:
        return lambda address: ctypes.cast(int(address), ctypes.POINTER(ctype))
    pointer = types.CPointer(item)

    def cast(typingctx, address):
        if not isinstance(address, types.Integer):
            return None

        def codegen(context, builder, signature, llargs):
            return builder.inttoptr(llargs[0], context.get_value_type(pointer))

        return pointer(address), codegen

    return intrinsic(cast)


doubles = _pointer_to(types.float64, ctypes.c_double)
ints = _pointer_to(types.int32, ctypes.c_int32)

if config.DISABLE_JIT:  # the kernels run as Python (_jit.py): the same calls through ctypes
    _C = {np.int32: ctypes.c_int32, float: ctypes.c_double, np.float64: ctypes.c_double}

    def ccall(address, args):  # noqa: F811
        fn = ctypes.CFUNCTYPE(None, *(_C.get(type(x), ctypes.c_int64) for x in args))(
            int(address))
        fn(*(x.item() if isinstance(x, np.generic) else x for x in args))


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
