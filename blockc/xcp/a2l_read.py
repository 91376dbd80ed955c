"""Reading an A2L file back into a memory map: what a master (the console's `--attach`) needs
of the program a server serves, taken from the A2L it uploads by GET_ID.

`read_a2l(text)` takes the MODULE's name, the EPK, every CHARACTERISTIC of a single value (a
parameter: its address, its unit and factor from its COMPU_METHOD, READ_ONLY or not) and every
MEASUREMENT (a signal: the same, at its ECU_ADDRESS), and the events of the XCP IF_DATA with
their cycles, so the frame time is the frame event's. A COMPU_METHOD is IDENTICAL or LINEAR
(`phys = a * value + b`, b = 0: the display unit is 1/a of the value's); any other, or a
file without a MODULE, is a BlockcError naming what it is. The grammar is the standard's
(ASAM MCD-2 MC): tokens, quoted strings, comments, and /begin ... /end blocks.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from ..errors import BlockcError, clip
from .memory import Item, MemoryMap

__all__ = ["A2lEvent", "A2lProgram", "read_a2l"]

_TOKEN = re.compile(r'"(?:[^"\\]|\\.)*"|/\*.*?\*/|//[^\n]*|\S+', re.S)
# an event's cycle unit, as IF_DATA XCP numbers it (UNIT_1NS = 0 ... UNIT_1S = 9)
_CYCLE_UNITS = {i: 10.0 ** (i - 9) for i in range(10)}


@dataclass(frozen=True)
class A2lEvent:
    name: str
    number: int
    period: float  # s (0: not periodic, an `on` event)


@dataclass
class A2lProgram:
    map: MemoryMap
    events: list[A2lEvent] = field(default_factory=list)

    @property
    def frame(self) -> float:
        """The frame time: the cycle of the frame event (the first periodic one)."""
        periodic = [e.period for e in self.events if e.period > 0]
        if not periodic:
            raise BlockcError("the A2L's XCP section has no periodic event: no frame time")
        return min(periodic)


def _tokens(text: str) -> list[str]:
    return [t for t in _TOKEN.findall(text) if not t.startswith(("/*", "//"))]


def _unquote(token: str) -> str:
    return token[1:-1] if token.startswith('"') else token


def _blocks(tokens: list[str], kind: str) -> list[list[str]]:
    """The tokens inside each `/begin KIND ... /end KIND`, nested blocks included."""
    out, i = [], 0
    while i < len(tokens) - 1:
        if tokens[i] == "/begin" and tokens[i + 1] == kind:
            depth, j = 1, i + 2
            while j < len(tokens) and depth:
                if tokens[j] == "/begin":
                    depth += 1
                elif tokens[j] == "/end":
                    depth -= 1
                j += 1
            out.append(tokens[i + 2:j - 1])
            i = j
        else:
            i += 1
    return out


def _number(token: str) -> float:
    try:
        return float(int(token, 0)) if token.lower().startswith("0x") else float(token)
    except ValueError:
        raise BlockcError(f"the A2L has {token!r} where a number belongs") from None


def _units(tokens: list[str]) -> dict[str, tuple[str, float]]:
    """Each COMPU_METHOD's (display unit, factor: the SI value of one display unit)."""
    methods = {}
    for block in _blocks(tokens, "COMPU_METHOD"):
        name, _, kind, _, unit = _shaped("COMPU_METHOD", block, 5)[:5]
        unit = _unquote(unit)
        if kind == "IDENTICAL":
            methods[name] = (unit, 1.0)
        elif kind == "LINEAR" and "COEFFS_LINEAR" in block:
            at = block.index("COEFFS_LINEAR")
            a, b = (_number(x) for x in _shaped("COMPU_METHOD", block, at + 3)[at + 1:at + 3])
            if not (a != 0 and math.isfinite(a)) or b != 0:
                raise BlockcError(f"COMPU_METHOD {name}: only phys = a * value (a != 0) is "
                                  "read here")
            methods[name] = (unit, 1.0 / a)
        else:
            raise BlockcError(f"COMPU_METHOD {name} is {kind}: only IDENTICAL and LINEAR are "
                              "read here")
    return methods


def _address(token: str) -> int:
    value = _number(token)
    if not (0 <= value < 1 << 32 and value == int(value)):
        raise BlockcError(f"the A2L has the address {token!r}: not one of 32 bits")
    return int(value)


def _shaped(kind: str, block: list[str], length: int) -> list[str]:
    """`block` if it has its first `length` fields; a BlockcError naming it otherwise."""
    if len(block) < length:
        name = block[0] if block else "(no name)"
        raise BlockcError(f"the A2L's {kind} {clip(name)} is too short: a field is missing")
    return block


def read_a2l(text: str) -> A2lProgram:
    tokens = _tokens(text)
    modules = _blocks(tokens, "MODULE")
    if not modules or not modules[0]:
        raise BlockcError("the A2L has no MODULE")
    module = modules[0]
    units = _units(module)
    epk = ""
    for block in _blocks(module, "MOD_PAR"):
        if "EPK" in block:
            epk = _unquote(_shaped("MOD_PAR", block, block.index("EPK") + 2)[
                block.index("EPK") + 1])
    mm = MemoryMap(module[0], epk)
    for block in _blocks(module, "CHARACTERISTIC"):
        name, _, kind, address, _, _, compu = _shaped("CHARACTERISTIC", block, 7)[:7]
        if kind != "VALUE":
            continue  # (a curve or a map: not a parameter of blockc's)
        unit, factor = units.get(compu, ("", 1.0))
        mm.params.append(Item(name, _address(address), unit, factor, "parameter", None,
                              writable="READ_ONLY" not in block))
    for block in _blocks(module, "MEASUREMENT"):
        name, what, _, compu = _shaped("MEASUREMENT", block, 4)[:4]
        if "ECU_ADDRESS" not in block:
            continue
        at = block.index("ECU_ADDRESS") + 1
        address = _address(_shaped("MEASUREMENT", block, at + 1)[at])
        unit, factor = units.get(compu, ("", 1.0))
        mm.signals.append(Item(name, address, unit, factor, _unquote(what), None))
    events = []
    for block in _blocks(module, "EVENT"):
        # "name" "short name" number DAQ max_lists cycle unit priority
        name, _, number, _, _, cycle, unit = _shaped("EVENT", block, 7)[:7]
        period = _number(cycle) * _CYCLE_UNITS.get(int(_number(unit)), 0.0) \
            if math.isfinite(_number(unit)) else 0.0
        if not math.isfinite(_number(number)):
            raise BlockcError(f"the A2L's EVENT {clip(name)} has no number")
        events.append(A2lEvent(_unquote(name), int(_number(number)), period))
    return A2lProgram(mm, sorted(events, key=lambda e: e.number))
