"""A scenario on the hardware backend (`backend: udp` or `backend: shm`, docs/scenarios.md): the
controller runs here on a hardware kernel, the plant in the rig emulator (its own process) on
loopback or in shared memory, one run per seed, one after the other. Both ends go through the
hardware backend's API (backends/hw/session.py), as `blockc run --backend` and `blockc rig` do.

Each run's logs are merged under the sim backend's names (`ctl.x`, `plant.y`), so the summary,
the picture and the files are those of a sim run, and a lock-step run can be compared with one
bit for bit (tests). Free running, the plant's rows are those current at each controller row's
tick (the ends' frames differ by the ticks each skipped).
"""

from __future__ import annotations

import json
import multiprocessing
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..build.front import UnknownLogSignal
from ..errors import BlockcError, SimulationError, internal_error
from ..ir.names import matches_star, of_part, split_part, split_shown
from ..results import Result
from ..results.plot import read_units
from ..results.writers import META
from .load import Scenario, located_log_error

__all__ = ["HardwareRuns", "RigJob", "on_controller_ticks", "serve_rig"]

HELLO_WAIT = 600.0  # s: a rig or a controller may still be compiling (a cold engine: minutes)


@dataclass(frozen=True)
class RigJob:
    """What the rig emulator of one run does (it crosses to the rig's process)."""

    plant: Path
    address: str
    duration: float
    frame: float | None
    params: dict[str, object]
    log: tuple[str, ...]
    decimate: int
    timeout: float
    watchdog: int
    realtime: bool
    out: Path  # where the plant's log goes (.npz)


def serve_rig(job: RigJob, report) -> None:
    """The rig's process: compile the plant for the hardware backend, serve it at the job's
    address until the controller ends the session, write its log. `report` (a pipe) receives
    None, or the message of what went wrong."""
    try:
        from ..backends.hw.address import open_at
        from ..backends.hw.behaviour import Behaviour
        from ..backends.hw.realtime import Priority, lock_memory
        from ..backends.hw.session import run_session
        from ..program import Program

        behaviour = Behaviour(timeout=job.timeout, watchdog=job.watchdog,
                              on_watchdog="continue", safe_inputs=True, realtime=job.realtime)
        priority = Priority(rig=True) if job.realtime else None
        program = Program(job.plant, log=list(job.log) or None, hardware=True)
        setup = lock_memory(priority)
        link = open_at(job.address, behaviour, listen=True, what="the rig's address",
                       hello_wait=HELLO_WAIT)
        session = run_session(program, link, job.duration, frame=job.frame,
                              params=job.params, decimate=job.decimate, priority=priority,
                              setup=setup)
        session.result.save(job.out)
        if session.error is not None:
            raise session.error
        report.send(None)
    except BlockcError as exc:
        report.send(exc.render())
    except Exception as exc:  # a bug: said as the command line says it
        report.send(f"blockc: {internal_error(exc)}")


class HardwareRuns:
    """The hardware backend: per run, a rig for the plant and the controller on its link."""

    parallel = False  # a hardware run has the machine to itself

    def __init__(self, scn: Scenario, notify: Callable[[str], None] | None = None,
                 progress=None) -> None:
        from ..program import Program

        self.scn = scn
        self.notify = notify or (lambda text: None)
        try:
            self.program = Program(scn.controller, log=of_part(scn.log, "ctl"), hardware=True,
                                   progress=progress)
        except UnknownLogSignal as exc:  # placed where the scenario names it
            raise located_log_error(scn, exc, "ctl.") from None
        self.program.check_params(_of_part(scn.params, "ctl"))

    def stopped(self, result: Result) -> str | None:
        return result.run_info.report.get("stopped")

    def param_values(self) -> dict[str, float]:
        """The controller's (the plant is compiled by its rig, run by run)."""
        return {f"ctl.{name}": value for name, value in self.program.params.items()}

    def run(self, duration: float, params: dict[str, object]) -> Result:
        """One run: the rig emulator for the plant, the controller on its link; the merged
        log."""
        from ..backends.hw.address import local_address, open_at
        from ..backends.hw.behaviour import Behaviour
        from ..backends.hw.realtime import Priority, lock_memory
        from ..backends.hw.session import run_session

        scn, opts = self.scn, self.scn.link
        with tempfile.TemporaryDirectory(prefix="blockc-rig-") as tmp:
            job = RigJob(scn.plant, local_address(scn.backend),
                         # free running, the rig outlives the controller (each end skips its
                         # own ticks), and the controller's last datagram ends it; in lock-step
                         # both run the same frames
                         duration * 1.1 + 1.0 if opts["realtime"] else duration,
                         scn.frame, _of_part(params, "plant"),
                         tuple(of_part(scn.log, "plant")), scn.decimate, opts["timeout"],
                         opts["watchdog"], opts["realtime"], Path(tmp) / "plant.npz")
            spawn = multiprocessing.get_context("spawn")  # a fresh process: no inherited threads
            answer, report = spawn.Pipe(duplex=False)
            rig = spawn.Process(target=serve_rig, args=(job, report), name="blockc-rig")
            rig.start()
            try:
                behaviour = Behaviour(timeout=opts["timeout"], watchdog=opts["watchdog"],
                                      realtime=opts["realtime"])
                priority = Priority() if opts["realtime"] else None
                setup = lock_memory(priority)
                link = open_at(job.address, behaviour, listen=False, what="the rig's address",
                               hello_wait=HELLO_WAIT)
                self.notify(f"running on {link.transport} with the rig at {link.peer}")
                session = run_session(self.program, link, duration, frame=scn.frame,
                                      params=_of_part(params, "ctl"), decimate=scn.decimate,
                                      priority=priority, setup=setup)
                failure = answer.recv() if answer.poll(HELLO_WAIT) else "no answer"
                rig.join(HELLO_WAIT)
            finally:
                if rig.is_alive():
                    rig.kill()
            if session.error is not None:
                raise session.error
            if failure is not None:
                raise BlockcError(f"the rig emulator for {scn.plant.name} failed: {failure}")
            with np.load(job.out) as plant_log:
                plant = {n: np.asarray(plant_log[n]) for n in plant_log.files
                         if not n.startswith(("rt:", "meta:"))}
                plant_ticks = np.asarray(plant_log["rt:tick_ns"])
                plant_meta = json.loads(str(plant_log[META])) if META in plant_log.files else {}
            plant_units = read_units(job.out)
        ctl = session.result
        if opts["realtime"]:
            plant = on_controller_ticks(plant, plant_ticks, ctl, scn.decimate)
        merged = _merge(ctl, plant, scn, plant_units)
        merged.run_info = ctl.run_info  # the controller's report and frame timing
        _describe(merged, ctl, plant_meta)
        return merged


def _describe(merged: Result, ctl: Result, plant_meta: dict) -> None:
    """Where each merged signal is defined and what the run came from, both sides' (the
    plant's from its rig's log): the files of both, every parameter under its part's name."""
    sides = {"ctl": (ctl.sources, ctl.provenance), "plant": (plant_meta.get("sources", {}),
                                                            plant_meta)}
    files: dict[str, str] = {}
    values: dict[str, object] = {}
    units: dict[str, str] = {}
    for part, (sources, provenance) in sides.items():
        merged.sources |= {f"{part}.{n}": where for n, where in sources.items()
                           if f"{part}.{n}" in merged}
        files |= provenance.get("files", {})
        values |= {f"{part}.{k}": v for k, v in provenance.get("params", {}).items()}
        units |= {f"{part}.{k}": u for k, u in provenance.get("param_units", {}).items()}
    merged.provenance_of = lambda: {"files": files, "params": values, "param_units": units}


def _of_part(params: dict[str, object], part: str) -> dict[str, object]:
    """The parameters of one part (`plant.x` -> `x`)."""
    return {rest: v for (p, rest), v in ((split_part(k), v) for k, v in params.items())
            if p == part}


def on_controller_ticks(plant: dict[str, np.ndarray], plant_ticks: np.ndarray, ctl: Result,
                         decimate: int) -> dict[str, np.ndarray]:
    """Free running, each end has its own frames (ticks either skipped are not the other's):
    the plant's rows as they stood at each controller row's tick, by the one clock of the
    machine (the newest plant row that had begun by then)."""
    rig_at = plant_ticks[::decimate][:len(next(iter(plant.values())))]
    ctl_at = ctl.run_info.frame_stats[::decimate, 3][:len(ctl)]
    row = np.clip(np.searchsorted(rig_at, ctl_at, side="right") - 1, 0, len(rig_at) - 1)
    return {n: v[row] for n, v in plant.items()}


def _merge(ctl: Result, plant: dict[str, np.ndarray], scn: Scenario,
           plant_units: dict[str, str]) -> Result:
    time_column = next(iter(plant))
    rows = min(len(ctl), len(plant[time_column]))
    # a controller stopped by a signal ends the rig one frame later: it has a row more
    if len(ctl) != len(plant[time_column]) and not (ctl.run_info.stopped_at is not None
                                                     and rows == len(ctl)):
        raise SimulationError(f"the controller logged {len(ctl)} rows and the rig "
                              f"{len(plant[time_column])}: the run did not complete", None, ctl)
    names, columns, units = [], [ctl.t[:rows]], {}
    for n in scn.log:
        part, own = split_part(split_shown(n)[0])  # (the unit: in its side's own log)
        if part == "ctl":
            matched = [m for m in ctl.names if matches_star(own, m)]
            columns += [ctl[m][:rows] for m in matched]
            names += [f"ctl.{m}" for m in matched]
            units |= {f"ctl.{m}": ctl.units.get(m, "") for m in matched}
        else:
            matched = [m for m in plant if m != time_column and matches_star(own, m)]
            columns += [plant[m][:rows] for m in matched]
            names += [f"plant.{m}" for m in matched]
            units |= {f"plant.{m}": plant_units.get(m, "") for m in matched}
    return Result(np.column_stack(columns), names, ctl.frame, ctl.frames, ctl.wall_time,
                  f"{scn.plant.stem}+{scn.controller.stem}", units=units)
