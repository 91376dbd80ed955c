"""A for loop's body vectorized (codegen/lanes.py) against the same loops kept scalar.

What is measured: the paper's engine alone (fired) or the paper's system (the torque-ramp
scenario's parameters and log), compiled twice in this process, `lanes=True` (the default) and
`lanes=False`, each compile timed (a cold one if the cache does not hold it); then both run
alternately (A B, B A, ...) for --reps rounds of --duration simulated seconds: `wall_time` (the
kernel alone) per frame, best and median, and the median of the pairs' ratios. Every round's
logs are compared bit for bit.

Run: python bench/lanes.py [--diagram engine|system] [--method ab2] [--reps 9] [--duration 2]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import blockc
from blockc.scenario.load import load

ROOT = Path(__file__).resolve().parent.parent


def _program(which: str, method: str | None, lanes: bool):
    if which == "engine":
        return blockc.compile_file(ROOT / "models" / "engine" / "engine4.blk", method=method,
                                   lanes=lanes)
    scn = load(ROOT / "scenarios" / "torque_ramp.yaml")
    return blockc.compile_system(scn.plant, scn.controller, log=scn.log, method=method,
                                 lanes=lanes)


def _params(which: str, round_: int) -> dict:
    if which == "engine":
        return {"fired": 1}
    scn = load(ROOT / "scenarios" / "torque_ramp.yaml")
    return {**scn.params, scn.seed_param: float(scn.seeds[round_ % len(scn.seeds)])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--diagram", choices=("engine", "system"), default="system")
    ap.add_argument("--method", default=None, help="integration method (default: the model's)")
    ap.add_argument("--reps", type=int, default=9)
    ap.add_argument("--duration", type=float, default=2.0)
    args = ap.parse_args()
    programs = {}
    for name, lanes in (("vectorized", True), ("scalar", False)):
        t0 = time.perf_counter()
        programs[name] = _program(args.diagram, args.method, lanes)
        print(f"{name}: compiled or loaded in {time.perf_counter() - t0:.1f} s", flush=True)
    times: dict[str, list[float]] = {name: [] for name in programs}
    for r in range(args.reps):
        order = list(programs) if r % 2 == 0 else list(programs)[::-1]
        results = {}
        for name in order:
            res = programs[name].run(args.duration, params=_params(args.diagram, r))
            times[name].append(res.wall_time / res.frames * 1e6)
            results[name] = res
        a, b = results["vectorized"], results["scalar"]
        same = a.names == b.names and np.array_equal(
            np.ascontiguousarray(a.data).view(np.uint64),
            np.ascontiguousarray(b.data).view(np.uint64))
        print(f"round {r}: " + ", ".join(f"{k} {v[-1]:.3f}" for k, v in times.items())
              + " us/frame; logs " + ("bit for bit equal" if same else "DIFFER"), flush=True)
        if not same:
            raise SystemExit("the vectorized loops' log differs from the scalar loops'")
    print(f"{args.diagram} ({args.method or 'its own method'}): {args.reps} pairs of "
          f"{results['scalar'].frames} frames")
    for name, t in times.items():
        print(f"  {name:10} best {min(t):.3f} us/frame, median {statistics.median(t):.3f}")
    ratios = [v / s for v, s in zip(times["vectorized"], times["scalar"], strict=True)]
    print(f"  vectorized / scalar: median of the pairs {statistics.median(ratios):.3f}, "
          f"best to best {min(times['vectorized']) / min(times['scalar']):.3f}")


if __name__ == "__main__":
    main()
