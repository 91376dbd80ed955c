"""Constant expressions: parameter values with dimensions, and literal folding.

Parameters are evaluated in Python (once per run, or per change of a value); the same IEEE
semantics as the generated code are used (division by zero gives inf, not an exception).
"""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import BlockcError, Note, Span
from ..ir import BOOL, Bin, Fn, IExpr, Literal, Par, ParamDecl, Sig, Un, signals_in
from ..ir.dims import WILD, D, known
from ..ir.ops import STATED, operator_of
from ..units import Dim, Quantity, article

__all__ = ["ParamEvaluator", "fold", "literal_dim", "require_const"]


def fold(e: IExpr, check_dims: bool = True) -> IExpr:
    """An operation whose operands are all literals, as one literal, its dimension checked and
    kept (`1 s + 2 m` is an error, `2 * 3 kg` a mass; not checked inside `e as unit`, where
    `check_dims` is False). An operation on conditions whose operands are not both conditions
    is left alone, for the type check to report."""
    if not isinstance(e, Bin | Un | Fn):
        return e
    args = e.children()
    if not all(isinstance(a, Literal) for a in args):
        return e
    op = operator_of(e)
    values = tuple(a.value for a in args)  # type: ignore[attr-defined]
    if op.operands == BOOL and not all(isinstance(v, bool) for v in values):
        return e
    dims = tuple(literal_dim(a) if check_dims else WILD for a in args)  # type: ignore[arg-type]
    value, d = op.fold(*values), op.dims(dims, values, e.span)
    # the folded number keeps a dimension that written units decided (not a condition's, or
    # cos()'s: a number, as a bare one)
    return Literal(e.span, value, d.dim if d.origin is not None and not isinstance(value, bool)
                   else None)


def literal_dim(e: Literal) -> D:
    """A literal's dimension for the rules of blockc.ir.dims: its unit's, or a bare number's."""
    if e.dim is None:
        return WILD
    return known(e.dim, e.span, "its unit")


def require_const(e: IExpr, where: str) -> None:
    """`e` must not depend on a signal (a parameter, a block's compile-time argument)."""
    sigs = signals_in(e)
    if sigs:
        raise BlockcError(f"{where} must be a constant expression, but '{sigs[0]}' is a signal",
                          e.span)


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
        decl = self.params.get(name)
        if decl is None:  # in scope, but its definition comes later in the same statement:
            # only a block call in a parameter's value gets here (an error of its own, later)
            raise BlockcError(f"parameter '{name}' has no value yet here: a block call is not "
                              "a parameter's value", use)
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
            dim = dim if dim is not None else q.dim
        self.values[name] = (value, dim)
        decl.dim = dim  # (the dimension check of signals reads it: passes/dims.py)
        return value, dim

    def value(self, e: IExpr) -> float | bool:
        """The value of a constant expression (its dimension was checked when it was
        elaborated): what a run's parameter vector is made of, for every slot at every change
        of a parameter, so it skips the dimensions."""
        if isinstance(e, Literal):
            return e.value
        if isinstance(e, Par):
            return self.param(e.name, e.span)[0]
        if isinstance(e, Sig):
            return self.eval(e)[0]  # raises: a signal is not a constant
        return operator_of(e).fold(*[self.value(a) for a in e.children()])

    def eval(self, e: IExpr) -> tuple[float | bool, Dim | None]:
        if isinstance(e, Literal):
            return e.value, e.dim
        if isinstance(e, Par):
            return self.param(e.name, e.span)
        if isinstance(e, Sig):
            raise BlockcError(f"'{e.name}' is a signal; a constant expression is required here",
                              e.span)
        op = operator_of(e)
        if op is STATED:  # `e as unit`: the unit's dimension, e's not checked
            return self.value(e), e.children()[1].dim  # type: ignore[attr-defined]
        evaluated = [self.eval(a) for a in e.children()]
        values = tuple(v for v, _ in evaluated)
        dims = tuple(WILD if d is None else known(d, a.span, "")
                     for (_, d), a in zip(evaluated, e.children(), strict=True))
        d = op.dims(dims, values, e.span)
        return op.fold(*values), d.dim if d.origin is not None else None  # (as `fold`)
