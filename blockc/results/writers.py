"""Log files written as a run goes: CSV, NPZ and MDF4, each opened with what it says of itself
and given the log's rows in order, a stretch at a time.

A run with a log file (`Program.run(..., out=)`, `blockc run --out`) hands each stretch of rows
to the file as the kernel leaves it, so the memory a long run needs is one stretch, not its
whole log: a CSV appends its lines, an MDF4 log its samples (asammdf keeps them in a temporary
file until `close` writes the compressed file). An NPZ holds whole arrays: it keeps the rows in
memory and writes them at `close`. `Result.save` writes a log in memory through the same
writers, in one stretch.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Protocol

import numpy as np

from ..errors import BlockcError
from ..units import unit_factor
from .mdf import SUFFIX, MdfWriter

__all__ = ["LOG_SUFFIXES", "LogWriter", "Described", "META", "RunInfo", "csv_header",
           "open_log", "split_header"]

META = "meta:log"  # the NPZ entry that describes the log (Result.metadata), as JSON text
LOG_SUFFIXES = (".csv", ".npz", SUFFIX)


def csv_header(name: str, unit: str) -> str:
    """A CSV column's header: `p [bar]`, or the name alone for a number."""
    return f"{name} [{unit}]" if unit else name


def split_header(header: str) -> tuple[str, str]:
    """(name, unit) of a CSV column's header (`p [bar]`)."""
    header = header.strip()
    if header.endswith("]") and " [" in header:
        name, _, unit = header[:-1].rpartition(" [")
        return name, unit
    return header, ""


class RunInfo(Protocol):
    """What a backend hands back about a run, beside the log."""

    def to_json(self) -> dict | None:
        """A report for people and tools (written beside a CSV log, inside an NPZ), or None."""
        ...

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Arrays kept in an NPZ log, under names no signal can have (`rt:...`)."""
        ...


class Described(Protocol):
    """What a log file says of itself (a `Result`'s, before or after its run)."""

    names: list[str]
    units: dict[str, str]
    sources: dict[str, str]

    @property
    def time_column(self) -> str: ...

    def metadata(self) -> dict: ...


class LogWriter(Protocol):
    """A log file being written."""

    path: Path

    def append(self, rows: np.ndarray) -> None:
        """Rows of the log as the kernel writes them: the time (s), then each signal in SI."""
        ...

    def close(self, run_info: RunInfo | None = None) -> None:
        """Finish the file, with what the backend says of the run."""
        ...

    def abandon(self) -> None:
        """Let go of what is held without finishing the file (an error of the writer)."""
        ...


def open_log(path: str | Path, result: Described) -> LogWriter:
    """A writer of `result`'s log (its names, units, sources and provenance; its rows come
    with `append`) to `path`, by the file's suffix. Raises BlockcError for another suffix or
    a file that cannot be written."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in LOG_SUFFIXES:
        raise BlockcError(f"output file must end in .csv, .npz or .mf4, got '{p.name}'")
    with _writing(p):
        if suffix == SUFFIX:
            return _MdfLog(p, result)
        if suffix == ".npz":
            return _NpzLog(p, result)
        return _CsvLog(p, result)


class _writing:
    """An OSError while the file is written: one message that names the file."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, exc, tb) -> bool:
        if isinstance(exc, OSError):
            raise BlockcError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        return False


class _CsvLog:
    """A header row `t [s],p [bar],...`; each row's values in those units."""

    def __init__(self, path: Path, result: Described):
        self.path = path
        self.file = path.open("w", newline="", encoding="utf-8")
        self.writer = csv.writer(self.file)
        self.factors = np.array([1.0] + [unit_factor(result.units.get(n, ""))
                                         for n in result.names])
        with _writing(path):
            self.writer.writerow([csv_header(result.time_column, "s"),
                                  *(csv_header(n, result.units.get(n, ""))
                                    for n in result.names)])

    def append(self, rows: np.ndarray) -> None:
        with _writing(self.path):
            self.writer.writerows([repr(float(v)) for v in row] for row in rows / self.factors)

    def close(self, run_info: RunInfo | None = None) -> None:
        with _writing(self.path):
            self.file.close()
            report = run_info.to_json() if run_info else None
            if report is not None:
                self.path.with_suffix(".report.json").write_text(json.dumps(report, indent=1))

    def abandon(self) -> None:
        self.file.close()


class _NpzLog:
    """One SI array per signal and the metadata (whole arrays: the rows stay in memory)."""

    def __init__(self, path: Path, result: Described):
        self.path = path
        self.result = result
        self.parts: list[np.ndarray] = []
        path.touch()  # (a file that cannot be written is found before the run)

    def append(self, rows: np.ndarray) -> None:
        self.parts.append(np.array(rows))

    def close(self, run_info: RunInfo | None = None) -> None:
        r = self.result
        data = np.concatenate(self.parts) if self.parts else np.empty((0, len(r.names) + 1))
        self.parts = []
        arrays = {r.time_column: data[:, 0],
                  **{n: data[:, j] for j, n in enumerate(r.names, start=1)}}
        with _writing(self.path):
            np.savez(self.path, **arrays, **(run_info.to_arrays() if run_info else {}),
                     **{META: np.array(json.dumps(r.metadata()))})

    def abandon(self) -> None:
        self.parts = []


class _MdfLog:
    """A channel per signal, with its unit and source (results/mdf.py)."""

    def __init__(self, path: Path, result: Described):
        self.path = path
        header = {k: v for k, v in result.metadata().items()
                  if k not in ("units", "sources", "time")}
        self.writer = MdfWriter(path, list(result.names), result.units, result.sources, header)

    def append(self, rows: np.ndarray) -> None:
        with _writing(self.path):
            self.writer.append(rows[:, 0], [rows[:, j] for j in range(1, rows.shape[1])])

    def close(self, run_info: RunInfo | None = None) -> None:
        with _writing(self.path):
            self.writer.close()

    def abandon(self) -> None:
        self.writer.abandon()
