"""Speed and compile time of the four-cylinder engine model (models/engine/engine4.blk).

What is measured:

  us/frame     `program.run(duration)` of the compiled engine (its own method, rk2, at its 100 us
               frame), fired at 9 deg of throttle (about 95 N m) and motored, wall time divided
               by the frames, logging the diagram's own log (27 signals every frame); best
               and median over the repetitions. "x real time" is the frame
               (100 us) over that. The runs alternate with the same number of frames of
               spring_pi's hand-written numba loop (bench/spring_pi.py), a fixed piece of work
               that shows how fast the machine was at the time: the engine's cost is also
               printed as a ratio to it.
  cold compile a fresh process `import blockc; blockc.compile_file(ENGINE).run(0.001)` on an
               empty BLOCKC_CACHE_DIR (blockc's runtime helpers warm, as a user who edits the
               diagram sees it), timed from outside
  warm start   the same process again on that cache
  --kernel     the engine as one part (what a sim run compiles: build/front.py) against the
               one kernel (`parts=False`): cold compiles alternated, each in an empty cache, and
               the fired runs interleaved in one process (their logs compared bit for bit)

Goal (issue 4): at least 50x faster than real time, warm start under 1 s.

Run: python bench/engine.py [--reps N] [--duration S] [--no-compile] [--kernel]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
ENGINE = ROOT / "models" / "engine" / "engine4.blk"
sys.path.insert(0, str(ROOT / "bench"))

import spring_pi  # noqa: E402  (the machine-speed reference loop)

CHILD = ("from pathlib import Path; import blockc; "
         "blockc.Program(Path({path!r}), parts={parts}).run(0.001)")


def whole_process(cache: str, parts: bool = True) -> float:
    env = dict(os.environ, BLOCKC_CACHE_DIR=cache)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", CHILD.format(path=str(ENGINE), parts=parts)],
                   env=env, check=True)
    return time.perf_counter() - t0


def part_against_kernel(reps: int, duration: float, compiles: int) -> None:
    """The one part against the one kernel: cold compiles alternated, then interleaved runs."""
    import numpy as np

    import blockc

    for i in range(compiles):
        times = {}
        for parts in ((True, False) if i % 2 == 0 else (False, True)):
            cache = tempfile.mkdtemp(prefix="blockc-bench-engine-")
            try:
                times[parts] = whole_process(cache, parts)
            finally:
                shutil.rmtree(cache, ignore_errors=True)
        print(f"cold compile, round {i + 1}: one part {times[True]:.1f} s, one kernel "
              f"{times[False]:.1f} s ({times[True] / times[False]:.3f})")
    progs = {"one part": blockc.Program(ENGINE), "one kernel": blockc.Program(ENGINE, parts=False)}
    fired = {"fired": 1.0, "throttle_deg": 9.0}
    frames = int(round(duration / progs["one part"].ir.frame)) + 1
    times: dict[str, list[float]] = {name: [] for name in progs}
    logs = {}
    for prog in progs.values():
        prog.run(0.01)
    for _ in range(reps):
        for name, prog in progs.items():
            t0 = time.perf_counter()
            r = prog.run(duration, params=fired)
            times[name].append(time.perf_counter() - t0)
            logs[name] = np.column_stack([r[n] for n in r.names])
    a, b = times["one part"], times["one kernel"]
    print(f"fired, {frames} frames, {reps} pairs; load average {spring_pi.loadavg()}")
    for name, ts in times.items():
        print(f"{name:<12} best {min(ts) / frames * 1e6:.3f}, median "
              f"{statistics.median(ts) / frames * 1e6:.3f} us/frame")
    ratio = statistics.median(x / y for x, y in zip(a, b, strict=True))
    print(f"one part / one kernel: {ratio:.3f} (median of the pairs); logs bit for bit equal: "
          f"{np.array_equal(logs['one part'], logs['one kernel'])}")


def compile_times(reps: int) -> None:
    cache = tempfile.mkdtemp(prefix="blockc-bench-engine-")
    try:
        cold = whole_process(cache)
        warm = [whole_process(cache) for _ in range(reps)]
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    print(f"cold compile (whole process, empty diagram cache): {cold:.1f} s")
    print(f"warm start (whole process, cached): best {min(warm):.2f} s, "
          f"median {statistics.median(warm):.2f} s over {reps}")


def speed(reps: int, duration: float) -> None:
    import blockc

    prog = blockc.compile_file(ENGINE)
    h = prog.ir.frame
    frames = int(round(duration / h)) + 1
    loops = spring_pi.build_loops(spring_pi.step_in_stages(
        blockc.compile_file(spring_pi.MODEL)))
    table = (spring_pi.TAB_X, spring_pi.TAB_Y)
    cases = {"fired, throttle 9 deg": {"fired": 1.0, "throttle_deg": 9.0},
             "motored, throttle 9 deg": {"fired": 0.0, "throttle_deg": 9.0}}
    times: dict[str, list[float]] = {name: [] for name in cases}
    ref: list[float] = []
    prog.run(0.01)  # warm the kernel
    spring_pi.run_hand(loops.hand, 1000, table)
    for _ in range(reps):
        for name, params in cases.items():
            t0 = time.perf_counter()
            prog.run(duration, params=params)
            times[name].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        spring_pi.run_hand(loops.hand, frames, table)
        ref.append(time.perf_counter() - t0)
    ref_us = statistics.median(ref) / frames * 1e6
    print(f"engine4, {frames} frames of {h * 1e6:.0f} us ({duration:g} s), method "
          f"{prog.ir.method}, {reps} repetitions; load average {spring_pi.loadavg()}")
    print(f"{'case':<26} {'best us/frame':>14} {'median':>8} {'x real time':>12} "
          f"{'/ reference':>12}")
    for name, ts in times.items():
        best, med = min(ts) / frames * 1e6, statistics.median(ts) / frames * 1e6
        print(f"{name:<26} {best:>14.3f} {med:>8.3f} {h * 1e6 / med:>11.1f}x "
              f"{med / ref_us:>11.1f}x")
    print(f"{'reference (spring_pi hand loop)':<26} {min(ref) / frames * 1e6:>9.3f} "
          f"{ref_us:>8.3f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--duration", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--no-compile", action="store_true", help="skip the compile-time runs")
    ap.add_argument("--kernel", action="store_true",
                    help="the one part against the one kernel (parts=False), side by side")
    args = ap.parse_args(argv)
    if args.kernel:
        part_against_kernel(args.reps, args.duration, 0 if args.no_compile else 2)
        return 0
    speed(args.reps, args.duration)
    if not args.no_compile:
        compile_times(3)
    return 0


if __name__ == "__main__":
    sys.exit(main())
