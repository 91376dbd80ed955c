"""What the sim kernel's stop flag costs: the same diagram's kernel with and without it, side by
side in one process.

Issue 13 made the sim backend's kernel read a stop flag at the start of each frame (Ctrl-C ends
a run at a frame boundary with its log). What is measured: the kernel of each diagram generated
twice from the same IR, once with the sim backend's hooks (`STOP[0]` tested every frame) and once
with no hooks at all (the kernel as it was before), both loaded and compiled, then called
alternately (A B A B ...) for --reps runs of --duration simulated seconds each, timed with
time.perf_counter around the kernel call alone. The logs are asserted bit for bit equal first.
Printed: best and median us/frame of each, and the median of the pairwise ratios flag / none.

Run: python bench/stop_flag.py [--reps 20] [--duration 2] [--diagram spring_pi|system]
"""

from __future__ import annotations

import argparse
import statistics
from pathlib import Path

import numpy as np

from blockc.build.cache import load_generated
from blockc.build.front import Options, compile_front
from blockc.build.kernel import KernelRun
from blockc.build.sources import SystemSource
from blockc.codegen.hooks import KernelHooks
from blockc.program import Program

ROOT = Path(__file__).resolve().parent.parent
NO_HOOKS = KernelHooks("sim")  # the sim kernel before issue 13: no argument, no test


def _source(which: str):
    if which == "spring_pi":
        return ROOT / "models" / "examples" / "spring_pi.blk"
    return SystemSource((("plant", ROOT / "models" / "engine" / "engine4.blk"),
                         ("ctl", ROOT / "controllers" / "engine_ctl.blk")))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=20)
    ap.add_argument("--duration", type=float, default=2.0, help="simulated s per run")
    ap.add_argument("--diagram", choices=("spring_pi", "system"), default="spring_pi")
    args = ap.parse_args()
    source = _source(args.diagram)
    # the kernel with the stop flag, and the parameter vector (a system as one merged kernel)
    program = Program(source, parts=False)
    bare = compile_front(source, program.overrides, Options(hooks=NO_HOOKS))
    old_kernel = load_generated(bare.generated.source)[0].run
    assert "STOP" not in bare.generated.source and "STOP" in program.source
    h = program.frame
    n = int(round(args.duration / h)) + 1
    width = len(program.log_names) + 1
    stop = np.zeros(1, dtype=np.int64)

    def call(kernel, generated, extra: tuple) -> tuple[float, np.ndarray]:
        IN = np.zeros(program.image_size)
        run = KernelRun(kernel, generated, program._P, h, program._LI, IN, np.zeros_like(IN),
                        extra)
        log = np.empty((n, width))
        return run.call(0, n, 1, log).wall, log

    _, with_flag = call(program.kernel, program.generated, (stop,))
    _, without = call(old_kernel, bare.generated, ())  # (compiles the old kernel)
    np.testing.assert_array_equal(with_flag, without)
    flag_t, none_t = [], []
    for _ in range(args.reps):
        flag_t.append(call(program.kernel, program.generated, (stop,))[0] / n * 1e6)
        none_t.append(call(old_kernel, bare.generated, ())[0] / n * 1e6)
    ratios = [a / b for a, b in zip(flag_t, none_t, strict=True)]
    print(f"{args.diagram}: {args.reps} pairs of {n} frames, logs bit for bit equal")
    print(f"  with the stop flag: best {min(flag_t):.4f} us/frame, median "
          f"{statistics.median(flag_t):.4f}")
    print(f"  without (before):   best {min(none_t):.4f} us/frame, median "
          f"{statistics.median(none_t):.4f}")
    print(f"  ratio flag / none: best-to-best {min(flag_t) / min(none_t):.3f}, median of pairs "
          f"{statistics.median(ratios):.3f}")


if __name__ == "__main__":
    main()
