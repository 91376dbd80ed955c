"""Expressions of the IR: literals, signals, parameters and the operations over them.

Expressions reference signals (`Sig`) and parameters (`Par`) by their full hierarchical names
(`ctl.pi.kp`). A subtree without `Sig` is constant for a run: literals fold at elaboration,
parameter subtrees become slots of the run's parameter vector, so changing a parameter value does
not change the generated code.

Every node has generic `children()` and `rebuild(children)`, so a pass over expressions is one
function over `walk` or `transform`, not a chain of isinstance tests. What an operation means
(its types, dimensions, value and code) is in one table, `blockc.ir.ops`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields, replace
from functools import cache

from ..errors import Span
from ..units import Dim

__all__ = [
    "BOOL", "REAL", "IExpr", "Literal", "Sig", "Each", "Par", "Bin", "Un", "Fn", "Reduce",
    "PerInstance", "walk", "transform", "signals_in", "params_in", "expr_key", "render",
]

REAL = "real"
BOOL = "bool"


@cache
def _child_fields(cls: type) -> tuple[tuple[str, bool], ...]:
    """(field name, holds a tuple) for the fields of `cls` that hold sub-expressions."""
    out = []
    for f in fields(cls):
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", "")
        if kind == "IExpr":
            out.append((f.name, False))
        elif kind.startswith("tuple[IExpr"):
            out.append((f.name, True))
    return tuple(out)


@dataclass(frozen=True)
class IExpr:
    span: Span

    def children(self) -> tuple[IExpr, ...]:
        """The sub-expressions, in order."""
        out: list[IExpr] = []
        for name, many in _child_fields(type(self)):
            value = getattr(self, name)
            out.extend(value) if many else out.append(value)
        return tuple(out)

    def rebuild(self, children: tuple[IExpr, ...]) -> IExpr:
        """The same node over other sub-expressions (as many as `children()` gives)."""
        changes, at = {}, 0
        for name, many in _child_fields(type(self)):
            n = len(getattr(self, name)) if many else 1
            part = children[at:at + n]
            changes[name] = tuple(part) if many else part[0]
            at += n
        return replace(self, **changes) if changes else self

    def shape(self) -> tuple:
        """The node without its children and position: its kind and own fields (`("Bin", "+")`).
        Two nodes of one shape over the same children are the same expression."""
        children = {name for name, _ in _child_fields(type(self))}
        return (type(self).__name__, *(getattr(self, f.name) for f in fields(self)
                                       if f.name != "span" and f.name not in children))

    def key(self) -> tuple:
        """Structural identity, ignoring source positions."""
        own = []
        for f in fields(self):
            if f.name == "span":
                continue
            value = getattr(self, f.name)
            if isinstance(value, IExpr):
                value = value.key()
            elif isinstance(value, tuple) and value and isinstance(value[0], IExpr):
                value = tuple(v.key() for v in value)
            own.append(value)
        return (type(self).__name__, *own)


@dataclass(frozen=True)
class Literal(IExpr):
    """A number or a boolean written in the diagram (or folded from literals), in SI units."""

    value: float | bool
    dim: Dim | None = None

    def children(self) -> tuple[IExpr, ...]:
        return ()

    def key(self) -> tuple:
        # the type tells true from 1.0; the dimension does not change the number
        return ("Literal", type(self.value).__name__, self.value)


@dataclass(frozen=True)
class Sig(IExpr):
    name: str


@dataclass(frozen=True)
class Each(Sig):
    """In a replicated node's template: the same instance's element of a replicated signal
    (`name` is instance 0's signal; the code reads element i of the loop)."""


@dataclass(frozen=True)
class Par(IExpr):
    name: str


@dataclass(frozen=True)
class Bin(IExpr):
    op: str  # a binary operator of blockc.ir.ops.BINARY
    left: IExpr
    right: IExpr

    def children(self) -> tuple[IExpr, ...]:  # (the generic one, spelled out: the commonest)
        return (self.left, self.right)


@dataclass(frozen=True)
class Un(IExpr):
    op: str  # a unary operator of blockc.ir.ops.UNARY
    operand: IExpr

    def children(self) -> tuple[IExpr, ...]:
        return (self.operand,)


@dataclass(frozen=True)
class Fn(IExpr):
    func: str  # a function of blockc.ir.ops.FUNCTIONS
    args: tuple[IExpr, ...]

    def children(self) -> tuple[IExpr, ...]:
        return self.args


@dataclass(frozen=True)
class Reduce(IExpr):
    """sum/min/max/mean over the instances of a replicated signal (`sum(cyl[*].torque)`)."""

    op: str
    args: tuple[IExpr, ...]


@dataclass(frozen=True)
class PerInstance(IExpr):
    """In a template: a constant expression that differs between instances (one per instance,
    in order); the code reads element i of a vector of parameter slots."""

    values: tuple[IExpr, ...]


def walk(e: IExpr) -> Iterator[IExpr]:
    """Every node of `e`, parents before children, left to right (without recursion, so a
    deep expression cannot exhaust Python's stack)."""
    todo = [e]
    while todo:
        x = todo.pop()
        yield x
        todo.extend(reversed(x.children()))


def transform(e: IExpr, fn: Callable[[IExpr], IExpr]) -> IExpr:
    """`e` rebuilt bottom-up, each node replaced by `fn` of it (over its transformed children)."""
    children = e.children()
    if children:
        e = e.rebuild(tuple(transform(c, fn) for c in children))
    return fn(e)


def signals_in(e: IExpr) -> list[str]:
    """Signal names referenced by `e`, in first-use order, without repeats."""
    return list(dict.fromkeys(x.name for x in walk(e) if isinstance(x, Sig)))


def params_in(e: IExpr) -> list[str]:
    return list(dict.fromkeys(x.name for x in walk(e) if isinstance(x, Par)))


def expr_key(e: IExpr) -> tuple:
    """Structural identity of an expression, ignoring source positions."""
    return e.key()


def render(e: IExpr) -> str:
    """An expression as text of validated names, numbers and operators (for comments of the
    generated code: no text of a user's file reaches it otherwise)."""
    if isinstance(e, Literal):
        v = e.value
        if isinstance(v, bool):
            return "true" if v else "false"
        whole = math.isfinite(v) and float(v).is_integer() and abs(v) < 1e16
        return str(int(v)) if whole else repr(float(v))
    if isinstance(e, Sig | Par):
        return e.name
    if isinstance(e, Bin):
        return f"{_operand(e.left)} {e.op} {_operand(e.right)}"
    if isinstance(e, Un):
        return f"not {_operand(e.operand)}" if e.op == "not" else f"{e.op}{_operand(e.operand)}"
    if isinstance(e, Fn | Reduce):
        name = e.func if isinstance(e, Fn) else e.op
        return f"{name}({', '.join(render(a) for a in e.args)})"
    if isinstance(e, PerInstance):
        return "[" + ", ".join(render(v) for v in e.values) + "]"
    raise TypeError(e)


def _operand(e: IExpr) -> str:
    text = render(e)
    return f"({text})" if isinstance(e, Bin) else text
