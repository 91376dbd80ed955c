"""`blockc check SCENARIO.yaml`: the scenario, both its diagrams and the system they make, checked
without compiling machine code or running anything.

What a run would find only after its compile is found here in a second: the scenario's keys
(scenario/load.py), each diagram with the scenario's parameters for its part, the merged system
(its parameters, the log list, the disconnected inputs), the parameter of the seeds and of the
summary's windows, and the signals the summary and the picture read (they must be logged); a
study's swept parameters and the signals of its metrics.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from ..build.check import CheckReport, check
from ..build.front import Options, UnknownLogSignal, compile_front
from ..build.sources import SystemSource, split_overrides
from ..errors import BlockcError, did_you_mean, unknown_parameter
from ..ir.names import expand_star
from ..units import quantity
from .load import Scenario, blame_param, load, located_log_error
from .metrics import check_metrics
from .trim import check_window, steady_signals
from .windows import bounds_of, check_bounds

__all__ = ["check_scenario"]


def check_scenario(path: str | Path, params: Mapping[str, object] | None = None,
                   _within: frozenset[Path] = frozenset()
                   ) -> tuple[Scenario, list[CheckReport], str]:
    """The scenario (with `params` as --set changes it), each part's report, and the line that
    says what its runs would be. Every mistake raises a located BlockcError. (`_within`: the
    trims whose check led here, each starting from the next one's point.)"""
    scn = load(path)
    scn.params.update(params or {})
    source = SystemSource((("plant", scn.plant), ("ctl", scn.controller)),
                          tuple(scn.disconnect))
    overrides = {k: quantity(k, v) for k, v in scn.params.items()}  # type: ignore[arg-type]
    by_part = split_overrides(source, overrides)
    reports = []
    for prefix, part in source.parts:
        try:
            reports.append(check(part, by_part[prefix]))
        except BlockcError as exc:
            given = {k: v for k, v in scn.params.items() if k.startswith(f"{prefix}.")}
            raise blame_param(scn, exc, lambda k, v, part=part, prefix=prefix: check(
                part, {k.removeprefix(f"{prefix}."): quantity(k, v)}), given) from None
    try:
        front = compile_front(source, overrides, Options(log=tuple(scn.log)))
    except UnknownLogSignal as exc:
        raise located_log_error(scn, exc) from None
    values = front.ir.param_values
    if scn.seed_param is not None and scn.seed_param not in values:
        raise BlockcError(f"seed_param: {unknown_parameter(scn.seed_param, values)}",
                          scn.key_spans.get("seed_param"))
    check_bounds(bounds_of(scn.summary), values)
    logged = set(front.log_labels)
    for what, name in _read_signals(scn):
        if not any(n in logged for n in expand_star(name, front.ir.signals)) and \
                name not in logged:
            raise BlockcError(f"{what} reads '{name}', which the scenario does not log"
                              f"{did_you_mean(name, logged)}: add it to 'log'",
                              scn.key_spans.get(what))
    if scn.sweep is not None:  # (a study: its parameters are the system's, its metrics
        for name in scn.sweep.names:  # read logged signals; its values are checked by a run)
            if name not in values:
                raise BlockcError(unknown_parameter(name, values), scn.key_spans.get(
                    f"sweep.{name}"))
    check_metrics(scn.metrics, list(front.log_labels), values)
    if scn.trim is not None:  # (its steady signals are logged; its windows whole rows)
        steady_signals(scn.trim, list(front.log_labels))
        check_window(scn.trim, scn.duration, scn.frame or front.ir.frame, scn.decimate)
    start = ""
    if scn.initial_trim is not None:  # (the trim is checked as well: it runs first)
        if scn.initial_trim in _within | {scn.path.resolve()}:
            raise BlockcError(f"'initial_state': {scn.initial_trim.name} starts from this "
                              "scenario's own operating point, through trims that start from "
                              "each other's", scn.key_spans.get("initial_state"))
        trim, _, _ = check_scenario(scn.initial_trim, None, _within | {scn.path.resolve()})
        if trim.trim is None:
            raise BlockcError(f"'initial_state': {scn.initial_trim.name} is not a trim scenario "
                              "(it has no 'trim:')", scn.key_spans.get("initial_state"))
        start = f" from the operating point of {scn.initial_trim.name}"
    runs = len(scn.seeds) * (len(scn.sweep.cases) if scn.sweep is not None else 1)
    what = (f"trim '{scn.name}', at most {scn.duration:g} s in windows of {scn.trim.window:g} s"
            if scn.trim is not None else
            f"scenario '{scn.name}', {runs} run{'s' * (runs != 1)} of {scn.duration:g} s{start}")
    line = (f"{scn.path}: ok: {what} on the {scn.backend} backend, {len(front.log_labels)} "
            f"signals logged, {len(front.ir.nodes)} blocks in the system\n")
    return scn, reports, line


def _read_signals(scn: Scenario) -> list[tuple[str, str]]:
    """(what reads it, signal) for every signal the summary and the picture use."""
    out = []
    for key in ("plot_signal", "plot_reference"):
        name = getattr(scn, key)
        if name:
            out.append((f"outputs.{key}", name))
    s = scn.summary
    for key in ("demand", "response"):
        if isinstance(s.get(key), str):
            out.append((f"summary.{key}", s[key]))
    for pair in s.get("burn_error") or []:
        if isinstance(pair, list):
            out += [("summary.burn_error", n) for n in pair if isinstance(n, str)]
    for name in (s.get("ranges") or {}):
        out.append(("summary.ranges", str(name)))
    return out
