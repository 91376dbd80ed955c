"""Scopes of elaboration: what the names of one diagram or subsystem instance stand for."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field

from ..errors import Span
from ..syntax import ast
from ..syntax.loader import FileScope

__all__ = ["Instance", "Family", "Scope", "suggest"]


@dataclass
class Instance:
    prefix: str  # "ctl."
    unit: ast.Unit
    outputs: list[str]


@dataclass
class Family:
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
    prefix: str
    unit: ast.Unit
    files: FileScope
    params: dict[str, str] = field(default_factory=dict)  # local -> full name
    signals: dict[str, str] = field(default_factory=dict)
    instances: dict[str, Instance] = field(default_factory=dict)
    declared: dict[str, Span] = field(default_factory=dict)
    frac: str | None = None  # inside an event task: the detector whose output `frac` names
    families: dict[str, Family] = field(default_factory=dict)  # replicated names
    consts: dict[str, float] = field(default_factory=dict)  # loop variables being expanded


def suggest(name: str, candidates) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""


