"""A definition (the diagram, or a subsystem) instantiated in a scope: its declarations, its
parameters, its statements, and the subsystem instances they create, recursively.

Errors are collected per statement, so one run reports every independent mistake of a file.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..blocks import EXPR, REGISTRY
from ..errors import BlockcError, Note, Span
from ..ir import IExpr, Literal, ParamDecl, Sig
from ..limits import MAX_SUBSYSTEM_DEPTH, LimitError
from ..syntax import ast
from .blockcall import block_node, match_args
from .consteval import require_const
from .context import ElabContext, chain_text
from .fmu import declare_fmu, elaborate_fmu, fmu_called
from .lowering import log_paths, lower
from .replication import declare_loop, elaborate_loop, expand_loops
from .scope import Instance, Scope, params_of, ports_of, statements, subsystem_called
from .tasks import elaborate_task

if TYPE_CHECKING:  # (a type only: the loader brings the parser, and lark, which a
    # warm start never needs)
    from ..syntax.loader import FileScope

__all__ = ["instantiate", "RESERVED"]

RESERVED = {"pi"}  # built-in constants: no definition may take their names


def instantiate(ctx: ElabContext, definition: ast.Definition, prefix: str,
                param_args: dict[str, IExpr], input_args: dict[str, tuple[IExpr, str]],
                stack: tuple[str, ...], files: FileScope) -> Scope:
    """Elaborate `definition` with its names under `prefix` (`ctl.`): its parameters set by
    `param_args`, its inputs by `input_args` ((value, text)); `stack` is the chain of
    definitions instantiating it (to report a subsystem that instantiates itself)."""
    scope = Scope(prefix, definition, files)
    with ctx.at(defined_in=definition.name, caller=ctx.defined_in):
        _declare(ctx, scope)
        for d in params_of(definition):
            full = prefix + d.name
            if d.name in param_args:
                expr = param_args[d.name]
            else:
                try:
                    with ctx.at(in_param=d.name):
                        expr = lower(ctx, d.value, scope)
                except BlockcError as exc:
                    ctx.report(exc)
                    expr = Literal(d.span, 0.0)
            shown, shown_at = d.unit if d.unit is not None else (written_unit(d.value), None)
            ctx.params[full] = ParamDecl(full, expr, d.span, unit=shown, unit_span=shown_at)
        expand_loops(ctx, scope)
        for name, _span in ports_of(definition, "input"):
            if name not in input_args:  # a diagram with inputs: reported by _declare
                continue
            expr, text = input_args[name]
            ctx.add_node(  # located at the call, in the instantiating definition's text
                prefix + name, EXPR, {"value": expr}, {}, {}, expr.span, {},
                f"{prefix}{name} = {text}    (input of {definition.name})",
                defined_in=ctx.caller)

        def statement(stmt: ast.Stmt, scope: Scope) -> None:
            _statement(ctx, stmt, scope, stack, statement)

        for stmt in definition.body:
            try:
                statement(stmt, scope)
            except BlockcError as exc:
                ctx.report(exc)
                if isinstance(stmt, ast.Assign):  # reported once: not again where it is used
                    ctx.failed.add(prefix + stmt.target)
        for name, span in ports_of(definition, "output"):
            inst = scope.instances.get(name)
            if inst is not None and name in scope.signals:  # output = an instance's only output
                ctx.add_node(prefix + name, EXPR,
                             {"value": Sig(span, inst.prefix + inst.outputs[0])}, {}, {}, span,
                             {}, f"{prefix}{name} = {name}.{inst.outputs[0]}")
    return scope


def _declare(ctx: ElabContext, scope: Scope) -> None:
    definition, prefix = scope.definition, scope.prefix

    def declare(name: str, span: Span) -> bool:
        if name in RESERVED:
            ctx.errors.append(BlockcError(f"'{name}' is a built-in constant and cannot be "
                                          "redefined", span))
            return False
        if name in scope.declared:
            ctx.errors.append(BlockcError(f"'{name}' is defined twice", span,
                                          [Note("first defined here", scope.declared[name])]))
            return False
        scope.declared[name] = span
        return True

    # Declarations in text order, so "defined twice" points at the later one; the
    # statements of a task belong to the enclosing scope.
    for stmt, task in statements(definition.body):
        if task is not None and not isinstance(stmt, ast.Assign | ast.LogStmt | ast.TaskStmt):
            ctx.errors.append(BlockcError(
                "a task holds equations and log statements only; declare parameters, "
                "inputs and outputs outside it", stmt.span, [Note("in this task", task.span)]))
        elif isinstance(stmt, ast.ForStmt):
            declare_loop(ctx, scope, stmt, declare)
        elif isinstance(stmt, ast.Assign) and stmt.index is not None:
            ctx.errors.append(BlockcError(
                f"'{stmt.target}[...] = ' defines a replicated name: write it inside a for "
                "loop (for k in 0..3 ... end)", stmt.target_span))
        elif isinstance(stmt, ast.ParamStmt):
            for d in stmt.defs:
                if declare(d.name, d.span):
                    scope.params[d.name] = prefix + d.name
        elif isinstance(stmt, ast.PortStmt) and stmt.kind == "input":
            for name, span in stmt.names:
                if definition.kind == "diagram":
                    ctx.errors.append(BlockcError("a diagram has no inputs (declare a "
                                                  "subsystem to take inputs)", span))
                elif declare(name, span):
                    scope.signals[name] = prefix + name
        elif isinstance(stmt, ast.Assign) and declare(stmt.target, stmt.target_span):
            sub = subsystem_called(stmt.value, scope)
            if fmu_called(stmt.value):  # (a bad FMU ends the compile: one message, not a cascade)
                scope.instances[stmt.target] = declare_fmu(scope, stmt.target, stmt.value)
            elif sub is not None:
                outs = [n for n, _ in ports_of(sub, "output")]
                scope.instances[stmt.target] = Instance(f"{prefix}{stmt.target}.", sub, outs)
            else:
                scope.signals[stmt.target] = prefix + stmt.target
        elif isinstance(stmt, ast.FrameStmt | ast.MethodStmt) and definition.kind != "diagram":
            word = "frame" if isinstance(stmt, ast.FrameStmt) else "method"
            ctx.errors.append(BlockcError(f"'{word}' belongs to the top diagram, not to a "
                                          "subsystem", stmt.span))
    for name, span in ports_of(definition, "output"):
        if definition.kind == "diagram":
            ctx.errors.append(BlockcError("a diagram has no outputs (log its signals "
                                          "instead)", span))
        elif name in scope.instances and len(scope.instances[name].outputs) == 1:
            scope.signals[name] = prefix + name  # an alias node is added by instantiate()
        elif name not in scope.signals:
            ctx.errors.append(BlockcError(f"output '{name}' is not defined in subsystem "
                                          f"'{definition.name}'", span))


def _statement(ctx: ElabContext, stmt: ast.Stmt, scope: Scope, stack: tuple[str, ...],
               statement) -> None:
    if isinstance(stmt, ast.LogStmt):
        for item, unit in zip(stmt.items, stmt.units or [None] * len(stmt.items),
                              strict=True):
            try:
                paths = log_paths(ctx, item, scope)
            except BlockcError as exc:
                ctx.report(exc)
                continue
            if paths is None:
                ctx.errors.append(BlockcError("log takes signal names (such as x, "
                                              "ctl.loop.i or cyl[*].p)", item.span))
            else:
                ctx.logs += [(scope.prefix + path, item.span, unit) for path in paths]
        return
    if isinstance(stmt, ast.TaskStmt):
        elaborate_task(ctx, stmt, scope, statement)
        return
    if isinstance(stmt, ast.ForStmt):
        elaborate_loop(ctx, stmt, scope, statement)
        return
    if not isinstance(stmt, ast.Assign) or scope.declared.get(stmt.target) != stmt.target_span:
        return  # (not declared, or a second definition: reported by _declare)
    if stmt.target in scope.instances:
        if scope.instances[stmt.target].fmu is not None:
            elaborate_fmu(ctx, stmt, scope)
        else:
            _instance(ctx, stmt, scope, stack)
        return
    full = scope.signals.get(stmt.target)
    if full is None:
        return
    text = f"{full} = {ast.render(stmt.value)}"
    value = stmt.value
    if isinstance(value, ast.Call) and value.func in REGISTRY:
        block_node(ctx, full, REGISTRY[value.func], value, scope, text, lower)
    else:
        expr = lower(ctx, value, scope, owner=full)
        ctx.add_node(full, EXPR, {"value": expr}, {}, {}, stmt.span, {}, text)


def _instance(ctx: ElabContext, stmt: ast.Assign, scope: Scope, stack: tuple[str, ...]) -> None:
    inst = scope.instances[stmt.target]
    call = stmt.value
    assert isinstance(call, ast.Call)
    sub = inst.definition
    if len(stack) > MAX_SUBSYSTEM_DEPTH:
        raise LimitError(f"subsystems nest at most {MAX_SUBSYSTEM_DEPTH} deep (docs/language.md, "
                         f"\"Limits\"): {chain_text((*stack, sub.name))}",
                         call.func_span)
    if sub.name in stack:
        chain = chain_text((*stack[stack.index(sub.name):], sub.name))
        raise BlockcError(f"subsystem '{sub.name}' instantiates itself ({chain})",
                          call.func_span)
    inputs = [n for n, _ in ports_of(sub, "input")]
    params = [d.name for d in params_of(sub)]
    matched = match_args(call, [(n, True) for n in inputs] + [(p, False) for p in params],
                         f"subsystem '{sub.name}'")
    input_args: dict[str, tuple[IExpr, str]] = {}
    param_args: dict[str, IExpr] = {}
    for name, arg in matched.items():
        e = lower(ctx, arg.value, scope)
        if name in params:
            require_const(e, f"parameter '{name}' of subsystem '{sub.name}'")
            param_args[name] = e
        else:
            input_args[name] = (e, ast.render(arg.value))
    ctx.instance_outputs[inst.prefix[:-1]] = inst.outputs
    with ctx.at(chain=(*ctx.chain, (sub.name, call.func_span))):
        instantiate(ctx, sub, inst.prefix, param_args, input_args, (*stack, sub.name),
                    ctx.loader.scope_of(sub))


def written_unit(value: ast.Expr) -> str:
    """The unit a parameter's value is written in (`1500 rpm`, `-2 bar`), the unit it is shown
    in unless it says another; '' for any other expression."""
    while isinstance(value, ast.UnaryOp) and value.op in "+-":
        value = value.operand
    return value.unit or "" if isinstance(value, ast.Number) else ""
