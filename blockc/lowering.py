"""Expressions in elaboration: AST expressions to IR expressions, resolving every name in its
scope; a block call nested in an expression becomes an anonymous node."""

from __future__ import annotations

import math

from . import ast
from .blocks import REGISTRY
from .consteval import fold
from .errors import BlockcError, Span
from .ir import Bin, Const, Fn, IExpr, Par, Sig, Un, signals_in
from .runtime import FUNCTIONS
from .scope import Scope, suggest
from .units import UnitError, parse_unit, scale

__all__ = ["Lowering", "require_const", "dotted"]


class Lowering:
    """Mixin of the Elaborator: expressions."""

    # ---------------------------------------------------------------- expressions
    def lower(self, e: ast.Expr, scope: Scope, owner: str | None = None) -> IExpr:
        """AST expression -> IR expression in `scope`; nested block calls become nodes."""
        if isinstance(e, ast.Number):
            if e.unit is None:
                return Const(e.span, e.value)
            try:
                factor, dim = parse_unit(e.unit)
            except UnitError as exc:
                raise BlockcError(str(exc), _unit_span(e)) from None
            return Const(e.span, scale(e.value, factor), dim)
        if isinstance(e, ast.Bool):
            return Const(e.span, e.value)
        if isinstance(e, ast.Name):
            return self._name(e, scope)
        if isinstance(e, ast.Member):
            return self._member(e, scope)
        if isinstance(e, ast.BinOp):
            return fold(Bin(e.span, e.op, self.lower(e.left, scope, owner),
                            self.lower(e.right, scope, owner)))
        if isinstance(e, ast.UnaryOp):
            inner = self.lower(e.operand, scope, owner)
            return inner if e.op == "+" else fold(Un(e.span, e.op, inner))
        if isinstance(e, ast.Call):
            return self._call(e, scope, owner)
        if isinstance(e, ast.Array):
            raise BlockcError("a list is only allowed as a block argument (such as x = [...])",
                              e.span)
        if isinstance(e, ast.String):
            raise BlockcError("a string is only allowed as a block argument (such as file = ...)",
                              e.span)
        raise TypeError(e)

    def _name(self, e: ast.Name, scope: Scope) -> IExpr:
        if e.id in scope.signals:
            return Sig(e.span, scope.signals[e.id])
        if e.id in scope.params:
            return Par(e.span, scope.params[e.id])
        if e.id in scope.instances:
            inst = scope.instances[e.id]
            if len(inst.outputs) == 1:
                return Sig(e.span, inst.prefix + inst.outputs[0])
            if not inst.outputs:
                raise BlockcError(f"instance '{e.id}' of '{inst.unit.name}' has no outputs, so "
                                  "it has no value", e.span)
            raise BlockcError(f"instance '{e.id}' of '{inst.unit.name}' has outputs "
                              f"{', '.join(inst.outputs) or '(none)'}: name one, as "
                              f"{e.id}.{inst.outputs[0] if inst.outputs else 'y'}", e.span)
        if e.id == "pi":
            return Const(e.span, math.pi)
        if e.id == "frac" and scope.frac is not None:
            return Sig(e.span, scope.frac)
        if e.id in REGISTRY or e.id in FUNCTIONS:
            raise BlockcError(f"'{e.id}' is a block or function: call it, as {e.id}(...)", e.span)
        known = list(scope.signals) + list(scope.params) + list(scope.instances)
        raise BlockcError(f"unknown name '{e.id}'{suggest(e.id, known)}", e.span)

    def _member(self, e: ast.Member, scope: Scope) -> IExpr:
        if not isinstance(e.base, ast.Name) or e.base.id not in scope.instances:
            path = dotted(e)
            raise BlockcError(f"'{path or ast.render(e.base)}' is not an output of a subsystem "
                              "instance of this scope", e.span)
        inst = scope.instances[e.base.id]
        if e.attr not in inst.outputs:
            raise BlockcError(
                f"'{e.attr}' is not an output of instance '{e.base.id}' (subsystem "
                f"'{inst.unit.name}'); outputs: {', '.join(inst.outputs) or '(none)'}"
                f"{suggest(e.attr, inst.outputs)}", e.span)
        return Sig(e.span, inst.prefix + e.attr)

    def _call(self, e: ast.Call, scope: Scope, owner: str | None) -> IExpr:
        if e.func in FUNCTIONS:
            _, arity = FUNCTIONS[e.func]
            if any(a.name for a in e.args):
                raise BlockcError(f"function {e.func}() takes positional arguments only", e.span)
            if len(e.args) != arity:
                raise BlockcError(f"function {e.func}() takes {arity} argument"
                                  f"{'s' if arity != 1 else ''}, got {len(e.args)}", e.span)
            return fold(Fn(e.span, e.func, tuple(self.lower(a.value, scope, owner)
                                                 for a in e.args)))
        if e.func in REGISTRY:
            self._anon += 1
            base = owner or self._owner or f"{scope.prefix}_"
            name = f"{base}.{e.func}{self._anon}"
            self._block_node(name, REGISTRY[e.func], e, scope, ast.render(e), anonymous=True)
            return Sig(e.span, name)
        if e.func in scope.files.subsystems:
            raise BlockcError(f"a subsystem instance needs a name: write 'name = {e.func}(...)' "
                              "on a line of its own", e.span)
        known = list(REGISTRY) + list(FUNCTIONS) + list(scope.files.subsystems)
        raise BlockcError(f"unknown block or function '{e.func}'{suggest(e.func, known)}",
                          e.func_span)



def _unit_span(e: ast.Number) -> Span:
    s = e.span
    if s.end_line == s.line and e.unit:
        return Span(s.file, s.line, max(s.col, s.end_col - len(e.unit)), s.line, s.end_col)
    return s


def dotted(e: ast.Expr) -> str | None:
    if isinstance(e, ast.Name):
        return e.id
    if isinstance(e, ast.Member):
        base = dotted(e.base)
        return f"{base}.{e.attr}" if base else None
    return None


def require_const(e: IExpr, where: str) -> None:

    sigs = signals_in(e)
    if sigs:
        raise BlockcError(f"{where} must be a constant expression, but '{sigs[0]}' is a signal",
                          e.span)

