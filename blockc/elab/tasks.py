"""Multi-rate and event tasks in elaboration: `every N frames ... end` and `on EVENT ... end`.

The statements of a task become ordinary nodes tagged with the task; the code generator guards
them with the task's firing flag, so their outputs hold between runs and their states update only
when the task runs. Semantics are in docs/semantics.md ("Tasks").
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ..blocks.events import EVENT_BLOCKS
from ..errors import BlockcError, Note
from ..ir import Task
from ..limits import MAX_FRAMES
from ..syntax import ast
from ..units import TIME, check_dim
from .blockcall import block_node
from .context import ElabContext
from .lowering import lower
from .scope import Scope

__all__ = ["elaborate_task", "resolve_periods", "EVENT_KINDS"]

EVENT_KINDS = tuple(EVENT_BLOCKS)

Statement = Callable[[ast.Stmt, Scope], None]


def _frames_or_time(ctx: ElabContext, e: ast.Expr, scope: Scope, what: str,
                    ) -> tuple[int | None, float | None]:
    """`10 frames` -> (10, None); a time expression -> (None, seconds)."""
    if isinstance(e, ast.Number) and e.unit == "frames":
        if not e.value.is_integer():
            raise BlockcError(f"{what} must be a whole number of frames, got {e.value:g}", e.span)
        if e.value > MAX_FRAMES:
            raise BlockcError(f"{what} is at most {MAX_FRAMES} frames (2^53), got {e.value:g}",
                              e.span)
        return int(e.value), None
    expr = lower(ctx, e, scope)
    value, dim = ctx.evaluator.eval(expr)
    ctx.mark_structural(expr)
    if dim is None:
        raise BlockcError(f"{what} needs a unit: write '{float(value):g} frames' or a time such "
                          "as 1 ms", e.span)
    msg = check_dim(dim, TIME, what)
    if msg:
        raise BlockcError(msg, e.span)
    return None, float(value)


def elaborate_task(ctx: ElabContext, stmt: ast.TaskStmt, scope: Scope,
                   statement: Statement) -> None:
    """The task of an `every` or `on` statement; its body elaborated by `statement`."""
    if ctx.task is not None:
        raise BlockcError("tasks cannot be nested: an 'every' or 'on' inside another one",
                          stmt.span, [Note("the enclosing task", ctx.tasks[ctx.task].span)])
    task = Task(len(ctx.tasks), "every" if stmt.kind == "every" else "event", stmt.span,
                rep=ctx.rep)
    if stmt.kind == "every":
        task.period_span = stmt.trigger.span
        task.offset_span = stmt.offset.span if stmt.offset is not None else None
        period, task.period_time = _frames_or_time(ctx, stmt.trigger, scope, "every")
        task.period = 1 if period is None else period  # a time: resolved with the frame
        if stmt.offset is not None:
            offset, task.offset_time = _frames_or_time(ctx, stmt.offset, scope, "offset")
            task.offset = 0 if offset is None else offset
        frac = None
    else:
        frac = _event_detector(ctx, stmt.trigger, scope, task)
    ctx.tasks.append(task)
    outer_frac, scope.frac = scope.frac, frac
    try:
        with ctx.at(task=task.id):
            for inner in stmt.body:
                try:
                    statement(inner, scope)
                except BlockcError as exc:
                    ctx.report(exc)
                    if isinstance(inner, ast.Assign):
                        ctx.failed.add(scope.prefix + inner.target)
    finally:
        scope.frac = outer_frac


def _event_detector(ctx: ElabContext, trigger: ast.Expr, scope: Scope, task: Task) -> str:
    """The hidden node that detects the event; returns its signal (the event's frac)."""
    if not isinstance(trigger, ast.Call) or trigger.func not in EVENT_BLOCKS:
        raise BlockcError("an event is rise(condition), fall(condition) or "
                          "cross(signal, level, wrap = ..., dir = up|down|either)", trigger.span)
    block = EVENT_BLOCKS[trigger.func]
    name = f"{scope.prefix}_{trigger.func}{ctx.next_anonymous()}"
    if trigger.func in ("rise", "fall"):
        if len(trigger.args) != 1 or trigger.args[0].name is not None:
            raise BlockcError(f"{trigger.func}() takes one condition", trigger.span)
        edge = ast.Arg("edge", ast.Name(trigger.span, trigger.func), trigger.span)
        call = ast.Call(trigger.span, block.name, (*trigger.args, edge), trigger.func_span)
    else:
        call = ast.Call(trigger.span, block.name, trigger.args, trigger.func_span)
    block_node(ctx, name, block, call, scope, ast.render(trigger), lower, anonymous=True)
    task.event = name
    return name


def resolve_periods(ctx: ElabContext, frame: float) -> None:
    """Turn periods written as times into whole numbers of frames (or report why not)."""
    for task in ctx.tasks:
        if task.kind != "every":
            continue
        for attr, what in (("period", "every"), ("offset", "offset")):
            secs = getattr(task, f"{attr}_time")
            if secs is None:
                continue
            n = secs / frame
            where = task.period_span if attr == "period" else task.offset_span
            if math.isfinite(n) and abs(n) > MAX_FRAMES:
                ctx.errors.append(BlockcError(
                    f"{what} {secs:g} s is {n:.3g} frames of {frame:g} s; it is at most "
                    f"{MAX_FRAMES} frames (2^53)", where or task.span))
                setattr(task, attr, 1 if attr == "period" else 0)
                continue
            if not math.isfinite(n) or abs(n - round(n)) > 1e-9 * max(1.0, abs(n)):
                ctx.errors.append(BlockcError(
                    f"{what} {secs:g} s is not a whole number of frames of {frame:g} s "
                    f"({n:.6g} frames)", where or task.span))
                setattr(task, attr, 1 if attr == "period" else 0)  # reported; go on checking
                continue
            setattr(task, attr, int(round(n)))
        if task.period < 1:
            ctx.errors.append(BlockcError(f"every: the period must be at least 1 frame, got "
                                          f"{task.period}", task.span))
        if task.offset < 0:
            ctx.errors.append(BlockcError(f"offset must not be negative, got {task.offset} "
                                          "frames", task.span))
