"""Constant expressions: parameter values with dimensions, and literal folding.

Parameters are evaluated in Python (once per run, or per change of a value); the same IEEE
semantics as the generated code are used (division by zero gives inf, not an exception).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from ..errors import BlockcError, Note, Span
from ..ir import Bin, Const, Fn, IExpr, Par, ParamDecl, Sig, Un
from ..runtime import FUNCTIONS, python_impl
from ..units import Dim, Quantity, article

__all__ = ["ParamEvaluator", "fold", "apply_op"]


def apply_op(op: str, a, b):
    """Binary operator on Python numbers with the generated code's semantics."""
    if op in ("and", "or"):
        return (bool(a) and bool(b)) if op == "and" else (bool(a) or bool(b))
    if op in ("==", "!=", "<", "<=", ">", ">="):
        a, b = float(a), float(b)
        return {"==": a == b, "!=": a != b, "<": a < b, "<=": a <= b, ">": a > b,
                ">=": a >= b}[op]
    a, b = float(a), float(b)
    if op == "+":
        return a + b
    if op == "-":
        return a - b
    if op == "*":
        return a * b
    if op == "/":
        return python_impl("div_")(a, b)
    if op == "^":
        return python_impl("pow_")(a, b)
    raise ValueError(op)


def apply_fn(name: str, args: list[float]) -> float:
    helper, _ = FUNCTIONS[name]
    if helper.startswith("math."):
        fn = getattr(math, helper[5:])
    elif helper == "abs":
        fn = abs
    else:
        fn = python_impl(helper)
    return float(fn(*[float(a) for a in args]))


def fold(e: IExpr) -> IExpr:
    """Fold a node whose operands are all literals into one literal, checking and keeping the
    dimension (`1 s + 2 m` is an error, `2 * 3 kg` is a mass)."""
    if isinstance(e, Bin) and e.op in ("and", "or") and not (
            isinstance(getattr(e.left, "value", None), bool)
            and isinstance(getattr(e.right, "value", None), bool)):
        return e  # not two conditions: left for the type check to report
    if isinstance(e, Un) and e.op == "not" and not isinstance(getattr(e.operand, "value", None),
                                                              bool):
        return e
    if isinstance(e, Bin) and isinstance(e.left, Const) and isinstance(e.right, Const):
        dim = ParamEvaluator._dim(e, e.left.dim, e.right.dim, e.right.value)
        return Const(e.span, apply_op(e.op, e.left.value, e.right.value), dim)
    if isinstance(e, Un) and isinstance(e.operand, Const):
        v = e.operand.value
        if e.op == "not":
            return Const(e.span, not bool(v))
        return Const(e.span, -float(v), e.operand.dim)
    if isinstance(e, Fn) and all(isinstance(a, Const) for a in e.args):
        return Const(e.span, apply_fn(e.func, [a.value for a in e.args]))
    return e


class ParamEvaluator:
    """Evaluates parameters (memoized, cycle-checked) and constant expressions with dimensions."""

    def __init__(self, params: Mapping[str, ParamDecl], overrides: Mapping[str, Quantity]):
        self.params = params
        self.overrides = overrides
        self.values: dict[str, tuple[float | bool, Dim | None]] = {}
        self._active: list[str] = []
        self._failed: dict[str, BlockcError] = {}

    def param(self, name: str, use: Span | None = None) -> tuple[float | bool, Dim | None]:
        if name in self.values:
            return self.values[name]
        if name in self._failed:  # one cycle, one message, whichever member is asked first
            raise self._failed[name]
        decl = self.params[name]
        if name in self._active:
            cycle = self._active[self._active.index(name):] + [name]
            exc = BlockcError(f"parameter cycle: {' -> '.join(cycle)}", decl.span,
                              [Note(f"'{n}' is defined here", self.params[n].span)
                               for n in cycle[:-1]])
            for n in cycle:
                self._failed[n] = exc
            raise exc
        self._active.append(name)
        try:
            value, dim = self.eval(decl.expr)
        finally:
            self._active.pop()
        if name in self.overrides:
            q = self.overrides[name]
            if q.dim is not None and dim is not None and q.dim != dim:
                raise BlockcError(f"parameter {name} is {article(str(dim))}, the value given "
                                  f"for it {article(str(q.dim))}", decl.span)
            value = q.value
        self.values[name] = (value, dim)
        return value, dim

    def value(self, e: IExpr) -> float | bool:
        return self.eval(e)[0]

    def eval(self, e: IExpr) -> tuple[float | bool, Dim | None]:
        if isinstance(e, Const):
            return e.value, e.dim
        if isinstance(e, Par):
            return self.param(e.name, e.span)
        if isinstance(e, Sig):
            raise BlockcError(f"'{e.name}' is a signal; a constant expression is required here",
                              e.span)
        if isinstance(e, Un):
            v, d = self.eval(e.operand)
            return ((not bool(v)), None) if e.op == "not" else (-float(v), d)
        if isinstance(e, Fn):
            vals = [self.eval(a)[0] for a in e.args]
            return apply_fn(e.func, vals), None
        if isinstance(e, Bin):
            (a, da), (b, db) = self.eval(e.left), self.eval(e.right)
            return apply_op(e.op, a, b), self._dim(e, da, db, b)
        raise TypeError(e)

    @staticmethod
    def _dim(e: Bin, da: Dim | None, db: Dim | None, b) -> Dim | None:
        op = e.op
        if op in ("+", "-"):
            if da is not None and db is not None and da != db:
                word = "add" if op == "+" else "subtract"
                raise BlockcError(f"cannot {word} {article(str(da))} and {article(str(db))}",
                                  e.span)
            return da if da is not None else db
        if op in ("*", "/"):
            if da is None and db is None:
                return None
            a, b2 = da or Dim(), db or Dim()
            return a * b2 if op == "*" else a / b2
        if op == "^":
            if da is None or da.is_dimensionless:
                return da
            fb = float(b)
            if not fb.is_integer():
                raise BlockcError(f"{article(str(da))} can only be raised to a whole power",
                                  e.span)
            return da ** int(fb)
        return None
