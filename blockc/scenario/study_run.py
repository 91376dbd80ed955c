"""One run of a study, in whatever process runs it: the program of the study's system (and a
program per distinct value of a swept structural parameter), the run, its row of the table
(metrics.py, the summary's measurements) and its log.

`StudyRunner(scn, options)` compiles the system (from the cache after the first compile: a
worker process or a Dask worker builds one and reuses it for every run it is given: `remote`),
and `runner(spec)` is the row of one run, or None when a stop came before it started. A run
that fails (a non-finite state, an FMU's error) is a row with its status and message.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from typing import Any

from ..errors import BlockcError
from ..units import quantity, unit_factor
from .load import Scenario
from .metrics import column, measure
from .outputs import was_stopped
from .run import SimRuns
from .summary import summarize
from .system import DEFAULT, SystemOptions
from .windows import resolved

__all__ = ["RunOptions", "RunSpec", "StudyRunner", "remote"]


@dataclass(frozen=True)
class RunSpec:
    index: int  # the run's number in the study, from 0
    case: int
    seed: int
    values: dict[str, Any]  # the case's parameter values, as the sweep gives them


@dataclass(frozen=True)
class RunOptions:
    duration: float
    system: SystemOptions = DEFAULT  # how the study's system is compiled


def _display(name: str, value: Any, unit: str) -> float:
    """A parameter's value in its display unit (a number: as it is)."""
    si = float(quantity(name, value).value)
    return si / unit_factor(unit) if unit and isinstance(value, str) else si


class StudyRunner:
    def __init__(self, scn: Scenario, options: RunOptions, compiling=None):
        self.scn, self.options = scn, options
        self.sim = SimRuns(scn, compiling, options.system)
        self.program = self.sim.program
        self.defaults = self.sim.param_values()
        self.units = self.program.param_units
        self.swept = scn.sweep.names if scn.sweep is not None else []
        self._structural = [n for n in self.swept if n in self.program.ir.structural]
        self._variants: dict[tuple, Any] = {}
        self._made = threading.Lock()

    def stop(self) -> None:
        """The runs in progress end at their next frame boundary; no other starts."""
        self.sim.stop()

    @property
    def stopping(self) -> bool:
        return self.sim.backend.stopping

    def variant(self, spec: RunSpec):
        """The program for this case: the study's, or one for its structural values (made
        once, by the first run that needs it; the others wait for it)."""
        key = tuple((n, str(spec.values[n])) for n in self._structural if n in spec.values and
                    quantity(n, spec.values[n]).value != self.program.ir.param_values.get(n))
        with self._made:
            if key not in self._variants:
                self._variants[key] = self.program.with_params(**dict(
                    (n, spec.values[n]) for n, _ in key)) if key else self.program
            return self._variants[key]

    def __call__(self, spec: RunSpec) -> dict[str, Any] | None:
        scn = self.scn
        if self.stopping:
            return None
        given = {**scn.params, **spec.values}
        if scn.seed_param:
            given[scn.seed_param] = float(spec.seed)
        row: dict[str, Any] = {"run": spec.index, "case": spec.case, "seed": spec.seed}
        for name in self.swept:
            unit = self.units.get(name, "")
            row[f"{name} ({unit})" if unit else name] = \
                _display(name, spec.values[name], unit) if name in spec.values else math.nan
        started = time.perf_counter()
        try:
            r = self.variant(spec).run(self.options.duration, frame=scn.frame, params=given,
                                       decimate=scn.decimate, backend=self.sim.backend,
                                       initial_state=scn.initial_state)
        except BlockcError as exc:  # (a SimulationError: a non-finite state, an FMU's error)
            row.update(status="failed", message=str(exc).splitlines()[0])
        else:
            row["status"] = "stopped" if was_stopped(r) else "ok"
            row["message"] = ""
            for m in scn.metrics:
                row[column(m, r)] = measure(m, r, self.defaults, given)
            if scn.summary:
                [measured] = summarize(scn, {spec.seed: r}, resolved(scn.summary, self.defaults,
                                                                     given))
                row.update({k: v for k, v in measured.items() if k != "seed"})
            if scn.write_logs:  # (written as each run ends: a study keeps no run's log)
                name = f"{scn.name}_case{spec.case}_seed{spec.seed}.{scn.log_format}"
                r.save(scn.out_dir / name)
                row["log"] = name
        row["wall_s"] = time.perf_counter() - started
        return row


_RUNNERS: dict[tuple, StudyRunner] = {}  # (a worker process's: one per study it runs)
_RUNNERS_LOCK = threading.Lock()


def remote(scn: Scenario, options: RunOptions, spec: RunSpec | None) -> dict[str, Any] | None:
    """One run in a worker process (a process pool's, a Dask worker's): the runner of this
    study, made by the worker's first run of it and kept, then the run (none: only the
    runner, a worker's start)."""
    key = (str(scn.path), scn.name, repr(sorted(scn.params.items())), options)
    with _RUNNERS_LOCK:
        if key not in _RUNNERS:
            _RUNNERS[key] = StudyRunner(scn, options)
        runner = _RUNNERS[key]
    return runner(spec) if spec is not None else None
