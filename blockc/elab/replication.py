"""Replication in elaboration: `for k in 0..3 ... end` defines `name[k]` once per index value.

The body is elaborated once per index with the loop variable bound to a constant, so each
instance is an ordinary part of the flat diagram (named `cyl[2].p`) and is scheduled and checked
like any other. Every node and task it creates is tagged with its replica and instance position:
the code generator then emits the instances of an outermost loop as one loop over arrays
(`blockc.codegen.replicas`), so the generated code does not grow with the number of instances.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from typing import TYPE_CHECKING

from ..errors import BlockcError, Note, Span
from ..ir import Replica, signals_in
from ..syntax import ast
from .scope import Family, Instance

if TYPE_CHECKING:
    from .elaborate import Elaborator, Scope

__all__ = ["declare_loop", "expand_families", "elaborate_loop", "index_value", "MAX_INSTANCES"]

MAX_INSTANCES = 4096


def declare_loop(el: Elaborator, scope: Scope, stmt: ast.ForStmt,
                 declare: Callable[[str, Span], bool]) -> None:
    """Declare the families a for loop defines; its body holds replicated definitions only."""
    for inner in stmt.body:
        if isinstance(inner, ast.ForStmt):
            el.errors.append(BlockcError(
                "for loops cannot be nested; replicate a subsystem that has its own for loop",
                inner.span, [Note("inside this loop", stmt.span)]))
        elif not isinstance(inner, ast.Assign):
            el.errors.append(BlockcError(
                "a for loop holds replicated definitions (name[k] = ...) only; put parameters, "
                "tasks and log statements outside it or in the subsystem it replicates",
                inner.span, [Note("in this loop", stmt.span)]))
        elif inner.index is None:
            el.errors.append(BlockcError(
                f"a definition in a for loop is replicated: write {inner.target}[{stmt.var}] = "
                "...", inner.target_span))
        elif not (isinstance(inner.index, ast.Name) and inner.index.id == stmt.var):
            el.errors.append(BlockcError(
                f"the index of a replicated definition must be the loop variable: write "
                f"{inner.target}[{stmt.var}]", inner.index.span))
        elif declare(inner.target, inner.target_span):
            scope.families[inner.target] = Family(inner.target, inner.target_span, stmt)


def _bound(el: Elaborator, e: ast.Expr, scope: Scope, what: str) -> int:
    expr = el.lower(e, scope)
    value, dim = el.evaluator.eval(expr)
    el._mark_structural(expr)
    if dim is not None and not dim.is_dimensionless:
        raise BlockcError(f"the {what} of a for range must be a whole number without a unit",
                          e.span)
    if isinstance(value, bool) or not float(value).is_integer():
        raise BlockcError(f"the {what} of a for range must be a whole number, got {value}",
                          e.span)
    return int(value)


def expand_families(el: Elaborator, scope: Scope) -> None:
    """Evaluate each loop's range and declare its members (`cyl[0]` ... `cyl[3]`)."""
    loops: dict[int, list[Family]] = {}
    for fam in scope.families.values():
        loops.setdefault(id(fam.loop), []).append(fam)
    for fams in loops.values():
        loop = fams[0].loop
        try:
            lo = _bound(el, loop.lo, scope, "start")
            hi = _bound(el, loop.hi, scope, "end")
            n = hi - lo + 1
            if n < 1:
                raise BlockcError(f"empty range {lo}..{hi}: a for loop needs at least one "
                                  "instance (both bounds are included)", loop.lo.span)
            if n > MAX_INSTANCES:
                raise BlockcError(f"a for loop has at most {MAX_INSTANCES} instances, this one "
                                  f"{n}", loop.hi.span)
        except BlockcError as exc:
            el.errors.append(exc)
            continue
        for fam in fams:
            fam.indices = list(range(lo, hi + 1))
            stmt = next(s for s in loop.body
                        if isinstance(s, ast.Assign) and s.target == fam.name)
            sub = el._subsystem_call(stmt.value, scope)
            for i in fam.indices:
                key = fam.key(i)
                scope.declared[key] = fam.span
                if sub is not None:
                    outs = [n for s in sub.body if isinstance(s, ast.PortStmt)
                            and s.kind == "output" for n, _ in s.names]
                    scope.instances[key] = Instance(f"{scope.prefix}{key}.", sub, outs)
                else:
                    scope.signals[key] = scope.prefix + key


def elaborate_loop(el: Elaborator, stmt: ast.ForStmt, scope: Scope,
                   stack: tuple[str, ...]) -> None:
    fam = next((f for f in scope.families.values() if f.loop is stmt), None)
    if fam is None or not fam.indices:  # nothing defined, or the range had an error
        return
    outer_rep = el._rep
    if outer_rep is None:  # only an outermost loop becomes a loop of the generated code
        replica = Replica(len(el.replicas), stmt.var, list(fam.indices), stmt.span, scope.prefix)
        el.replicas.append(replica)
    first_error = len(el.errors)
    try:
        for pos, index in enumerate(fam.indices):
            scope.consts[stmt.var] = float(index)
            if outer_rep is None:
                el._rep = (replica.id, pos)
            for inner in stmt.body:
                if not isinstance(inner, ast.Assign) or inner.target not in scope.families:
                    continue  # reported by declare_loop
                key = scope.families[inner.target].key(index)
                try:
                    el._statement(replace(inner, target=key, index=None), scope, stack)
                except BlockcError as exc:
                    el.errors.append(exc)
                    el.failed.add(scope.prefix + key)
    finally:
        scope.consts.pop(stmt.var, None)
        el._rep = outer_rep
    # A mistake in the body is made once, not once per instance: report it once.
    seen: set[tuple[str, Span | None]] = set()
    kept = []
    for exc in el.errors[first_error:]:
        sig = (exc.message, exc.span)
        if sig not in seen:
            seen.add(sig)
            kept.append(exc)
    el.errors[first_error:] = kept


def index_value(el: Elaborator, e: ast.Index, scope: Scope) -> tuple[Family, int]:
    """The family an index expression names and the (checked) index value."""
    base = e.base
    if not isinstance(base, ast.Name) or base.id not in scope.families:
        what = base.id if isinstance(base, ast.Name) else ast.render(base)
        raise BlockcError(f"'{what}' is not defined in a for loop, so it cannot be indexed",
                          base.span)
    fam = scope.families[base.id]
    if e.index is None:
        raise BlockcError(f"{base.id}[*] stands for every instance: it is allowed in sum(), "
                          "mean(), min(), max() and log only", e.span)
    expr = el.lower(e.index, scope)
    if signals_in(expr):
        raise BlockcError("an index must be a constant: a number, a parameter or the loop "
                          "variable, not a signal", e.index.span)
    value, dim = el.evaluator.eval(expr)
    el._mark_structural(expr)
    if (dim is not None and not dim.is_dimensionless) or isinstance(value, bool) or \
            not float(value).is_integer():
        raise BlockcError(f"an index must be a whole number, got {value}", e.index.span)
    i = int(value)
    if fam.indices and i not in fam.indices:
        raise BlockcError(f"index {i} is out of range: '{fam.name}' is defined for "
                          f"{fam.indices[0]}..{fam.indices[-1]}", e.index.span,
                          [Note("defined here", fam.span)])
    return fam, i
