"""A scenario's `trim:` key: a run to a steady operating point (trim_run.py runs it;
docs/scenarios.md, "Trim runs").

    trim:
      steady: {ctl.torque: 0.02 ftlbf, ctl.throttle: 0.05 deg, "ctl.fuel[*].trim": 0.001}
      window: 0.4 s

It is steady when, for every steady signal, its mean over a window differs from its mean over
the window before by no more than its tolerance (a number in the signal's display unit, or a
quantity): a mean, so that a signal that swings within a cycle (a pressure, the brake torque)
settles too when the window is a whole number of cycles.
"""

from __future__ import annotations

from dataclasses import dataclass

import yaml

from ..errors import BlockcError, Span, clip, did_you_mean
from ..ir.names import expand_star, split_shown
from ..syntax.yamldoc import AnyKey, YamlDoc, finite, node_span
from ..units import UnitError, check_dim, parse_quantity, parse_unit, unit_factor

__all__ = ["Steady", "TrimSpec", "check_window", "load_trim", "steady_signals", "tolerance"]

TRIM_KEYS = {"steady": "the signals that must settle, each with its tolerance",
             "window": "the span each mean is taken over, as '0.4 s' (whole cycles)"}


@dataclass(frozen=True)
class Steady:
    signal: str  # a logged signal, or a family as ctl.fuel[*].trim
    tolerance: float | str  # a number in the signal's display unit, or a quantity
    span: Span
    entry: str = ""  # as the key says it: the signal, and the unit it is shown in if any


@dataclass(frozen=True)
class TrimSpec:
    steady: list[Steady]
    window: float  # s
    window_span: Span | None = None


def load_trim(doc: YamlDoc, node: yaml.Node, seconds) -> TrimSpec:
    """The `trim:` key (`seconds(key, node)` reads a time as the scenario's other keys)."""
    keys = {k: v for k, (_, v) in doc.mapping(node, "'trim'", TRIM_KEYS).items()}
    for key, what in TRIM_KEYS.items():
        if key not in keys:
            raise doc.fail(node, f"missing key '{key}' in trim: {what}")
    steady = []
    for name, (key, value) in doc.mapping(keys["steady"], "'steady'", AnyKey()).items():
        tol = doc.value(value)
        if isinstance(tol, bool) or not isinstance(tol, int | float | str):
            raise doc.fail(value, f"steady '{clip(name)}': a tolerance, as 0.01 or '0.05 deg'")
        if isinstance(tol, str):
            try:
                parse_quantity(tol)
            except UnitError as exc:
                raise doc.fail(value, f"steady '{clip(name)}': {exc.message}") from None
        elif not (finite(tol) and tol > 0):
            raise doc.fail(value, f"steady '{clip(name)}': the tolerance must be a positive "
                                  f"number, got {clip(repr(tol))}")
        # (an entry may say the unit it is shown in, as a log entry does: `plant.p in bar`)
        steady.append(Steady(split_shown(name)[0], tol, node_span(str(doc.path), key), name))
    if not steady:
        raise doc.fail(keys["steady"], "'steady' names at least one signal")
    return TrimSpec(steady, seconds("window", keys["window"]),
                    node_span(str(doc.path), keys["window"]))


def check_window(spec: TrimSpec, duration: float, frame: float, decimate: int) -> int:
    """The frames of a window: a whole number of logged rows (each window's mean is over the
    same rows), and at least two windows within the duration (the first is only compared)."""
    frames = spec.window / frame
    rows = frames / decimate
    if abs(rows - round(rows)) > 1e-9 * max(1.0, rows) or round(rows) < 1:
        raise BlockcError(f"'window' ({spec.window:g} s) must be a whole number of logged rows: "
                          f"of frames of {frame:g} s, every {decimate} logged", spec.window_span)
    if duration < 2 * spec.window * (1 - 1e-9):
        raise BlockcError(f"a trim compares each window with the one before: its duration "
                          f"({duration:g} s) must hold two windows of {spec.window:g} s at least",
                          spec.window_span)
    return round(frames)


def tolerance(s: Steady, name: str, unit: str) -> float:
    """The tolerance of signal `name` (shown in `unit`) in SI."""
    if not isinstance(s.tolerance, str):
        return float(s.tolerance) * unit_factor(unit)
    q = parse_quantity(s.tolerance)
    if q.dim is None:  # (a number YAML read as text: 1e-3)
        return float(q.value) * unit_factor(unit)
    if not unit and not q.dim.is_dimensionless:
        raise BlockcError(f"steady '{s.signal}': {s.tolerance} is not a tolerance of "
                          f"'{name}', which is a number (no unit): give a number", s.span)
    if unit and check_dim(q.dim, parse_unit(unit)[1], name):
        raise BlockcError(f"steady '{s.signal}': {s.tolerance} is not a tolerance of "
                          f"'{name}', which is in {unit}", s.span)
    if q.value <= 0:
        raise BlockcError(f"steady '{s.signal}': the tolerance must be positive, got "
                          f"{s.tolerance}", s.span)
    return float(q.value)


def steady_signals(spec: TrimSpec, logged: list[str]) -> list[tuple[Steady, str]]:
    """Each steady entry's logged signals (a family: each instance); an unlogged one is an
    error at its key."""
    found = []
    for s in spec.steady:
        names = [n for n in expand_star(s.signal, logged) if n in logged]
        if not names:
            raise BlockcError(f"steady: '{clip(s.signal)}' is not a signal of the system"
                              f"{did_you_mean(s.signal, logged)}", s.span)
        found += [(s, n) for n in names]
    return found
