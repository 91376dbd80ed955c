"""Results of a run: numpy arrays by signal name, written as CSV, NPZ or MDF4 (writers.py).

What a backend knows of a run beyond the log (a hardware link's counters and timing, its
report) is one object, `Result.run_info`, which says itself what it adds to the files.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..units import unit_factor
from ..version import __version__
from .writers import RunInfo, open_log

__all__ = ["Result", "RunInfo"]


class Result:
    """Logged signals of one run. `result.t` is time (s); `result["x"]` a signal's samples.

    In CSV and NPZ files the time column is `t` (or `time` if a logged signal is named `t`)."""

    def __init__(self, data: np.ndarray, names: list[str], frame: float, frames: int,
                 wall_time: float, diagram: str, units: dict[str, str] | None = None):
        self.data = data  # in SI, whatever unit a signal is shown in
        self.names = list(names)
        # the unit each signal is shown in (files, plots, the summary); '' a number
        self.units = {n: (units or {}).get(n, "") for n in self.names}
        self.sources: dict[str, str] = {}  # where each signal is defined (file:line:col)
        # what the run came from (files' hashes, parameters, seed), made when first asked for:
        # a short run of a parameter study should not pay for it unless its log is written
        self.provenance_of: Callable[[], dict] | None = None
        self._provenance: dict | None = None
        self.frame = frame
        self.frames = frames  # the frame the run ended before (of its whole clock)
        self.start_frame = 0  # the frame it began at: > 0 from a saved state
        self.rows = len(data)  # rows the run logged; more than len(data) for a run whose log
        self.file: Path | None = None  # file was written as it went (only its last rows here)
        self.wall_time = wall_time
        self.diagram = diagram
        self._index = {n: i + 1 for i, n in enumerate(self.names)}
        self.outputs: dict[str, float] = {}  # the final output image (AO0, DO1, ...)
        self.run_info: RunInfo | None = None  # what the backend knows of the run
        self.profile: tuple[np.ndarray, ...] = ()  # a profiled kernel's counters (profiling.py)

    @property
    def provenance(self) -> dict:
        if self._provenance is None:
            self._provenance = self.provenance_of() if self.provenance_of is not None else {}
        return self._provenance

    @property
    def t(self) -> np.ndarray:
        return self.data[:, 0]

    def __getitem__(self, name: str) -> np.ndarray:
        """A logged signal's samples; `t` or `time` is the time unless a signal has that name."""
        if name in self._index:
            return self.data[:, self._index[name]]
        if name in ("t", "time"):
            return self.t
        raise KeyError(f"signal '{name}' was not logged; logged: {', '.join(self.names)}")

    @property
    def time_column(self) -> str:
        """Name of the time column in files: `t`, or `time` (`time_s`) if a signal is named so."""
        for name in ("t", "time", "time_s"):
            if name not in self._index:
                return name
        return "_t"

    def __contains__(self, name: str) -> bool:
        return name in self._index

    def __len__(self) -> int:
        return len(self.data)

    @property
    def frames_run(self) -> int:
        """The frames this run computed (a run from a saved state began after frame 0)."""
        return self.frames - self.start_frame

    @property
    def us_per_frame(self) -> float:
        return 1e6 * self.wall_time / max(1, self.frames_run)

    @property
    def realtime_factor(self) -> float:
        """How many times faster than real time the run went."""
        return (self.frames_run * self.frame) / self.wall_time if self.wall_time > 0 else \
            float("inf")

    def as_dict(self) -> dict[str, np.ndarray]:
        return {self.time_column: self.t, **{n: self[n] for n in self.names}}

    def shown(self, name: str) -> np.ndarray:
        """A signal's samples in the unit it is shown in (`result.units[name]`)."""
        factor = unit_factor(self.units.get(name, ""))
        values = self[name]
        return values if factor == 1.0 else values / factor

    def metadata(self) -> dict:
        """What a log file says about itself: the diagram, the frame, each column's unit (the
        unit it is shown in; the values of an NPZ are SI, a CSV's are in that unit) and where
        it is defined, and the run's provenance."""
        return {"diagram": self.diagram, "frame_s": self.frame, "blockc": __version__,
                "time": {"name": self.time_column, "unit": "s"},
                "units": {n: self.units.get(n, "") for n in self.names},
                "sources": {n: self.sources[n] for n in self.names if n in self.sources},
                **self.provenance}

    def save(self, path: str | Path) -> None:
        """Write CSV (`.csv`: a header row `t [s],p [bar],...`, values in those units), NPZ
        (`.npz`: one SI array per signal, and the metadata) or MDF4 (`.mf4`: results/mdf.py)."""
        log = open_log(path, self)
        try:
            log.append(self.data)
        except BaseException:
            log.abandon()
            raise
        log.close(self.run_info)
