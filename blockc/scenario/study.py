"""A parameter study: a scenario's cases (its `sweep:`), each run once per seed, and one row of
the study's table for each run (docs/studies.md).

The system is compiled once (a structural parameter in a sweep compiles a program per
distinct value, each from the cache after its first); every case's values are checked
before any run, a refused one located at its key in the sweep. The runs go in threads (one
per core by default). A row holds the run's number, case and seed, the swept parameters in
their display units, the metrics (metrics.py) and the summary's measurements, the run's
status (ok; failed, with the run's message: a non-finite state, an FMU's error; stopped by
Ctrl-C, kept if it finished enough to be measured, as a scenario's log is) and its wall time.
A failed run does not stop the study. The table goes to `NAME_study.csv` and `NAME_study.npz`
(a column per key; numbers as float64, NaN where there is none), the logs beside it unless
`outputs.logs: false`, and the manifest lists them.
"""

from __future__ import annotations

import csv
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BlockcError
from .executors import run_all
from .load import Scenario, blame_param
from .metrics import check_metrics
from .outputs import prepare_out_dir, write_manifest
from .run import progress_line
from .study_run import RunOptions, RunSpec, StudyRunner
from .system import SystemOptions
from .windows import bounds_of, check_bounds

__all__ = ["RunSpec", "Study", "run_study", "runs_of"]


@dataclass
class Study:
    scn: Scenario
    rows: list[dict[str, Any]]
    files: list[Path] = field(default_factory=list)
    wall: float = 0.0
    compile_time: float = 0.0
    stopped: str | None = None
    columns: list[str] = field(default_factory=list)


def runs_of(scn: Scenario, runs: int | None = None) -> list[RunSpec]:
    """Every case once per seed (cases first), at most `runs` of them."""
    cases = scn.sweep.cases if scn.sweep is not None else [{}]
    specs = [RunSpec(0, c, seed, case) for c, case in enumerate(cases) for seed in scn.seeds]
    specs = [RunSpec(i, s.case, s.seed, s.values) for i, s in enumerate(specs)]
    return specs[:runs] if runs else specs


def run_study(scn: Scenario, *, duration: float | None = None, runs: int | None = None,
              progress: bool = True, workers: int | None = None, compiling=None,
              check_finite: str = "states", fast_math: bool = False,
              method: str | None = None, executor: str = "threads") -> Study:
    """Compile the system, check every case, run them all on `executor` (threads, processes,
    or a Dask cluster: `dask:local:N`, `dask:tcp://HOST:PORT`; executors.py), write the
    table, the logs (unless the scenario says not) and the manifest."""
    stream = sys.stderr if progress else None
    t0 = time.perf_counter()
    options = RunOptions(duration if duration is not None else scn.duration,
                         SystemOptions(check_finite, fast_math, method))
    runner = StudyRunner(scn, options, compiling)
    program = runner.program
    compile_time = time.perf_counter() - t0
    check_bounds(bounds_of(scn.summary), runner.defaults)
    check_metrics(scn.metrics, list(program.log_labels), runner.defaults)
    specs = runs_of(scn, runs)
    # (a refused value, before any run, where the sweep writes it: each case once, not once
    # a seed)
    for values in {spec.case: spec.values for spec in specs}.values():
        try:
            program.check_params({**scn.params, **values})
        except BlockcError as exc:
            raise blame_param(scn, exc, lambda k, v: program.check_params({k: v}),
                              given=values, where="sweep") from None
    prepare_out_dir(scn)
    started = time.perf_counter()
    done, stopped = run_all(executor, runner, specs, workers,
                            lambda i: progress_line(i, len(specs), started, stream)
                            if stream is not None else None)
    wall = time.perf_counter() - started
    table = [row for row in sorted(done, key=lambda r: r["run"])]
    files = [scn.out_dir / row.pop("log") for row in table if row.get("log")]
    columns = _columns(table)
    files += write_table(scn, table, columns)
    files += pictures(scn, table, files)
    files.append(write_manifest(scn, seeds=list(scn.seeds), results={}, files=files,
                                content_hash=program.content_hash, stopped=stopped,
                                duration=options.duration, method=program.method,
                                study={"runs": len(specs), "rows": len(table),
                                       "executor": executor,
                                       "failed": sum(r["status"] == "failed" for r in table)}))
    return Study(scn, table, files, wall, compile_time, stopped, columns)


def pictures(scn: Scenario, table: list[dict[str, Any]], files: list[Path]) -> list[Path]:
    """With `outputs: plot:`, the metric (`plot_metric`, else the first) against the first
    swept parameter, a line per value of the second; with `plot_signal` and the logs, that
    signal over the cases (each case's first seed), into `NAME_cases.png`."""
    from ..results.plot import read_shown
    from ..results.study_plot import composite_of_cases, metric_picture, read_table

    made: list[Path] = []
    swept = scn.sweep.names if scn.sweep is not None else []
    if scn.plot and swept and (scn.metrics or scn.plot_metric) and table:
        metric = scn.plot_metric or scn.metrics[0].name
        made.append(metric_picture(read_table(scn.out_dir / f"{scn.name}_study.npz"), metric,
                                   swept[0], swept[1] if len(swept) > 1 else None,
                                   scn.out_dir / scn.plot, f"{scn.name}: {metric}"))
    if scn.plot_signal and scn.write_logs:
        first: dict[int, dict[str, Any]] = {}
        for row in table:
            if row["status"] == "ok" and row["case"] not in first:
                first[row["case"]] = row
        by_name = {p.name: p for p in files}
        logs, unit = [], ""
        for case, row in sorted(first.items()):
            name = f"{scn.name}_case{case}_seed{row['seed']}.{scn.log_format}"
            if name in by_name:
                label = ", ".join(f"{k} = {row[k]:g}" for k in row
                                  if any(k.split(" (")[0] == n for n in swept)
                                  and isinstance(row[k], float) and math.isfinite(row[k]))
                columns, units = read_shown(by_name[name])
                unit = units.get(scn.plot_signal, "")
                logs.append((label or f"case {case}", columns))
        if logs:
            made.append(composite_of_cases(logs, scn.plot_signal, unit,
                                           scn.out_dir / f"{scn.name}_cases.png",
                                           f"{scn.name}: {scn.plot_signal} over the cases"))
    return made


def _columns(rows: list[dict[str, Any]]) -> list[str]:
    """Every key of the rows, in the order they first appear; status, message and wall time
    last."""
    seen: dict[str, None] = {}
    for row in rows:
        seen.update(dict.fromkeys(row))
    last = ["status", "message", "wall_s"]
    return [c for c in seen if c not in last] + [c for c in last if c in seen]


def write_table(scn: Scenario, rows: list[dict[str, Any]], columns: list[str]) -> list[Path]:
    """The study's table as CSV (a row per run) and NPZ (a column per key)."""
    csv_path = scn.out_dir / f"{scn.name}_study.csv"
    npz_path = scn.out_dir / f"{scn.name}_study.npz"
    try:
        with csv_path.open("w", newline="", encoding="utf-8") as f:
            out = csv.writer(f)
            out.writerow(columns)
            for row in rows:
                out.writerow(["" if row.get(c) is None else _cell(row.get(c, "")) for c in columns])
        arrays = {}
        for c in columns:
            values = [row.get(c) for row in rows]
            if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
                arrays[c] = np.array(values, dtype=np.int64)  # (run, case, seed)
            elif all(v is None or _numeric(v) for v in values):
                arrays[c] = np.array([math.nan if v is None else _number(v) for v in values])
            else:
                arrays[c] = np.array(["" if v is None else str(v) for v in values])
        np.savez(npz_path, **arrays)
    except OSError as exc:
        raise BlockcError(f"cannot write the study's table in {scn.out_dir}: "
                          f"{exc.strerror}") from None
    return [csv_path, npz_path]


def _numeric(v: Any) -> bool:
    if isinstance(v, int | float) and not isinstance(v, bool):
        return True
    try:
        float(v)
        return True
    except (TypeError, ValueError):
        return v == "-"  # (the summary's: not measured)


def _number(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan  # (the summary's '-': not measured)


def _cell(v: Any) -> str:
    return repr(v) if isinstance(v, float) else str(v)
