"""Multi-rate and event tasks in elaboration: `every N frames ... end` and `on EVENT ... end`.

The statements of a task become ordinary nodes tagged with the task; the code generator guards
them with the task's firing flag, so their outputs hold between runs and their states update only
when the task runs. Semantics are in docs/semantics.md ("Tasks").
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..blocks.events import EVENT_BLOCKS
from ..errors import BlockcError, Note
from ..ir import Task
from ..syntax import ast
from ..units import TIME, check_dim

if TYPE_CHECKING:
    from .elaborate import Elaborator, Scope

__all__ = ["elaborate_task", "resolve_periods", "EVENT_KINDS"]

EVENT_KINDS = tuple(EVENT_BLOCKS)


def _frames_or_time(el: Elaborator, e: ast.Expr, scope: Scope, what: str,
                    ) -> tuple[int | None, float | None]:
    """`10 frames` -> (10, None); a time expression -> (None, seconds)."""
    if isinstance(e, ast.Number) and e.unit == "frames":
        if not e.value.is_integer():
            raise BlockcError(f"{what} must be a whole number of frames, got {e.value:g}", e.span)
        return int(e.value), None
    expr = el.lower(e, scope)
    value, dim = el.evaluator.eval(expr)
    el._mark_structural(expr)
    if dim is None:
        raise BlockcError(f"{what} needs a unit: write '{float(value):g} frames' or a time such "
                          "as 1 ms", e.span)
    msg = check_dim(dim, TIME, what)
    if msg:
        raise BlockcError(msg, e.span)
    return None, float(value)


def elaborate_task(el: Elaborator, stmt: ast.TaskStmt, scope: Scope,
                   stack: tuple[str, ...]) -> None:
    if el._task is not None:
        raise BlockcError("tasks cannot be nested: an 'every' or 'on' inside another one",
                          stmt.span, [Note("the enclosing task", el.tasks[el._task].span)])
    task = Task(len(el.tasks), "every" if stmt.kind == "every" else "event", stmt.span,
                rep=el._rep)
    if stmt.kind == "every":
        task.period_span = stmt.trigger.span
        task.offset_span = stmt.offset.span if stmt.offset is not None else None
        period, task.period_time = _frames_or_time(el, stmt.trigger, scope, "every")
        task.period = 1 if period is None else period  # a time: resolved with the frame
        if stmt.offset is not None:
            offset, task.offset_time = _frames_or_time(el, stmt.offset, scope, "offset")
            task.offset = 0 if offset is None else offset
        frac = None
    else:
        frac = _event_detector(el, stmt.trigger, scope, task)
    el.tasks.append(task)
    outer_task, outer_frac = el._task, scope.frac
    el._task, scope.frac = task.id, frac
    try:
        for inner in stmt.body:
            try:
                el._statement(inner, scope, stack)
            except BlockcError as exc:
                el.errors.append(exc)
                if isinstance(inner, ast.Assign):
                    el.failed.add(scope.prefix + inner.target)
    finally:
        el._task, scope.frac = outer_task, outer_frac


def _event_detector(el: Elaborator, trigger: ast.Expr, scope: Scope, task: Task) -> str:
    """The hidden node that detects the event; returns its signal (the event's frac)."""
    if not isinstance(trigger, ast.Call) or trigger.func not in EVENT_BLOCKS:
        raise BlockcError("an event is rise(condition), fall(condition) or "
                          "cross(signal, level, wrap = ..., dir = up|down|either)", trigger.span)
    block = EVENT_BLOCKS[trigger.func]
    el._anon += 1
    name = f"{scope.prefix}_{trigger.func}{el._anon}"
    if trigger.func in ("rise", "fall"):
        if len(trigger.args) != 1 or trigger.args[0].name is not None:
            raise BlockcError(f"{trigger.func}() takes one condition", trigger.span)
        edge = ast.Arg("edge", ast.Name(trigger.span, trigger.func), trigger.span)
        call = ast.Call(trigger.span, block.name, (*trigger.args, edge), trigger.func_span)
    else:
        call = ast.Call(trigger.span, block.name, trigger.args, trigger.func_span)
    el._block_node(name, block, call, scope, ast.render(trigger), anonymous=True)
    task.event = name
    return name


def resolve_periods(el: Elaborator, frame: float) -> None:
    """Turn periods written as times into whole numbers of frames (or report why not)."""
    for task in el.tasks:
        if task.kind != "every":
            continue
        for attr, what in (("period", "every"), ("offset", "offset")):
            seconds = getattr(task, f"{attr}_time")
            if seconds is None:
                continue
            n = seconds / frame
            if not math.isfinite(n) or abs(n - round(n)) > 1e-9 * max(1.0, abs(n)):
                where = task.period_span if attr == "period" else task.offset_span
                el.errors.append(BlockcError(
                    f"{what} {seconds:g} s is not a whole number of frames of {frame:g} s "
                    f"({n:.6g} frames)", where or task.span))
                setattr(task, attr, 1 if attr == "period" else 0)  # reported; go on checking
                continue
            setattr(task, attr, int(round(n)))
        if task.period < 1:
            el.errors.append(BlockcError(f"every: the period must be at least 1 frame, got "
                                         f"{task.period}", task.span))
        if task.offset < 0:
            el.errors.append(BlockcError(f"offset must not be negative, got {task.offset} "
                                         "frames", task.span))
