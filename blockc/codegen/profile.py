"""An instrumented kernel for `blockc profile`: the cycle counter read after every block.

The generated frame is the same code with, after each block's lines (and after the non-block
code of a frame: the loop and its task flags, the log, the integration arithmetic, the finiteness
check), a mark: the cycles since the previous mark are added to that section's counter, and its
count of marks to another. A section is a block in one phase (outputs, the Runge-Kutta stages,
the discrete update), so one compile gives every view (per block, per subsystem instance, per
definition, per block family, per phase); `blockc.profiling` aggregates them. Before the first
frame the kernel marks an empty section a few dozen times, which measures what one mark costs;
the report subtracts it from every section.

A mark is a read of the cycle counter and two additions, between blocks that take a few
nanoseconds each: the profiled frame is slower than the real one, and the compiler cannot
interleave neighbouring blocks' instructions across a mark. The shares are what to read.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..ir import Node
from .emitter import Emitter

__all__ = ["CALIBRATION_MARKS", "VIEWS", "Profiler", "Section"]

CALIBRATION_MARKS = 64  # marks of the empty section before the first frame
PROFILE_ARGS = ("PROF", "PROFN")  # int64 arrays: cycles and marks per section

# how sections are grouped: a view's name -> what it groups by
VIEWS = {
    "instance": "subsystem instance (a for loop's instances as one, name[*])",
    "block": "block (each signal's block, over its phases)",
    "subsystem": "definition: the diagram or subsystem that holds the block",
    "family": "block family (INT, TAB1, EXPR, ...)",
    "phase": "phase of the frame (outputs, Runge-Kutta stages, update, log, frame, checks)",
}


@dataclass(frozen=True)
class Section:
    """What a profile counter measures."""

    phase: str  # "outputs", "stages", "update", "log", "frame", "checks", "timer"
    node: str | None = None  # the block's signal name (None: code of the frame itself)
    kind: str = ""  # the block's family (INT, TAB1, EXPR, ...)
    defined_in: str = ""  # the diagram or subsystem definition that holds it
    what: str = ""  # for code of the frame itself: what it is
    looped: int = 0  # instances of its for loop (0: not in one)


class Profiler:
    def __init__(self) -> None:
        self.sections: list[Section] = []
        self._index: dict[Section, int] = {}

    def _section(self, section: Section) -> int:
        if section not in self._index:
            self._index[section] = len(self.sections)
            self.sections.append(section)
        return self._index[section]

    def mark(self, e: Emitter, section: Section, after: str | None = None) -> None:
        i = self._section(section)
        clock = f"cycles_after_({after})" if after else "cycles_()"
        e(f"_t1 = {clock}", f"PROF[{i}] += _t1 - _t0", f"PROFN[{i}] += 1", "_t0 = _t1")

    def block(self, e: Emitter, phase: str, node: Node, looped: int, output: str) -> None:
        """The mark after a block's lines, once its `output` (variable) is computed."""
        self.mark(e, Section(phase, node.name, node.kind, node.defined_in, looped=looped),
                  output)

    def frame_code(self, e: Emitter, phase: str, what: str) -> None:
        self.mark(e, Section(phase, what=what))

    def start(self, e: Emitter) -> None:
        """Before the first frame: the clock's origin, and the cost of a mark."""
        e("_t0 = cycles_()", f"for _c in range({CALIBRATION_MARKS}):")
        with e.indent():
            self.mark(e, Section("timer", what="an empty mark"))
