"""Compile time of spring_pi.blk, measured as whole processes, cold and warm.

What is measured: the wall time of a fresh `python -c "import blockc;
blockc.compile_file(MODEL).run(0.001)"` process, timed from outside with time.perf_counter around
subprocess.run (interpreter start, imports, parse, elaboration, code generation, numba compile or
cache load, a 11-frame run, exit). The child also reports its own import time and
`program.compile_time` (compile_file's in-process figure), printed as a breakdown. Scenarios:

  cold          empty BLOCKC_CACHE_DIR and an empty NUMBA_CACHE_DIR: the generated kernel and
                blockc's runtime helpers (blockc/runtime/, cache=True) are all compiled
  cold diagram  empty BLOCKC_CACHE_DIR, numba's default cache layout (the generated module's
                cache goes to BLOCKC_CACHE_DIR/__pycache__, the helpers' cache stays beside
                blockc/runtime/ and is warm): what a user sees for a new or edited diagram
  warm          a second process on the same BLOCKC_CACHE_DIR: everything loaded from cache

and, side by side in the same rounds, the baselines `python -c pass`, `python -c "import numba"`,
`python -c "import blockc"` and "numba floor": a process that imports numba and calls one trivial
cache=True function loaded from its cache (numba's fixed cost of a first call, which every warm
start pays). The numba floor and the warm start are also measured with scipy hidden
(sys.modules["scipy"] = None): numba imports scipy.linalg at its first compile or cache load
when scipy is installed (a BLAS probe; scipy is only a test dependency of blockc). blockc skips
that probe (blockc/runtime/__init__.py), so its warm start can be below the numba floor.

Rounds run the scenarios one after another (A B C ... A B C ...), so machine noise is spread over
all of them; best and median over the rounds are printed. Goal: warm start under 1 s.

Run: python bench/compile_time.py [--reps N]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "examples" / "spring_pi.blk"

# The measured child: the command of the issue, with perf_counter reads and one line of JSON.
CHILD = (
    "import time; t0 = time.perf_counter(); import blockc; t1 = time.perf_counter(); "
    f"p = blockc.compile_file({str(MODEL)!r}); p.run(0.001); "
    "import json; print(json.dumps({'import': t1 - t0, 'compile_time': p.compile_time}))"
)

# numba imports scipy.linalg (to look for BLAS) the first time it compiles or loads anything, if
# scipy is installed; scipy is only a test dependency of blockc. Hiding it shows what that costs.
HIDE_SCIPY = "import sys; sys.modules['scipy'] = None; "

TINY = '''from numba import njit


@njit(cache=True)
def f(x):
    return x + 1.0
'''


@dataclass
class Scenario:
    """One kind of process: how to make its environment, and what it measured."""

    name: str
    code: str
    env: Callable[[], dict[str, str]]
    wall: list[float] = field(default_factory=list)
    imports: list[float] = field(default_factory=list)
    compile_times: list[float] = field(default_factory=list)


class Dirs:
    """Fresh temporary directories, all removed at the end."""

    def __init__(self) -> None:
        self.root = Path(tempfile.mkdtemp(prefix="blockc_compile_bench_"))
        self.count = 0

    def fresh(self, what: str) -> str:
        self.count += 1
        path = self.root / f"{what}_{self.count}"
        path.mkdir()
        return str(path)

    def remove(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)


def base_env() -> dict[str, str]:
    """This process's environment without any cache setting of its own."""
    env = dict(os.environ)
    env.pop("NUMBA_CACHE_DIR", None)
    env.pop("BLOCKC_CACHE_DIR", None)
    return env


def run_child(code: str, env: dict[str, str]) -> tuple[float, dict[str, float]]:
    """Run `python -c code`; return its wall time and the JSON it printed (if any)."""
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          cwd=ROOT)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"child failed ({proc.returncode}):\n{proc.stderr}")
    lines = proc.stdout.strip().splitlines()
    return wall, (json.loads(lines[-1]) if lines else {})


def loadavg() -> str:
    """The 1, 5 and 15 minute load averages from /proc/loadavg."""
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "n/a"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=7, help="rounds (default 7)")
    args = ap.parse_args(argv)

    dirs = Dirs()
    try:
        warm_blockc = dirs.fresh("blockc_warm")
        tiny_dir = dirs.fresh("tiny")
        Path(tiny_dir, "tiny_cached.py").write_text(TINY)
        tiny_code = f"import sys; sys.path.insert(0, {tiny_dir!r}); import tiny_cached; " \
                    "tiny_cached.f(1.0)"

        def with_(**extra: str) -> dict[str, str]:
            return {**base_env(), **extra}

        scenarios = [
            Scenario("python -c pass", "pass", base_env),
            Scenario("python -c 'import numba'", "import numba", base_env),
            Scenario("python -c 'import blockc'", "import blockc", base_env),
            Scenario("numba floor (1 cached njit call)", tiny_code, base_env),
            Scenario("blockc warm", CHILD, lambda: with_(BLOCKC_CACHE_DIR=warm_blockc)),
            Scenario("numba floor, scipy hidden", HIDE_SCIPY + tiny_code, base_env),
            Scenario("blockc warm, scipy hidden", HIDE_SCIPY + CHILD,
                     lambda: with_(BLOCKC_CACHE_DIR=warm_blockc)),
            Scenario("blockc cold diagram", CHILD,
                     lambda: with_(BLOCKC_CACHE_DIR=dirs.fresh("blockc"))),
            Scenario("blockc cold (+ empty numba cache)", CHILD,
                     lambda: with_(BLOCKC_CACHE_DIR=dirs.fresh("blockc"),
                                   NUMBA_CACHE_DIR=dirs.fresh("numba"))),
        ]
        # Prime the caches the warm scenarios read (also the helpers' cache beside runtime.py).
        run_child(CHILD, with_(BLOCKC_CACHE_DIR=warm_blockc))
        run_child(tiny_code, base_env())
        cached = sorted(p.name for p in Path(warm_blockc, "__pycache__").glob("*.nbi"))
        assert cached, f"no numba cache index in {warm_blockc}/__pycache__"

        for _ in range(args.reps):
            for sc in scenarios:
                wall, info = run_child(sc.code, sc.env())
                sc.wall.append(wall)
                if info:
                    sc.imports.append(info["import"])
                    sc.compile_times.append(info["compile_time"])
    finally:
        dirs.remove()

    print(f"compile time of {MODEL.relative_to(ROOT)}, whole processes, {args.reps} rounds; "
          f"python {sys.version.split()[0]}, nproc {os.cpu_count()}, loadavg {loadavg()}")
    print(f"PYTHONDONTWRITEBYTECODE={os.environ.get('PYTHONDONTWRITEBYTECODE', '')!r}; "
          f"warm cache index: {', '.join(cached)}")
    print()
    print(f"{'process':36s} {'best s':>8s} {'median s':>9s} {'import blockc':>14s} "
          f"{'compile_time':>13s}")
    for sc in scenarios:
        row = f"{sc.name:36s} {min(sc.wall):8.3f} {statistics.median(sc.wall):9.3f}"
        if sc.compile_times:
            row += (f" {statistics.median(sc.imports):14.3f}"
                    f" {statistics.median(sc.compile_times):13.3f}")
        print(row)
    print("(import blockc and compile_time: medians of the children's own perf_counter figures)")
    print()
    med = {sc.name: statistics.median(sc.wall) for sc in scenarios}
    warm = med["blockc warm"]
    print(f"warm start: {warm:.3f} s median; of which python + numba import "
          f"{med[scenarios[1].name]:.3f} s, numba floor {med[scenarios[3].name]:.3f} s "
          f"({med['numba floor, scipy hidden']:.3f} s with scipy hidden)")
    print(f"blockc above the numba floor with scipy hidden: "
          f"{med['blockc warm, scipy hidden'] - med['numba floor, scipy hidden']:.3f} s; "
          f"scipy's cost in a warm start (warm - warm with scipy hidden): "
          f"{warm - med['blockc warm, scipy hidden']:.3f} s")
    print(f"goal warm start < 1 s: {'MET' if warm < 1.0 else 'NOT MET'} (by the median)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
