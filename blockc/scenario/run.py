"""Running a scenario (scenario/load.py): one compiled program, one run per seed, the logs, the
composite picture of the runs and the summary table.

How the runs go is the backend's: on the sim backend they share one compiled system and run in
threads (the kernel releases the GIL), as many at a time as the machine has cores; on the
hardware backend (scenario/hardware.py) one at a time, each with its rig. Each run's log is
written as `<name>_seed<N>.npz`.
"""

from __future__ import annotations

import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from ..errors import BlockcError
from ..results import Result
from .load import Scenario
from .summary import composite, summarize, table, write_summary

__all__ = ["Experiment", "Runs", "SimRuns", "run", "table"]


@dataclass
class Experiment:
    scenario: Scenario
    results: dict[int, Result]  # by seed
    rows: list[dict[str, str]]  # the summary table
    files: list[Path]
    wall: float  # seconds for all the runs (compile excluded)
    compile_time: float
    stopped: str | None = None  # the signal that stopped a hardware run (the rest not run)


class Runs(Protocol):
    """How a scenario's runs go on one backend."""

    parallel: bool  # the runs may go at the same time, in threads

    def run(self, duration: float, params: dict[str, object]) -> Result:
        """One run with the scenario's parameters and the seed's (`params`)."""
        ...

    def stopped(self, result: Result) -> str | None:
        """The signal that stopped a run before its end (then no further run is made)."""
        ...


class SimRuns:
    """The sim backend: plant and controller in one compiled system, runs in threads."""

    parallel = True

    def __init__(self, scn: Scenario) -> None:
        from ..program import compile_system

        self.scn = scn
        # the parameters are given to each run, not to the compile: the compiled system (and
        # its cache entry) is the same for every scenario of this plant, controller and log
        self.program = compile_system(scn.plant, scn.controller, log=scn.log,
                                      disconnected=tuple(scn.disconnect))
        self.program.check_params(scn.params)  # a wrong name fails once, before any run

    def run(self, duration: float, params: dict[str, object]) -> Result:
        return self.program.run(duration, frame=self.scn.frame, params=params,
                                decimate=self.scn.decimate)

    def stopped(self, result: Result) -> str | None:
        return None  # Ctrl-C interrupts the whole scenario (issue 13 keeps its logs)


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
    """Compile the scenario's program and run it once per seed; write the logs, the picture
    and the summary into the scenario's output directory."""
    stream = sys.stderr if progress else None

    def say(text: str) -> None:
        if stream is not None:
            stream.write(f"  {text}\n")
            stream.flush()

    t0 = time.perf_counter()
    if scn.backend == "sim":
        backend_runs: Runs = SimRuns(scn)
    else:
        from .hardware import HardwareRuns

        backend_runs = HardwareRuns(scn, notify=say)
    compile_time = time.perf_counter() - t0
    seeds = scn.seeds[:runs] if runs else scn.seeds
    T = duration if duration is not None else scn.duration

    def one(seed: int) -> Result:
        extra = {scn.seed_param: float(seed)} if scn.seed_param else {}
        return backend_runs.run(T, {**scn.params, **extra})

    started = time.perf_counter()
    results: dict[int, Result] = {}
    stopped = None
    if backend_runs.parallel:
        n_workers = workers or min(len(seeds), os.cpu_count() or 1)
        with ThreadPoolExecutor(max_workers=n_workers) as pool:
            futures = {seed: pool.submit(one, seed) for seed in seeds}
            for i, seed in enumerate(seeds, start=1):
                results[seed] = futures[seed].result()
                if stream is not None:
                    _progress(i, len(seeds), started, stream)
    else:
        # one run at a time, from this thread: Ctrl-C stops the run in progress at a frame
        # boundary, and the runs so far are kept
        for i, seed in enumerate(seeds, start=1):
            say(f"run {i} of {len(seeds)} (seed {seed}) on the {scn.backend} backend")
            results[seed] = one(seed)
            stopped = backend_runs.stopped(results[seed])
            if stopped:
                break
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
    files += write_summary(scn, rows)
    if scn.plot:
        files.append(composite(scn, results))
    return Experiment(scn, results, rows, files, wall, compile_time, stopped)
