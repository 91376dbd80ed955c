"""Running a scenario (blockc/scenario.py): one compiled system, one run per seed, the logs, the
composite picture of the runs and the summary table.

The runs share the compiled kernel and run in threads (the kernel releases the GIL), as many at
a time as the machine has cores. Each run's log is written as `<name>_seed<N>.npz`.
"""

from __future__ import annotations

import math
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import BlockcError
from ..results.result import Result
from . import hardware as experiment_hw
from .load import Scenario

__all__ = ["Experiment", "run"]

FT_LBF = 1.3558179483314004  # N m per ft lbf


@dataclass
class Experiment:
    scenario: Scenario
    results: dict[int, Result]  # by seed
    rows: list[dict[str, str]]  # the summary table
    files: list[Path]
    wall: float  # seconds for all the runs (compile excluded)
    compile_time: float
    stopped: str | None = None  # the signal that stopped a hardware run (the rest not run)


def _progress(done: int, total: int, started: float, stream) -> None:
    width = 30
    fill = int(width * done / total)
    rate = (time.perf_counter() - started) / max(done, 1)
    eta = rate * (total - done)
    stream.write(f"\r  [{'#' * fill}{'.' * (width - fill)}] {done}/{total} runs, "
                 f"{time.perf_counter() - started:5.1f} s, about {eta:4.1f} s to go")
    if done == total:
        stream.write("\n")
    stream.flush()


def run(scn: Scenario, *, duration: float | None = None, runs: int | None = None,
        progress: bool = True, workers: int | None = None) -> Experiment:
    """Compile the scenario's system and run it once per seed; write the logs, the picture and
    the summary into the scenario's output directory."""
    from ..program import Program, compile_system

    t0 = time.perf_counter()
    hardware = scn.backend != "sim"
    if hardware:  # the controller here, the plant in the rig emulator
        program = Program(scn.controller, log=experiment_hw.split(scn.log, "ctl"),
                          hardware=True)
        program.check_params({k[4:]: v for k, v in scn.params.items() if k.startswith("ctl.")})
    else:
        # the parameters are given to each run, not to the compile: the compiled system (and
        # its cache entry) is the same for every scenario of this plant, controller and log
        program = compile_system(scn.plant, scn.controller, log=scn.log,
                                 disconnected=tuple(scn.disconnect))
        program.check_params(scn.params)  # a wrong name fails once, before any run
    compile_time = time.perf_counter() - t0
    seeds = scn.seeds[:runs] if runs else scn.seeds
    T = duration if duration is not None else scn.duration

    def one(seed: int) -> Result:
        extra = {scn.seed_param: float(seed)} if scn.seed_param else {}
        if hardware:
            return experiment_hw.run_seed(scn, program, T, {**scn.params, **extra},
                                          notify=_say if show else None)
        return program.run(T, frame=scn.frame, params={**scn.params, **extra},
                           decimate=scn.decimate)

    stream = sys.stderr
    show = progress and stream is not None

    def _say(text: str) -> None:
        stream.write(f"  {text}\n")
        stream.flush()

    started = time.perf_counter()
    results: dict[int, Result] = {}
    stopped = None
    if hardware:
        # one rig at a time, from this thread: a hardware run has the machine to itself, and
        # Ctrl-C stops it at a frame boundary (blockc/realtime.py), the runs so far kept
        for i, seed in enumerate(seeds, start=1):
            if show:
                _say(f"run {i} of {len(seeds)} (seed {seed}) on the {scn.backend} backend")
            results[seed] = one(seed)
            stopped = results[seed].report.get("stopped")
            if stopped:
                break
    else:
        n_workers = workers or min(len(seeds), os.cpu_count() or 1)
        with ThreadPoolExecutor(max_workers=n_workers) as pool:
            futures = {seed: pool.submit(one, seed) for seed in seeds}
            for i, seed in enumerate(seeds, start=1):
                results[seed] = futures[seed].result()
                if show:
                    _progress(i, len(seeds), started, stream)
    wall = time.perf_counter() - started

    try:
        scn.out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BlockcError(f"cannot create the output directory {scn.out_dir}: "
                          f"{exc.strerror}") from None
    files = []
    for seed, r in results.items():
        path = scn.out_dir / f"{scn.name}_seed{seed}.npz"
        r.save(path)
        files.append(path)
    rows = summarize(scn, results)
    files += _write_summary(scn, rows)
    if scn.plot:
        files.append(composite(scn, results))
    return Experiment(scn, results, rows, files, wall, compile_time, stopped)


def _window(r: Result, span: list[float]) -> np.ndarray:
    return (r.t >= span[0]) & (r.t <= span[1])


def _fmt(x: float, digits: int = 2) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def summarize(scn: Scenario, results: dict[int, Result]) -> list[dict[str, str]]:
    """One row per run: rise time and lag of the ramp, overshoot, the steady error in the holds,
    each cylinder's burn-duration error, and the ranges of the listed signals."""
    s = scn.summary
    if not s:
        return []
    rows = []
    for seed, r in results.items():
        row = {"seed": str(seed)}
        demand, response = r[s["demand"]], r[s["response"]]
        if "rise" in s:
            a, b = s["rise"]
            lo, hi = np.interp(a, r.t, demand), np.interp(b, r.t, demand)
            after = r.t >= a
            t10 = _first(r.t, after & (response >= lo + 0.1 * (hi - lo)))
            t90 = _first(r.t, after & (response >= lo + 0.9 * (hi - lo)))
            d90 = _first(r.t, after & (demand >= lo + 0.9 * (hi - lo)))
            row["rise 10-90% (s)"] = _fmt(t90 - t10)
            row["lag at 90% (s)"] = _fmt(t90 - d90)
            hold = (r.t >= t90) & (r.t <= t90 + 5.0) if math.isfinite(t90) else after
            over = max(0.0, float(np.max(response[hold]) - hi)) if hold.any() else math.nan
            row["overshoot (%)"] = _fmt(100 * over / abs(hi - lo) if hi != lo else math.nan, 1)
        if "holds" in s:
            steady = np.zeros(len(r), dtype=bool)
            for span in s["holds"]:
                steady |= _window(r, span)
            err = response[steady] - demand[steady]
            some = bool(steady.any())  # (a run shorter than the holds: no figure, "-")
            row["torque error rms (N m)"] = _fmt(float(np.sqrt(np.mean(err**2))) if some
                                                 else math.nan)
            row["torque error mean (N m)"] = _fmt(float(np.mean(err)) if some else math.nan)
            for i, (m, sp) in enumerate(s.get("burn_error", [])):
                rel = np.abs(r[m][steady] - r[sp][steady]) / np.abs(r[sp][steady])
                row[f"burn error {i + 1} (%)"] = _fmt(100 * float(np.mean(rel)) if some
                                                      else math.nan, 1)
        for name, unit in (s.get("ranges") or {}).items():
            x = r[name][r.t > 1.0]
            if unit == "deg":
                x = np.degrees(x)
            elif unit == "afr":  # an equivalence ratio shown as the air/fuel ratio
                x = 14.6 / x[x > 0]
            row[f"{name} ({unit})"] = (f"{_fmt(float(np.min(x)), 1)}..{_fmt(float(np.max(x)), 1)}"
                                       if len(x) else "-")
        rows.append(row)
    return rows


def _first(t: np.ndarray, mask: np.ndarray) -> float:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if len(idx) else math.nan


def table(rows: list[dict[str, str]]) -> str:
    """The rows as a Markdown table."""
    if not rows:
        return ""
    cols = list(rows[0])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(row.get(c, "") for c in cols) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _write_summary(scn: Scenario, rows: list[dict[str, str]]) -> list[Path]:
    if not rows:
        return []
    md = scn.out_dir / f"{scn.name}_summary.md"
    md.write_text(f"# {scn.name}: {len(rows)} runs\n\n" + table(rows), encoding="utf-8")
    csv_path = scn.out_dir / f"{scn.name}_summary.csv"
    cols = list(rows[0])
    csv_path.write_text("\n".join([",".join(cols)] + [",".join(row[c] for c in cols)
                                                     for row in rows]) + "\n", encoding="utf-8")
    return [md, csv_path]


def composite(scn: Scenario, results: dict[int, Result]) -> Path:
    """Every run's plot signal against time, and the reference once over them (Figure 14)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sig = scn.plot_signal or scn.log[0]
    fig, ax = plt.subplots(figsize=(9, 5), dpi=100)
    for seed, r in results.items():
        ax.plot(r.t, r[sig], linewidth=0.7, alpha=0.8, label=f"seed {seed}")
    first = next(iter(results.values()))
    if scn.plot_reference:
        ax.plot(first.t, first[scn.plot_reference], "k--", linewidth=1.5,
                label=scn.plot_reference)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{sig} (SI units)")
    if "torque" in sig:  # the paper's figure is in ft-lbf
        sec = ax.secondary_yaxis("right", functions=(lambda v: v / FT_LBF, lambda v: v * FT_LBF))
        sec.set_ylabel("ft-lbf")
    ax.set_title(f"{scn.name}: {sig}, {len(results)} runs")
    ax.grid(True, linewidth=0.3)
    if len(results) <= 12:
        ax.legend(loc="upper left", fontsize="x-small", ncol=2)
    path = scn.out_dir / scn.plot
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path
