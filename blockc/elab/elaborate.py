"""The entry of elaboration: the file's diagram instantiated at the top, then what belongs to
the whole diagram (its frame and method, the parameter overrides, the periods of tasks written
as times, the I/O channels, the log)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

from ..blocks.io import check_channels
from ..errors import BlockcError, CompileErrors, Note, Span, did_you_mean, unknown_parameter
from ..fmi.description import check_step
from ..ir import METHODS, DiagramIR, LogItem, resolve_path
from ..passes.dims import infer_dims
from ..syntax import ast
from ..units import TIME, Quantity, check_dim, shown_in
from .context import ElabContext
from .instantiate import instantiate
from .lowering import lower
from .scope import BUILTIN_NAMES, Scope
from .tasks import resolve_periods

if TYPE_CHECKING:  # (a type only: the loader brings the parser, and lark, which a
    # warm start never needs)
    from ..syntax.loader import FileScope, Loader

__all__ = ["elaborate", "METHODS", "DEFAULT_FRAME", "DEFAULT_METHOD"]

DEFAULT_FRAME = 100e-6
DEFAULT_METHOD = "rk4"


def elaborate(files: FileScope, loader: Loader, overrides: Mapping[str, Quantity],
              frame: float | None = None, units: str = "check") -> DiagramIR:
    """Elaborate the file's diagram; `frame` replaces the diagram's own frame; `units` is how
    its signals' dimensions are checked (passes/dims.py: check, strict or off)."""
    if not files.diagrams:
        holds = "only subsystems" if files.own else "it is empty" if not files.subsystems \
            else "only imports"
        raise BlockcError(f"this file defines no diagram ({holds}); a file to run needs "
                          "'diagram NAME ... end'", Span(str(files.path), 1, 1))
    if len(files.diagrams) > 1:
        d = files.diagrams[1]
        raise BlockcError("a file may define only one diagram", d.name_span,
                          [Note("the first one", files.diagrams[0].name_span)])
    ctx = ElabContext(loader, dict(overrides), frame)
    ctx.errors += _reserved_names(loader)
    diagram = files.diagrams[0]
    ctx.chain = ((diagram.name, diagram.name_span),)
    scope = instantiate(ctx, diagram, "", {}, {}, (diagram.name,), files)
    frame_value, frame_span, method = DEFAULT_FRAME, None, DEFAULT_METHOD
    first: dict[type, ast.Stmt] = {}
    for stmt in diagram.body:
        if isinstance(stmt, ast.FrameStmt | ast.MethodStmt):
            if type(stmt) in first:
                word = "frame" if isinstance(stmt, ast.FrameStmt) else "method"
                ctx.errors.append(BlockcError(f"'{word}' is given twice", stmt.span,
                                              [Note("first given here", first[type(stmt)].span)]))
                continue
            first[type(stmt)] = stmt
        if isinstance(stmt, ast.FrameStmt):
            frame_span = stmt.span
            frame_value = _frame(ctx, stmt, scope)
        elif isinstance(stmt, ast.MethodStmt):
            if stmt.name not in METHODS:
                ctx.errors.append(BlockcError(
                    f"unknown integration method '{stmt.name}'; choose one of "
                    f"{', '.join(METHODS)}{did_you_mean(stmt.name, METHODS)}", stmt.name_span))
            method = stmt.name
    for name in ctx.overrides:
        if name not in ctx.params:
            ctx.errors.append(BlockcError(unknown_parameter(name, ctx.params)))
    if ctx.frame_override is not None:
        frame_value = ctx.frame_override
    resolve_periods(ctx, frame_value)
    for node in ctx.nodes:  # (an FMU that steps internally by a fixed step: the frame's too)
        if node.kind == "FMU":
            try:
                check_step(node.statics["fmu_name"], node.statics["fmu_fixed_step"],
                           frame_value, node.span)
            except BlockcError as exc:
                ctx.report(exc)
    ctx.errors += check_channels(ctx.nodes)
    for name in ctx.params:
        try:
            ctx.evaluator.param(name)
        except BlockcError as exc:
            ctx.report(exc)
    logs = _resolve_logs(ctx)
    if ctx.errors:
        raise CompileErrors(ctx.errors)
    values = {n: ctx.evaluator.param(n)[0] for n in ctx.params}
    ir = DiagramIR(diagram.name, files.path, frame_value, frame_span, method, ctx.nodes,
                   ctx.signals, ctx.params, ctx.structural, logs, values,
                   ctx.instance_outputs, ctx.tasks, ctx.replicas)
    ir.dims = infer_dims(ir, units, {f.path: f.source.units for f in loader.scopes()})
    errors = [BlockcError(msg, item.unit_span) for item in logs if item.unit
              if (msg := shown_in(item.label or item.name, item.unit,
                                  ir.dims.get(item.name))) is not None]
    errors += [BlockcError(msg, d.unit_span) for d in ctx.params.values() if d.unit_span
               if (msg := shown_in(d.name, d.unit, d.dim, "parameter ")) is not None]
    if errors:
        raise CompileErrors(errors)
    return ir


def _reserved_names(loader: Loader) -> list[BlockcError]:
    """A subsystem named like a built-in block or function could never be called."""
    return [BlockcError(f"'{name}' is a built-in block or function: name the subsystem "
                        "otherwise", d.name_span)
            for files in loader.scopes() for name, d in files.own.items()
            if name in BUILTIN_NAMES]


def _frame(ctx: ElabContext, stmt: ast.FrameStmt, scope: Scope) -> float:
    try:
        e = lower(ctx, stmt.value, scope)
        value, dim = ctx.evaluator.eval(e)
        ctx.mark_structural(e)
    except BlockcError as exc:
        ctx.report(exc)
        return DEFAULT_FRAME
    msg = check_dim(dim, TIME, "frame")
    if msg:
        ctx.errors.append(BlockcError(msg, stmt.value.span))
    elif not (isinstance(value, float | int) and math.isfinite(value) and value > 0):
        ctx.errors.append(BlockcError(f"frame must be a positive time, got {value}",
                                      stmt.value.span))
    return float(value)


def _resolve_logs(ctx: ElabContext) -> list[LogItem]:
    out: list[LogItem] = []
    seen = set()
    for label, span, unit in ctx.logs:
        name = resolve_path(label, ctx.instance_outputs, ctx.signals)
        if label in ctx.failed or any(label.startswith(f + ".") for f in ctx.failed):
            continue
        if name is None:
            ctx.errors.append(BlockcError(f"log: unknown signal '{label}'"
                                          f"{did_you_mean(label, ctx.signals)}", span))
        elif label not in seen:
            seen.add(label)
            out.append(LogItem(name, span, label, *(unit or ("", None))))
    return out
