"""What the kernel's samples cost (codegen/sampling.py): the same diagram's kernel with and
without the sampling code, side by side in one process.

A served kernel (`Program(..., live=True)`, what XCP and the console run) reads DQ[0] once a
frame (a live run's master may bind sample lists at any frame, on the hardware backend in the
middle of the run's one call); an unserved one has no sampling code. What is measured: the
kernel of each diagram generated twice from the same IR, once as a served run compiles it and
once without the sampling code (`generate(..., sampling=False)`, an unserved run's kernel),
both loaded, then called alternately (A B A B ...) for --reps runs of --duration simulated
seconds each, timed around the kernel call alone. A third kernel call per round samples
--signals named signals on the frame event every --prescaler frames (at 100 us and 10: 1 kHz),
as an XCP DAQ list or a console scope would. The logs of all three are asserted bit for bit
equal first. Printed: best and median us/frame, and the medians of the pairwise ratios.

Run: python bench/sampling.py [--reps 20] [--duration 2] [--diagram spring_pi|system]
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np
from stop_flag import _source  # (the same two diagrams: bench/ is the script's directory)

from blockc.backends.samples import SampleList, SampleRing
from blockc.build.cache import load_generated
from blockc.build.kernel import KernelRun
from blockc.codegen.module import generate
from blockc.program import Program


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated s per run")
    ap.add_argument("--diagram", choices=("spring_pi", "system"), default="spring_pi")
    ap.add_argument("--signals", type=int, default=32)
    ap.add_argument("--prescaler", type=int, default=10)
    args = ap.parse_args()
    program = Program(_source(args.diagram), live=True)  # (a system: one merged kernel)
    g = program.generated
    bare = generate(program.ir, program.schedule, program.hooks, sampling=False)
    assert "DQ[" not in bare.source and "DQ[" in g.source
    old_kernel = load_generated(bare.source)[0].run
    h = program.frame
    n = int(round(args.duration / h)) + 1
    width = len(program.log_names) + 1
    names = tuple(list(g.image.address)[:args.signals])
    ring = SampleRing(g.image.address, len(g.events))
    ring.bind([SampleList(0, names, args.prescaler)])

    def call(kernel, generated, samples=None) -> tuple[float, np.ndarray]:
        IN = np.zeros(program.image_size)
        run = KernelRun(kernel, generated, program._P, h, program._LI, IN, np.zeros_like(IN),
                        program.hooks.idle_args(), (), None, samples)
        log = np.empty((n, width))
        done = run.call(0, n, 1, log)
        ring.take()  # (what a master takes: the rows, in the host's time, not the kernel's)
        return done.wall, log

    runs = {"without the sampling code (unserved)": (old_kernel, bare, None),
            "with it, nothing bound": (program.kernel, g, None),
            f"with it, {len(names)} signals every {args.prescaler} frames":
                (program.kernel, g, (ring.DQ, ring.DR))}
    logs = [call(*how)[1] for how in runs.values()]
    for log in logs[1:]:
        np.testing.assert_array_equal(log, logs[0])
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(args.reps):
        for name, how in runs.items():
            times[name].append(call(*how)[0] / n * 1e6)
    base = times[next(iter(runs))]
    print(f"{args.diagram}: {args.reps} rounds of {n} frames ({h * 1e6:g} us), logs bit for "
          "bit equal")
    for name, t in times.items():
        ratios = [a / b for a, b in zip(t, base, strict=True)]
        print(f"  {name:42} best {min(t):.4f} us/frame, median {statistics.median(t):.4f}, "
              f"median ratio {statistics.median(ratios):.3f}")


if __name__ == "__main__":
    main()
