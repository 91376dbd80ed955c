"""An FMU block's step against the same FMU stepped by hand and through fmpy (issue 16).

The suite's first-order lag FMU (tests/fmus/lag2.c, FMI 2.0 co-simulation, built here with
gcc) stepped `--steps` times with a varying input, interleaved over `--reps` rounds in this
one process, each on an instance of its own (blockc/fmi/instance.py):

  (a) a diagram with one FMU block (`g = FMU(..., u = sin(10 * TIME()))`, at 100 us, logging
      u and y every frame): the kernel's time (`result.wall_time`);
  (b) a hand-written numba loop doing the diagram's work (its input, its log row) and calling
      fmi2SetReal, fmi2DoStep and fmi2GetReal through their addresses (runtime/fmi_calls.py);
  (c) fmpy's FMU2Slave setReal / doStep / getReal in a Python loop.

Printed: us per step, the ratios against the issue's goals (the diagram within 1.5x of (b),
50x faster than (c)), and whether the outputs are equal bit for bit.

    python bench/fmu.py [--steps 200000] [--reps 5]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # (the suite's FMU builder: tests/fmus/build.py)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)

    import numba
    import numpy as np

    import blockc
    from blockc.fmi import read_fmu
    from blockc.fmi.instance import FmuInstance
    from blockc.runtime.fmi_calls import fmi2_do_step_, fmi2_reals_
    from tests.fmus.build import build

    @numba.njit(nogil=True)
    def by_address(A, U, h, Y, VR_IN, VR_OUT, V, LOG):
        """The diagram's work by hand: its input computed, its log row (t, u, y) written,
        the FMU stepped; Y[k] is the output after step k."""
        y = 0.0
        for k in range(U.shape[0]):
            t = k * h
            u = math.sin(10.0 * t)
            LOG[k, 0], LOG[k, 1], LOG[k, 2] = t, u, y
            V[0] = u
            fmi2_reals_(A[1], A[0], VR_IN.ctypes.data, 1, V.ctypes.data)
            fmi2_do_step_(A[3], A[0], t, h, 1)
            fmi2_reals_(A[2], A[0], VR_OUT.ctypes.data, 1, V.ctypes.data)
            y = V[0]
            Y[k] = y

    def by_fmpy(slave, U, h, Y):
        for k in range(U.shape[0]):
            slave.setReal([0], [U[k]])
            slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            Y[k] = slave.getReal([1])[0]

    with tempfile.TemporaryDirectory() as tmp:
        fmu_file = build("lag2", Path(tmp))
        model = read_fmu(fmu_file, None)
        n, h = args.steps, 1e-4
        program = blockc.compile_string(
            f'diagram bench_fmu\n  frame 100 us\n  u = sin(10 * TIME())\n'
            f'  g = FMU("{fmu_file}", u = u, T = 0.05)\n  y = g.y\n  log u, y\nend\n',
            "bench_fmu.blk")
        duration = (n - 1) * h
        U = program.run(duration)["u"]  # (the loops step the diagram's own input)
        refs_in, refs_out = np.array([0], dtype=np.uint32), np.array([1], dtype=np.uint32)
        with FmuInstance(model, "warm") as fmu:  # (numba compiles the loop)
            by_address(fmu.addresses, U[:2], h, np.empty(2), refs_in, refs_out, np.zeros(1),
                       np.empty((2, 3)))
        names = ("the diagram (FMU block)", "a numba loop by address", "fmpy's Python loop")
        times: dict[str, list[float]] = {name: [] for name in names}
        equal = True
        for _ in range(args.reps):
            r = program.run(duration)
            times[names[0]].append(r.wall_time)
            a, b = np.empty(n), np.empty(n)
            with FmuInstance(model, "a", {"T": 0.05}) as fmu:
                t0 = time.perf_counter()
                by_address(fmu.addresses, U, h, a, refs_in, refs_out, np.zeros(1),
                           np.empty((n, 3)))
                times[names[1]].append(time.perf_counter() - t0)
            with FmuInstance(model, "b", {"T": 0.05}) as fmu:
                t0 = time.perf_counter()
                by_fmpy(fmu._slave, U, h, b)
                times[names[2]].append(time.perf_counter() - t0)
            # the diagram's y is one frame behind: its frame k + 1 shows step k
            equal = equal and bool(np.array_equal(a, b)) and \
                bool(np.array_equal(r["y"][1:], a[:-1]))
    per = {name: statistics.median(t) / n * 1e6 for name, t in times.items()}
    print(f"{n} steps of the lag FMU, {args.reps} rounds interleaved, median us per step:")
    for name in names:
        print(f"  {name:26} {per[name]:9.4f}")
    print(f"  the diagram / the numba loop: {per[names[0]] / per[names[1]]:.2f} (goal <= 1.5); "
          f"fmpy / the diagram: {per[names[2]] / per[names[0]]:.0f}x (goal >= 50)")
    print(f"  outputs bit for bit equal (the diagram's one frame later): {equal}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
