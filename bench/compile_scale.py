"""Generated-code size and compile time against diagram size.

Synthetic diagrams of N blocks (N = 100, 1000, 5000 by default): chains of cells, each cell a
saturated proportional loop around a first-order lag with a table and a discrete integrator
(5 blocks: EXPR, LIMIT, INT, TAB1, DINT), integrated with rk4 so that the continuous path is
re-emitted per stage, as in a real model. For each N, in fresh processes: the cold compile (empty
cache directory, runtime helpers already cached) and the warm start (second process, same cache),
both as whole-process wall time; the generated code's size in lines; and the run's time per
frame (best of three 0.2 s runs, in a third, warm process). A diagram of 500 blocks or more is
cut into segments compiled in parallel (passes/partition.py); `--uncut` measures each size
also as one kernel (`Program(..., parts=False)`), case after case, as the baseline.

Then the same for a replicated subsystem (`--replicas`, N = 1, 4, 16 by default): a subsystem of
five such cells (25 blocks) instantiated N times by a for loop, whose instances are emitted as
one loop: the generated code and its compile time should not grow with N.

    python bench/compile_scale.py [--sizes 100,1000,5000] [--replicas 1,4,16] [--reps 1]
                                  [--uncut]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = """
import sys, time
t0 = time.perf_counter()
from pathlib import Path
from blockc.program import Program
p = Program(Path(sys.argv[1]), parts=sys.argv[2] == "cut")
if sys.argv[3] == "speed":
    r = min((p.run(0.2) for _ in range(3)), key=lambda r: r.wall_time)
    print(r.wall_time / r.frames * 1e6)
else:
    p.run(0.001)
    pieces = len(getattr(p.generated, "parts", [])) or 1
    print(len(p.source.splitlines()), pieces, p.compile_time)
"""


def diagram(n_blocks: int) -> str:
    """A diagram of about n_blocks blocks (5 per cell)."""
    cells = max(1, n_blocks // 5)
    lines = [f"diagram scale{n_blocks}", "  frame 100 us", "  method rk4",
             "  param kp = 2.0, tau = 0.05, ki = 0.1", "  r = STEP(at = 1 ms, to = 1.0)"]
    prev = "r"
    for i in range(cells):
        lines += [
            f"  e{i} = {prev} - x{i}",
            f"  u{i} = LIMIT(kp * e{i}, -1, 1)",
            f"  x{i} = INT((u{i} - x{i}) / tau)",
            f"  y{i} = TAB1(x{i}, x = [-1, 0, 0.5, 1], y = [-1, 0, 0.7, 1])",
            f"  z{i} = DINT(ki * y{i})",
        ]
        prev = f"y{i}"
    lines += [f"  log x0, x{cells - 1}, z{cells - 1}", "end", ""]
    return "\n".join(lines)


def replicated(n: int) -> str:
    """A subsystem of 5 cells (25 blocks) instantiated n times in a for loop."""
    lines = ["subsystem cells", "  input r", "  output y", "  param kp = 2.0, tau = 0.05",
             "  param ki = 0.1"]
    prev = "r"
    for i in range(5):
        lines += [
            f"  e{i} = {prev} - x{i}",
            f"  u{i} = LIMIT(kp * e{i}, -1, 1)",
            f"  x{i} = INT((u{i} - x{i}) / tau)",
            f"  y{i} = TAB1(x{i}, x = [-1, 0, 0.5, 1], y = [-1, 0, 0.7, 1])",
            f"  z{i} = DINT(ki * y{i})",
        ]
        prev = f"y{i}"
    lines += ["  y = y4 + z4", "end", "", f"diagram rep{n}", "  frame 100 us", "  method rk4",
              "  r = STEP(at = 1 ms, to = 1.0)", f"  for k in 1..{n}",
              "    c[k] = cells(r = r * k, kp = 2.0 + k / 10)", "  end", "  total = sum(c[*])",
              "  log total", "end", ""]
    return "\n".join(lines)


def one_process(path: Path, cache: Path, kind: str, what: str = "compile"
                ) -> tuple[float, list[str]]:
    """A process that compiles (or loads) `path` as `kind` ("cut" or "uncut"): its wall time
    and what it printed."""
    env = {**os.environ, "BLOCKC_CACHE_DIR": str(cache)}
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", CHILD, str(path), kind, what], env=env,
                         capture_output=True, text=True, timeout=3600)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(out.stderr)
    return wall, out.stdout.split()


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="100,1000,5000")
    ap.add_argument("--replicas", default="1,4,16")
    ap.add_argument("--reps", type=int, default=1)
    ap.add_argument("--uncut", action="store_true",
                    help="each diagram also as one kernel, the baseline (case after case)")
    args = ap.parse_args(argv)
    sizes = [int(s) for s in args.sizes.split(",")] if args.sizes else []
    replicas = [int(s) for s in args.replicas.split(",")] if args.replicas else []
    with open("/proc/loadavg") as f:
        load = f.read().strip()
    print(f"compile scale, rk4, 5 blocks per cell; python {sys.version.split()[0]}, "
          f"nproc {os.cpu_count()}, loadavg {load}")
    print(f"{'blocks':>7} {'kernel':>12} {'lines':>7} {'cold s':>8} {'warm s':>8} "
          f"{'cold compile_time':>18} {'us/frame':>9}")
    with tempfile.TemporaryDirectory(prefix="blockc-scale-") as tmp:
        cases = [(f"{n}", f"scale{n}", diagram(n)) for n in sizes]
        cases += [(f"25 x {n}", f"rep{n}", replicated(n)) for n in replicas]
        for label, name, text in cases:
            if label.startswith("25 x ") and label.endswith(f" {replicas[0]}"):
                print("replicated subsystem (25 blocks) in a for loop of N instances:")
            path = Path(tmp) / f"{name}.blk"
            path.write_text(text)
            kinds = ["cut", "uncut"] if args.uncut and not label.startswith("25 x ") else ["cut"]
            rows: dict[str, dict[str, list]] = {k: {"cold": [], "warm": [], "ctime": [],
                                                     "speed": []} for k in kinds}
            shape: dict[str, tuple[str, str]] = {}
            for rep in range(args.reps):
                for kind in kinds:  # (the cut and the uncut kernel one after the other)
                    cache = Path(tmp) / f"cache_{name}_{kind}_{rep}"
                    cold, (lines, pieces, ctime) = one_process(path, cache, kind)
                    warm, _ = one_process(path, cache, kind)
                    _, (speed,) = one_process(path, cache, kind, "speed")
                    shape[kind] = (lines, pieces)
                    for key, value in (("cold", cold), ("warm", warm), ("ctime", float(ctime)),
                                       ("speed", float(speed))):
                        rows[kind][key].append(value)
            for kind in kinds:
                lines, pieces = shape[kind]
                shown = "one function" if pieces == "1" else f"{pieces} segments"
                m = {key: statistics.median(v) for key, v in rows[kind].items()}
                print(f"{label:>7} {shown:>12} {lines:>7} {m['cold']:>8.2f} {m['warm']:>8.2f} "
                      f"{m['ctime']:>18.2f} {m['speed']:>9.3f}", flush=True)


if __name__ == "__main__":
    main()
