"""Block calls in elaboration: matching arguments to a block's declaration and lowering each
kind of argument (ports, run-time parameters, compile-time values, choices, lists, strings)
into a node.

The expression lowering that block arguments need is passed in (`lower`): lowering.py calls
this module for the blocks nested in expressions, so this module does not import it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..blocks import Block
from ..blocks.base import ArgSpec
from ..errors import BlockcError, Span, did_you_mean
from ..ir import IExpr, Literal, Node
from ..ir.dims import WILD, known, same
from ..syntax import ast
from ..units import Dim, check_dim
from .consteval import require_const
from .context import ElabContext
from .scope import Scope

__all__ = ["block_node", "match_args"]

Lower = Callable[[ElabContext, ast.Expr, Scope], IExpr]


@dataclass
class _Args:
    """A block call's arguments as a node holds them."""

    inputs: dict[str, IExpr] = field(default_factory=dict)
    params: dict[str, IExpr] = field(default_factory=dict)
    statics: dict[str, Any] = field(default_factory=dict)
    spans: dict[str, Span] = field(default_factory=dict)


def block_node(ctx: ElabContext, name: str, block: Block, call: ast.Call, scope: Scope,
               text: str, lower: Lower, *, anonymous: bool = False) -> Node:
    """The node of block call `call` defining signal `name`, its arguments lowered and the
    block's compile-time checks passed."""
    matched = match_args(call, [(a.name, a.required) for a in block.args], block.name)
    args = _Args()
    with ctx.at(owner=name):
        for spec in block.args:
            arg = matched.get(spec.name)
            if arg is None:
                _default(spec, call, args)
                continue
            args.spans[spec.name] = arg.value.span
            _LOWER_ARG[spec.kind](ctx, spec, arg, scope, lower, args,
                                  f"{block.name}: argument '{spec.name}'")
    node = ctx.add_node(name, block, args.inputs, args.params, args.statics, call.span,
                        args.spans, text, anonymous=anonymous)
    if node.task is not None and any(s.kind == "cont" for s in block.states(node)):
        raise BlockcError(f"{block.name} integrates continuously, every frame, and cannot "
                          "be inside a task: use a discrete block (DINT, ...) there", call.span)
    block.check(node)
    return node


# ---- one function per kind of argument given (blocks/base.py, ArgSpec)

def _default(spec: ArgSpec, call: ast.Call, args: _Args) -> None:
    """An argument not given: its default (match_args has checked the required ones)."""
    if spec.kind == "port":
        args.inputs[spec.name] = Literal(call.span, spec.default)
    elif spec.kind == "param":
        args.params[spec.name] = Literal(call.span, float(spec.default))
    else:
        args.statics[spec.name] = spec.default


def _port(ctx, spec: ArgSpec, arg, scope, lower, args: _Args, where: str) -> None:
    args.inputs[spec.name] = lower(ctx, arg.value, scope)


def _param(ctx, spec: ArgSpec, arg, scope, lower, args: _Args, where: str) -> None:
    e = lower(ctx, arg.value, scope)
    require_const(e, where)
    _, dim = ctx.evaluator.eval(e)
    msg = check_dim(dim, spec.dim, where)
    if msg:
        raise BlockcError(msg, arg.value.span)
    args.params[spec.name] = e


def _static(ctx, spec: ArgSpec, arg, scope, lower, args: _Args, where: str) -> None:
    e = lower(ctx, arg.value, scope)
    require_const(e, where)
    ctx.mark_structural(e)
    value = float(ctx.evaluator.value(e))
    span = arg.value.span
    if spec.integer and not value.is_integer():
        raise BlockcError(f"{where} must be a whole number, got {value:g}", span)
    if spec.minimum is not None and value < spec.minimum:
        raise BlockcError(f"{where} must be at least {spec.minimum:g}, got {value:g}", span)
    if spec.maximum is not None and value > spec.maximum:
        raise BlockcError(f"{where} must be at most {spec.maximum:g}, got {value:g}", span)
    args.statics[spec.name] = int(value) if spec.integer else value


def _choice(ctx, spec: ArgSpec, arg, scope, lower, args: _Args, where: str) -> None:
    v = arg.value
    word = v.id if isinstance(v, ast.Name) else v.value if isinstance(v, ast.String) else None
    if word not in spec.choices:
        raise BlockcError(f"{where} must be one of {', '.join(spec.choices)}", v.span)
    args.statics[spec.name] = word


def _array(ctx, spec: ArgSpec, arg, scope, lower, args: _Args, where: str) -> None:
    if not isinstance(arg.value, ast.Array):
        raise BlockcError(f"{where} must be a list of numbers: [1, 2, 3]", arg.value.span)
    args.statics[spec.name], args.statics[f"{spec.name}_dim"] = _constants(
        ctx, arg.value.items, scope, lower, where, spec.dim)
    args.statics[f"{spec.name}_spans"] = [i.span for i in arg.value.items]


def _matrix(ctx, spec: ArgSpec, arg, scope, lower, args: _Args, where: str) -> None:
    rows = arg.value.items if isinstance(arg.value, ast.Array) else None
    if not rows or not all(isinstance(r, ast.Array) for r in rows):
        raise BlockcError(f"{where} must be a list of rows: [[1, 2], [3, 4]]", arg.value.span)
    values, dims = [], []
    for row in rows:
        if len(row.items) != len(rows[0].items):
            raise BlockcError(f"{where}: every row needs {len(rows[0].items)} values, "
                              f"this one has {len(row.items)}", row.span)
        row_values, row_dim = _constants(ctx, row.items, scope, lower, where)
        values.append(row_values)
        dims.append(WILD if row_dim is None else known(row_dim, row.span, "its unit"))
    args.statics[spec.name] = values
    args.statics[f"{spec.name}_dim"] = same([(f"row {i + 1}", d) for i, d in enumerate(dims)],
                                            arg.value.span, "mix").dim
    args.statics[f"{spec.name}_spans"] = [[i.span for i in r.items] for r in rows]


def _string(ctx, spec: ArgSpec, arg, scope, lower, args: _Args, where: str) -> None:
    if not isinstance(arg.value, ast.String):
        raise BlockcError(f"{where} must be a string in double quotes", arg.value.span)
    args.statics[spec.name] = arg.value.value


_LOWER_ARG = {"port": _port, "param": _param, "static": _static, "choice": _choice,
              "array": _array, "matrix": _matrix, "string": _string}


def _constants(ctx: ElabContext, items, scope: Scope, lower: Lower, where: str,
               dim=None) -> tuple[list[float], Dim | None]:
    """The values of a list's constant expressions (their parameters become structural),
    each checked against the dimension the argument expects, and their one dimension (None:
    bare numbers); a list that mixes two dimensions is an error."""
    values, dims = [], []
    for item in items:
        e = lower(ctx, item, scope)
        require_const(e, where)
        ctx.mark_structural(e)
        value, got = ctx.evaluator.eval(e)
        msg = check_dim(got, dim, where)
        if msg:
            raise BlockcError(msg, item.span)
        values.append(float(value))
        dims.append((f"item {len(dims) + 1}", WILD if got is None else known(got, item.span,
                                                                             "its unit")))
    common = same(dims, items[0].span if items else Span("", 0, 0), "mix") if dims else WILD
    return values, common.dim


def match_args(call: ast.Call, specs: list[tuple[str, bool]], what: str) -> dict[str, ast.Arg]:
    """The call's arguments by the names of `specs` ((name, required) in positional order)."""
    names = [n for n, _ in specs]
    out: dict[str, ast.Arg] = {}
    seen_named = False
    positional = 0
    for arg in call.args:
        if arg.name is None:
            if seen_named:
                raise BlockcError("a positional argument cannot follow a named one", arg.span)
            if positional >= len(names):
                raise BlockcError(f"{what} takes at most {len(names)} argument"
                                  f"{'s' if len(names) != 1 else ''} ({', '.join(names)}), "
                                  f"got {len(call.args)}", arg.span)
            out[names[positional]] = arg
            positional += 1
            continue
        seen_named = True
        if arg.name not in names:
            raise BlockcError(f"{what} has no argument '{arg.name}'"
                              f"{did_you_mean(arg.name, names)}; "
                              f"arguments: {', '.join(names) or '(none)'}",
                              Span(arg.span.file, arg.span.line, arg.span.col, arg.span.line,
                                   arg.span.col + len(arg.name)))
        if arg.name in out:
            raise BlockcError(f"argument '{arg.name}' is given twice", arg.span)
        out[arg.name] = arg
    for name, required in specs:
        if required and name not in out:
            raise BlockcError(f"{what}: missing argument '{name}'", call.span)
    return out
