"""Expressions in elaboration: AST expressions to IR expressions, resolving every name in its
scope; a block call nested in an expression becomes an anonymous node."""

from __future__ import annotations

import math

from ..blocks import REGISTRY
from ..errors import BlockcError, Span
from ..ir import Bin, Const, Fn, IExpr, Par, Reduce, Sig, Un, signals_in
from ..runtime import FUNCTIONS
from ..syntax import ast
from ..units import UnitError, parse_unit, scale
from .consteval import fold
from .scope import Scope, suggest

__all__ = ["Lowering", "require_const", "REDUCTIONS"]

# Reductions over every instance of a replicated signal: sum(cyl[*].torque).
REDUCTIONS = ("sum", "mean", "min", "max")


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
        if isinstance(e, ast.Index):
            return self._value_of(self._indexed_key(e, scope), scope, e.span)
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
        if e.id in scope.consts:
            return Const(e.span, scope.consts[e.id])
        if e.id in scope.families:
            fam = scope.families[e.id]
            rng = f" for {fam.indices[0]}..{fam.indices[-1]}" if fam.indices else ""
            raise BlockcError(f"'{e.id}' is defined in a for loop{rng}: index it, as "
                              f"{e.id}[{fam.indices[0] if fam.indices else 0}], or write "
                              f"{e.id}[*] in sum(), mean(), min() or max()", e.span)
        if e.id in scope.signals or e.id in scope.params or e.id in scope.instances:
            return self._value_of(e.id, scope, e.span)
        if e.id == "pi":
            return Const(e.span, math.pi)
        if e.id == "frac" and scope.frac is not None:
            return Sig(e.span, scope.frac)
        if e.id in REGISTRY or e.id in FUNCTIONS:
            raise BlockcError(f"'{e.id}' is a block or function: call it, as {e.id}(...)", e.span)
        known = list(scope.signals) + list(scope.params) + list(scope.instances)
        raise BlockcError(f"unknown name '{e.id}'{suggest(e.id, known)}", e.span)

    def _value_of(self, key: str, scope: Scope, span: Span) -> IExpr:
        """The value of a local name (`x`, `ctl`, `cyl[2]`) in `scope`."""
        if key in scope.signals:
            return Sig(span, scope.signals[key])
        if key in scope.params:
            return Par(span, scope.params[key])
        inst = scope.instances[key]
        if len(inst.outputs) == 1:
            return Sig(span, inst.prefix + inst.outputs[0])
        if not inst.outputs:
            raise BlockcError(f"instance '{key}' of '{inst.unit.name}' has no outputs, so "
                              "it has no value", span)
        raise BlockcError(f"instance '{key}' of '{inst.unit.name}' has outputs "
                          f"{', '.join(inst.outputs)}: name one, as {key}.{inst.outputs[0]}",
                          span)

    def _indexed_key(self, e: ast.Index, scope: Scope) -> str:
        from .replication import index_value

        fam, i = index_value(self, e, scope)
        return fam.key(i)

    def _member_key(self, e: ast.Member, scope: Scope) -> str:
        """The instance a member expression's base names (`ctl` or `cyl[2]`)."""
        if isinstance(e.base, ast.Index):
            return self._indexed_key(e.base, scope)  # raises for name[*]: not one instance
        if isinstance(e.base, ast.Name) and e.base.id in scope.instances:
            return e.base.id
        if isinstance(e.base, ast.Name) and e.base.id in scope.families:
            return self._name(e.base, scope)  # raises: a family must be indexed
        raise BlockcError(f"'{ast.render(e.base)}' is not a subsystem instance of this scope, so "
                          f"'.{e.attr}' names nothing", e.span)

    def _member(self, e: ast.Member, scope: Scope, key: str | None = None) -> IExpr:
        key = key or self._member_key(e, scope)
        inst = scope.instances.get(key)
        if inst is None:
            raise BlockcError(f"'{key}' is a signal, not a subsystem instance, so '.{e.attr}' "
                              "names nothing", e.span)
        if e.attr not in inst.outputs:
            raise BlockcError(
                f"'{e.attr}' is not an output of instance '{key}' (subsystem "
                f"'{inst.unit.name}'); outputs: {', '.join(inst.outputs) or '(none)'}"
                f"{suggest(e.attr, inst.outputs)}", e.span)
        return Sig(e.span, inst.prefix + e.attr)

    def _every(self, e: ast.Expr, scope: Scope) -> list[IExpr] | None:
        """The instances `x[*]` or `x[*].out` stands for; None if `e` is not of that form."""
        base = e.base if isinstance(e, ast.Member) else e
        if not (isinstance(base, ast.Index) and base.index is None):
            return None
        if not isinstance(base.base, ast.Name) or base.base.id not in scope.families:
            from .replication import index_value

            index_value(self, base, scope)  # raises: not a replicated name
        fam = scope.families[base.base.id]
        keys = fam.keys()
        if isinstance(e, ast.Member):
            return [self._member(e, scope, key) for key in keys]
        return [self._value_of(key, scope, e.span) for key in keys]

    def paths(self, e: ast.Expr, scope: Scope) -> list[str] | None:
        """Local signal paths a log item names (`x`, `ctl.i`, `cyl[2].p`, `cyl[*].p`)."""
        if isinstance(e, ast.Name):
            return [e.id]
        if isinstance(e, ast.Index):
            if e.index is None:
                if isinstance(e.base, ast.Name) and e.base.id in scope.families:
                    return scope.families[e.base.id].keys()
                return None
            return [self._indexed_key(e, scope)]
        if isinstance(e, ast.Member):
            bases = self.paths(e.base, scope)
            return None if bases is None else [f"{b}.{e.attr}" for b in bases]
        return None

    def _call(self, e: ast.Call, scope: Scope, owner: str | None) -> IExpr:
        if e.func in REDUCTIONS:
            every = (self._every(e.args[0].value, scope)
                     if len(e.args) == 1 and e.args[0].name is None else None)
            if every is not None:
                return Reduce(e.span, e.func, tuple(every))
            if e.func not in FUNCTIONS:
                raise BlockcError(f"{e.func}() takes every instance of a replicated signal, as "
                                  f"{e.func}(cyl[*].torque)", e.span)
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


def require_const(e: IExpr, where: str) -> None:

    sigs = signals_in(e)
    if sigs:
        raise BlockcError(f"{where} must be a constant expression, but '{sigs[0]}' is a signal",
                          e.span)

