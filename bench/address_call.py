"""What a call through an address costs a kernel: the fact behind compiling parts separately.

Issue 14 asks that editing the controller not recompile the engine. One way is to compile each
part as its own C-callable function (numba's `cfunc`) and have the system's loop call it through
an address passed at run time: numba then links none of the part's code into the loop, so
nothing of it is optimized again. What is measured: a loop of `--frames` iterations whose body is
one dependent multiply-add on an array element, (a) inline in the loop and (b) in a cfunc the loop
calls through its address (an LLVM `inttoptr` and an indirect call, `_call`), interleaved, best
and median ns per iteration. The difference is the price of one part call per frame.

Run: python bench/address_call.py [--frames N] [--reps N]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from llvmlite import ir
from numba import carray, cfunc, njit, types
from numba.extending import intrinsic


@intrinsic
def _doubles(typingctx, address):
    """A float64 pointer from an integer address (what a part receives)."""
    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], ir.PointerType(ir.DoubleType()))
    return types.CPointer(types.float64)(types.int64), codegen


@intrinsic
def _call(typingctx, function, data, n):
    """Call the C function at address `function` with (data, n)."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(ir.VoidType(), [ir.IntType(64), ir.IntType(64)])
        builder.call(builder.inttoptr(args[0], fnty.as_pointer()), [args[1], args[2]])
        return context.get_dummy_value()
    return types.void(types.int64, types.int64, types.int64), codegen


@cfunc(types.void(types.int64, types.int64))
def _part(data, n):
    a = carray(_doubles(data), (n,))
    a[0] = a[0] * 0.999 + 1.0


@njit
def _through_address(function, arr, frames):
    data = arr.ctypes.data
    for _ in range(frames):
        _call(function, data, arr.size)
    return arr[0]


@njit
def _inline(arr, frames):
    for _ in range(frames):
        arr[0] = arr[0] * 0.999 + 1.0
    return arr[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=10_000_000)
    ap.add_argument("--reps", type=int, default=7)
    args = ap.parse_args()
    a, b = np.zeros(4), np.zeros(4)
    _through_address(_part.address, a, 10)  # compile both first
    _inline(b, 10)
    called, inline = [], []
    for _ in range(args.reps):
        a[0] = b[0] = 0.0
        t0 = time.perf_counter()
        x = _through_address(_part.address, a, args.frames)
        t1 = time.perf_counter()
        y = _inline(b, args.frames)
        t2 = time.perf_counter()
        assert x == y  # the same arithmetic, in the same order
        called.append((t1 - t0) / args.frames * 1e9)
        inline.append((t2 - t1) / args.frames * 1e9)
    print(f"{args.reps} x {args.frames} iterations, interleaved (ns per iteration, best / median)")
    print(f"  inline multiply-add        {min(inline):6.2f} / {statistics.median(inline):6.2f}")
    print(f"  the same through a call    {min(called):6.2f} / {statistics.median(called):6.2f}")
    print(f"  the call: {statistics.median(c - i for c, i in zip(called, inline, strict=True)):.2f}"
          " ns (median of pairwise differences)")


if __name__ == "__main__":
    main()
