"""Block calls in elaboration: matching arguments to a block's declaration and lowering each
kind of argument (ports, run-time parameters, compile-time values, choices, lists, strings)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..blocks import Block
from ..blocks.base import ArgSpec
from ..errors import BlockcError, Span
from ..ir import Const, IExpr, params_in
from ..syntax import ast
from ..units import check_dim
from .lowering import require_const
from .scope import Scope, suggest

if TYPE_CHECKING:
    pass

__all__ = ["BlockArgs", "match_args"]


class BlockArgs:
    """Mixin of the Elaborator: block calls to nodes."""

    # ---------------------------------------------------------------- blocks
    def _block_node(self, name: str, block: Block, call: ast.Call, scope: Scope, text: str,
                    anonymous: bool) -> None:
        matched = match_args(call, [(a.name, a.required) for a in block.args], block.name)
        inputs: dict[str, IExpr] = {}
        params: dict[str, IExpr] = {}
        statics: dict[str, object] = {}
        spans: dict[str, Span] = {}
        outer, self._owner = self._owner, name
        try:
            for spec in block.args:
                arg = matched.get(spec.name)
                if arg is not None:
                    spans[spec.name] = arg.value.span
                self._lower_arg(block, spec, arg, scope, call, inputs, params, statics)
        finally:
            self._owner = outer
        node = self._add_node(name, block, inputs, params, statics, call.span, spans, text,
                              anonymous)
        if node.task is not None and any(s.kind == "cont" for s in block.states(node)):
            raise BlockcError(f"{block.name} integrates continuously, every frame, and cannot "
                              "be inside a task: use a discrete block (DINT, ...) there",
                              call.span)
        block.check(node)

    def _lower_arg(self, block: Block, spec: ArgSpec, arg: ast.Arg | None, scope: Scope,
                   call: ast.Call, inputs, params, statics) -> None:
        where = f"{block.name}: argument '{spec.name}'"
        if spec.kind == "port":
            inputs[spec.name] = (self.lower(arg.value, scope) if arg else
                                 Const(call.span, spec.default))
        elif spec.kind == "param":
            if arg is None:
                params[spec.name] = Const(call.span, float(spec.default))
                return
            e = self.lower(arg.value, scope)
            require_const(e, where)
            value, dim = self.evaluator.eval(e)
            msg = check_dim(dim, spec.dim, where)
            if msg:
                raise BlockcError(msg, arg.value.span)
            params[spec.name] = e
        elif spec.kind == "static":
            statics[spec.name] = (spec.default if arg is None
                                  else self._static_number(spec, arg, scope, where))
        elif spec.kind == "choice":
            if arg is None:
                statics[spec.name] = spec.default
                return
            v = arg.value
            word = (v.id if isinstance(v, ast.Name)
                    else v.value if isinstance(v, ast.String) else None)
            if word not in spec.choices:
                raise BlockcError(f"{where} must be one of {', '.join(spec.choices)}", v.span)
            statics[spec.name] = word
        elif spec.kind == "array":
            if arg is None:
                statics[spec.name] = spec.default
                return
            if not isinstance(arg.value, ast.Array):
                raise BlockcError(f"{where} must be a list of numbers: [1, 2, 3]", arg.value.span)
            statics[spec.name] = self._constants(arg.value.items, scope, where, spec.dim)
            statics[f"{spec.name}_spans"] = [i.span for i in arg.value.items]
        elif spec.kind == "matrix":
            if arg is None:
                statics[spec.name] = spec.default
                return
            rows = arg.value.items if isinstance(arg.value, ast.Array) else None
            if not rows or not all(isinstance(r, ast.Array) for r in rows):
                raise BlockcError(f"{where} must be a list of rows: [[1, 2], [3, 4]]",
                                  arg.value.span)
            values = []
            for row in rows:
                if len(row.items) != len(rows[0].items):
                    raise BlockcError(f"{where}: every row needs {len(rows[0].items)} values, "
                                      f"this one has {len(row.items)}", row.span)
                values.append(self._constants(row.items, scope, where))
            statics[spec.name] = values
            statics[f"{spec.name}_spans"] = [[i.span for i in r.items] for r in rows]
        elif spec.kind == "string":
            if arg is None:
                statics[spec.name] = spec.default
                return
            if not isinstance(arg.value, ast.String):
                raise BlockcError(f"{where} must be a string in double quotes", arg.value.span)
            statics[spec.name] = arg.value.value

    def _constants(self, items, scope: Scope, where: str, dim=None) -> list[float]:
        """The values of a list's constant expressions (their parameters become structural),
        each checked against the dimension the argument expects."""
        values = []
        for item in items:
            e = self.lower(item, scope)
            require_const(e, where)
            self._mark_structural(e)
            value, got = self.evaluator.eval(e)
            msg = check_dim(got, dim, where)
            if msg:
                raise BlockcError(msg, item.span)
            values.append(float(value))
        return values

    def _static_number(self, spec: ArgSpec, arg: ast.Arg, scope: Scope, where: str):
        e = self.lower(arg.value, scope)
        require_const(e, where)
        self._mark_structural(e)
        value = float(self.evaluator.value(e))
        span = arg.value.span
        if spec.integer and not value.is_integer():
            raise BlockcError(f"{where} must be a whole number, got {value:g}", span)
        if spec.minimum is not None and value < spec.minimum:
            raise BlockcError(f"{where} must be at least {spec.minimum:g}, got {value:g}", span)
        if spec.maximum is not None and value > spec.maximum:
            raise BlockcError(f"{where} must be at most {spec.maximum:g}, got {value:g}", span)
        return int(value) if spec.integer else value

    def _mark_structural(self, e: IExpr) -> None:
        """Parameters reached from `e` shape the generated code: changing them recompiles."""
        todo = params_in(e)
        while todo:
            p = todo.pop()
            if p in self.structural:
                continue
            self.structural.add(p)
            todo.extend(params_in(self.params[p].expr))


def match_args(call: ast.Call, specs: list[tuple[str, bool]], what: str) -> dict[str, ast.Arg]:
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
            raise BlockcError(f"{what} has no argument '{arg.name}'{suggest(arg.name, names)}; "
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

