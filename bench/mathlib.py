"""What the engine's arithmetic costs on this CPU: each math function blockc's kernels call, in
nanoseconds per call and in multiply-adds, compiled as the kernels are.

Why: the engine costs 2.5 times more, relative to plain arithmetic, on the AMD machines than on
the earlier Intel ones (bench/RESULTS.md). A kernel is divisions, square roots, powers and the
odd exponential (`blockc profile` shows where); this says what each one costs here, with normal
inputs and with subnormal ones (a state decaying towards zero passes through them, and some
processors take a slow path there).

What is measured: for each function, a compiled loop of --n calls (one loop, `_chain`, compiled
for each function), each call's argument depending on the previous result (latency, as in a
kernel's chain of blocks), timed with perf_counter around the whole loop, the best of --reps
runs; the reference is the same loop of one multiply and one add. The functions are blockc's
own runtime helpers (blockc/runtime/core.py), so their IEEE guards are included as in a kernel.

Run: python bench/mathlib.py [--n 2000000] [--reps 7]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

from blockc.runtime.core import div_, exp_, log_, pow_, sqrt_

SUBNORMAL = 1e-310  # below the smallest normal double (2.2e-308)


_step = njit(inline="always", error_model="numpy")


@njit(error_model="numpy")
def _chain(n, x, step):
    """n calls of `step`, each on the previous result: latency, as a kernel's chain of blocks
    (numba compiles this loop once per step function, with the step inlined)."""
    acc = x
    for _ in range(n):
        acc = step(acc)
    return acc


_fma = _step(lambda a: a * 0.999999 + 1e-9)
_div = _step(lambda a: div_(1.0, a + 1.5))
_sqrt = _step(lambda a: sqrt_(a + 2.0))
_exp = _step(lambda a: exp_(a * 1e-3 - 0.5))
_log = _step(lambda a: log_(a + 3.0))
# a polytropic exponent, as the engine's gas laws; the argument stays near 1.7 (a + 1.5 alone
# grew to inf in a few calls, and pow(inf, y) is its fast path: 5.5 ns was that path's cost)
_pow = _step(lambda a: pow_(a * 1e-3 + 1.5, 1.35))
# wrap_'s reduction by a period, for an argument more than two periods away (within two, wrap_
# subtracts instead: blockc/ir/ieee.py)
_fmod = _step(lambda a: float(np.fmod(a * 1e-3 + 30.0, 12.566370614359172)))
# stay subnormal: every operand and result below the smallest normal double (2.2e-308)
_fma_subnormal = _step(lambda a: a * 0.5 + 1e-310)
_div_subnormal = _step(lambda a: div_(a, 1.0000001) + 1e-311)


CASES = [("multiply-add (reference)", _fma, 0.5), ("division", _div, 0.5), ("sqrt", _sqrt, 0.5),
         ("exp", _exp, 0.5), ("log", _log, 0.5), ("pow(x, 1.35)", _pow, 0.5),
         ("fmod(x, 4 pi)", _fmod, 0.5),
         ("multiply-add, subnormal", _fma_subnormal, SUBNORMAL),
         ("division, subnormal", _div_subnormal, SUBNORMAL)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2_000_000)
    ap.add_argument("--reps", type=int, default=7)
    args = ap.parse_args()
    best: dict[str, float] = {}
    for _name, step, x in CASES:
        _chain(10, x, step)  # compile first
    for _ in range(args.reps):  # the cases in turn, round after round
        for name, step, x in CASES:
            t0 = time.perf_counter()
            _chain(args.n, x, step)
            ns = (time.perf_counter() - t0) / args.n * 1e9
            best[name] = min(best.get(name, ns), ns)
    ref = best[CASES[0][0]]
    print(f"{args.n} dependent calls each, best of {args.reps} rounds")
    for name, _, _ in CASES:
        print(f"  {name:26} {best[name]:7.2f} ns/call  {best[name] / ref:6.1f} multiply-adds")


if __name__ == "__main__":
    main()
