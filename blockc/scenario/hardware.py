"""A scenario on the hardware backend (`backend: udp` or `backend: shm`, docs/scenarios.md): the
controller runs here on a hardware kernel, the plant in the rig emulator (`blockc rig`, its own
process) on loopback or in shared memory, one run per seed, one after the other.

Each run's logs are merged under the sim backend's names (`ctl.x`, `plant.y`), so the summary,
the picture and the files are those of a sim run, and a lock-step run can be compared with one
bit for bit (tests/test_experiment.py). Free running, the plant's rows are those current at each
controller row's tick (the ends' frames differ by the ticks each skipped).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from ..errors import BlockcError, SimulationError
from ..results.result import Result
from .load import Scenario

__all__ = ["run_seed", "split"]


def split(names: list[str], part: str) -> list[str]:
    """The names of one part (`plant.` or `ctl.`), without the prefix."""
    prefix = part + "."
    return [n[len(prefix):] for n in names if n.startswith(prefix)]


def _rig_command(scn: Scenario, address: str, duration: float, params: dict, out: Path):
    link = scn.link
    cmd = [sys.executable, "-m", "blockc", "rig", str(scn.plant), "--listen", address,
           "--duration", f"{duration!r} s", "--out", str(out), "--quiet",
           "--decimate", str(scn.decimate), "--timeout", f"{link['timeout']!r} s",
           "--watchdog", str(link["watchdog"])]
    plant_log = split(scn.log, "plant")
    if plant_log:
        cmd += ["--log", ",".join(plant_log)]
    if scn.frame is not None:
        cmd += ["--frame", f"{scn.frame!r} s"]
    if link["realtime"]:
        cmd += ["--realtime"]
    for name, value in params.items():
        cmd += ["--set", f"{name}={value}"]
    return cmd


def run_seed(scn: Scenario, controller, duration: float, params: dict[str, object],
             notify=None) -> Result:
    """One run: the rig emulator for the plant, the controller on its link; the merged log.
    `notify(text)`, if given, hears when the run begins."""
    from ..backends.hw import report as rtreport
    from ..backends.hw.link import Behaviour, local_address, open_at
    from ..backends.hw.realtime import Priority, lock_memory, run_linked

    plant_params = {k[6:]: v for k, v in params.items() if k.startswith("plant.")}
    ctl_params = {k[4:]: v for k, v in params.items() if k.startswith("ctl.")}
    link_opts = scn.link
    address = local_address(scn.backend)
    with tempfile.TemporaryDirectory(prefix="blockc-rig-") as tmp:
        out = Path(tmp) / "plant.npz"
        # free running, the rig outlives the controller (each end skips its own ticks), and
        # the controller's last datagram ends it; in lock-step both run the same frames
        rig_duration = duration * 1.1 + 1.0 if link_opts["realtime"] else duration
        rig = subprocess.Popen(_rig_command(scn, address, rig_duration, plant_params, out),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            behaviour = Behaviour(timeout=link_opts["timeout"], watchdog=link_opts["watchdog"],
                                  realtime=link_opts["realtime"])
            priority = Priority() if link_opts["realtime"] else None
            setup = lock_memory(priority)
            link = open_at(address, behaviour, unit=False, what="the rig's address",
                           hello_wait=600.0)
            if notify is not None:
                notify(f"running on {link.transport} with the rig at {link.peer}")
            try:
                outcome = run_linked(
                    lambda: controller.run(duration, frame=scn.frame, params=ctl_params,
                                           decimate=scn.decimate, link=link),
                    link, priority, setup)
            finally:
                link.close()
            _, err = rig.communicate(timeout=600)
        finally:
            rig.kill()
        if outcome.error is not None:
            raise outcome.error
        if rig.returncode != 0:
            raise BlockcError(f"the rig emulator for {scn.plant.name} failed: "
                              f"{err.strip() or f'exit {rig.returncode}'}")
        with np.load(out) as plant_log:
            plant = {n: np.asarray(plant_log[n]) for n in plant_log.files
                     if not n.startswith("rt:")}
            plant_ticks = np.asarray(plant_log["rt:tick_ns"])
    ctl = outcome.result
    if link_opts["realtime"]:
        plant = _on_controller_ticks(plant, plant_ticks, ctl, scn.decimate)
    merged = _merge(ctl, plant, scn)
    # the controller's report and frame timing go into the run's log
    merged.report = rtreport.build(ctl, link, outcome, realtime=link_opts["realtime"])
    merged.frame_stats = ctl.frame_stats
    return merged


def _on_controller_ticks(plant: dict[str, np.ndarray], plant_ticks: np.ndarray, ctl: Result,
                         decimate: int) -> dict[str, np.ndarray]:
    """Free running, each end has its own frames (ticks either skipped are not the other's):
    the plant's rows as they stood at each controller row's tick, by the one clock of the
    machine (the newest plant row that had begun by then)."""
    rig_at = plant_ticks[::decimate][:len(next(iter(plant.values())))]
    ctl_at = ctl.frame_stats[::decimate, 3][:len(ctl)]
    row = np.clip(np.searchsorted(rig_at, ctl_at, side="right") - 1, 0, len(rig_at) - 1)
    return {n: v[row] for n, v in plant.items()}


def _merge(ctl: Result, plant: dict[str, np.ndarray], scn: Scenario) -> Result:
    time_column = next(iter(plant))
    rows = min(len(ctl), len(plant[time_column]))
    # a controller stopped by a signal ends the rig one frame later: it has a row more
    if len(ctl) != len(plant[time_column]) and not (ctl.stopped_at is not None
                                                     and rows == len(ctl)):
        raise SimulationError(f"the controller logged {len(ctl)} rows and the rig "
                              f"{len(plant[time_column])}: the run did not complete", None, ctl)
    names, columns = [], [ctl.t[:rows]]
    for n in scn.log:
        part, _, own = n.partition(".")
        if part == "ctl":
            matched = [m for m in ctl.names if _matches(own, m)]
            columns += [ctl[m][:rows] for m in matched]
            names += [f"ctl.{m}" for m in matched]
        else:
            matched = [m for m in plant if m != time_column and _matches(own, m)]
            columns += [plant[m][:rows] for m in matched]
            names += [f"plant.{m}" for m in matched]
    merged = Result(np.column_stack(columns), names, ctl.frame, ctl.frames, ctl.wall_time,
                    f"{scn.plant.stem}+{scn.controller.stem}")
    merged.io_counts = ctl.io_counts
    return merged


def _matches(pattern: str, name: str) -> bool:
    """`cyl[*].phi` matches `cyl[2].phi`; any other name matches itself."""
    if "[*]" not in pattern:
        return pattern == name
    head, _, tail = pattern.partition("[*]")
    if not (name.startswith(head + "[") and name.endswith(tail)):
        return False
    index = name[len(head) + 1:len(name) - len(tail) - 1]
    return index.isdigit() and name[len(head) + 1 + len(index)] == "]"
