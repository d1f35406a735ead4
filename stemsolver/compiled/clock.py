"""A monotonic clock that compiled kernels read: ``monotonic()``, in seconds.

A step made in one compiled call still reports the time of its parts (the clinging
query and the Psi step inside the regular step, the push-out apart from its record),
so the kernel reads the clock between them.  numba has no clock of its own; this
module declares the C library's ``clock_gettime(CLOCK_MONOTONIC, &ts)`` by name in an
intrinsic, so the cached machine code refers to the symbol and the loader resolves it
in the next process (a kernel that called a ctypes function could not be cached).  It
is the clock of ``time.perf_counter`` on Linux, about 35 ns a reading.

This is the one module that uses numba's code-generation API (``numba.core.cgutils``,
llvmlite's IR).  Where the C library has no ``clock_gettime`` (Windows), ``monotonic``
reads 0.0 and ``KERNEL_CLOCK`` is False: the kernels' parts then time as 0 and a caller
gives the whole of a phase, which Python times, to one of its parts.  With numba's JIT off
(``NUMBA_DISABLE_JIT=1``) the kernels run as Python and ``monotonic`` is ``time.perf_counter``.
"""
from __future__ import annotations

import sys
import time

from llvmlite import ir
from numba.core import cgutils, config, types
from numba.extending import intrinsic

from .jit import kernel

#: The id of the monotonic clock in <time.h>, where the C library has ``clock_gettime``.
CLOCK_IDS = {"linux": 1, "darwin": 6}
KERNEL_CLOCK = sys.platform in CLOCK_IDS


@intrinsic
def _clock_gettime(typingctx):
    """Seconds of the monotonic clock (``clock_gettime``; 0.0 where the C library has none)."""
    def codegen(context, builder, signature, args):
        double = ir.DoubleType()
        if not KERNEL_CLOCK:
            return ir.Constant(double, 0.0)
        word = ir.IntType(64)
        timespec = ir.LiteralStructType([word, word])  # struct timespec {time_t tv_sec; long tv_nsec;} on 64 bits
        call = ir.FunctionType(ir.IntType(32), [ir.IntType(32), timespec.as_pointer()])
        clock_gettime = cgutils.get_or_insert_function(builder.module, call, "clock_gettime")
        spec = cgutils.alloca_once(builder, timespec)
        builder.call(clock_gettime, [ir.Constant(ir.IntType(32), CLOCK_IDS[sys.platform]), spec])
        seconds = builder.sitofp(builder.load(cgutils.gep_inbounds(builder, spec, 0, 0)), double)
        nanoseconds = builder.sitofp(builder.load(cgutils.gep_inbounds(builder, spec, 0, 1)), double)
        return builder.fadd(seconds, builder.fmul(nanoseconds, ir.Constant(double, 1e-9)))
    return types.float64(), codegen


@kernel(inline=True)
def monotonic():
    """Seconds of the monotonic clock, read inside a kernel (differences only: its origin is arbitrary)."""
    return _clock_gettime()


if config.DISABLE_JIT:  # the kernels are Python functions: an intrinsic cannot run there
    monotonic = time.perf_counter  # noqa: F811
