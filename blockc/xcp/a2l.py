"""The A2L file (ASAM MCD-2 MC) of a compiled program: every parameter a CHARACTERISTIC and
every named signal a MEASUREMENT, at its address in the memory map (memory.py), each with its
unit as a COMPU_METHOD (the SI value the run keeps, shown in the unit the diagram says:
`phys = value / factor`), and the EPK that names the compile.

Only validated names reach the file: blockc's identifiers (with `.` and `[i]`, which A2L's
identifiers allow) and numbers; a description is blockc's own words and a source location,
with any double quote of a path replaced.

The XCP section (if_data.py) says how to reach the server and what its DAQ offers: the events
a list can be bound to, the frame and each task of the diagram, as the server numbers them.
"""

from __future__ import annotations

import re

from ..codegen.sampling import SampleEvent
from ..version import __version__
from .if_data import A2ML, if_data
from .memory import EPK_ADDRESS, Item, MemoryMap
from .server import DEFAULT_ADDRESS

__all__ = ["write_a2l"]

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_.\[\]]*")
_LIMIT = 1e300  # (a parameter's real limits are its blocks' checks, applied on a write)


def _ident(name: str) -> str:
    if not _IDENT.fullmatch(name):  # (never for blockc's names; kept so no other text passes)
        raise ValueError(f"not an A2L identifier: {name!r}")
    return name


def _text(s: str) -> str:
    return s.replace("\\", "/").replace('"', "'")


def _where(item: Item) -> str:
    span = item.span
    return f" at {span.file}:{span.line}:{span.col}" if span is not None else ""


def _compu_methods(mm: MemoryMap) -> dict[str, str]:
    """A COMPU_METHOD name for each unit the map shows values in."""
    names: dict[str, str] = {}
    for item in (*mm.params, *mm.signals):
        if item.unit not in names:
            stem = re.sub(r"[^A-Za-z0-9]+", "_", item.unit).strip("_") or "none"
            names[item.unit] = f"CM_{len(names)}_{stem}"
    return names


def _compu_method(name: str, unit: str, factor: float) -> list[str]:
    if not unit or factor == 1.0:
        return [f'    /begin COMPU_METHOD {name} "{_text(unit) or "a number"}"',
                f'      IDENTICAL "%12.6" "{_text(unit)}"', "    /end COMPU_METHOD"]
    return [f'    /begin COMPU_METHOD {name} "SI value shown in {_text(unit)}"',
            f'      LINEAR "%12.6" "{_text(unit)}"',
            f"      COEFFS_LINEAR {1.0 / factor!r} 0", "    /end COMPU_METHOD"]


def write_a2l(mm: MemoryMap, events: list[SampleEvent], h: float,
              address: tuple[str, int] = DEFAULT_ADDRESS) -> str:
    """The A2L text of `mm`, whose program has `events` at frames of `h` s, served at
    `address` (XCP on UDP)."""
    methods = _compu_methods(mm)
    module = _ident(re.sub(r"[^A-Za-z0-9_]", "_", mm.name))  # (a system's: "plant+ctl")
    lines = ["ASAP2_VERSION 1 71",
             f'/begin PROJECT {module} "blockc program {module}"',
             "  /begin HEADER", f'    "written by blockc {__version__}"',
             f'    VERSION "{_text(mm.epk)}"', "  /end HEADER",
             f'  /begin MODULE {module} "the compiled diagram {module}"', A2ML,
             '    /begin MOD_COMMON ""', "      BYTE_ORDER MSB_LAST",
             "      ALIGNMENT_FLOAT64_IEEE 1", "    /end MOD_COMMON",
             '    /begin MOD_PAR ""', f'      EPK "{_text(mm.epk)}"',
             f"      ADDR_EPK 0x{EPK_ADDRESS:08X}", "    /end MOD_PAR",
             *if_data(events, h, address),
             "    /begin RECORD_LAYOUT RL_FLOAT64",
             "      FNC_VALUES 1 FLOAT64_IEEE COLUMN_DIR DIRECT", "    /end RECORD_LAYOUT"]
    factors = {item.unit: item.factor for item in (*mm.params, *mm.signals)}
    for unit, name in methods.items():
        lines += _compu_method(name, unit, factors[unit])
    for p in mm.params:
        limit = _LIMIT / p.factor if p.factor > 1.0 else _LIMIT
        lines += [f'    /begin CHARACTERISTIC {_ident(p.name)} "parameter{_text(_where(p))}"',
                  f"      VALUE 0x{p.address:08X} RL_FLOAT64 0 {methods[p.unit]} "
                  f"{-limit!r} {limit!r}",
                  *(["      READ_ONLY"] if not p.writable else []),
                  "    /end CHARACTERISTIC"]
    for s in mm.signals:
        low, high = (0.0, 1.0) if s.boolean else (-_LIMIT, _LIMIT)
        lines += [f'    /begin MEASUREMENT {_ident(s.name)} "{_text(s.what)}{_text(_where(s))}"',
                  f"      FLOAT64_IEEE {methods[s.unit]} 0 0 {low!r} {high!r}",
                  f"      ECU_ADDRESS 0x{s.address:08X}",
                  "    /end MEASUREMENT"]
    lines += ["  /end MODULE", "/end PROJECT", ""]
    return "\n".join(lines)
