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
import os
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..backends.stopping import run_stoppable
from ..errors import BlockcError
from ..units import quantity
from .load import Scenario, blame_param
from .metrics import check_metrics, column, measure
from .outputs import remove_earlier, was_stopped, write_manifest
from .run import SimRuns, progress_line
from .summary import summarize
from .windows import bounds_of, check_bounds, resolved

__all__ = ["RunSpec", "Study", "run_study", "runs_of"]


@dataclass(frozen=True)
class RunSpec:
    index: int  # the run's number in the study, from 0
    case: int
    seed: int
    values: dict[str, Any]  # the case's parameter values, as the sweep gives them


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


def _display(name: str, value: Any, unit: str) -> float:
    """A parameter's value in its display unit (a number: as it is)."""
    si = float(quantity(name, value).value)
    return si / float(quantity(name, f"1 {unit}").value) if unit and isinstance(value, str) \
        else si


def run_study(scn: Scenario, *, duration: float | None = None, runs: int | None = None,
              progress: bool = True, workers: int | None = None, compiling=None,
              check_finite: str = "states", fast_math: bool = False,
              method: str | None = None) -> Study:
    stream = sys.stderr if progress else None
    t0 = time.perf_counter()
    sim = SimRuns(scn, compiling, check_finite, fast_math, method)
    program = sim.program
    compile_time = time.perf_counter() - t0
    defaults = sim.param_values()
    check_bounds(bounds_of(scn.summary), defaults)
    check_metrics(scn.metrics, list(program.log_labels), defaults)
    specs = runs_of(scn, runs)
    for spec in specs:  # (a refused value, before any run, where the sweep writes it)
        try:
            program.check_params({**scn.params, **spec.values})
        except BlockcError as exc:
            raise blame_param(scn, exc, lambda k, v: program.check_params({k: v}),
                              given=spec.values, where="sweep") from None
    T = duration if duration is not None else scn.duration
    units = program.param_units
    swept = scn.sweep.names if scn.sweep is not None else []
    rows: dict[int, dict[str, Any]] = {}
    logs: dict[int, Path] = {}
    try:
        scn.out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BlockcError(f"cannot create the output directory {scn.out_dir}: "
                          f"{exc.strerror}") from None
    remove_earlier(scn)
    structural = [n for n in swept if n in program.ir.structural]
    variants: dict[tuple, Any] = {}  # (a program per distinct value of the structural ones)
    made = threading.Lock()

    def variant(spec: RunSpec):
        key = tuple((n, str(spec.values[n])) for n in structural if n in spec.values and
                    quantity(n, spec.values[n]).value != program.ir.param_values.get(n))
        with made:  # (made once, by the first run that needs it; the others wait for it)
            if key not in variants:
                variants[key] = program.with_params(**dict(
                    (n, spec.values[n]) for n, _ in key)) if key else program
            return variants[key]

    def one(spec: RunSpec) -> None:
        if sim.backend.stopping:
            return
        given = {**scn.params, **spec.values}
        if scn.seed_param:
            given[scn.seed_param] = float(spec.seed)
        row: dict[str, Any] = {"run": spec.index, "case": spec.case, "seed": spec.seed}
        for name in swept:
            row[f"{name} ({units[name]})" if units.get(name) else name] = \
                _display(name, spec.values[name], units.get(name, "")) \
                if name in spec.values else math.nan
        started = time.perf_counter()
        try:
            r = None if sim.backend.stopping else variant(spec).run(
                T, frame=scn.frame, params=given, decimate=scn.decimate, backend=sim.backend)
        except BlockcError as exc:  # (a SimulationError: a non-finite state, an FMU's error)
            row.update(status="failed", message=str(exc).splitlines()[0])
            r = None
        else:
            if r is None:
                return
            row["status"] = "stopped" if was_stopped(r) else "ok"
            row["message"] = ""
            for m in scn.metrics:
                row[column(m, r)] = measure(m, r, defaults, given)
            if scn.summary:
                [measured] = summarize(scn, {spec.seed: r}, resolved(scn.summary, defaults,
                                                                     given))
                row.update({k: v for k, v in measured.items() if k != "seed"})
            if scn.write_logs:  # (written as each run ends: a study keeps no run's log)
                path = scn.out_dir / f"{scn.name}_case{spec.case}_seed{spec.seed}." \
                                     f"{scn.log_format}"
                r.save(path)
                logs[spec.index] = path
        row["wall_s"] = time.perf_counter() - started
        rows[spec.index] = row

    started = time.perf_counter()
    n_workers = workers or min(len(specs), os.cpu_count() or 1)

    def all_runs() -> None:
        with ThreadPoolExecutor(max_workers=n_workers) as pool:
            futures = [pool.submit(one, spec) for spec in specs]
            for i, future in enumerate(futures, start=1):
                future.result()
                if stream is not None and not sim.backend.stopping:
                    progress_line(i, len(specs), started, stream)

    stopped_by = run_stoppable(all_runs, sim.stop)
    stopped_by.get()
    wall = time.perf_counter() - started
    files = [logs[i] for i in sorted(logs)]
    table = [rows[i] for i in sorted(rows)]
    columns = _columns(table)
    files += write_table(scn, table, columns)
    files.append(write_manifest(scn, seeds=list(scn.seeds), results={}, files=files,
                                content_hash=program.content_hash,
                                stopped=stopped_by.signal, duration=T, method=program.method,
                                study={"runs": len(specs), "rows": len(table),
                                       "failed": sum(r["status"] == "failed" for r in table)}))
    return Study(scn, table, files, wall, compile_time, stopped_by.signal, columns)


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
