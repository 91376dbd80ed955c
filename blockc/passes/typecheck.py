"""Types of expressions: every signal is real or bool; bool converts to real (1.0/0.0) where a
number is expected, never the other way round (a condition is written as a comparison). What
each operation takes and gives is the operator table's (`blockc.ir.ops`)."""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import BlockcError
from ..ir import BOOL, REAL, IExpr, Literal, Par, PerInstance, Reduce, Sig
from ..ir.ops import operator_of

__all__ = ["ExprTyper"]


class ExprTyper:
    """`memo`: remember each expression's type (the code generator asks for every level of
    every expression, once all signals are typed)."""

    def __init__(self, types: dict[str, str], param_values: Mapping[str, float | bool],
                 memo: bool = False):
        self.types = types
        self.param_values = param_values
        self._memo: dict[int, str] | None = {} if memo else None

    def type_of(self, e: IExpr) -> str:
        if self._memo is None:
            return self._type_of(e)
        t = self._memo.get(id(e))
        if t is None:
            t = self._memo[id(e)] = self._type_of(e)
        return t

    def _type_of(self, e: IExpr) -> str:
        if isinstance(e, Literal):
            return BOOL if isinstance(e.value, bool) else REAL
        if isinstance(e, Sig):
            return self.types.get(e.name, REAL)
        if isinstance(e, PerInstance):
            return self.type_of(e.values[0])
        if isinstance(e, Par):
            return BOOL if isinstance(self.param_values.get(e.name), bool) else REAL
        if isinstance(e, Reduce):
            for a in e.args:
                self.type_of(a)
            return REAL
        op = operator_of(e)
        operands = e.children()
        for operand, t in zip(operands, [self.type_of(x) for x in operands], strict=True):
            if op.operands == BOOL and t != BOOL:
                raise BlockcError(f"'{op.name}' needs conditions (booleans), but this operand "
                                  "is a real number; compare it, as x > 0", operand.span)
        return op.result
