"""The state of one elaboration, passed explicitly to every function of this package.

`ElabContext` holds what elaboration builds (nodes, signals, parameters, tasks, replicas, logs,
errors) and where it is (the definition whose text is being read, the task and the replica
instance its statements belong to, the node whose arguments are being lowered). `at(...)` moves
into a position for the statements of a `with` block and back out after them.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from ..blocks import Block
from ..errors import BlockcError, Note, Span
from ..ir import IExpr, Node, ParamDecl, Replica, Task, params_in
from ..limits import MAX_BLOCKS, LimitError
from ..units import Quantity
from .consteval import ParamEvaluator

if TYPE_CHECKING:  # (a type only: the loader brings the parser, and lark, which a
    # warm start never needs)
    from ..syntax.loader import Loader

__all__ = ["ElabContext"]


def chain_text(names: list[str] | tuple[str, ...], ends: int = 4) -> str:
    """`top -> a -> b`, its middle left out when it is long (a chain can be thousands long)."""
    if len(names) > 2 * ends + 1:
        names = [*names[:ends], f"... ({len(names) - 2 * ends} more)", *names[-ends:]]
    return " -> ".join(names)


@dataclass
class ElabContext:
    loader: Loader
    overrides: Mapping[str, Quantity]
    frame_override: float | None = None
    # ---- what elaboration builds
    nodes: list[Node] = field(default_factory=list)
    signals: dict[str, int] = field(default_factory=dict)  # signal -> node id
    signal_spans: dict[str, Span] = field(default_factory=dict)
    params: dict[str, ParamDecl] = field(default_factory=dict)
    structural: set[str] = field(default_factory=set)  # parameters that shape the code
    # (full path, where, the unit it is shown in and where that is written, if given)
    logs: list[tuple[str, Span, tuple[str, Span] | None]] = field(default_factory=list)
    errors: list[BlockcError] = field(default_factory=list)
    failed: set[str] = field(default_factory=set)  # signals whose definition had an error
    instance_outputs: dict[str, list[str]] = field(default_factory=dict)  # "loop.ctl" -> ["u"]
    tasks: list[Task] = field(default_factory=list)
    replicas: list[Replica] = field(default_factory=list)
    anonymous: int = 0  # block calls inside expressions so far (their names count them)
    # ---- where elaboration is
    defined_in: str = ""  # the diagram or subsystem whose text is being elaborated
    caller: str = ""  # the definition that instantiates it
    task: int | None = None  # the task whose statements are being elaborated
    rep: tuple[int, int] | None = None  # (replica, instance position) being elaborated
    owner: str | None = None  # the node whose arguments are being lowered
    in_param: str | None = None  # the parameter whose value is being lowered
    check_dims: bool = True  # False inside `e as unit` (an empirical law's inside)
    # the diagram, then the subsystem instances being elaborated in it: (name, where it is
    # called, or the diagram's name)
    chain: tuple[tuple[str, Span], ...] = ()

    def __post_init__(self) -> None:
        self.evaluator = ParamEvaluator(self.params, self.overrides)

    @contextmanager
    def at(self, **position: Any) -> Iterator[None]:
        """Elaborate the statements of the `with` block at `position` (`task=`, `rep=`,
        `owner=`, `defined_in=`, `caller=`), then return to where elaboration was."""
        saved = {name: getattr(self, name) for name in position}
        for name, value in position.items():
            setattr(self, name, value)
        try:
            yield
        finally:
            for name, value in saved.items():
                setattr(self, name, value)

    def report(self, exc: BlockcError) -> None:
        """Keep a mistake and go on elaborating; a limit passed stops elaboration at once."""
        if isinstance(exc, LimitError):
            raise exc
        self.errors.append(exc)

    def next_anonymous(self) -> int:
        self.anonymous += 1
        return self.anonymous

    def add_node(self, name: str, block: Block, inputs: dict[str, IExpr],
                 params: dict[str, IExpr], statics: dict[str, Any], span: Span,
                 arg_spans: dict[str, Span], text: str, *, anonymous: bool = False,
                 defined_in: str | None = None) -> Node:
        """A node for signal `name`, in the current task and replica instance."""
        if len(self.nodes) >= MAX_BLOCKS:
            chain = chain_text([name for name, _ in self.chain])
            raise LimitError(
                f"the diagram elaborates to more than {MAX_BLOCKS} blocks (docs/language.md, "
                f"\"Limits\"), here in {chain}", span,
                [Note(f"{name} is instantiated here", where)
                 for name, where in self.chain[1:][-3:]])
        node = Node(len(self.nodes), name, block, inputs, params, statics, span, arg_spans,
                    text, anonymous=anonymous,
                    defined_in=self.defined_in if defined_in is None else defined_in,
                    task=self.task, rep=self.rep, checked_dims=self.check_dims)
        if self.task is not None and self.tasks[self.task].event:
            node.after.append(self.tasks[self.task].event)  # an event's nodes follow its detector
        self.nodes.append(node)
        self.signals[name] = node.id
        self.signal_spans[name] = span
        return node

    def mark_structural(self, e: IExpr) -> None:
        """Parameters reached from `e` shape the generated code: changing them recompiles."""
        todo = params_in(e)
        while todo:
            p = todo.pop()
            if p in self.structural:
                continue
            self.structural.add(p)
            todo.extend(params_in(self.params[p].expr))
