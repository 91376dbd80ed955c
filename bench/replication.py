"""A for loop compiled as one loop against the same instances unrolled: compile time, size, speed.

models/examples/four_cylinders.blk with its loop bound set to N (4 and 16 by default), compiled
both ways in fresh cache directories (cold: the runtime helpers already cached), then run
interleaved, the two programs alternating, so that the ratio is measured under the same load.

    python bench/replication.py [--n 4,16] [--reps 15]
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "examples" / "four_cylinders.blk"


def compile_cold(text: str, loops: bool, cache: Path):
    os.environ["BLOCKC_CACHE_DIR"] = str(cache)
    import blockc

    t0 = time.perf_counter()
    prog = blockc.compile_string(text, "four_cylinders.blk", loops=loops)
    return prog, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", default="4,16")  # (3 warms the helpers up)
    ap.add_argument("--reps", type=int, default=15)
    args = ap.parse_args(argv)
    with open("/proc/loadavg") as f:
        load = f.read().strip()
    print(f"four_cylinders.blk, for j in 0..N-1; python {sys.version.split()[0]}, "
          f"nproc {os.cpu_count()}, loadavg {load}")
    base = MODEL.read_text()
    with tempfile.TemporaryDirectory(prefix="blockc-rep-") as tmp:
        warm = Path(tmp) / "warmup"  # compile the runtime helpers once, outside the timings
        three = base.replace("for j in 0..3", "for j in 0..2")  # not one of the measured Ns
        compile_cold(three, True, warm)
        compile_cold(three, False, warm)
        print(f"{'N':>3} {'form':>9} {'lines':>6} {'compile s':>10} {'us/frame':>9}")
        for n in [int(x) for x in args.n.split(",")]:
            text = re.sub(r"for j in 0\.\.3", f"for j in 0..{n - 1}", base)
            text = text.replace("j * 180 deg", f"j * {720.0 / n!r} deg")
            progs = {}
            for loops in (True, False):
                cache = Path(tmp) / f"c{n}{loops}"
                os.system(f"cp -r {warm} {cache}")
                progs[loops] = compile_cold(text, loops, cache)
            times: dict[bool, list[float]] = {True: [], False: []}
            for _ in range(args.reps):
                for loops, (prog, _) in progs.items():
                    r = prog.run(1.0, decimate=100)
                    times[loops].append(r.us_per_frame)
            for loops, (prog, ct) in progs.items():
                form = "loop" if loops else "unrolled"
                print(f"{n:>3} {form:>9} {len(prog.source.splitlines()):>6} {ct:>10.2f} "
                      f"{statistics.median(times[loops]):>9.3f}")
            ratio = statistics.median(a / b for a, b in zip(times[True], times[False],
                                                             strict=True))
            print(f"    loop / unrolled us per frame (median of pairs): {ratio:.3f}")


if __name__ == "__main__":
    main()
