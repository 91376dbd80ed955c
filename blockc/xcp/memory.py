"""The memory map an XCP master sees of a compiled program: where each parameter and signal is.

XCP reads and writes memory by address; a blockc run has no memory of its own a master could
address (a kernel's values are its locals and arrays), so the map is blockc's own layout, the
same for every run of one compiled program (docs/xcp.md, "The memory map"):

- the EPK at 0x00000000: an ASCII text that names the compiled program (its content hash), so
  a tool can tell an A2L file of another compile;
- the parameters from 0x00010000, 8 bytes each (IEEE double, little-endian, in SI units), in
  the program's order of them (`Program.params`): a calibration writes there;
- the signals from 0x00100000, 8 bytes each (a condition as 0.0 or 1.0), in the program's
  order of its named signals: a measurement reads there.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass, field

from ..build.cache import content_hash
from ..codegen.module import GeneratedModule, fixed_while_running
from ..errors import BlockcError, Span
from ..ir import DiagramIR
from ..units import display_unit, unit_factor
from .protocol import (
    ERR_ACCESS_DENIED,
    ERR_OUT_OF_RANGE,
    ERR_WRITE_PROTECTED,
    ID_A2L_FILE,
    ID_A2L_NAME,
    XcpRefusal,
)

__all__ = ["EPK_ADDRESS", "Item", "MapMemory", "MemoryMap", "PARAMS_BASE", "SIGNALS_BASE",
           "memory_map"]

EPK_ADDRESS = 0x0000_0000
PARAMS_BASE = 0x0001_0000
SIGNALS_BASE = 0x0010_0000
SIZE = 8  # (every value is an IEEE double)


@dataclass(frozen=True)
class Item:
    """A parameter or a signal at its address."""

    name: str
    address: int
    unit: str  # the unit it is shown in ('' a number); its value is in SI
    factor: float  # the SI value of one `unit`
    what: str  # what it is, for the A2L's description (a block kind, "parameter")
    span: Span | None
    writable: bool = False  # a parameter a run can take while it goes (not a structural one,
    # which needs another compile, nor an FMU's)
    boolean: bool = False


@dataclass
class MemoryMap:
    name: str  # the diagram's
    epk: str
    params: list[Item] = field(default_factory=list)
    signals: list[Item] = field(default_factory=list)

    def find(self, address: int) -> Item | None:
        """The item whose 8 bytes start at `address` (None: unmapped)."""
        for items, base in ((self.params, PARAMS_BASE), (self.signals, SIGNALS_BASE)):
            index, rest = divmod(address - base, SIZE)
            if rest == 0 and 0 <= index < len(items):
                return items[index]
        return None


def memory_map(ir: DiagramIR, generated: GeneratedModule, types: dict[str, str]) -> MemoryMap:
    """The map of a compiled diagram: its IR, its generated module (its signal image, its
    text's hash for the EPK) and its signals' types (`Schedule.types`). A Program gives them
    (`program.ir`, `program.generated`, `program.schedule.types`), and so does the front half
    alone, without numba (`blockc a2l`)."""
    if not isinstance(generated, GeneratedModule):  # (a system's parts, a diagram's segments)
        raise BlockcError("a live run (XCP, the console) is of one kernel, not of parts "
                          "compiled apart: compile the program with parts=False")
    epk = f"blockc {ir.name} {content_hash(generated.source)}"
    mm = MemoryMap(ir.name, epk)
    fixed = fixed_while_running(ir, generated)  # (what a live run refuses to write)
    for i, name in enumerate(ir.param_values):  # (Program.params' order)
        unit = ir.param_unit(name)
        mm.params.append(Item(name, PARAMS_BASE + SIZE * i, unit, unit_factor(unit),
                              "parameter", ir.params[name].span,
                              writable=name not in fixed))
    shown = {item.name: item.unit for item in ir.logs if item.unit}
    image = generated.image.address
    named = [n for n in ir.nodes if not n.anonymous and n.name in image]
    for i, node in enumerate(named):
        unit = shown.get(node.name) or display_unit(ir.dims.get(node.name))
        mm.signals.append(Item(node.name, SIGNALS_BASE + SIZE * i, unit, unit_factor(unit),
                               node.kind, node.span, boolean=types.get(node.name) == "bool"))
    return mm


class MapMemory:
    """A memory map served to an XCP master (protocol.Memory): the EPK; the parameters'
    values now (`values()`, by name, SI), each write of them handed to `stage` as one request
    (name -> value: it checks them as `--set` does, raising BlockcError, and applies them at a
    frame boundary; None: no calibration, every write refused); the signals' latest
    frame-consistent sample (`signals()`, by name; one missing reads as NaN)."""

    def __init__(self, mm: MemoryMap, a2l: str, values: Callable[[], dict[str, float]],
                 signals: Callable[[], dict[str, float]],
                 stage: Callable[[dict[str, float]], None] | None = None):
        self.map, self.a2l = mm, a2l
        self.values, self.signals, self.stage = values, signals, stage

    def _region(self, address: int, size: int) -> tuple[bytes, int] | None:
        """The bytes of the region `address .. address + size` lies in, and its start."""
        epk = self.map.epk.encode("ascii")
        regions = ((EPK_ADDRESS, lambda: epk, len(epk)),
                   (PARAMS_BASE, lambda: self._pack(self.map.params, self.values()),
                    SIZE * len(self.map.params)),
                   (SIGNALS_BASE, lambda: self._pack(self.map.signals, self.signals()),
                    SIZE * len(self.map.signals)))
        for base, data, length in regions:
            if base <= address and address + size <= base + length:
                return data(), base
        return None

    @staticmethod
    def _pack(items: list[Item], values: dict[str, float]) -> bytes:
        return struct.pack(f"<{len(items)}d", *(values.get(i.name, math.nan) for i in items))

    def read(self, address: int, size: int) -> bytes:
        found = self._region(address, size)
        if found is None:
            raise XcpRefusal(ERR_ACCESS_DENIED)
        data, base = found
        return data[address - base:address - base + size]

    def write(self, address: int, data: bytes) -> None:
        if self._region(address, len(data)) is None:
            raise XcpRefusal(ERR_ACCESS_DENIED)
        first = self.map.find(address)
        if self.stage is None or first is None or first not in self.map.params \
                or len(data) % SIZE:
            raise XcpRefusal(ERR_WRITE_PROTECTED)  # (a signal, the EPK, part of a value)
        index = self.map.params.index(first)
        items = self.map.params[index:index + len(data) // SIZE]
        if not all(item.writable for item in items):
            raise XcpRefusal(ERR_WRITE_PROTECTED)
        values = struct.unpack(f"<{len(items)}d", data)
        try:
            self.stage(dict(zip((i.name for i in items), values, strict=True)))
        except BlockcError:
            raise XcpRefusal(ERR_OUT_OF_RANGE) from None

    def identification(self, kind: int) -> bytes:
        if kind == ID_A2L_NAME:
            return self.map.name.encode("ascii")
        if kind == ID_A2L_FILE:
            return self.a2l.encode("ascii")
        return b""
