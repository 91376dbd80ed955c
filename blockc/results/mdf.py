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

__all__ = ["write_mdf", "read_mdf", "SUFFIX"]

SUFFIX = ".mf4"
_COMPRESSION = 2  # transposed deflate: the best ratio for float channels


def _mdf():
    try:
        import asammdf
    except ImportError:  # pragma: no cover - asammdf is a dependency
        raise BlockcError("writing or reading .mf4 needs asammdf: pip install asammdf") from None
    return asammdf


def write_mdf(path: Path, t: np.ndarray, columns: dict[str, np.ndarray], units: dict[str, str],
              sources: dict[str, str], provenance: dict, compress: bool = True) -> None:
    """Write the log (`t` in s, each column SI) as an MDF 4.10 file."""
    asammdf = _mdf()
    signals = []
    for name, values in columns.items():
        unit = units.get(name, "")
        factor = unit_factor(unit)
        signals.append(asammdf.Signal(
            np.ascontiguousarray(values, dtype=np.float64), t, name=name, unit=unit,
            conversion=None if factor == 1.0 else {"a": 1.0 / factor, "b": 0.0},
            comment=sources.get(name, "")))
    mdf = asammdf.MDF(version="4.10")
    try:
        text = json.dumps(provenance, sort_keys=True)
        text = text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")  # (XML)
        mdf.header.comment = f"<HDcomment><TX>{text}</TX></HDcomment>"
        if signals:
            mdf.append(signals, acq_name=str(provenance.get("diagram", "")), common_timebase=True,
                       comment="blockc log")
        mdf.save(path, overwrite=True, compression=_COMPRESSION if compress else 0)
    finally:
        mdf.close()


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
