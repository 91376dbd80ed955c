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

from dataclasses import dataclass, field

from ..build.cache import content_hash
from ..codegen.module import GeneratedModule
from ..errors import Span
from ..ir import DiagramIR
from ..units import display_unit, unit_factor

__all__ = ["EPK_ADDRESS", "Item", "MemoryMap", "PARAMS_BASE", "SIGNALS_BASE", "memory_map"]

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
    writable: bool = False  # a tunable parameter (a structural one recompiles: read-only)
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
    epk = f"blockc {ir.name} {content_hash(generated.source)}"
    mm = MemoryMap(ir.name, epk)
    for i, name in enumerate(ir.param_values):  # (Program.params' order)
        unit = ir.param_unit(name)
        mm.params.append(Item(name, PARAMS_BASE + SIZE * i, unit, unit_factor(unit),
                              "parameter", ir.params[name].span,
                              writable=name not in ir.structural))
    shown = {item.name: item.unit for item in ir.logs if item.unit}
    image = generated.image.address
    named = [n for n in ir.nodes if not n.anonymous and n.name in image]
    for i, node in enumerate(named):
        unit = shown.get(node.name) or display_unit(ir.dims.get(node.name))
        mm.signals.append(Item(node.name, SIGNALS_BASE + SIZE * i, unit, unit_factor(unit),
                               node.kind, node.span, boolean=types.get(node.name) == "bool"))
    return mm
