"""An FMU's step from compiled code, by address, against fmpy's own Python loop (issue 16).

The suite's first-order lag FMU (tests/fmus/lag2.c, FMI 2.0 co-simulation, built here with gcc)
stepped `--steps` times with a varying input, interleaved over `--reps` rounds in this one
process: (a) a numba loop calling the FMU's fmi2SetReal, fmi2DoStep and fmi2GetReal through
their addresses (runtime/fmi_calls.py), each on its own instance (blockc/fmi/instance.py);
(b) fmpy's FMU2Slave setReal / doStep / getReal in a Python loop. Printed: us per step, the
ratio, and whether the outputs are equal bit for bit. The FMU block of a diagram (the issue's
goal, within 1.5x of (a) and 50x faster than (b)) is not built yet: this is its per-frame path.

    python bench/fmu.py [--steps 200000] [--reps 5]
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
    ap.add_argument("--steps", type=int, default=200_000)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)

    import numba
    import numpy as np

    from blockc.fmi import read_fmu
    from blockc.fmi.instance import Fmu2Instance
    from blockc.runtime.fmi_calls import fmi2_do_step_, fmi2_reals_
    from tests.fmus.build import build

    @numba.njit(nogil=True)
    def by_address(A, U, h, Y, VR_IN, VR_OUT, V):
        for k in range(U.shape[0]):
            V[0] = U[k]
            fmi2_reals_(A[1], A[0], VR_IN.ctypes.data, 1, V.ctypes.data)
            fmi2_do_step_(A[3], A[0], k * h, h, 1)
            fmi2_reals_(A[2], A[0], VR_OUT.ctypes.data, 1, V.ctypes.data)
            Y[k] = V[0]

    def by_fmpy(slave, U, h, Y):
        for k in range(U.shape[0]):
            slave.setReal([0], [U[k]])
            slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            Y[k] = slave.getReal([1])[0]

    with tempfile.TemporaryDirectory() as tmp:
        model = read_fmu(build("lag2", Path(tmp)), None)
        n, h = args.steps, 1e-4
        U = np.sin(np.arange(n) * 1e-3)
        refs_in, refs_out = np.array([0], dtype=np.uint32), np.array([1], dtype=np.uint32)
        with Fmu2Instance(model, "warm") as fmu:  # (numba compiles the loop)
            by_address(fmu.addresses, U[:2], h, np.empty(2), refs_in, refs_out, np.zeros(1))
        times: dict[str, list[float]] = {"by address (numba)": [], "fmpy's Python loop": []}
        equal = True
        for _ in range(args.reps):
            a, b = np.empty(n), np.empty(n)
            with Fmu2Instance(model, "a", {"T": 0.05}) as fmu:
                t0 = time.perf_counter()
                by_address(fmu.addresses, U, h, a, refs_in, refs_out, np.zeros(1))
                times["by address (numba)"].append(time.perf_counter() - t0)
            with Fmu2Instance(model, "b", {"T": 0.05}) as fmu:
                t0 = time.perf_counter()
                by_fmpy(fmu._slave, U, h, b)
                times["fmpy's Python loop"].append(time.perf_counter() - t0)
            equal = equal and bool(np.array_equal(a, b))
    fast, slow = (statistics.median(t) / n * 1e6 for t in times.values())
    print(f"{n} steps of the lag FMU, {args.reps} rounds, median us per step:")
    for name, t in times.items():
        print(f"  {name:22} {statistics.median(t) / n * 1e6:9.4f}")
    print(f"  fmpy / by address: {slow / fast:.0f}x; outputs bit for bit equal: {equal}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
