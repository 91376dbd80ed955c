"""The torque-ramp experiment: engine model plus controller in one run loop (the sim backend).

What is measured:

  us/frame     one run of the system (scenarios/torque_ramp.yaml's parameters and log, 1 ms
               decimation) for `--duration` simulated seconds, wall time over frames; best and
               median of the repetitions, interleaved with the same number of frames of
               spring_pi's hand-written loop as the machine-speed reference. "x real time" is the
               100 us frame over that.
  --merged     the same runs of the system compiled as one merged kernel (`parts=False`),
               interleaved with those of its parts compiled on their own (the default): the
               price of calling each part through its address, as a ratio
  eleven runs  `blockc.scenario.run.run` of the whole scenario (eleven seeds of 60 s): the wall
               time of the runs (threads, one per core; compile excluded, from a warm cache),
               and the same eleven runs one at a time, for the threads' gain.

Goal (issue 5): engine plus controller at least 50x faster than real time, all eleven runs in
under 15 s.

  --method     the system compiled with another integration method (ab2: docs/engine.md)

Run: python bench/closed_loop.py [--reps N] [--duration S] [--no-eleven] [--merged] [--method M]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "torque_ramp.yaml"
sys.path.insert(0, str(ROOT / "bench"))

import spring_pi  # noqa: E402  (the machine-speed reference loop)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--no-eleven", action="store_true", help="skip the eleven 60 s runs")
    ap.add_argument("--method", help="integration method (default: the diagrams')")
    ap.add_argument("--merged", action="store_true",
                    help="also run the system as one merged kernel, interleaved")
    args = ap.parse_args(argv)

    import blockc
    from blockc.scenario import load as scenario
    from blockc.scenario import run as experiment

    scn = scenario.load(SCENARIO)
    t0 = time.perf_counter()
    prog = blockc.compile_system(scn.plant, scn.controller, log=scn.log, method=args.method,
                                 **scn.params)
    print(f"compile and load: {time.perf_counter() - t0:.2f} s (cached: run it twice)")
    merged = blockc.compile_system(scn.plant, scn.controller, log=scn.log, parts=False,
                                   method=args.method, **scn.params) if args.merged else None
    frames = int(round(args.duration / prog.ir.frame)) + 1
    loops = spring_pi.build_loops(spring_pi.step_in_stages(
        blockc.compile_file(spring_pi.MODEL)))
    table = (spring_pi.TAB_X, spring_pi.TAB_Y)
    prog.run(0.01)
    spring_pi.run_hand(loops.hand, 1000, table)
    sys_t, ref_t, merged_t = [], [], []
    for rep in range(args.reps):
        t0 = time.perf_counter()
        r = prog.run(args.duration, params={"plant.seed": float(rep + 1)},
                     decimate=scn.decimate)
        sys_t.append(time.perf_counter() - t0)
        if merged is not None:
            t0 = time.perf_counter()
            m = merged.run(args.duration, params={"plant.seed": float(rep + 1)},
                           decimate=scn.decimate)
            merged_t.append(time.perf_counter() - t0)
            assert (m.data == r.data).all(), "the merged kernel logged other numbers"
        t0 = time.perf_counter()
        spring_pi.run_hand(loops.hand, frames, table)
        ref_t.append(time.perf_counter() - t0)
    med = statistics.median(sys_t) / frames * 1e6
    ref = statistics.median(ref_t) / frames * 1e6
    print(f"engine4 + engine_ctl ({prog.method}), {frames} frames of 100 us ({args.duration:g} s), "
          f"{args.reps} repetitions; load average {spring_pi.loadavg()}")
    print(f"  system: best {min(sys_t) / frames * 1e6:.3f} us/frame, median {med:.3f} "
          f"({100 / med:.1f}x real time); reference {ref:.3f} us/frame, ratio {med / ref:.1f}")
    if merged_t:
        ratios = [a / b for a, b in zip(sys_t, merged_t, strict=True)]
        print(f"  as one merged kernel: best {min(merged_t) / frames * 1e6:.3f} us/frame, "
              f"median {statistics.median(merged_t) / frames * 1e6:.3f}; parts / merged "
              f"{statistics.median(ratios):.3f} (median of the pairs), the logs bit for bit equal")
    if not args.no_eleven:
        for workers in (None, 1):
            exp = experiment.run(scn, progress=False, workers=workers, method=args.method)
            n = len(exp.results)
            label = "threads, one per core" if workers is None else "one at a time"
            print(f"  eleven runs of 60 s ({label}): {exp.wall:.2f} s for {n} runs "
                  f"({sum(r.frames_run for r in exp.results.values())} frames)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
