"""The time windows of a scenario's summary, which may follow its parameters.

A bound is a time (`10`, `'10 s'`) or a parameter of the system with an optional offset
(`ctl.up_start`, `'ctl.up_end + 5 s'`), read with the run's values: `--set ctl.up_start=5s`
moves the ramp and the window that measures it together. Each bound is checked where it is
written (the YAML key's position), its parameter when the system is compiled.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import yaml

from ..errors import BlockcError, Span, clip, did_you_mean
from ..syntax.yamldoc import YamlDoc, finite, node_span
from ..units import TIME, UnitError, parse_quantity, quantity

__all__ = ["Bound", "bounds_of", "check_bounds", "resolved", "values_for", "window_bounds"]

_REFERENCE = re.compile(r"\s*([A-Za-z_][A-Za-z0-9_.\[\]]*)\s*(?:([+-])\s*(.+?))?\s*")


@dataclass(frozen=True)
class Bound:
    """A window's end: `param` (or none) plus `offset` seconds."""

    offset: float
    param: str | None = None
    span: Span | None = None

    def at(self, values: Mapping[str, float]) -> float:
        return self.offset + (values[self.param] if self.param is not None else 0.0)


def _time(doc: YamlDoc, node: yaml.Node, text: str) -> float:
    try:
        q = parse_quantity(text)
    except UnitError as exc:
        raise doc.fail(node, f"a window's end must be a time or a parameter: {exc.message}"
                       ) from None
    if q.dim is not None and q.dim != TIME:
        raise doc.fail(node, f"a window's end must be a time, got '{clip(text)}'")
    return q.value


def bound(doc: YamlDoc, node: yaml.Node) -> Bound:
    value = doc.value(node)
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise doc.fail(node, "a window's end must be a time (as 10 or '10 s') or a parameter "
                             "(as ctl.up_start or 'ctl.up_end + 5 s')")
    if not isinstance(value, str):
        if not finite(value):
            raise doc.fail(node, f"a window's end must be finite, got {clip(repr(value))}")
        return Bound(float(value))
    m = _REFERENCE.fullmatch(value)
    if m is None or m.group(1)[0].isdigit():
        return Bound(_time(doc, node, value))
    offset = _time(doc, node, m.group(3)) if m.group(3) else 0.0
    return Bound(-offset if m.group(2) == "-" else offset, m.group(1),
                 node_span(str(doc.path), node))


def window_bounds(doc: YamlDoc, node: yaml.Node, what: str) -> list[Bound]:
    """[from, to]: two bounds."""
    if not isinstance(node, yaml.SequenceNode) or len(node.value) != 2:
        raise doc.fail(node, f"'{what}' is a window [from, to]: two times or parameters")
    return [bound(doc, item) for item in node.value]


def bounds_of(summary: Mapping[str, object]) -> list[Bound]:
    """Every bound of a summary's windows (`rise`, `holds`)."""
    ends = list(summary.get("rise") or [])  # type: ignore[call-overload]
    for hold in summary.get("holds") or []:  # type: ignore[attr-defined]
        ends += list(hold)
    return [b for b in ends if isinstance(b, Bound)]


def values_for(bounds: list[Bound], defaults: Mapping[str, float],
               given: Mapping[str, object]) -> dict[str, float]:
    """The parameter values `bounds` are read with in a run whose parameters are `defaults`
    with `given` (its overrides, as the scenario writes them)."""
    values = dict(defaults)
    for b in bounds:
        if b.param is not None and b.param in given:
            values[b.param] = float(quantity(b.param, given[b.param]).value)  # type: ignore
    return values


def resolved(summary: Mapping[str, object], defaults: Mapping[str, float],
             given: Mapping[str, object]) -> dict[str, object]:
    """The summary with its windows in seconds for runs with these parameters (a window
    written as numbers stays as it is)."""
    values = values_for(bounds_of(summary), defaults, given)

    def at(end: object) -> float:
        return end.at(values) if isinstance(end, Bound) else float(end)  # type: ignore[arg-type]

    out = dict(summary)
    if summary.get("rise"):
        out["rise"] = [at(e) for e in summary["rise"]]  # type: ignore[union-attr]
    if summary.get("holds"):
        out["holds"] = [[at(e) for e in hold] for hold in summary["holds"]]  # type: ignore
    return out


def check_bounds(bounds: list[Bound], params: Mapping[str, float]) -> None:
    """Every parameter a bound names is one of the system's."""
    for b in bounds:
        if b.param is not None and b.param not in params:
            raise BlockcError(f"unknown parameter '{clip(b.param)}' in a summary window"
                              f"{did_you_mean(b.param, params)}", b.span)
