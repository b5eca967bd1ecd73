"""C functions called by address from numba kernels: :func:`ccall` and the pointer casts
:data:`doubles` and :data:`ints` (used by the MuJoCo plant's kernels, _mjc.py).

:func:`ccall` calls an address with the C signature its arguments give (a pointer passed as a
64-bit integer: the same register on the x86-64 and AArch64 C conventions). Nothing is baked
into the compiled code, so numba's disk cache stays valid from one process to the next. A
call by address has no type check: its callers check what they call.
"""
from __future__ import annotations

import ctypes

import numpy as np
from llvmlite import ir
from numba import config, types
from numba.extending import intrinsic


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


def pointer_to(item, ctype):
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


doubles = pointer_to(types.float64, ctypes.c_double)
ints = pointer_to(types.int32, ctypes.c_int32)

if config.DISABLE_JIT:  # the kernels run as Python (_jit.py): the same calls through ctypes
    _C = {np.int32: ctypes.c_int32, float: ctypes.c_double, np.float64: ctypes.c_double}

    def ccall(address, args):  # noqa: F811
        fn = ctypes.CFUNCTYPE(None, *(_C.get(type(x), ctypes.c_int64) for x in args))(
            int(address))
        fn(*(x.item() if isinstance(x, np.generic) else x for x in args))
