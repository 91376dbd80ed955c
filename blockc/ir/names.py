"""Hierarchical names of signals and parameters, and the patterns over them.

A name is a path of instance names and a signal: `ctl.pi.i`, `cyl[2].p`. In a system each name
begins with its part (`plant.cyl[2].p`, `ctl.kp`). `name[*]` stands for every instance of a
replicated name, in index order (`cyl[*].p`: `cyl[0].p`, `cyl[1].p`, ...).
"""

from __future__ import annotations

import re
from collections.abc import Iterable

__all__ = ["STAR", "expand_star", "matches_star", "split_part", "of_part", "with_part",
           "split_shown"]

STAR = "[*]"


def _star_pattern(pattern: str) -> re.Pattern[str]:
    return re.compile(re.escape(pattern).replace(re.escape(STAR), r"\[(-?\d+)\]") + "$")


def matches_star(pattern: str, name: str) -> bool:
    """`cyl[*].p` matches `cyl[2].p`; a pattern without `[*]` matches itself only."""
    if STAR not in pattern:
        return pattern == name
    return _star_pattern(pattern).match(name) is not None


def expand_star(pattern: str, names: Iterable[str]) -> list[str]:
    """The names `pattern` stands for, in index order; a pattern without `[*]` is itself, and
    one that matches nothing is kept, for the caller to report as unknown."""
    if STAR not in pattern:
        return [pattern]
    rx = _star_pattern(pattern)
    found = sorted((tuple(int(g) for g in m.groups()), name)
                   for name in names if (m := rx.match(name)))
    return [name for _, name in found] or [pattern]


def split_shown(entry: str) -> tuple[str, str]:
    """(name, unit) of a log request's entry: `plant.p in bar`, or a name alone (unit '')."""
    name, _, unit = entry.partition(" in ")
    return name.strip(), unit.strip()


def split_part(name: str) -> tuple[str, str]:
    """(part, name within the part): `plant.cyl[0].p` -> ("plant", "cyl[0].p")."""
    part, _, rest = name.partition(".")
    return part, rest


def of_part(names: Iterable[str], part: str) -> list[str]:
    """The names of one part, without its prefix."""
    return [rest for p, rest in map(split_part, names) if p == part and rest]


def with_part(part: str, name: str) -> str:
    return f"{part}.{name}"
