"""IR expressions -> Python source. Only generated names, numeric literals and helper names are
ever emitted; constant subtrees that involve parameters become slots of the parameter vector."""

from __future__ import annotations

import math

from ..ir import BOOL, REAL, Each, IExpr, Literal, PerInstance, Reduce, Sig, expr_key, walk
from ..ir.ops import REDUCTIONS, operator_of
from ..passes.typecheck import ExprTyper

__all__ = ["literal", "SlotTable", "IntTable", "ExprCompiler"]


def literal(value: float | bool) -> str:
    if isinstance(value, bool):
        return "True" if value else "False"
    v = float(value)
    if math.isnan(v):
        return "math.nan"
    if math.isinf(v):
        return "math.inf" if v > 0 else "(-math.inf)"
    text = repr(v)
    return f"({text})" if v < 0 or text.startswith("-") else text


class IntTable:
    """Integers of the instances of a replicated subsystem (I/O channels, noise streams), read
    by the loop from the kernel's int64 array TI at element `base + i`."""

    def __init__(self) -> None:
        self.values: list[int] = []
        self._index: dict[tuple[int, ...], int] = {}

    def add(self, values: list[int] | tuple[int, ...]) -> int:
        key = tuple(int(v) for v in values)
        if key not in self._index:
            self._index[key] = len(self.values)
            self.values.extend(key)
        return self._index[key]


class SlotTable:
    """Run-time constants: each distinct parameter expression gets one slot of P."""

    def __init__(self) -> None:
        self.exprs: list[IExpr] = []
        self._index: dict[tuple, int] = {}

    def slot(self, e: IExpr) -> str:
        key = expr_key(e)
        if key not in self._index:
            self._index[key] = len(self.exprs)
            self.exprs.append(e)
        return f"p{self._index[key]}"

    def scalar_slots(self) -> list[int]:
        """The slots read into locals at the start of `run` (not the per-instance vectors)."""
        in_vector = {i for key, base in self._index.items() if key[0] == "vector"
                     for i in range(base, base + len(key) - 1)}
        return [i for i in range(len(self.exprs)) if i not in in_vector]

    def vector(self, values: tuple[IExpr, ...]) -> int:
        """Consecutive slots holding one value per instance; returns the first."""
        key = ("vector", *[expr_key(v) for v in values])
        if key not in self._index:
            self._index[key] = len(self.exprs)
            self.exprs.extend(values)
        return self._index[key]


def _has_signal(e: IExpr) -> bool:
    return any(isinstance(x, Sig) for x in walk(e))


class ExprCompiler:
    def __init__(self, typer: ExprTyper, sig_var: dict[str, str], slots: SlotTable,
                 array_var: dict[str, str] | None = None,
                 vectors: dict[tuple[str, ...], str] | None = None):
        self.typer = typer
        self.sig_var = sig_var
        self.slots = slots
        self.array_var = array_var or {}  # a template's signal -> its array (`Each`)
        self.vectors = vectors or {}  # every instance's signal, in order -> their array
        # Inside a loop over instances: template signals already computed in this iteration,
        # read from the local that holds them rather than from their array.
        self.local_each: dict[str, str] = {}

    def real(self, e: IExpr) -> str:
        """Code of `e` as a number (a condition becomes 1.0 or 0.0)."""
        code = self.code(e)
        return f"(1.0 if {code} else 0.0)" if self.typer.type_of(e) == BOOL else code

    def typed(self, e: IExpr, want: str) -> str:
        if want == REAL:
            return self.real(e)
        return self.code(e)

    def code(self, e: IExpr) -> str:
        if isinstance(e, Literal):
            return literal(e.value)
        if isinstance(e, Each):  # inside the loop over a replica's instances
            return self.local_each.get(e.name) or f"{self.array_var[e.name]}[i]"
        if isinstance(e, PerInstance):
            base = self.slots.vector(e.values)
            code = f"P[{base} + i]"
            return f"({code} != 0.0)" if self.typer.type_of(e) == BOOL else code
        if not _has_signal(e):
            slot = self.slots.slot(e)  # P holds numbers: a constant condition is stored as 1/0
            return f"({slot} != 0.0)" if self.typer.type_of(e) == BOOL else slot
        if isinstance(e, Sig):
            return self.sig_var[e.name]
        if isinstance(e, Reduce):
            return self.reduce(e)
        op = operator_of(e)
        args = e.children()
        as_code = self.code if op.operands == BOOL else self.real
        return op.emit(tuple(as_code(a) for a in args), args)

    def reduce(self, e: Reduce) -> str:
        """A reduction over instances, in index order (the sum's rounding is fixed)."""
        r = REDUCTIONS[e.op]
        vector = self.vector_of(e)
        if vector is not None:
            return f"{r.vector}({vector})"
        terms = [self.real(a) for a in e.args]
        acc = terms[0]
        for t in terms[1:]:
            acc = r.pair(acc, t)
        return f"({acc} / {float(len(terms))!r})" if r.mean else acc

    def vector_of(self, e: Reduce) -> str | None:
        """The array holding every argument in order, if they are one replicated signal."""
        if not all(isinstance(a, Sig) for a in e.args):
            return None
        return self.vectors.get(tuple(a.name for a in e.args))  # type: ignore[attr-defined]
