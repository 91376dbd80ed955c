"""Logs in ASAM MDF4 (`.mf4`), the test cell's measurement format, through asammdf.

Each logged signal is a channel of one data group with the log's time as its master channel.
A channel's raw values are the log's, in SI, bit for bit as in an NPZ; its conversion to the
unit it is shown in (`log p in bar`) is a linear one, so a tool reading the physical values
(CANape, INCA, asammdf's `get`) sees bar, and one reading raw values sees the SI numbers. Each
channel's comment says where the signal is defined in the diagram. The file header's comment
holds the provenance as JSON: the diagram, the content hash of every file it was compiled from,
the parameters, the seed and blockc's version. The data blocks are compressed (deflate of the
transposed samples).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import BlockcError
from ..units import unit_factor

__all__ = ["MdfWriter", "SUFFIX", "read_mdf", "write_mdf"]

SUFFIX = ".mf4"
_COMPRESSION = 2  # transposed deflate: the best ratio for float channels
_BLOCK_BYTES = 1 << 20  # a data block's samples (asammdf's 4 MiB cost 15 MB to close)


def _mdf():
    try:
        import asammdf
    except ImportError:  # pragma: no cover - asammdf is a dependency
        raise BlockcError("writing or reading .mf4 needs asammdf: pip install asammdf") from None
    return asammdf


class MdfWriter:
    """An MDF 4.10 log written as the run goes: the first rows make the data group (a channel
    per signal, in SI with its conversion to the unit it is shown in), later rows extend it.
    asammdf keeps the samples in a temporary file, not in memory; `close` writes the file,
    compressed, from it, a data block at a time. `path` is made at once: a file that cannot
    be written is found before the run."""

    def __init__(self, path: Path, names: list[str], units: dict[str, str],
                 sources: dict[str, str], provenance: dict, compress: bool = True):
        path.touch()
        self.path = path
        self.names = names
        self.units = units
        self.sources = sources
        self.compress = compress
        self.acquisition = str(provenance.get("diagram", ""))
        self.started = False
        self.mdf = _mdf().MDF(version="4.10")
        # the close reads the samples back a data block at a time: its memory is a few blocks
        self.mdf.configure(write_fragment_size=_BLOCK_BYTES)
        text = json.dumps(provenance, sort_keys=True)
        text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")  # (XML)
        self.mdf.header.comment = f"<HDcomment><TX>{text}</TX></HDcomment>"

    def append(self, t: np.ndarray, columns: list[np.ndarray]) -> None:
        """Rows of the log: their time (s) and each signal's SI values, in `names` order."""
        if not self.names:
            return
        columns = [np.ascontiguousarray(c, dtype=np.float64) for c in columns]
        t = np.ascontiguousarray(t, dtype=np.float64)
        if self.started:
            self.mdf.extend(0, [(t, None), *((c, None) for c in columns)])
            return
        asammdf = _mdf()
        signals = []
        for name, values in zip(self.names, columns, strict=True):
            unit = self.units.get(name, "")
            factor = unit_factor(unit)
            signals.append(asammdf.Signal(
                values, t, name=name, unit=unit,
                conversion=None if factor == 1.0 else {"a": 1.0 / factor, "b": 0.0},
                comment=self.sources.get(name, "")))
        self.mdf.append(signals, acq_name=self.acquisition, common_timebase=True,
                        comment="blockc log")
        self.started = True

    def close(self) -> None:
        """Write the file (a log of no rows still has its channels) and let go of the data."""
        try:
            if not self.started:
                self.append(np.empty(0), [np.empty(0) for _ in self.names])
            self.mdf.save(self.path, overwrite=True,
                          compression=_COMPRESSION if self.compress else 0)
        finally:
            self.mdf.close()

    def abandon(self) -> None:
        """Let go of the data without writing the file."""
        self.mdf.close()


def write_mdf(path: Path, t: np.ndarray, columns: dict[str, np.ndarray], units: dict[str, str],
              sources: dict[str, str], provenance: dict, compress: bool = True) -> None:
    """Write a whole log (`t` in s, each column SI) as an MDF 4.10 file."""
    writer = MdfWriter(path, list(columns), units, sources, provenance, compress)
    try:
        writer.append(t, list(columns.values()))
    except BaseException:
        writer.abandon()
        raise
    writer.close()


def read_mdf(path: Path) -> tuple[dict[str, np.ndarray], dict[str, str], dict]:
    """(columns as shown, in each one's unit; units; the header's provenance) of an .mf4 log
    (the time first, as `t`)."""
    asammdf = _mdf()
    try:
        mdf = asammdf.MDF(path)
    except Exception as exc:  # (asammdf raises many kinds for a file that is not MDF)
        raise BlockcError(f"{path}: not a readable MDF4 log ({exc})") from None
    try:
        # every channel but each group's master (the time), read at once: one pass over the
        # compressed blocks, not one per channel
        wanted = [(channel.name, g, i) for g, group in enumerate(mdf.groups)
                  for i, channel in enumerate(group.channels) if i != mdf.masters_db.get(g, 0)]
        signals = mdf.select(wanted) if wanted else []
        provenance = _provenance(mdf.header.comment)
    finally:
        mdf.close()
    if not signals:
        raise BlockcError(f"{path}: an MDF4 log without signals")
    names = [s.name for s in signals]
    # the time's name, as Result.time_column: `t`, or `time` when a signal is named `t`
    time = next(n for n in ("t", "time", "time_s", "_t") if n not in names)
    columns = {time: np.asarray(signals[0].timestamps, dtype=float)}
    units = {time: "s"}
    for s in signals:
        columns[s.name] = np.asarray(s.samples, dtype=float)
        units[s.name] = s.unit or ""
    return columns, units, provenance


def _provenance(comment: str) -> dict:
    """The JSON in the header comment's TX element (asammdf hands the comment back as XML)."""
    from xml.etree import ElementTree  # (here: a warm start that writes no .mf4 skips it)

    try:
        text = ElementTree.fromstring(comment).findtext("TX") if comment.startswith("<") \
            else comment
        return json.loads(text or "")
    except (ElementTree.ParseError, ValueError):
        return {}
