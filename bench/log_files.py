"""Write time and file size of the torque ramp's log as NPZ, CSV and MDF4 (compressed and not),
and the run's wall time with its MDF4 log written as it goes against the run in memory.

One run of the paper's system (the scenario's parameters and log list, decimation 10: 1 ms rows,
or `--decimate`) for `--duration` simulated seconds; then its log written in each format, the
formats interleaved over `--reps` rounds in this one process, each write timed alone. Printed:
the median write time, the file size, and both against the NPZ's. Then, interleaved over the
same rounds, two whole runs timed from the call to the file on disk: `run()` in memory then
`save()` as NPZ, and `run(out=...mf4)`, the MDF4 log written in stretches during the run
(Program.run's default stretch, 2 MiB of rows, or `--chunk-rows`), compressed at its close.

    python bench/log_files.py [--duration 60] [--reps 3] [--decimate 10] [--chunk-rows N]

(Issue 15 calls it bench/logging.py: under that name it shadowed the standard library's
`logging`, which numba imports, for every script of this directory run as `python bench/X.py`.)
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0, help="simulated seconds")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--decimate", type=int, default=None, help="the scenario's (10) if not given")
    ap.add_argument("--chunk-rows", type=int, default=None, help="rows a stretch of the run")
    args = ap.parse_args(argv)

    import blockc
    from blockc.results.mdf import write_mdf
    from blockc.scenario import load as scenario

    scn = scenario.load(ROOT / "scenarios" / "torque_ramp.yaml")
    program = blockc.compile_system(scn.plant, scn.controller, log=scn.log)
    params = {**scn.params, scn.seed_param: scn.seeds[0]}
    decimate = args.decimate or scn.decimate
    t0 = time.perf_counter()
    r = program.run(args.duration, params=params, decimate=decimate)
    run_s = time.perf_counter() - t0
    rows, cols = r.data.shape
    print(f"log: {rows} rows x {cols} columns ({r.data.nbytes / 1e6:.1f} MB in memory), "
          f"the run {run_s:.2f} s; {args.reps} rounds")

    def mdf(path: Path, compress: bool) -> None:
        write_mdf(path, r.t, {n: r[n] for n in r.names}, r.units, r.sources,
                  {"diagram": r.diagram}, compress=compress)

    writers = {
        "npz": (".npz", r.save),
        "csv": (".csv", r.save),
        "mf4 compressed": (".mf4", lambda p: mdf(p, True)),
        "mf4 uncompressed": (".mf4", lambda p: mdf(p, False)),
    }
    times, sizes = _interleaved(writers, args.reps)
    base_t, base_s = statistics.median(times["npz"]), sizes["npz"]
    print(f"{'format':18} {'write s':>8} {'vs npz':>7} {'MB':>8} {'vs npz':>7}")
    for name in writers:
        t, s = statistics.median(times[name]), sizes[name]
        print(f"{name:18} {t:8.3f} {t / base_t:7.2f} {s / 1e6:8.2f} {s / base_s:7.2f}")

    def in_memory(path: Path) -> None:
        program.run(args.duration, params=params, decimate=decimate).save(path)

    def as_it_goes(path: Path) -> None:
        program.run(args.duration, params=params, decimate=decimate, out=path,
                    chunk_rows=args.chunk_rows)

    runs = {"run, then save .npz": (".npz", in_memory),
            "run writing .mf4": (".mf4", as_it_goes)}
    walls, _ = _interleaved(runs, args.reps)
    ratios = [b / a for a, b in zip(*walls.values(), strict=True)]
    print(f"{'whole run':22} {'wall s (median)':>15}")
    for name, w in walls.items():
        print(f"{name:22} {statistics.median(w):15.3f}")
    print(f"ratio, .mf4 as it goes / in memory + .npz: median of {len(ratios)} pairs "
          f"{statistics.median(ratios):.3f} (each pair: {', '.join(f'{x:.3f}' for x in ratios)})")
    return 0


def _interleaved(jobs: dict[str, tuple[str, Callable[[Path], None]]], reps: int
                 ) -> tuple[dict[str, list[float]], dict[str, int]]:
    """Each job (a name: the suffix of its file, what writes it) timed alone, the jobs in turn
    over `reps` rounds: the times of each, and the size of each one's file."""
    times: dict[str, list[float]] = {name: [] for name in jobs}
    sizes: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(reps):
            for name, (suffix, job) in jobs.items():
                path = Path(tmp) / f"{name.replace(' ', '_').replace(',', '')}{rep}{suffix}"
                t0 = time.perf_counter()
                job(path)
                times[name].append(time.perf_counter() - t0)
                sizes[name] = path.stat().st_size
                path.unlink()
    return times, sizes


if __name__ == "__main__":
    sys.exit(main())
