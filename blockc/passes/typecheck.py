"""Types of expressions: every signal is real or bool; bool converts to real (1.0/0.0) where a
number is expected, never the other way round (a condition is written as a comparison)."""

from __future__ import annotations

from collections.abc import Mapping

from ..errors import BlockcError
from ..ir import BOOL, REAL, Bin, Const, Fn, IExpr, Par, PerInstance, Reduce, Sig, Un

__all__ = ["ExprTyper", "ARITH", "COMPARE", "LOGIC"]

ARITH = {"+", "-", "*", "/", "^"}
COMPARE = {"==", "!=", "<", "<=", ">", ">="}
LOGIC = {"and", "or"}


class ExprTyper:
    def __init__(self, types: dict[str, str], param_values: Mapping[str, float | bool]):
        self.types = types
        self.param_values = param_values

    def type_of(self, e: IExpr) -> str:
        if isinstance(e, Const):
            return BOOL if isinstance(e.value, bool) else REAL
        if isinstance(e, Sig):
            return self.types.get(e.name, REAL)
        if isinstance(e, PerInstance):
            return self.type_of(e.values[0])
        if isinstance(e, Par):
            return BOOL if isinstance(self.param_values.get(e.name), bool) else REAL
        if isinstance(e, Un):
            t = self.type_of(e.operand)
            if e.op == "not":
                self._need_bool(t, e.operand, "not")
                return BOOL
            return REAL
        if isinstance(e, Fn | Reduce):
            for a in e.args:
                self.type_of(a)
            return REAL
        if isinstance(e, Bin):
            lt, rt = self.type_of(e.left), self.type_of(e.right)
            if e.op in LOGIC:
                self._need_bool(lt, e.left, e.op)
                self._need_bool(rt, e.right, e.op)
                return BOOL
            if e.op in COMPARE:
                return BOOL
            return REAL
        raise TypeError(e)

    @staticmethod
    def _need_bool(t: str, e: IExpr, op: str) -> None:
        if t != BOOL:
            raise BlockcError(f"'{op}' needs conditions (booleans), but this operand is a real "
                              "number; compare it, as x > 0", e.span)
