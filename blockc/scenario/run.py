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
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol

from ..backends.stopping import map_stoppable
from ..errors import BlockcError
from ..results import Result
from ..terminal import is_terminal
from .load import Scenario
from .outputs import check_out_dir, manifest_path, prepare_out_dir, was_stopped, write_manifest
from .summary import composite, summarize, table, write_summary
from .system import DEFAULT, SystemOptions, compile_scenario
from .trim_run import start_point
from .windows import bounds_of, check_bounds, resolved

if TYPE_CHECKING:
    from ..backends.live import Live
    from ..program import CompileWatcher, Program

__all__ = ["Experiment", "Runs", "SimRuns", "manifest_path", "refuse_a_point_on_hardware", "run",
           "table", "was_stopped"]


@dataclass
class Experiment:
    scenario: Scenario
    results: dict[int, Result]  # by seed
    rows: list[dict[str, str]]  # the summary table
    files: list[Path]
    wall: float  # seconds for all the runs (compile excluded)
    compile_time: float
    stopped: str | None = None  # the signal that stopped the runs (the rest not run)
    seeds: list[int] = field(default_factory=list)  # the runs asked for


class Runs(Protocol):
    """How a scenario's runs go on one backend."""

    parallel: bool  # the runs may go at the same time, in threads

    def run(self, duration: float, params: dict[str, object]) -> Result:
        """One run with the scenario's parameters and the seed's (`params`)."""
        ...

    def stopped(self, result: Result) -> str | None:
        """The signal that stopped a run before its end (then no further run is made)."""
        ...

    @property
    def program(self):
        """The compiled program the runs share (for its content hash)."""
        ...

    def param_values(self) -> dict[str, float]:
        """The system's parameters by their scenario names (`ctl.up_start`), SI values."""
        ...


class SimRuns:
    """The sim backend: plant and controller in one compiled system, runs in threads. A stop
    (Ctrl-C) ends the runs in progress at their next frame and starts no other."""

    parallel = True

    def __init__(self, scn: Scenario, progress: CompileWatcher | None = None,
                 options: SystemOptions = DEFAULT) -> None:
        from ..backends.sim import SimBackend

        self.scn = scn
        self.backend = SimBackend()
        self.live: Live | None = None  # (a served scenario: its runs one at a time, live)
        self.program = compile_scenario(scn, progress, options)
        start_point(scn, self.program, options, progress=progress is not None,
                    compiling=progress)

    def run(self, duration: float, params: dict[str, object]) -> Result | None:
        if self.backend.stopping:
            return None  # not started: the scenario is stopping
        return self.program.run(duration, frame=self.scn.frame, params=params,
                                decimate=self.scn.decimate, backend=self.backend,
                                live=self.live, initial_state=self.scn.initial_state)

    def stopped(self, result: Result) -> str | None:
        return None  # the signal is taken for all the runs at once (run_stoppable)

    def stop(self) -> None:
        self.backend.stop()

    def param_values(self) -> dict[str, float]:
        return self.program.params


def refuse_a_point_on_hardware(scn: Scenario, who: str, span=None, hint: str = "") -> None:
    """A scenario on a hardware backend cannot start from an operating point: the plant's
    state is the rig's. (`who`: the scenario as the message names it.)"""
    if scn.backend != "sim" and (scn.initial_state or scn.initial_trim):
        raise BlockcError(f"{who} starts from an operating point (initial_state:), which the "
                          f"{scn.backend} backend cannot load: the plant's state is the rig's"
                          f"{hint}", span)


def progress_line(done: int, total: int, started: float, stream) -> None:
    """The progress bar over a scenario's runs, with the time they took and the time left."""
    width = 30
    fill = int(width * done / total)
    rate = (time.perf_counter() - started) / max(done, 1)
    eta = rate * (total - done)
    text = (f"[{'#' * fill}{'.' * (width - fill)}] {done}/{total} runs, "
            f"{time.perf_counter() - started:5.1f} s, about {eta:4.1f} s to go")
    if is_terminal(stream):  # redrawn in place
        stream.write(f"\r  {text}" + ("\n" if done == total else ""))
    else:  # a log or a pipe: a line per finished run, no carriage returns
        stream.write(f"  {text}\n")
    stream.flush()


def run(scn: Scenario, *, duration: float | None = None, runs: int | None = None,
        progress: bool = True, workers: int | None = None,
        compiling: CompileWatcher | None = None, check_finite: str = "states",
        fast_math: bool = False, method: str | None = None,
        serve: Callable[[Program], Live] | None = None) -> Experiment:
    """Compile the scenario's program and run it once per seed; write the logs, the picture
    and the summary into the scenario's output directory. `compiling` is told when a compile
    starts and ends (the command line shows it). With `serve` (the sim backend), the system is
    compiled as one kernel (a live run's: backends/live.py), `serve(program)` gives the live
    interface its runs go through, and they go one at a time."""
    stream = sys.stderr if progress else None

    def say(text: str) -> None:
        if stream is not None:
            stream.write(f"  {text}\n")
            stream.flush()

    t0 = time.perf_counter()
    if scn.backend == "sim":
        backend_runs: Runs = SimRuns(scn, compiling, SystemOptions(
            check_finite, fast_math, method, merged=serve is not None))
        if serve is not None:
            backend_runs.live = serve(backend_runs.program)
    else:
        from .hardware import HardwareRuns

        refuse_a_point_on_hardware(scn, scn.name, scn.key_spans.get("initial_state"))
        backend_runs = HardwareRuns(scn, notify=say, progress=compiling)
    compile_time = time.perf_counter() - t0
    # a window's parameter is checked before any run, located where the scenario names it
    defaults = backend_runs.param_values()
    check_bounds(bounds_of(scn.summary), defaults)
    seeds = scn.seeds[:runs] if runs else scn.seeds
    T = duration if duration is not None else scn.duration

    live = backend_runs.live if isinstance(backend_runs, SimRuns) else None
    series = None
    if live is not None:  # (a served scenario: its clients see which run goes, and each row)
        from ..backends.live import RunSeries

        series = live.series = RunSeries(scn.name, len(seeds))
    window = resolved(scn.summary, defaults, scn.params)

    def one(seed: int) -> Result:
        extra = {scn.seed_param: float(seed)} if scn.seed_param else {}
        if series is not None:
            series.current = seeds.index(seed) + 1
        result = backend_runs.run(T, {**scn.params, **extra})
        if series is not None and result is not None and not was_stopped(result):
            series.rows.extend(summarize(scn, {seed: result}, window))
        return result

    # (before the runs, once the system compiled: a directory that cannot take the files is
    # said before the runs' time is spent, and no run's log is lost to it; the earlier
    # outputs are removed after the runs, so a run that fails leaves them as they were)
    check_out_dir(scn)
    started = time.perf_counter()
    results: dict[int, Result] = {}
    stopped = None
    if isinstance(backend_runs, SimRuns):
        sim = backend_runs.backend
        n_workers = 1 if serve is not None else workers or min(len(seeds), os.cpu_count() or 1)
        outcome = map_stoppable(one, seeds, n_workers, sim.stop, lambda: sim.stopping,
                                None if stream is None else
                                lambda i: progress_line(i, len(seeds), started, stream))
        results.update({seed: r for seed, r in zip(seeds, outcome.get(), strict=True)
                        if r is not None})
        stopped = outcome.signal
        if stopped and stream is not None:
            stream.write("\n")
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

    prepare_out_dir(scn)
    files = []
    for seed, r in results.items():
        path = scn.out_dir / f"{scn.name}_seed{seed}.{scn.log_format}"
        if scn.seed_param is not None:
            r.provenance["seed"] = seed
        r.save(path)
        files.append(path)
    # a run that a stop cut short keeps its log, but is not measured beside complete ones
    complete = {seed: r for seed, r in results.items() if not was_stopped(r)}
    program = backend_runs.program
    rows = summarize(scn, complete, window)
    files += write_summary(scn, rows)
    unwritten: BlockcError | None = None
    if scn.plot and results:
        try:
            files.append(composite(scn, results))
        except BlockcError as exc:  # (the logs and the summary are written: listed, then said)
            unwritten = exc
    files.append(write_manifest(scn, seeds=seeds, results=results, files=files,
                                content_hash=program.content_hash,
                                stopped=stopped, duration=T,
                                method=program.method if scn.backend == "sim" else None))
    if unwritten is not None:
        raise unwritten
    return Experiment(scn, results, rows, files, wall, compile_time, stopped, list(seeds))
