"""Scopes of elaboration: what the names of one diagram or subsystem instance stand for, and
what a definition declares (its ports and parameters)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ..blocks import EXPR, REGISTRY
from ..errors import Span
from ..fmi import FmuModel
from ..ir.ops import FUNCTIONS
from ..syntax import ast

if TYPE_CHECKING:  # (a type only: the loader brings the parser, and lark, which a
    # warm start never needs)
    from ..syntax.loader import FileScope

__all__ = ["BUILTIN_NAMES", "Instance", "Replicated", "Scope", "ports_of", "params_of",
           "statements", "subsystem_called"]

# Names a subsystem cannot take: a call by that name is the built-in block or function.
BUILTIN_NAMES = frozenset(FUNCTIONS) | frozenset(REGISTRY) | {EXPR.name}


@dataclass
class Instance:
    """A subsystem instance of a scope (`ctl = pi(...)`): its names begin with `prefix`."""

    prefix: str  # "ctl."
    definition: ast.Definition  # (an FMU's: kind "FMU", named as its model)
    outputs: list[str]
    fmu: FmuModel | None = None  # the FMU an FMU instance runs (elab/fmu.py)


@dataclass
class Replicated:
    """A name defined in a for loop (`cyl[k] = ...`): one member per index value."""

    name: str
    span: Span
    loop: ast.ForStmt
    indices: list[int] = field(default_factory=list)  # filled once the range is evaluated

    def key(self, index: int) -> str:
        return f"{self.name}[{index}]"

    def keys(self) -> list[str]:
        return [self.key(i) for i in self.indices]


@dataclass
class Scope:
    """One diagram or subsystem instance being elaborated: its local names and what each
    stands for (full hierarchical names)."""

    prefix: str
    definition: ast.Definition
    files: FileScope
    params: dict[str, str] = field(default_factory=dict)  # local -> full name
    signals: dict[str, str] = field(default_factory=dict)
    instances: dict[str, Instance] = field(default_factory=dict)
    declared: dict[str, Span] = field(default_factory=dict)
    frac: str | None = None  # inside an event task: the detector whose output `frac` names
    replicated: dict[str, Replicated] = field(default_factory=dict)  # names of for loops
    consts: dict[str, float] = field(default_factory=dict)  # loop variables being expanded


def statements(body, task: ast.TaskStmt | None = None
               ) -> Iterator[tuple[ast.Stmt, ast.TaskStmt | None]]:
    """Every statement of a body with the task it is in, task bodies included."""
    for stmt in body:
        yield stmt, task
        if isinstance(stmt, ast.TaskStmt):
            yield from statements(stmt.body, stmt)


def ports_of(definition: ast.Definition, kind: str) -> list[tuple[str, Span]]:
    """The inputs or outputs (`kind`) a definition declares, with where each is written."""
    return [p for s in definition.body if isinstance(s, ast.PortStmt) and s.kind == kind
            for p in s.names]


def params_of(definition: ast.Definition) -> list[ast.ParamDef]:
    return [d for s in definition.body if isinstance(s, ast.ParamStmt) for d in s.defs]


def subsystem_called(e: ast.Expr, scope: Scope) -> ast.Definition | None:
    """The subsystem `e` instantiates, if it is a call of one this scope's file sees."""
    if isinstance(e, ast.Call) and e.func not in BUILTIN_NAMES:
        return scope.files.subsystems.get(e.func)
    return None
