"""A model-exchange FMU in a diagram against the diagram's own integrator and against fmpy's
own fixed-step simulation (issue 16).

The suite's first-order lag FMU (tests/fmus/lag2.c, FMI 2.0, its model-exchange interface,
built here with gcc), driven by u = sin(10 t) at 100 us for `--steps` frames with RK4,
interleaved over `--reps` rounds in this one process:

  (a) the diagram `g = FMU(..., "model exchange", u = u, T = 0.05)`: four evaluations of the
      FMU a frame (set time, states, input; get derivative and outputs), by address;
  (b) the same diagram with the lag written as `y = INT((u - y) / 0.05)`: the same numbers
      (checked bit for bit here), no FMU;
  (c) fmpy's `simulate_fmu` of the FMU, model exchange, its fixed-step Euler solver at the
      same step (one evaluation a step, in Python), started and timed as a whole.

Printed: us per frame, (a) / (b) (what the FMU's calls cost against arithmetic) and
(c) / (a).

    python bench/fmu_exchange.py [--steps 100000] [--reps 5]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # (the suite's FMU builder: tests/fmus/build.py)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)

    import numpy as np
    from fmpy import simulate_fmu

    import blockc
    from tests.fmus.build import build

    with tempfile.TemporaryDirectory() as tmp:
        fmu_file = build("lag2", Path(tmp))
        n, h = args.steps, 1e-4
        head = "diagram bench_me\n  frame 100 us\n  method rk4\n  u = sin(10 * TIME())\n"
        fmu = blockc.compile_string(
            head + f'  g = FMU("{fmu_file}", "model exchange", u = u, T = 0.05)\n'
                   '  y = g.y\n  log u, y\nend\n', "bench_me.blk")
        own = blockc.compile_string(head + "  y = INT((u - y) / 0.05)\n  log u, y\nend\n",
                                    "bench_own.blk")
        duration = (n - 1) * h
        fmpy_steps = max(2, n // 10)  # (fmpy's Python loop: a tenth of the frames, per frame)
        names = ("the diagram (model-exchange FMU)", "the diagram (INT, no FMU)",
                 "fmpy simulate_fmu (Euler)")
        times: dict[str, list[float]] = {name: [] for name in names}
        equal = True
        for _ in range(args.reps):
            a, b = fmu.run(duration), own.run(duration)
            times[names[0]].append(a.wall_time / n)
            times[names[1]].append(b.wall_time / n)
            equal = equal and bool(np.array_equal(a["y"], b["y"]))
            t0 = time.perf_counter()
            simulate_fmu(str(fmu_file), fmi_type="ModelExchange", solver="Euler", step_size=h,
                         stop_time=(fmpy_steps - 1) * h, output_interval=h,
                         start_values={"T": 0.05}, output=["y"])
            times[names[2]].append((time.perf_counter() - t0) / fmpy_steps)
    per = {name: statistics.median(t) * 1e6 for name, t in times.items()}
    print(f"{n} frames of the lag FMU (model exchange, RK4; fmpy {fmpy_steps} Euler steps), "
          f"{args.reps} rounds interleaved, median us per frame:")
    for name in names:
        print(f"  {name:34} {per[name]:9.4f}")
    print(f"  the FMU / the INT: {per[names[0]] / per[names[1]]:.1f}x; "
          f"fmpy / the FMU: {per[names[2]] / per[names[0]]:.0f}x")
    print(f"  the FMU's y and the INT's bit for bit equal: {equal}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
