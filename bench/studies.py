"""A study's runs per second on each executor, against the ideal (issue 19).

A study of `--runs` short runs of the paper's system (engine and controller, `--seconds` of
simulated time each, a grid over the spark schedule and the cycle-to-cycle variability, no
logs): first one run alone, timed `--reps` times (the median is one run's time); then the
whole study on threads, processes and a Dask LocalCluster of `--workers` workers, in turn,
each from a warm cache. The ideal is one run's time x runs / workers; each executor's
fraction of it is ideal / its wall time. The compile is outside the wall time (paid once,
before); the start of the process pool or the cluster, and each worker's load of the
program from the cache, are inside it. The machine's speed drifts over minutes, so each
executor is also given against the runs alone timed just before and just after it.

    python bench/studies.py [--runs 200] [--seconds 1] [--workers 2] [--rounds 1]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUDY = """\
name: bench_study
plant: {root}/models/engine/engine4.blk
controller: {root}/controllers/engine_ctl.blk
duration: {seconds} s
params: {{plant.bus: 1, plant.throttle_deg: 5}}
seed_param: plant.seed
seeds: [1]
log: [ctl.torque]
sweep:
  random:
    samples: {runs}
    seed: 1
    bounds: {{ctl.spark_sched: [18 deg, 30 deg], plant.ccv: [0, 0.1]}}
metrics:
  torque_mean: {{mean: ctl.torque}}
outputs:
  dir: {out}
  logs: false
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--rounds", type=int, default=1)
    args = ap.parse_args(argv)

    from blockc.scenario import load as scenario
    from blockc.scenario.study import run_study, runs_of
    from blockc.scenario.study_run import RunOptions, StudyRunner

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.yaml"
        path.write_text(STUDY.format(root=ROOT, seconds=args.seconds, runs=args.runs,
                                     out=Path(tmp) / "out"))
        scn = scenario.load(path)
        runner = StudyRunner(scn, RunOptions(args.seconds))  # (compiled, or from the cache)
        one: list[float] = []

        def alone() -> list[float]:
            """`--reps` runs alone, timed (kept in `one` too)."""
            times = []
            for spec in runs_of(scn, args.reps):
                t0 = time.perf_counter()
                runner(spec)
                times.append(time.perf_counter() - t0)
            one.extend(times)
            return times

        print(f"{args.runs} runs of {args.seconds:g} s of the engine and controller on "
              f"{args.workers} workers, {args.rounds} round(s), the executors' order turned "
              f"each round; runs alone timed between the studies (--reps {args.reps} each)")
        executors = ["threads", "processes", f"dask:local:{args.workers}"]
        walls: dict[str, list[tuple[float, float, int]]] = {e: [] for e in executors}
        before = alone()
        for r in range(args.rounds):
            for executor in executors[r % 3:] + executors[:r % 3]:
                study = run_study(scn, progress=False, workers=args.workers,
                                  executor=executor)
                after = alone()
                # (this machine's speed drifts over minutes: each study against the runs
                # alone timed just before and just after it, as well as against all of them)
                walls[executor].append((study.wall, statistics.median(before + after),
                                        sum(row["status"] == "ok" for row in study.rows)))
                before = after
        run = statistics.median(one)
        ideal = run * args.runs / args.workers
        print(f"  one run alone {run * 1e3:.1f} ms (median of {len(one)}, from "
              f"{min(one) * 1e3:.1f} to {max(one) * 1e3:.1f}); ideal {ideal:.2f} s")
        for executor, studies in walls.items():
            for wall, near, ok in studies:
                near_ideal = near * args.runs / args.workers
                print(f"  {executor:14s} {wall:7.2f} s, {args.runs / wall:6.1f} runs/s, "
                      f"{100 * ideal / wall:5.1f}% of ideal, {100 * near_ideal / wall:5.1f}% "
                      f"of the ideal of the runs alone beside it ({near * 1e3:.1f} ms; {ok} "
                      "rows ok)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
