"""IR expressions -> Python source. Only generated names, numeric literals and helper names are
ever emitted; constant subtrees that involve parameters become slots of the parameter vector."""

from __future__ import annotations

import math

from ..ir import BOOL, REAL, Each, IExpr, Literal, PerInstance, Reduce, Sig, expr_key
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
        # a slot read from P where it is used (`P[3]`), not from a local loaded once (`p3`):
        # a part's (codegen/part.py)
        self.read_in_place = False

    def slot(self, e: IExpr) -> str:
        key = expr_key(e)
        if key not in self._index:
            self._index[key] = len(self.exprs)
            self.exprs.append(e)
        i = self._index[key]
        return f"P[{i}]" if self.read_in_place else f"p{i}"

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


# An emitted expression nests at most this many operations: deeper ones are computed into
# temporaries first (`h<node>_<k> = ...`), because Python's parser and compiler take only about
# 200 nested brackets and a few thousand nested operations (a sum of 600 terms would not
# import). An expression of a real diagram is far shallower, and emitted as one expression.
HOIST_HEIGHT = 24


def _signal_map(root: IExpr) -> dict[int, bool]:
    """id(node) -> whether its subtree reads a signal, for every node of `root`: one pass, so
    that a deep expression does not cost a walk per level."""
    out: dict[int, bool] = {}
    todo: list[tuple[IExpr, bool]] = [(root, False)]
    while todo:
        e, done = todo.pop()
        if done:
            out[id(e)] = isinstance(e, Sig) or any(out[id(c)] for c in e.children())
        elif id(e) not in out:
            todo.append((e, True))
            todo.extend((c, False) for c in e.children())
    return out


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
        self.prelude: list[str] | None = None  # where deep parts go (`hoisting`), if anywhere
        self.prefix = ""
        self._signals: dict[int, bool] = {}

    def real(self, e: IExpr) -> str:
        """Code of `e` as a number (a condition becomes 1.0 or 0.0)."""
        return self.measured(e, REAL)[0]

    def typed(self, e: IExpr, want: str) -> str:
        return self.measured(e, want)[0]

    def code(self, e: IExpr) -> str:
        return self.measured(e, BOOL)[0]

    def measured(self, e: IExpr, want: str) -> tuple[str, int]:
        """(code, how many operations it nests) of `e`, as a number (`want` REAL: a condition
        becomes 1.0 or 0.0) or as it is. With `prelude` set (`hoisting`), deeper parts are
        computed into temporaries appended to it."""
        outer, self._signals = self._signals, _signal_map(e)
        try:
            return self._as(e, want)
        finally:
            self._signals = outer

    def hoisting(self, prelude: list[str], prefix: str):
        """While in the `with` block, parts nested deeper than HOIST_HEIGHT go into temporaries
        named `prefix<k>`, whose lines are appended to `prelude`."""
        compiler = self

        class _Hoisting:
            def __enter__(self) -> None:
                self.saved = compiler.prelude, compiler.prefix
                compiler.prelude, compiler.prefix = prelude, prefix

            def __exit__(self, *exc) -> None:
                compiler.prelude, compiler.prefix = self.saved

        return _Hoisting()

    def _as(self, e: IExpr, want: str) -> tuple[str, int]:
        text, height = self._code(e)
        if want == REAL and self.typer.type_of(e) == BOOL:
            return f"(1.0 if {text} else 0.0)", height + 1
        return text, height

    def _hoist(self, text: str, height: int) -> tuple[str, int]:
        if height < HOIST_HEIGHT or self.prelude is None:
            return text, height
        name = f"{self.prefix}{len(self.prelude)}"
        self.prelude.append(f"{name} = {text}")
        return name, 0

    def _code(self, e: IExpr) -> tuple[str, int]:
        if isinstance(e, Literal):
            return literal(e.value), 0
        if isinstance(e, Each):  # inside the loop over a replica's instances
            return self.local_each.get(e.name) or f"{self.array_var[e.name]}[i]", 0
        if isinstance(e, PerInstance):
            base = self.slots.vector(e.values)
            code = f"P[{base} + i]"
            return (f"({code} != 0.0)" if self.typer.type_of(e) == BOOL else code), 0
        if not self._signals[id(e)]:
            slot = self.slots.slot(e)  # P holds numbers: a constant condition is stored as 1/0
            return (f"({slot} != 0.0)" if self.typer.type_of(e) == BOOL else slot), 0
        if isinstance(e, Sig):
            return self.sig_var[e.name], 0
        if isinstance(e, Reduce):
            return self.reduce(e)
        op = operator_of(e)
        args = e.children()
        parts = [self._as(a, op.operands) for a in args]
        text = op.emit(tuple(code for code, _ in parts), args)
        return self._hoist(text, 1 + max(height for _, height in parts))

    def reduce(self, e: Reduce) -> tuple[str, int]:
        """A reduction over instances, in index order (the sum's rounding is fixed)."""
        r = REDUCTIONS[e.op]
        vector = self.vector_of(e)
        if vector is not None:
            return f"{r.vector}({vector})", 0
        terms = [self._as(a, REAL) for a in e.args]
        acc, height = terms[0]
        for t, h in terms[1:]:
            acc, height = self._hoist(r.pair(acc, t), 1 + max(height, h))
        if r.mean:
            return self._hoist(f"({acc} / {float(len(terms))!r})", height + 1)
        return acc, height

    def vector_of(self, e: Reduce) -> str | None:
        """The array holding every argument in order, if they are one replicated signal."""
        if not all(isinstance(a, Sig) for a in e.args):
            return None
        return self.vectors.get(tuple(a.name for a in e.args))  # type: ignore[attr-defined]
