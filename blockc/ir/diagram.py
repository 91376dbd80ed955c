"""The elaborated diagram: a flat list of block nodes wired by hierarchical signal names, its
parameters, tasks and replicas, and the schedule the sorting pass makes of it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..errors import Span
from ..units import Dim, display_unit
from .exprs import REAL, IExpr

__all__ = ["CHECK_FINITE", "METHODS", "ParamDecl", "Node", "Task", "Replica", "LogItem",
           "DiagramIR", "Schedule", "resolve_path"]

# The integration methods of continuous states (DiagramIR.method; codegen/methods.py emits them).
METHODS = ("euler", "ab2", "rk2", "rk4")
# What a kernel checks finite at the end of each frame: the states (a fault that grows through
# them; the default, nearly free), or every real signal (a NaN anywhere, found at its block).
CHECK_FINITE = ("states", "all")



def resolve_path(path: str, instance_outputs: dict[str, list[str]],
                 signals: dict[str, int]) -> str | None:
    """The signal a dotted path names (an instance with one output names that output)."""
    outs = instance_outputs.get(path)
    if outs is not None and len(outs) == 1:
        path = f"{path}.{outs[0]}"
    return path if path in signals else None


@dataclass
class ParamDecl:
    """A parameter of the diagram or of one subsystem instance (`ctl.kp`), tunable by `--set`."""

    name: str
    expr: IExpr  # over other parameters, already in their full names
    span: Span
    dim: Dim | None = None
    # the unit it is shown in: its `in bar`, else the unit its value is written in (`1500 rpm`),
    # else '' (its dimension's default: `DiagramIR.param_unit`)
    unit: str = ""
    unit_span: Span | None = None  # where `in bar` is written


@dataclass
class Node:
    """One block of the flat diagram. Its (single) output is the signal `name`."""

    id: int
    name: str
    block: Any  # its blocks.base.Block: the IR holds it, the block library defines it (ir
    # imports nothing above it)
    inputs: dict[str, IExpr]  # port -> expression (signals and constants)
    params: dict[str, IExpr]  # run-time numeric parameters (constant expressions)
    statics: dict[str, Any]  # compile-time values (counts, modes, table data)
    span: Span
    arg_spans: dict[str, Span] = field(default_factory=dict)
    text: str = ""  # the statement re-rendered from the tree (for comments and listings)
    out_type: str = REAL
    anonymous: bool = False  # a block call nested inside an expression
    defined_in: str = ""  # the diagram or subsystem whose text defines this node
    task: int | None = None  # the multi-rate or event task the node runs in (None: every frame)
    after: list[str] = field(default_factory=list)  # signals it must follow (an event's detector)
    rep: tuple[int, int] | None = None  # (replica, instance position) inside a for loop
    home: str = ""  # in a system, the part's prefix ("plant."): `name` without it is the
    # name within its own diagram
    checked_dims: bool = True  # False: a block call inside `e as unit` (its dimensions unchecked)

    @property
    def kind(self) -> str:
        return self.block.name


@dataclass
class Task:
    """A group of nodes that runs every N frames (`every`) or when an event happens (`on`)."""

    id: int
    kind: str  # "every" | "event"
    span: Span
    period: int = 1  # frames (every)
    offset: int = 0  # frames (every)
    period_time: float | None = None  # the period as written, when given as a time
    offset_time: float | None = None
    event: str | None = None  # the detector node's signal (event): < 0 no event, else frac
    period_span: Span | None = None  # where the period and the offset are written
    offset_span: Span | None = None
    rep: tuple[int, int] | None = None  # (replica, instance position) inside a for loop


@dataclass
class Replica:
    """One elaborated `for` loop: its instances, in order of the index values."""

    id: int
    var: str
    indices: list[int]
    span: Span
    prefix: str  # the scope the loop is written in ("" or "eng.")
    unrolled: str = ""  # why its instances are emitted one by one instead of as a loop


@dataclass(frozen=True)
class LogItem:
    name: str  # the signal
    span: Span | None
    label: str = ""  # what the user wrote (an instance name stands for its only output)
    unit: str = ""  # the unit it is shown in (`log p in bar`), else its dimension's default
    unit_span: Span | None = None


@dataclass
class DiagramIR:
    name: str
    file: str
    frame: float
    frame_span: Span | None
    method: str
    nodes: list[Node]
    signals: dict[str, int]  # signal name -> node id
    params: dict[str, ParamDecl]
    structural: set[str]  # parameters whose value shapes the generated code
    logs: list[LogItem]
    param_values: dict[str, float] = field(default_factory=dict)
    instance_outputs: dict[str, list[str]] = field(default_factory=dict)
    tasks: list[Task] = field(default_factory=list)
    replicas: list[Replica] = field(default_factory=list)
    # a system (blockc/passes/merge.py): one I/O bus per part, and the channels copied between them
    buses: int = 1
    bus_names: list[str] = field(default_factory=list)  # the parts' prefixes, in bus order
    links: list[tuple[int, int]] = field(default_factory=list)  # (input slot, output slot)
    hardware: bool = False  # a hardware kernel: the I/O unit's exchange at every frame's end
    # every signal's dimension (None: a bare number's, or not known; passes/dims.py)
    dims: dict[str, Dim | None] = field(default_factory=dict)

    def resolve(self, path: str) -> str | None:
        return resolve_path(path, self.instance_outputs, self.signals)

    def param_unit(self, name: str) -> str:
        """The unit parameter `name` is shown in ('' for a number)."""
        decl = self.params[name]
        return decl.unit or display_unit(decl.dim)


@dataclass
class Schedule:
    """The sorted diagram (made by `blockc.passes.schedule`)."""

    order: list[Node]  # the outputs phase, in evaluation order
    path: list[Node]  # the continuous path: re-evaluated at each Runge-Kutta stage
    types: dict[str, str]  # signal -> real | bool
    graph: Any = None  # the networkx feedthrough graph (dropped once sorted)
    groups: dict[int, Any] = field(default_factory=dict)  # looped replicas (passes.grouping.Group)
