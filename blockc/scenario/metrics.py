"""A scenario's metrics: the numbers a study's table gives for each run (docs/studies.md).

    metrics:
      torque_mean: {mean: ctl.torque, from: ctl.up_end + 5 s, to: ctl.down_start}
      torque_rms: {rms: ctl.torque, from: 5 s}
      spark_end: {final: ctl.spark}
      torque_at_12s: {at: ctl.torque, t: 12 s}

Each is one of mean, rms, min, max or final of a logged signal over a window (`from` and
`to`, each a time or a parameter with an offset, as the summary's windows: windows.py; the
whole run without them), or its value `at` a time `t` (the logged row nearest it). Values are
in the signal's display unit (the log's `in`, else its own), which the column's name says.
A window with no logged row in it gives NaN.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import yaml

from ..errors import BlockcError, Span, clip, did_you_mean
from ..results import Result
from ..syntax.yamldoc import AnyKey, YamlDoc, node_span
from .windows import Bound, bound, values_for

__all__ = ["KINDS", "Metric", "check_metrics", "column", "load_metrics", "measure"]

KINDS = ("mean", "rms", "min", "max", "final", "at")
WINDOW_KEYS = {"from": "where the window starts (default: the run's start)",
               "to": "where it ends (default: the run's end)", "t": "the time of `at`"}
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*")
_SIGNAL = re.compile(r"[A-Za-z_][A-Za-z0-9_.\[\]]*")  # (ctl.an[0].d90)


@dataclass(frozen=True)
class Metric:
    name: str
    kind: str
    signal: str
    start: Bound | None = None  # (for `at`: its time)
    end: Bound | None = None
    span: Span | None = None  # the signal's, in the scenario

    def bounds(self) -> list[Bound]:
        return [b for b in (self.start, self.end) if b is not None]


def load_metrics(doc: YamlDoc, node: yaml.Node) -> list[Metric]:
    metrics = []
    for name, (key, value) in doc.mapping(node, "'metrics'", AnyKey()).items():
        if not _NAME.fullmatch(name):
            raise doc.fail(key, f"a metric's name is a word (letters, digits, _ and .), got "
                                f"'{clip(name)}'")
        allowed = {**dict.fromkeys(KINDS, "a signal"), **WINDOW_KEYS}
        entries = doc.mapping(value, f"metric '{name}'", allowed)
        kinds = [k for k in entries if k in KINDS]
        if len(kinds) != 1:
            raise doc.fail(value, f"metric '{name}' is one of {', '.join(KINDS)}: SIGNAL")
        kind = kinds[0]
        signal_node = entries[kind][1]
        signal = doc.value(signal_node)
        if not isinstance(signal, str) or not _SIGNAL.fullmatch(signal):
            raise doc.fail(signal_node, f"metric '{name}': '{kind}' names a logged signal, as "
                                        "ctl.torque or ctl.an[0].d90")
        if kind == "at":
            if "t" not in entries or "from" in entries or "to" in entries:
                raise doc.fail(value, f"metric '{name}': 'at' takes a time 't' (no window)")
            start, end = bound(doc, entries["t"][1]), None
        else:
            if "t" in entries:
                raise doc.fail(entries["t"][0], f"metric '{name}': 't' is for 'at'; a window "
                                                "is 'from' and 'to'")
            start = bound(doc, entries["from"][1]) if "from" in entries else None
            end = bound(doc, entries["to"][1]) if "to" in entries else None
        metrics.append(Metric(name, kind, signal, start, end,
                              node_span(str(doc.path), signal_node)))
    return metrics


def check_metrics(metrics: list[Metric], logged: list[str], params: Mapping[str, float]
                  ) -> None:
    """Every metric's signal is logged and every parameter its window names is the system's."""
    for m in metrics:
        if m.signal not in logged:
            raise BlockcError(f"metric '{m.name}': '{clip(m.signal)}' is not logged (add it to "
                              f"'log'){did_you_mean(m.signal, logged)}", m.span)
        for b in m.bounds():
            if b.param is not None and b.param not in params:
                raise BlockcError(f"metric '{m.name}': unknown parameter '{clip(b.param)}'"
                                  f"{did_you_mean(b.param, params)}", b.span)


def column(m: Metric, r: Result) -> str:
    unit = r.units.get(m.signal, "")
    return f"{m.name} ({unit})" if unit else m.name


def measure(m: Metric, r: Result, defaults: Mapping[str, float],
            given: Mapping[str, object]) -> float:
    """The metric of run `r`, whose parameters are `defaults` with `given` (its overrides)."""
    values = values_for(m.bounds(), defaults, given)
    t, x = r.t, r.shown(m.signal)
    if m.kind == "at":
        assert m.start is not None
        return float(x[int(np.argmin(np.abs(t - m.start.at(values))))]) if len(t) else math.nan
    lo = m.start.at(values) if m.start is not None else -math.inf
    hi = m.end.at(values) if m.end is not None else math.inf
    window = x[(t >= lo) & (t <= hi)]
    if not len(window):
        return math.nan
    if m.kind == "final":
        return float(window[-1])
    return float({"mean": np.mean, "min": np.min, "max": np.max,
                  "rms": lambda w: np.sqrt(np.mean(w ** 2))}[m.kind](window))
