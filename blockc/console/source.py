"""Where a console's pages get a run from: the run itself in this process (`LiveSource`, its
live interface: backends/live.py), or a run's XCP server elsewhere (`XcpSource`, attach.py).

A source gives the server (server.py) the memory map (names, display units: xcp/memory.py),
the frame time and events, the parameters' values, a scope per page (a sample list of the
page's own, rows of frames and SI values), checked writes, control, and the run's status.
Values cross a source in SI; the server shows them in display units.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from ..backends.live import Live, SampleList
from ..xcp.memory import MemoryMap, memory_map

__all__ = ["LiveSource", "Source"]


class Source(Protocol):
    map: MemoryMap
    frame: float  # s
    events: list[tuple[str, float]]  # (name, period in s; 0 for an `on` event)

    def values(self) -> dict[str, float]:
        """Every parameter's value now, SI."""
        ...

    def scope(self, client: str, names: Sequence[str], every: int) -> int:
        """Sample `names` every `every` frames for `client` (none: stop); the `every` it
        could (XCP's prescaler is a byte), or a BlockcError that changes nothing."""
        ...

    def take(self, client: str) -> tuple[np.ndarray, np.ndarray]:
        """`client`'s rows since its last take: frames, and a row of SI values for each."""
        ...

    def stage(self, values: dict[str, float]) -> None:
        """Write parameters (SI), checked; a BlockcError says why a refused one changes
        nothing."""
        ...

    def control(self, action: str) -> None:
        """pause, resume or stop; a BlockcError when the run cannot."""
        ...

    def status(self) -> dict:
        """frame, running, state, fault, pausable, link, and a series when there is one."""
        ...


class LiveSource:
    """A run of `program` in this process, through its live interface `live`."""

    def __init__(self, program, live: Live):
        program = program.for_live()  # (what its live run runs: `Program.for_live`)
        self.program, self.live = program, live
        self.map = memory_map(program.ir, program.generated, program.schedule.types)
        self.frame = program.frame
        self.events = [(e.name, e.period * program.frame) for e in program.events]

    def values(self) -> dict[str, float]:
        values = self.live.values()
        return {p.name: values.get(p.name, self.program.params.get(p.name, 0.0))
                for p in self.map.params}

    def scope(self, client: str, names: Sequence[str], every: int) -> int:
        self.live.bind([SampleList(0, tuple(names), every)] if names else [], client)
        return every

    def take(self, client: str) -> tuple[np.ndarray, np.ndarray]:
        taken = self.live.take(client)
        if not taken:
            return np.zeros(0, dtype=np.int64), np.zeros((0, 0))
        return taken[0].frames, taken[0].values

    def stage(self, values: dict[str, float]) -> None:
        self.live.stage(values)

    def control(self, action: str) -> None:
        if action == "stop":
            self.live.stop()
        else:
            self.live.pause(action == "pause")

    def status(self) -> dict:
        live = self.live
        status = {"frame": live.frame, "running": live.running, "state": live.state,
                  "fault": live.fault, "pausable": live.pausable, "link": live.link()}
        series = live.series
        if series is not None:
            status["series"] = {"title": series.title, "run": series.current,
                                "runs": series.runs, "rows": list(series.rows)}
        return status
