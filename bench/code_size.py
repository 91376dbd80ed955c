"""Does a frame's time grow faster than its work once its code outgrows the processor's
instruction caches? (Issue 14: the engine costs 2.5 times more, relative to plain arithmetic, on
the AMD machines than on the Intel ones; its frame loop is about 11,000 instructions, some
60 KB of machine code, where both have a 32 KB L1 instruction cache.)

Each case is a numba loop of frames whose body is K first-order lags, each with its own state,
gain and step factor, written out one after the other as a kernel writes blocks. A variant says
what each lag is:

- independent: `x7 = x7 + c7 * (g7 * u - x7)`, no lag waits for another; the work per frame is
  K lags at any K, and what grows with K is the code a frame runs through (and the values it
  keeps: beyond the 32 vector registers they live on the stack, as a large kernel's do);
- chain: `x7 = x7 + c7 * (g7 * x6 - x7)`, each lag driven by the one before it, so a frame's
  lags are one chain of dependent operations, the time bounded by their latency;
- divide: `x7 = x7 + h * (g7 * u - x7) / tau7`, a division a lag, bounded by the divider.

Printed per case: the machine code's size (numba's assembly, instructions counted) and ns per
lag per frame, best and median of --reps runs of --frames frames, every case interleaved round
by round (A B C A B C ...). A front end that keeps up shows a flat ns per lag past the
instruction caches' size; one that waits for instructions shows it rising.

Run: python bench/code_size.py [--sizes 32,128,512] [--variants independent,chain]
     [--frames 20000] [--reps 7]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from numba import njit

VARIANTS = ("independent", "chain", "divide")


def _source(k: int, variant: str) -> str:
    """The loop of frames over k lags (its text: numba compiles it as a kernel is compiled)."""
    lines = ["def frames(P, X, n, h):"]
    lines += [f"    x{j} = X[{j}]" for j in range(k)]
    lines += [f"    g{j} = P[{2 * j}]" for j in range(k)]
    divide = variant == "divide"
    step = "tau" if divide else "c"  # (the time constant, or the step factor h / tau)
    lines += [f"    {step}{j} = P[{2 * j + 1}]" for j in range(k)]
    lines += ["    u = 1.0", "    for f in range(n):", "        u = -u"]
    for j in range(k):
        drive = f"x{j - 1}" if variant == "chain" and j > 0 else "u"
        lines.append(f"        x{j} = x{j} + h * (g{j} * {drive} - x{j}) / tau{j}" if divide
                     else f"        x{j} = x{j} + c{j} * (g{j} * {drive} - x{j})")
    lines += [f"    X[{j}] = x{j}" for j in range(k)]
    lines += ["    return X"]
    return "\n".join(lines)


def _compiled(k: int, variant: str):
    space: dict = {}
    exec(compile(_source(k, variant), f"<lags {k}>", "exec"), space)  # noqa: S102 (our own text)
    kernel = njit(nogil=True, error_model="numpy")(space["frames"])
    P = np.random.default_rng(k).uniform(0.5, 1.0, 2 * k)  # (gains below 1: a chain decays)
    if variant != "divide":  # (the step factor h / tau, in the time constant's place)
        P[1::2] = 1e-4 / P[1::2]
    X = np.zeros(k)
    t0 = time.perf_counter()
    kernel(P, X, 1, 1e-4)
    compile_s = time.perf_counter() - t0
    asm = kernel.inspect_asm(kernel.signatures[0])
    instructions = sum(1 for line in asm.splitlines()
                       if line.startswith("\t") and not line.startswith("\t."))
    return kernel, P, instructions, compile_s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="32,128,512")
    ap.add_argument("--variants", default="independent,chain",
                    help=f"comma-separated, of {', '.join(VARIANTS)}")
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--reps", type=int, default=7)
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    variants = args.variants.split(",")
    if not set(variants) <= set(VARIANTS):
        raise SystemExit(f"--variants: of {', '.join(VARIANTS)}, got {args.variants}")
    cases = {}
    for variant in variants:
        for k in sizes:
            cases[variant, k] = case = _compiled(k, variant)
            print(f"{variant}, K = {k}: {case[2]} instructions, compiled in {case[3]:.1f} s",
                  flush=True)
    times: dict[tuple[str, int], list[float]] = {key: [] for key in cases}
    for _ in range(args.reps):
        for (variant, k), (kernel, P, _, _) in cases.items():
            X = np.zeros(k)
            t0 = time.perf_counter()
            kernel(P, X, args.frames, 1e-4)
            times[variant, k].append((time.perf_counter() - t0) / args.frames / k * 1e9)
    print(f"{args.reps} rounds of {args.frames} frames, every case interleaved")
    print("variant          K  instructions  ns per lag (best / median)")
    for (variant, k), t in times.items():
        print(f"{variant:12} {k:5d}  {cases[variant, k][2]:12d}  {min(t):.3f} / "
              f"{statistics.median(t):.3f}")


if __name__ == "__main__":
    main()
