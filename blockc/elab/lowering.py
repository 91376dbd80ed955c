"""Expressions in elaboration: AST expressions to IR expressions, resolving every name in its
scope; a block call nested in an expression becomes an anonymous node (blockcall.py)."""

from __future__ import annotations

import math

from ..blocks import REGISTRY
from ..errors import BlockcError, Note, Span, did_you_mean
from ..ir import Bin, Fn, IExpr, Literal, Par, Reduce, Sig, Un, signals_in
from ..ir.ops import FUNCTIONS, REDUCTIONS, STATED
from ..syntax import ast
from ..units import UnitError, parse_unit, scaled
from .blockcall import block_node
from .consteval import fold
from .context import ElabContext
from .scope import Replicated, Scope

__all__ = ["lower", "log_paths", "index_value"]


def lower(ctx: ElabContext, e: ast.Expr, scope: Scope, owner: str | None = None) -> IExpr:
    """AST expression -> IR expression in `scope`; nested block calls become nodes named after
    `owner` (the signal being defined)."""
    if isinstance(e, ast.Number):
        if not math.isfinite(e.value):
            raise BlockcError("this number is out of range: it is not finite in double "
                              "precision (at most about 1.8e308)", e.span)
        if e.unit is None:
            return Literal(e.span, e.value)
        try:
            factor, dim = parse_unit(e.unit)
        except UnitError as exc:
            raise BlockcError(exc.message, _unit_span(e)) from None
        try:
            return Literal(e.span, scaled(e.value, factor, ast.render(e)), dim)
        except UnitError as exc:
            raise BlockcError(exc.message, e.span) from None
    if isinstance(e, ast.Bool):
        return Literal(e.span, e.value)
    if isinstance(e, ast.Name):
        return _name(ctx, e, scope)
    if isinstance(e, ast.Member):
        return _member(ctx, e, scope)
    if isinstance(e, ast.Index):
        return _value_of(_indexed_key(ctx, e, scope), scope, e.span)
    if isinstance(e, ast.BinOp):
        return fold(Bin(e.span, e.op, lower(ctx, e.left, scope, owner),
                        lower(ctx, e.right, scope, owner)), ctx.check_dims)
    if isinstance(e, ast.UnaryOp):
        inner = lower(ctx, e.operand, scope, owner)
        return inner if e.op == "+" else fold(Un(e.span, e.op, inner), ctx.check_dims)
    if isinstance(e, ast.Stated):
        return _stated(ctx, e, scope, owner)
    if isinstance(e, ast.Call):
        return _call(ctx, e, scope, owner)
    if isinstance(e, ast.Array):
        raise BlockcError("a list is only allowed as a block argument (such as x = [...])",
                          e.span)
    if isinstance(e, ast.String):
        raise BlockcError("a string is only allowed as a block argument (such as file = ...)",
                          e.span)
    raise TypeError(e)


def _stated(ctx: ElabContext, e: ast.Stated, scope: Scope, owner: str | None) -> IExpr:
    """`e as unit`: e's value (SI) times the unit's factor, of the unit's dimension; e's own
    dimensions are not checked (docs/language.md, "Units")."""
    try:
        factor, dim = parse_unit(e.unit)
    except UnitError as exc:
        raise BlockcError(exc.message, e.unit_span) from None
    outer, ctx.check_dims = ctx.check_dims, False
    try:
        inner = lower(ctx, e.operand, scope, owner)
    finally:
        ctx.check_dims = outer
    return fold(Fn(e.span, STATED.name, (inner, Literal(e.unit_span, factor, dim))), outer)


def _name(ctx: ElabContext, e: ast.Name, scope: Scope) -> IExpr:
    if e.id in scope.consts:
        return Literal(e.span, scope.consts[e.id])
    if e.id in scope.replicated:
        rep = scope.replicated[e.id]
        rng = f" for {rep.indices[0]}..{rep.indices[-1]}" if rep.indices else ""
        raise BlockcError(f"'{e.id}' is defined in a for loop{rng}: index it, as "
                          f"{e.id}[{rep.indices[0] if rep.indices else 0}], or write "
                          f"{e.id}[*] in sum(), mean(), min() or max()", e.span)
    if e.id in scope.signals or e.id in scope.params or e.id in scope.instances:
        return _value_of(e.id, scope, e.span)
    if e.id == "pi":
        return Literal(e.span, math.pi)
    if e.id == "frac" and scope.frac is not None:
        return Sig(e.span, scope.frac)
    if e.id in REGISTRY or e.id in FUNCTIONS:
        raise BlockcError(f"'{e.id}' is a block or function: call it, as {e.id}(...)", e.span)
    known = list(scope.signals) + list(scope.params) + list(scope.instances)
    raise BlockcError(f"unknown name '{e.id}'{did_you_mean(e.id, known)}", e.span)


def _value_of(key: str, scope: Scope, span: Span) -> IExpr:
    """The value of a local name (`x`, `ctl`, `cyl[2]`) in `scope`."""
    if key in scope.signals:
        return Sig(span, scope.signals[key])
    if key in scope.params:
        return Par(span, scope.params[key])
    inst = scope.instances[key]
    what = inst.definition.name
    if len(inst.outputs) == 1:
        return Sig(span, inst.prefix + inst.outputs[0])
    if not inst.outputs:
        raise BlockcError(f"instance '{key}' of '{what}' has no outputs, so it has no value",
                          span)
    raise BlockcError(f"instance '{key}' of '{what}' has outputs {', '.join(inst.outputs)}: "
                      f"name one, as {key}.{inst.outputs[0]}", span)


def index_value(ctx: ElabContext, e: ast.Index, scope: Scope) -> tuple[Replicated, int]:
    """The replicated name an index expression names and the (checked) index value."""
    base = e.base
    if not isinstance(base, ast.Name) or base.id not in scope.replicated:
        what = base.id if isinstance(base, ast.Name) else ast.render(base)
        raise BlockcError(f"'{what}' is not defined in a for loop, so it cannot be indexed",
                          base.span)
    rep = scope.replicated[base.id]
    if e.index is None:
        raise BlockcError(f"{base.id}[*] stands for every instance: it is allowed in sum(), "
                          "mean(), min(), max() and log only", e.span)
    expr = lower(ctx, e.index, scope)
    if signals_in(expr):
        raise BlockcError("an index must be a constant: a number, a parameter or the loop "
                          "variable, not a signal", e.index.span)
    value, dim = ctx.evaluator.eval(expr)
    ctx.mark_structural(expr)
    if (dim is not None and not dim.is_dimensionless) or isinstance(value, bool) or \
            not float(value).is_integer():
        raise BlockcError(f"an index must be a whole number, got {value}", e.index.span)
    i = int(value)
    if rep.indices and i not in rep.indices:
        raise BlockcError(f"index {i} is out of range: '{rep.name}' is defined for "
                          f"{rep.indices[0]}..{rep.indices[-1]}", e.index.span,
                          [Note("defined here", rep.span)])
    return rep, i


def _indexed_key(ctx: ElabContext, e: ast.Index, scope: Scope) -> str:
    rep, i = index_value(ctx, e, scope)
    return rep.key(i)


def _member_key(ctx: ElabContext, e: ast.Member, scope: Scope) -> str:
    """The instance a member expression's base names (`ctl` or `cyl[2]`)."""
    if isinstance(e.base, ast.Index):
        return _indexed_key(ctx, e.base, scope)  # raises for name[*]: not one instance
    if isinstance(e.base, ast.Name) and e.base.id in scope.instances:
        return e.base.id
    if isinstance(e.base, ast.Name) and e.base.id in scope.replicated:
        _name(ctx, e.base, scope)  # raises: a replicated name must be indexed
    raise BlockcError(f"'{ast.render(e.base)}' is not a subsystem instance of this scope, so "
                      f"'.{e.attr}' names nothing", e.span)


def _member(ctx: ElabContext, e: ast.Member, scope: Scope, key: str | None = None) -> IExpr:
    key = key or _member_key(ctx, e, scope)
    inst = scope.instances.get(key)
    if inst is None:
        raise BlockcError(f"'{key}' is a signal, not a subsystem instance, so '.{e.attr}' "
                          "names nothing", e.span)
    if e.attr not in inst.outputs:
        raise BlockcError(
            f"'{e.attr}' is not an output of instance '{key}' ("
            f"{'FMU' if inst.fmu is not None else 'subsystem'} '{inst.definition.name}'); "
            f"outputs: {', '.join(inst.outputs) or '(none)'}"
            f"{did_you_mean(e.attr, inst.outputs)}", e.span)
    return Sig(e.span, inst.prefix + e.attr)


def _every(ctx: ElabContext, e: ast.Expr, scope: Scope) -> list[IExpr] | None:
    """The instances `x[*]` or `x[*].out` stands for; None if `e` is not of that form."""
    base = e.base if isinstance(e, ast.Member) else e
    if not (isinstance(base, ast.Index) and base.index is None):
        return None
    if not isinstance(base.base, ast.Name) or base.base.id not in scope.replicated:
        index_value(ctx, base, scope)  # raises: not a replicated name
    keys = scope.replicated[base.base.id].keys()
    if isinstance(e, ast.Member):
        return [_member(ctx, e, scope, key) for key in keys]
    return [_value_of(key, scope, e.span) for key in keys]


def log_paths(ctx: ElabContext, e: ast.Expr, scope: Scope) -> list[str] | None:
    """Local signal paths a log item names (`x`, `ctl.i`, `cyl[2].p`, `cyl[*].p`)."""
    if isinstance(e, ast.Name):
        return [e.id]
    if isinstance(e, ast.Index):
        if e.index is None:
            if isinstance(e.base, ast.Name) and e.base.id in scope.replicated:
                return scope.replicated[e.base.id].keys()
            return None
        return [_indexed_key(ctx, e, scope)]
    if isinstance(e, ast.Member):
        bases = log_paths(ctx, e.base, scope)
        return None if bases is None else [f"{b}.{e.attr}" for b in bases]
    return None


def _call(ctx: ElabContext, e: ast.Call, scope: Scope, owner: str | None) -> IExpr:
    if e.func in REDUCTIONS:
        every = (_every(ctx, e.args[0].value, scope)
                 if len(e.args) == 1 and e.args[0].name is None else None)
        if every is not None:
            return Reduce(e.span, e.func, tuple(every))
        if e.func not in FUNCTIONS:
            raise BlockcError(f"{e.func}() takes every instance of a replicated signal, as "
                              f"{e.func}(cyl[*].torque)", e.span)
    if e.func in FUNCTIONS:
        arity = FUNCTIONS[e.func].arity
        if any(a.name for a in e.args):
            raise BlockcError(f"function {e.func}() takes positional arguments only", e.span)
        if len(e.args) != arity:
            raise BlockcError(f"function {e.func}() takes {arity} argument"
                              f"{'s' if arity != 1 else ''}, got {len(e.args)}", e.span)
        return fold(Fn(e.span, e.func, tuple(lower(ctx, a.value, scope, owner)
                                             for a in e.args)), ctx.check_dims)
    if e.func in REGISTRY:
        if ctx.in_param is not None:
            raise BlockcError(f"parameter '{ctx.in_param}' must be a constant expression; "
                              f"{e.func}(...) is a block, whose output is a signal", e.span)
        base = owner or ctx.owner or f"{scope.prefix}_"
        name = f"{base}.{e.func}{ctx.next_anonymous()}"
        block_node(ctx, name, REGISTRY[e.func], e, scope, ast.render(e), lower, anonymous=True)
        return Sig(e.span, name)
    if e.func in scope.files.subsystems:
        raise BlockcError(f"a subsystem instance needs a name: write 'name = {e.func}(...)' "
                          "on a line of its own", e.span)
    known = list(REGISTRY) + list(FUNCTIONS) + list(scope.files.subsystems)
    if e.func == "FMU":
        raise BlockcError('an FMU is instantiated by a statement of its own, as '
                          'gb = FMU("gearbox.fmu", u = x); its outputs are gb.<output>',
                          e.func_span)
    raise BlockcError(f"unknown block or function '{e.func}'{did_you_mean(e.func, known)}",
                      e.func_span)


def _unit_span(e: ast.Number) -> Span:
    s = e.span
    if s.end_line == s.line and e.unit:
        return Span(s.file, s.line, max(s.col, s.end_col - len(e.unit)), s.line, s.end_col)
    return s
