"""The clock of a profiled kernel (`blockc profile`): the processor's cycle counter.

Compiled, `cycles_()` is one instruction (`llvm.readcyclecounter`: RDTSC on x86-64, a counter
at a constant rate on every current processor), cheap enough to read between the blocks of a
frame; `blockc profile` converts cycles to seconds by the run's wall time. As plain Python
(NUMBA_DISABLE_JIT=1) it is `time.perf_counter_ns()`, which keeps the same meaning: only
differences are used.
"""

from __future__ import annotations

import time

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic, overload

from . import _jit  # noqa: F401  (numba's start-up, as every runtime module)
from ._lanes_jit import Lanes, wget_

__all__ = ["PYTHON_IMPLS", "cycles_", "cycles_after_"]

PYTHON_IMPLS: dict = {}  # (cycles_ is plain Python already)


def cycles_() -> int:
    """A monotonic count (cycles compiled, nanoseconds as plain Python)."""
    return time.perf_counter_ns()


def cycles_after_(value: float) -> int:
    """`cycles_()` once `value` is computed: the compiler may not move a block's work past the
    mark that follows it (it would sink a value into the branch that logs it, and charge it
    there)."""
    return time.perf_counter_ns()


@intrinsic
def _use(typingctx, value):
    """An empty instruction that reads `value` from a register (a compiler barrier for it)."""
    def codegen(context, builder, signature, args):
        asm = ir.InlineAsm(ir.FunctionType(ir.VoidType(), [ir.DoubleType()]), "", "x",
                           side_effect=True)
        builder.call(asm, [args[0]])
        return context.get_dummy_value()

    return types.none(types.float64), codegen


@intrinsic
def _readcyclecounter(typingctx):
    def codegen(context, builder, signature, args):
        fence = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), []),
                                               "llvm.x86.sse2.lfence")
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []),
                                            "llvm.readcyclecounter")
        builder.call(fence, [])  # what came before is done: it is charged to its own section
        count = builder.call(fn, [])
        builder.call(fence, [])  # and what follows starts after the read
        return count

    return types.int64(), codegen


@overload(cycles_, jit_options={"cache": True})
def _cycles_compiled():
    def impl():
        return _readcyclecounter()

    return impl


@overload(cycles_after_, jit_options={"cache": True})
def _cycles_after_compiled(value):
    if isinstance(value, Lanes):  # (a vectorized loop's value: its first lane, one register
        # that the vector instruction computed with the others; a float or a boolean, below)
        def impl_lanes(value):
            return cycles_after_(wget_(value, 0))

        return impl_lanes
    if isinstance(value, types.Boolean):  # (a condition: numba has no float() of a bool)
        def impl_bool(value):
            _use(1.0 if value else 0.0)
            return _readcyclecounter()

        return impl_bool

    def impl(value):
        _use(float(value))
        return _readcyclecounter()

    return impl
