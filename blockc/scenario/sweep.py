"""A scenario's sweep: the cases of a parameter study (docs/studies.md).

    sweep:
      grid:                                   # every combination (the first varies slowest)
        plant.spark_adv: [20 deg, 25 deg, 30 deg]
        ctl.kp: {from: 1, to: 3, steps: 5}    # 1, 1.5, ..., 3 (ends included)
    sweep:
      cases:                                  # a list of cases, each its own values
        - {plant.spark_adv: 20 deg, ctl.kp: 1}
        - {plant.spark_adv: 30 deg}
    sweep:
      random:                                 # a Latin hypercube within bounds, seeded
        samples: 20
        seed: 1
        bounds: {plant.spark_adv: [15 deg, 35 deg], ctl.kp: [1, 3]}

A value is a number or a quantity as a parameter takes it (`'20 deg'`); a range's or a
bound's two ends are in one unit, and the values between them are written in it, so each is
checked against the parameter's dimension as `--set` checks it. Each case runs once per seed
of the scenario. Every mistake is one message at its key; a name the system does not have is
found when it is compiled (`blame`, at the name's key).
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml

from ..errors import Span, clip
from ..syntax.yamldoc import AnyKey, YamlDoc, finite, node_span

__all__ = ["MAX_CASES", "Sweep", "load_sweep"]

KINDS = {"grid": "parameters and their values (lists, or ranges {from, to, steps})",
         "cases": "a list of cases: each a mapping of parameters to values",
         "random": "samples, seed and bounds {parameter: [low, high]}: a Latin hypercube"}
RANGE_KEYS = {"from": "the first value", "to": "the last value",
              "steps": "how many values, ends included (2 or more)"}
RANDOM_KEYS = {"samples": "how many cases", "seed": "the sampler's seed (a whole number)",
               "bounds": "each parameter's [low, high]"}
MAX_CASES = 1_000_000
_QUANTITY = re.compile(r"\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*")


@dataclass
class Sweep:
    kind: str
    names: list[str]
    cases: list[dict[str, Any]]  # each case's values, as a parameter takes them
    spans: dict[str, Span] = field(default_factory=dict)  # where each name is written


def _value(doc: YamlDoc, node: yaml.Node, name: str) -> Any:
    value = doc.value(node)
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise doc.fail(node, f"'{clip(name)}': a value is a number or a quantity as '20 deg'")
    if not isinstance(value, str) and not finite(value):
        raise doc.fail(node, f"'{clip(name)}': {clip(repr(value))} is not a finite number")
    return value


def _split(doc: YamlDoc, node: yaml.Node, name: str) -> tuple[float, str]:
    """A range's end: its number and its unit's text ('' for a plain number)."""
    value = _value(doc, node, name)
    if not isinstance(value, str):
        return float(value), ""
    m = _QUANTITY.fullmatch(value)
    if m is None:
        raise doc.fail(node, f"'{clip(name)}': a range's end is a number with a unit, as "
                             f"'20 deg', got '{clip(value)}'")
    return float(m.group(1)), m.group(2)


def _ends(doc: YamlDoc, lo: yaml.Node, hi: yaml.Node, name: str) -> tuple[float, float, str]:
    (a, unit), (b, other) = _split(doc, lo, name), _split(doc, hi, name)
    if unit != other:
        raise doc.fail(hi, f"'{clip(name)}': both ends in one unit, got '{unit}' and '{other}'")
    if not a < b:
        raise doc.fail(hi, f"'{clip(name)}': the last end must be above the first "
                           f"({a:g} to {b:g})")
    return a, b, unit


def _written(x: float, unit: str) -> Any:
    return f"{x!r} {unit}" if unit else x


def _grid_values(doc: YamlDoc, node: yaml.Node, name: str) -> list[Any]:
    if isinstance(node, yaml.SequenceNode):
        if not node.value:
            raise doc.fail(node, f"'{clip(name)}': a list of at least one value")
        return [_value(doc, item, name) for item in node.value]
    if isinstance(node, yaml.MappingNode):
        keys = {k: v for k, (_, v) in doc.mapping(node, f"'{clip(name)}'s range",
                                                   RANGE_KEYS).items()}
        for key, what in RANGE_KEYS.items():
            if key not in keys:
                raise doc.fail(node, f"'{clip(name)}': a range needs '{key}': {what}")
        steps = doc.value(keys["steps"])
        if isinstance(steps, bool) or not isinstance(steps, int) or not 2 <= steps <= MAX_CASES:
            raise doc.fail(keys["steps"], f"'steps' must be a whole number from 2 to "
                                          f"{MAX_CASES}, got {clip(repr(steps))}")
        a, b, unit = _ends(doc, keys["from"], keys["to"], name)
        return [_written(float(x), unit) for x in np.linspace(a, b, steps)]
    raise doc.fail(node, f"'{clip(name)}': a list of values, or a range {{from, to, steps}}")


def _grid(doc: YamlDoc, node: yaml.Node) -> Sweep:
    entries = doc.mapping(node, "'grid'", AnyKey())
    if not entries:
        raise doc.fail(node, "'grid' needs at least one parameter")
    names = list(entries)
    axes = [_grid_values(doc, v, k) for k, (_, v) in entries.items()]
    if math.prod(len(a) for a in axes) > MAX_CASES:
        raise doc.fail(node, f"the grid has {math.prod(len(a) for a in axes)} cases; a sweep "
                             f"has at most {MAX_CASES}")
    cases = [dict(zip(names, values, strict=True)) for values in itertools.product(*axes)]
    spans = {k: node_span(str(doc.path), key) for k, (key, _) in entries.items()}
    return Sweep("grid", names, cases, spans)


def _cases(doc: YamlDoc, node: yaml.Node) -> Sweep:
    if not isinstance(node, yaml.SequenceNode) or not node.value:
        raise doc.fail(node, "'cases' is a list of cases, each a mapping of parameters to values")
    if len(node.value) > MAX_CASES:
        raise doc.fail(node, f"a sweep has at most {MAX_CASES} cases")
    names: list[str] = []
    spans: dict[str, Span] = {}
    cases = []
    for item in node.value:
        entries = doc.mapping(item, "a case", AnyKey())
        if not entries:
            raise doc.fail(item, "a case gives at least one parameter")
        for k, (key, _) in entries.items():
            if k not in spans:
                names.append(k)
                spans[k] = node_span(str(doc.path), key)
        cases.append({k: _value(doc, v, k) for k, (_, v) in entries.items()})
    return Sweep("cases", names, cases, spans)


def _random(doc: YamlDoc, node: yaml.Node) -> Sweep:
    keys = {k: v for k, (_, v) in doc.mapping(node, "'random'", RANDOM_KEYS).items()}
    for key, what in RANDOM_KEYS.items():
        if key not in keys:
            raise doc.fail(node, f"'random' needs '{key}': {what}")
    samples, seed = doc.value(keys["samples"]), doc.value(keys["seed"])
    if isinstance(samples, bool) or not isinstance(samples, int) or \
            not 1 <= samples <= MAX_CASES:
        raise doc.fail(keys["samples"], f"'samples' must be a whole number from 1 to "
                                        f"{MAX_CASES}, got {clip(repr(samples))}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise doc.fail(keys["seed"], f"'seed' must be a whole number >= 0, got "
                                     f"{clip(repr(seed))}")
    entries = doc.mapping(keys["bounds"], "'bounds'", AnyKey())
    if not entries:
        raise doc.fail(keys["bounds"], "'bounds' needs at least one parameter")
    names = list(entries)
    ends = []
    for name, (_, v) in entries.items():
        if not isinstance(v, yaml.SequenceNode) or len(v.value) != 2:
            raise doc.fail(v, f"'{clip(name)}': bounds are [low, high]")
        ends.append(_ends(doc, v.value[0], v.value[1], name))
    # a Latin hypercube: each parameter's range cut in `samples` strata, one sample in each,
    # the strata of the parameters paired at random
    rng = np.random.default_rng(seed)
    u = np.stack([(rng.permutation(samples) + rng.random(samples)) / samples for _ in names])
    cases = [{n: _written(float(lo + u[i, j] * (hi - lo)), unit)
              for i, (n, (lo, hi, unit)) in enumerate(zip(names, ends, strict=True))}
             for j in range(samples)]
    spans = {k: node_span(str(doc.path), key) for k, (key, _) in entries.items()}
    return Sweep("random", names, cases, spans)


def load_sweep(doc: YamlDoc, node: yaml.Node) -> Sweep:
    """The scenario's `sweep:` (one of grid, cases, random)."""
    entries = doc.mapping(node, "'sweep'", KINDS)
    if len(entries) != 1:
        raise doc.fail(node, "'sweep' has one of grid, cases or random")
    (kind, (_, value)), = entries.items()
    return {"grid": _grid, "cases": _cases, "random": _random}[kind](doc, value)
