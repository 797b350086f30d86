"""The compiler of the hot loops: numba's ``njit`` with its on-disk cache, and ``fma``.

Every compiled kernel of the package (``hybridnav/control/_ekm_kernels.py``,
``hybridnav/sim/_kernels.py``) is plain Python on floats and numpy arrays, compiled by
numba with ``cache=True``: the machine code is kept in ``__pycache__`` beside the module,
so only the first run after an install or a change of a kernel compiles (a few seconds,
once). The kernels do the same floating-point operations in the same order as the numpy
and Python code they stand for, so the results are the same bytes; tests/test_kernels.py
holds each kernel to that code.
"""

from __future__ import annotations

from llvmlite import ir
from numba import njit as _njit
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["njit", "fma"]


def njit(fn):
    """Compile ``fn`` with numba: no Python objects, cached on disk, and no fast-math, so
    every operation rounds as IEEE 754 says (no reassociation, and no contraction of
    ``a * b + c`` into one rounding unless the source calls :func:`fma`)."""
    return _njit(cache=True, nogil=True)(fn)


@intrinsic
def fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (LLVM's ``llvm.fma.f64``: the FMA instruction where the
    CPU has one, else a correctly rounded library call). Callable from kernels only."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        d = ir.DoubleType()
        f = cgutils.get_or_insert_function(builder.module, ir.FunctionType(d, [d, d, d]),
                                           "llvm.fma.f64")
        return builder.call(f, [context.cast(builder, v, t, types.float64)
                                for v, t in zip(args, signature.args, strict=True)])

    return sig, codegen
