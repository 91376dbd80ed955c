"""Replication in elaboration: `for k in 0..3 ... end` defines `name[k]` once per index value.

The body is elaborated once per index with the loop variable bound to a constant, so each
instance is an ordinary part of the flat diagram (named `cyl[2].p`) and is scheduled and checked
like any other. Every node and task it creates is tagged with its replica and instance position:
the code generator then emits the instances of an outermost loop as one loop over arrays
(`blockc.passes.grouping`), so the generated code does not grow with the number of instances.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from ..errors import BlockcError, Note, Span
from ..ir import Replica
from ..limits import MAX_INSTANCES
from ..syntax import ast
from .context import ElabContext
from .fmu import fmu_called
from .lowering import lower
from .scope import Instance, Replicated, Scope, ports_of, subsystem_called

__all__ = ["declare_loop", "expand_loops", "elaborate_loop"]

Statement = Callable[[ast.Stmt, Scope], None]


def declare_loop(ctx: ElabContext, scope: Scope, stmt: ast.ForStmt,
                 declare: Callable[[str, Span], bool]) -> None:
    """Declare the names a for loop defines; its body holds replicated definitions only."""
    for inner in stmt.body:
        if isinstance(inner, ast.ForStmt):
            ctx.errors.append(BlockcError(
                "for loops cannot be nested; replicate a subsystem that has its own for loop",
                inner.span, [Note("inside this loop", stmt.span)]))
        elif not isinstance(inner, ast.Assign):
            ctx.errors.append(BlockcError(
                "a for loop holds replicated definitions (name[k] = ...) only; put parameters, "
                "tasks and log statements outside it or in the subsystem it replicates",
                inner.span, [Note("in this loop", stmt.span)]))
        elif inner.index is None:
            ctx.errors.append(BlockcError(
                f"a definition in a for loop is replicated: write {inner.target}[{stmt.var}] = "
                "...", inner.target_span))
        elif fmu_called(inner.value):
            ctx.errors.append(BlockcError(
                "an FMU is not replicated by a for loop directly: put it in a subsystem and "
                "replicate that (each instance then has an FMU of its own)", inner.value.span,
                [Note("in this loop", stmt.span)]))
        elif not (isinstance(inner.index, ast.Name) and inner.index.id == stmt.var):
            ctx.errors.append(BlockcError(
                f"the index of a replicated definition must be the loop variable: write "
                f"{inner.target}[{stmt.var}]", inner.index.span))
        elif declare(inner.target, inner.target_span):
            scope.replicated[inner.target] = Replicated(inner.target, inner.target_span, stmt)


def _bound(ctx: ElabContext, e: ast.Expr, scope: Scope, what: str) -> int:
    expr = lower(ctx, e, scope)
    value, dim = ctx.evaluator.eval(expr)
    ctx.mark_structural(expr)
    if dim is not None and not dim.is_dimensionless:
        raise BlockcError(f"the {what} of a for range must be a whole number without a unit",
                          e.span)
    if isinstance(value, bool) or not float(value).is_integer():
        raise BlockcError(f"the {what} of a for range must be a whole number, got {value}",
                          e.span)
    return int(value)


def expand_loops(ctx: ElabContext, scope: Scope) -> None:
    """Evaluate each loop's range and declare its members (`cyl[0]` ... `cyl[3]`)."""
    loops: dict[int, list[Replicated]] = {}
    for rep in scope.replicated.values():
        loops.setdefault(id(rep.loop), []).append(rep)
    for reps in loops.values():
        loop = reps[0].loop
        try:
            lo = _bound(ctx, loop.lo, scope, "start")
            hi = _bound(ctx, loop.hi, scope, "end")
            n = hi - lo + 1
            if n < 1:
                raise BlockcError(f"empty range {lo}..{hi}: a for loop needs at least one "
                                  "instance (both bounds are included)", loop.lo.span)
            if n > MAX_INSTANCES:
                raise BlockcError(f"a for loop has at most {MAX_INSTANCES} instances, this one "
                                  f"{n}", loop.hi.span)
        except BlockcError as exc:
            ctx.report(exc)
            continue
        for rep in reps:
            rep.indices = list(range(lo, hi + 1))
            stmt = next(s for s in loop.body
                        if isinstance(s, ast.Assign) and s.target == rep.name)
            sub = subsystem_called(stmt.value, scope)
            for i in rep.indices:
                key = rep.key(i)
                scope.declared[key] = rep.span
                if sub is not None:
                    outs = [n for n, _ in ports_of(sub, "output")]
                    scope.instances[key] = Instance(f"{scope.prefix}{key}.", sub, outs)
                else:
                    scope.signals[key] = scope.prefix + key


def elaborate_loop(ctx: ElabContext, stmt: ast.ForStmt, scope: Scope,
                   statement: Statement) -> None:
    """Elaborate the loop's body once per index (each definition by `statement`)."""
    rep = next((r for r in scope.replicated.values() if r.loop is stmt), None)
    if rep is None or not rep.indices:  # nothing defined, or the range had an error
        return
    outermost = ctx.rep is None  # only an outermost loop becomes a loop of the generated code
    if outermost:
        replica = Replica(len(ctx.replicas), stmt.var, list(rep.indices), stmt.span,
                          scope.prefix)
        ctx.replicas.append(replica)
    first_error = len(ctx.errors)
    try:
        for pos, index in enumerate(rep.indices):
            scope.consts[stmt.var] = float(index)
            with ctx.at(rep=(replica.id, pos) if outermost else ctx.rep):
                for inner in stmt.body:
                    if not isinstance(inner, ast.Assign) or inner.target not in scope.replicated:
                        continue  # reported by declare_loop
                    key = scope.replicated[inner.target].key(index)
                    try:
                        statement(replace(inner, target=key, index=None), scope)
                    except BlockcError as exc:
                        ctx.report(exc)
                        ctx.failed.add(scope.prefix + key)
    finally:
        scope.consts.pop(stmt.var, None)
    # A mistake in the body is made once, not once per instance: report it once.
    seen: set[tuple[str, Span | None]] = set()
    kept = []
    for exc in ctx.errors[first_error:]:
        sig = (exc.message, exc.span)
        if sig not in seen:
            seen.add(sig)
            kept.append(exc)
    ctx.errors[first_error:] = kept
