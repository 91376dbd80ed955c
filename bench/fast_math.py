"""The opt-in fast-math kernel (`--fast-math`, codegen.module.FAST_MATH) against the default
one: how much faster, and how far its numbers move.

What is measured: the same diagram (spring_pi, or the paper's system with the torque-ramp
scenario's parameters and log) compiled twice, with and without fast math, both run alternately
(A B A B ...) for --reps runs of --duration simulated seconds; `result.wall_time` (the kernel
alone) per frame, best and median, and the median of the pairwise ratios fast / default. Then the
accuracy: for every logged signal, the largest difference between the two logs, absolute and
relative to the signal's range over the run.

Run: python bench/fast_math.py [--diagram spring_pi|system] [--method ab2] [--reps 10]
     [--duration 2]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np

import blockc
from blockc.scenario.load import load

ROOT = Path(__file__).resolve().parent.parent


def _programs(which: str, fast: bool, method: str | None):
    if which == "spring_pi":
        return blockc.compile_file(ROOT / "models" / "examples" / "spring_pi.blk",
                                   fast_math=fast, method=method), {}
    scn = load(ROOT / "scenarios" / "torque_ramp.yaml")
    program = blockc.compile_system(scn.plant, scn.controller, log=scn.log, fast_math=fast,
                                    method=method)
    return program, {**scn.params, scn.seed_param: float(scn.seeds[0])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--diagram", choices=("spring_pi", "system"), default="spring_pi")
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--method", default=None, help="integration method (default: the model's)")
    args = ap.parse_args()
    default, params = _programs(args.diagram, False, args.method)
    fast, _ = _programs(args.diagram, True, args.method)
    runs = {"default": [], "fast": []}
    logs = {}
    for _ in range(args.reps):
        for name, program in (("default", default), ("fast", fast)):
            r = program.run(args.duration, params=params)
            runs[name].append(r.wall_time / r.frames * 1e6)
            logs[name] = r
    ratios = [f / d for f, d in zip(runs["fast"], runs["default"], strict=True)]
    print(f"{args.diagram} ({args.method or 'its own method'}): {args.reps} pairs of "
          f"{logs['fast'].frames} frames")
    for name, t in runs.items():
        print(f"  {name:8} best {min(t):.4f} us/frame, median {statistics.median(t):.4f}")
    print(f"  ratio fast / default: median of pairs {statistics.median(ratios):.3f}, "
          f"best to best {min(runs['fast']) / min(runs['default']):.3f}")
    print("  largest difference of each logged signal (absolute; relative to its range):")
    worst = []
    for sig in logs["default"].names:
        a, b = logs["default"][sig], logs["fast"][sig]
        span = float(np.ptp(a)) or 1.0
        diff = float(np.max(np.abs(a - b)))
        worst.append((diff / span, sig, diff))
    for rel, sig, diff in sorted(worst, reverse=True)[:12]:
        print(f"    {sig:24} {diff:11.3g}  {rel:9.2e}")


if __name__ == "__main__":
    main()
