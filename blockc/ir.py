"""The elaborated diagram: a flat list of block nodes wired by hierarchical signal names.

Expressions in the IR reference signals (`Sig`) and parameters (`Par`) by their full hierarchical
names (`ctl.pi.kp`). A subtree without `Sig` is constant for a run: literals fold at elaboration,
parameter subtrees become slots of the run's parameter vector, so changing a parameter value does
not change the generated code.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from .errors import Span
from .units import Dim

if TYPE_CHECKING:
    from .blocks.base import Block

__all__ = [
    "IExpr", "Const", "Sig", "Par", "Bin", "Un", "Fn", "Reduce", "Each", "PerInstance", "Node",
    "Replica", "ParamDecl",
    "LogItem", "Task",
    "DiagramIR", "Schedule", "resolve_path", "signals_in", "expr_key", "params_in", "REAL", "BOOL",
]

REAL = "real"
BOOL = "bool"


@dataclass(frozen=True)
class IExpr:
    span: Span


@dataclass(frozen=True)
class Const(IExpr):
    value: float | bool
    dim: Dim | None = None


@dataclass(frozen=True)
class Sig(IExpr):
    name: str


@dataclass(frozen=True)
class Par(IExpr):
    name: str


@dataclass(frozen=True)
class Bin(IExpr):
    op: str
    left: IExpr
    right: IExpr


@dataclass(frozen=True)
class Un(IExpr):
    op: str
    operand: IExpr


@dataclass(frozen=True)
class Fn(IExpr):
    func: str
    args: tuple[IExpr, ...]


@dataclass(frozen=True)
class Reduce(IExpr):
    """sum/min/max/mean over the instances of a replicated signal (`sum(cyl[*].torque)`)."""

    op: str
    args: tuple[IExpr, ...]


@dataclass(frozen=True)
class Each(Sig):
    """In a replicated node's template: the same instance's element of a replicated signal
    (`name` is instance 0's signal; the code reads element i of the loop)."""


@dataclass(frozen=True)
class PerInstance(IExpr):
    """In a template: a constant expression that differs between instances (one per instance,
    in order); the code reads element i of a vector of parameter slots."""

    values: tuple[IExpr, ...]


def _children(e: IExpr) -> tuple[IExpr, ...]:
    if isinstance(e, Bin):
        return (e.left, e.right)
    if isinstance(e, Un):
        return (e.operand,)
    if isinstance(e, Fn | Reduce):
        return e.args
    return ()


def expr_key(e: IExpr) -> tuple:
    """Structural identity of an expression, ignoring source positions."""
    if isinstance(e, Const):
        return ("c", type(e.value).__name__, e.value)
    if isinstance(e, Par):
        return ("p", e.name)
    if isinstance(e, Sig):
        return ("s", e.name)
    if isinstance(e, Bin):
        return ("b", e.op, expr_key(e.left), expr_key(e.right))
    if isinstance(e, Un):
        return ("u", e.op, expr_key(e.operand))
    if isinstance(e, Fn):
        return ("f", e.func, *[expr_key(a) for a in e.args])
    if isinstance(e, Reduce):
        return ("r", e.op, *[expr_key(a) for a in e.args])
    if isinstance(e, PerInstance):
        return ("v", *[expr_key(a) for a in e.values])
    raise TypeError(e)


def signals_in(e: IExpr) -> list[str]:
    """Signal names referenced by `e`, in first-use order, without repeats."""
    out: dict[str, None] = {}

    def walk(x: IExpr) -> None:
        if isinstance(x, Sig):
            out[x.name] = None
        for c in _children(x):
            walk(c)

    walk(e)
    return list(out)


def params_in(e: IExpr) -> list[str]:
    out: dict[str, None] = {}

    def walk(x: IExpr) -> None:
        if isinstance(x, Par):
            out[x.name] = None
        for c in _children(x):
            walk(c)

    walk(e)
    return list(out)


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


@dataclass
class Node:
    """One block of the flat diagram. Its (single) output is the signal `name`."""

    id: int
    name: str
    block: Block
    inputs: dict[str, IExpr]  # port -> expression (signals and constants)
    params: dict[str, IExpr]  # run-time numeric parameters (constant expressions)
    statics: dict[str, Any]  # compile-time values (counts, modes, table data)
    span: Span
    arg_spans: dict[str, Span] = field(default_factory=dict)
    text: str = ""  # the statement re-rendered from the tree (for comments and listings)
    out_type: str = REAL
    anonymous: bool = False  # a block call nested inside an expression
    unit: str = ""  # the diagram or subsystem whose text defines this node
    task: int | None = None  # the multi-rate or event task the node runs in (None: every frame)
    after: list[str] = field(default_factory=list)  # signals it must follow (an event's detector)
    rep: tuple[int, int] | None = None  # (replica, instance position) inside a for loop
    home: str = ""  # in a system, the part's prefix ("plant."): `name` without it is the
    # name within its own diagram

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
    # a system (blockc/system.py): one I/O bus per part, and the channels copied between them
    buses: int = 1
    bus_names: list[str] = field(default_factory=list)  # the parts' prefixes, in bus order
    links: list[tuple[int, int]] = field(default_factory=list)  # (input slot, output slot)
    hardware: bool = False  # a hardware kernel: the I/O unit's exchange at every frame's end

    def resolve(self, path: str) -> str | None:
        return resolve_path(path, self.instance_outputs, self.signals)


@dataclass
class Schedule:
    """The sorted diagram (made by `schedule.schedule`)."""

    order: list[Node]  # the outputs phase, in evaluation order
    path: list[Node]  # the continuous path: re-evaluated at each Runge-Kutta stage
    types: dict[str, str]  # signal -> real | bool
    graph: Any = None  # the networkx feedthrough graph (dropped once sorted)
    groups: dict[int, Any] = field(default_factory=dict)  # looped replicas (grouping.Group)
