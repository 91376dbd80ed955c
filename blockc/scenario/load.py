"""Scenario files: an experiment as data (docs/scenarios.md).

A scenario names the plant, the controller, the backend, the duration and the frame, parameter
overrides, the seeds of its runs, the signals to log and where the outputs go. `load` reads and
checks one (every mistake is one message with the file, line and column of the key); `run`
compiles the system once and runs it once per seed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..backends import BACKENDS
from ..build.front import UnknownLogSignal
from ..errors import BlockcError, CompileErrors, Note, Span, clip, did_you_mean
from ..ir.names import split_shown
from ..limits import MAX_FRAMES
from ..syntax.source import check_path
from ..syntax.yamldoc import AnyKey, YamlDoc, finite, node_span
from ..units import TIME, UnitError, check_dim, parse_quantity
from .metrics import Metric, load_metrics
from .sweep import Sweep, load_sweep
from .trim import TrimSpec, load_trim
from .windows import window_bounds

__all__ = ["Scenario", "load"]


# key -> (what it holds, required)
KEYS: dict[str, tuple[str, bool]] = {
    "name": ("the experiment's name (used for the output files)", True),
    "plant": ("the plant diagram, relative to the scenario file", True),
    "controller": ("the controller diagram, relative to the scenario file", True),
    "backend": ("sim, or udp or shm: the plant in the rig emulator", False),
    "link": ("the hardware backend's link: timeout, watchdog, realtime", False),
    "duration": ("simulated time of each run, as '60 s'", True),
    "frame": ("the frame time, as '100 us' (default: the diagrams')", False),
    "params": ("parameter overrides by part: plant.x: 1, ctl.y: '2 deg'", False),
    "seeds": ("a list of whole numbers: one run each", False),
    "seed_param": ("the parameter each run's seed is given to, as plant.seed", False),
    "disconnect": ("inputs left unwired, as [ctl.AI2]: a wiring fault", False),
    "log": ("the signals to record, as ctl.torque or plant.cyl[*].p", True),  # (a trim: its
    # steady signals are logged without it)
    "decimate": ("log every n-th frame (default 1)", False),
    "outputs": ("where the logs, the picture and the summary go", True),
    "summary": ("what the summary measures (the demand and response signals)", False),
    "initial_state": ("the operating point each run starts from: a state file (.npz, blockc "
                      "run --save-state) or a trim scenario (.yaml)", False),
    "trim": ("a trim run to a steady operating point: steady, window (docs/scenarios.md)",
             False),
    "sweep": ("the cases of a parameter study: grid, cases or random (docs/studies.md)", False),
    "metrics": ("what a study's table measures of each run: mean, rms, min, max, final, at",
                False),
}
OUTPUT_KEYS = {"dir": "a directory, relative to the scenario file",
               "plot": "the composite picture's file name (.png)",
               "plot_signal": "the signal drawn for every run",
               "plot_reference": "a signal drawn once, over them (the demand)",
               "plot_metric": "a study: the metric its picture draws (default: the first)",
               "format": "each run's log file: npz (the default), mf4 or csv",
               "logs": "true (the default): a log file per run; false: the table only"}
LOG_FORMATS = ("npz", "mf4", "csv")
LINK_KEYS = {"timeout": "the longest wait for a frame's input, as '100 ms'",
             "watchdog": "frames without input that stop the run (0: never)",
             "realtime": "true: paced at the frame, free running; false: lock-step"}
SUMMARY_KEYS = {"demand": "the demanded signal", "response": "the signal that follows it",
                "holds": "time windows [from, to] of steady demand, in seconds",
                "rise": "[from, to] in seconds: the ramp whose rise time is measured",
                "burn_error": "pairs [measured, set point] per cylinder, as signal names",
                "ranges": "signals whose range over the run is reported"}


@dataclass
class Scenario:
    path: Path
    name: str
    plant: Path
    controller: Path
    backend: str
    duration: float
    frame: float | None
    params: dict[str, Any]
    seeds: list[int]
    seed_param: str | None
    log: list[str]
    disconnect: list[str]
    decimate: int
    out_dir: Path
    plot: str | None
    plot_signal: str | None
    plot_reference: str | None
    summary: dict[str, Any] = field(default_factory=dict)
    log_format: str = "npz"  # each run's log: npz, mf4 or csv
    link: dict[str, Any] = field(default_factory=dict)
    log_spans: dict[str, Span] = field(default_factory=dict)  # where each log entry is written
    key_spans: dict[str, Span] = field(default_factory=dict)  # "summary.demand" -> its value
    sweep: Sweep | None = None  # a parameter study's cases (sweep.py), each run once per seed
    metrics: list[Metric] = field(default_factory=list)  # the study table's columns
    write_logs: bool = True  # a log file per run
    plot_metric: str | None = None  # a study's picture: the metric drawn
    initial_state: Path | None = None  # an operating point each run starts from
    initial_trim: Path | None = None  # a trim scenario whose operating point that is
    trimmed_by: Path | None = None  # that trim, once its point is the initial_state
    trim: TrimSpec | None = None  # a trim run: to a steady operating point (trim.py)

    @property
    def study(self) -> bool:
        """A parameter study: its runs' rows go into a table (study.py)."""
        return self.sweep is not None or bool(self.metrics)


def _text(doc: YamlDoc, key: str, node: yaml.Node) -> str:
    v = doc.value(node)
    if not isinstance(v, str) or not v.strip():
        raise doc.fail(node, f"'{key}' must be text ({KEYS.get(key, ('',))[0]})")
    return v


def _seconds(doc: YamlDoc, key: str, node: yaml.Node, positive: bool = True) -> float:
    v = doc.value(node)
    try:
        q = parse_quantity(str(v)) if isinstance(v, str) else None
    except UnitError as exc:
        raise doc.fail(node, f"'{key}': {exc.message}") from None
    if q is None:
        if isinstance(v, int | float) and not isinstance(v, bool):
            if not finite(v):
                raise doc.fail(node, f"'{key}' must be a finite time, got {clip(repr(v))}")
            seconds = float(v)
        else:
            raise doc.fail(node, f"'{key}' must be a time, as '60 s'")
    else:
        if check_dim(q.dim, TIME, key):
            raise doc.fail(node, f"'{key}' must be a time, as '60 s', got '{v}'")
        seconds = float(q.value)  # (parse_quantity refuses a non-finite one)
    if positive and not seconds > 0:
        raise doc.fail(node, f"'{key}' must be a positive time, got '{v}'")
    return seconds


def _path(doc: YamlDoc, key: str, node: yaml.Node) -> Path:
    """A path the scenario names, relative to the scenario file."""
    return (doc.path.parent / check_path(_text(doc, key, node), key, node_span(str(doc.path),
                                                                              node))).resolve()


def _file(doc: YamlDoc, key: str, node: yaml.Node) -> Path:
    p = _path(doc, key, node)
    try:
        found = p.is_file()
    except OSError as exc:  # a name longer than the system allows
        raise doc.fail(node, f"'{key}': {exc.strerror}: {clip(str(p))}") from None
    if not found:
        raise doc.fail(node, f"'{key}': no such file {clip(str(p))}")
    return p


def _link(doc: YamlDoc, node: yaml.Node | None, backend: str) -> dict[str, Any]:
    link: dict[str, Any] = {"timeout": 0.1, "watchdog": 0, "realtime": False}
    if node is None:
        return link
    if backend == "sim":
        raise doc.fail(node, "'link' is for the hardware backends (backend: udp or shm)")
    keys = {k: v for k, (_, v) in doc.mapping(node, "link", LINK_KEYS).items()}
    if "timeout" in keys:
        link["timeout"] = _seconds(doc, "timeout", keys["timeout"])
    if "watchdog" in keys:
        w = doc.value(keys["watchdog"])
        if isinstance(w, bool) or not isinstance(w, int) or not 0 <= w <= MAX_FRAMES:
            raise doc.fail(keys["watchdog"], "'watchdog' must be a whole number of frames >= 0 "
                                             "(and at most 2^53)")
        link["watchdog"] = w
    if "realtime" in keys:
        rt = doc.value(keys["realtime"])
        if not isinstance(rt, bool):
            raise doc.fail(keys["realtime"], "'realtime' must be true or false")
        link["realtime"] = rt
    return link


def located_log_error(scn: Scenario, exc: UnknownLogSignal, part: str = "") -> BlockcError:
    """An unknown signal of a log request, placed at the scenario's `log:` entry that asked
    for it; `part` is the prefix the request lost on its way to one part's diagram."""
    span = scn.log_spans.get(part + exc.label)
    return exc.at(span) if span is not None else exc


def blame_param(scn: Scenario, exc: BlockcError, accepts: Callable[[str, Any], None],
                given: Mapping[str, Any] | None = None, where: str = "params") -> BlockcError:
    """`exc`, raised by a check of the scenario's parameters, with the scenario's own place
    for the value at fault (under `where`: params, or sweep): the first one that
    `accepts(name, value)` refuses alone. An error
    with no position of its own (an unknown name) moves there; one located in a diagram (a
    value of the wrong dimension) gets a note there."""
    if isinstance(exc, CompileErrors):
        if len(exc.errors) != 1:
            return exc  # several mistakes: each already where it is
        exc = exc.errors[0]
    for name, value in (given if given is not None else scn.params).items():
        span = scn.key_spans.get(f"{where}.{name}")
        if span is None:
            continue
        try:
            accepts(name, value)
        except BlockcError:
            if exc.span is None:
                return BlockcError(exc.message, span, exc.notes)
            exc.notes.append(Note(f"the scenario gives {name} = {clip(str(value))} here", span))
            return exc
    return exc


def _trim(doc: YamlDoc, get: dict[str, yaml.Node], backend: str, seeds: int
          ) -> TrimSpec | None:
    """A trim scenario's `trim:`, and the keys a trim has no use for refused."""
    if "trim" not in get:
        return None
    if backend != "sim":
        raise doc.fail(get["trim"], f"a trim runs on the sim backend; on the {backend} "
                                    "backend the plant's state is the rig's")
    for key, why in (("sweep", "a study starts from a trim's operating point with "
                               "initial_state: instead"),
                     ("metrics", "a trim measures its steady signals"),
                     ("summary", "a trim measures its steady signals")):
        if key in get:
            raise doc.fail(get[key], f"'{key}' is not for a trim scenario: {why}")
    if seeds > 1:
        raise doc.fail(get["seeds"], "a trim is one run: give it one seed (or none)")
    return load_trim(doc, get["trim"], lambda key, node: _seconds(doc, key, node))


def load(path: str | Path) -> Scenario:
    """Read and check a scenario file."""
    doc = YamlDoc(Path(path), "scenario")
    top = doc.mapping(doc.root, "the scenario", KEYS)
    for key, (what, required) in KEYS.items():
        if required and key not in top and not (key == "log" and "trim" in top):
            raise doc.fail(doc.root, f"missing key '{key}': {what}")
    get = {k: v for k, (_, v) in top.items()}
    backend = doc.value(get["backend"]) if "backend" in get else "sim"
    if backend not in BACKENDS:
        raise doc.fail(get["backend"], f"unknown backend '{backend}'; this version has "
                                       f"{', '.join(BACKENDS)}")
    link = _link(doc, get.get("link"), backend)
    if backend != "sim" and "disconnect" in get:
        raise doc.fail(get["disconnect"], f"'disconnect' is a wiring fault the sim backend "
                                          f"simulates; on the {backend} backend, unplug it")
    params: dict[str, Any] = {}
    param_spans: dict[str, Span] = {}
    if "params" in get:
        for k, v in doc.mapping(get["params"], "params", AnyKey()).items():
            value = doc.value(v[1])
            if isinstance(value, bool) or not isinstance(value, int | float | str):
                raise doc.fail(v[1], f"parameter '{clip(k)}': a number or a quantity as '2 deg'")
            if not isinstance(value, str) and not finite(value):
                raise doc.fail(v[1], f"parameter '{clip(k)}': {clip(repr(value))} is not a "
                                     "finite number")
            params[k] = value
            param_spans[k] = node_span(str(doc.path), v[1])
    seeds: list[int] = []
    if "seeds" in get:
        raw = doc.value(get["seeds"])
        if not isinstance(raw, list) or not raw or not all(
                isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= MAX_FRAMES
                for s in raw):
            raise doc.fail(get["seeds"], "'seeds' must be a list of whole numbers >= 0 (and at "
                                         "most 2^53: a seed is given to a parameter exactly)")
        seeds = raw
    seed_param = _text(doc, "seed_param", get["seed_param"]) if "seed_param" in get else None
    if seeds and seed_param is None:
        raise doc.fail(get["seeds"], "'seeds' needs 'seed_param': the parameter they set")
    log = doc.value(get["log"]) if "log" in get else []
    if "log" in get and (not isinstance(log, list) or not log or not all(
            isinstance(s, str) for s in log)):
        raise doc.fail(get["log"], "'log' must be a list of signal names")
    # (by the signal's name: an entry may say the unit it is shown in, `plant.p in bar`)
    log_spans = {split_shown(item.value)[0]: node_span(str(doc.path), item)
                 for item in get["log"].value if isinstance(item, yaml.ScalarNode)} \
        if "log" in get else {}
    trim = _trim(doc, get, backend, len(seeds))
    if trim is not None:  # (its steady signals are logged, where the trim names them)
        named = {split_shown(entry)[0] for entry in log}
        log += [s.entry for s in trim.steady if s.signal not in named]
        log_spans.update({s.signal: s.span for s in trim.steady if s.signal not in log_spans})
    disconnect = doc.value(get["disconnect"]) if "disconnect" in get else []
    if not isinstance(disconnect, list) or not all(isinstance(s, str) for s in disconnect):
        raise doc.fail(get["disconnect"], "'disconnect' must be a list of inputs, as [ctl.AI2]")
    decimate = doc.value(get["decimate"]) if "decimate" in get else 1
    if isinstance(decimate, bool) or not isinstance(decimate, int) or \
            not 1 <= decimate <= MAX_FRAMES:
        raise doc.fail(get["decimate"], "'decimate' must be a whole number >= 1 (and at most "
                                        "2^53)")
    outs = {k: v for k, (_, v) in doc.mapping(get["outputs"], "outputs", OUTPUT_KEYS).items()}
    if "dir" not in outs:
        raise doc.fail(get["outputs"], "missing key 'dir' in outputs: where the files go")
    plot = _text(doc, "plot", outs["plot"]) if "plot" in outs else None
    if plot is not None and not plot.lower().endswith(".png"):
        raise doc.fail(outs["plot"], f"'plot' is written as PNG: it must end in .png, got "
                                     f"'{plot}'")
    log_format = _text(doc, "format", outs["format"]) if "format" in outs else "npz"
    if log_format not in LOG_FORMATS:
        raise doc.fail(outs["format"], f"'format' must be one of {', '.join(LOG_FORMATS)}, got "
                                       f"'{log_format}'{did_you_mean(log_format, LOG_FORMATS)}")
    write_logs = doc.value(outs["logs"]) if "logs" in outs else True
    if not isinstance(write_logs, bool):
        raise doc.fail(outs["logs"], "'logs' must be true or false")
    summary: dict[str, Any] = {}
    key_spans = {f"outputs.{k}": node_span(str(doc.path), v) for k, v in outs.items()}
    key_spans.update({f"params.{k}": span for k, span in param_spans.items()})
    if "seed_param" in get:
        key_spans["seed_param"] = node_span(str(doc.path), get["seed_param"])
    if "summary" in get:
        for k, (_, v) in doc.mapping(get["summary"], "summary", SUMMARY_KEYS).items():
            key_spans[f"summary.{k}"] = node_span(str(doc.path), v)
            if k == "rise":
                summary[k] = window_bounds(doc, v, "rise")
            elif k == "holds":
                if not isinstance(v, yaml.SequenceNode):
                    raise doc.fail(v, "'holds' is a list of windows [from, to]")
                summary[k] = [window_bounds(doc, item, "holds") for item in v.value]
            else:
                summary[k] = doc.value(v)
    sweep = load_sweep(doc, get["sweep"]) if "sweep" in get else None
    if sweep is not None:
        key_spans.update({f"sweep.{k}": span for k, span in sweep.spans.items()})
        if backend != "sim":
            raise doc.fail(get["sweep"], f"a sweep runs on the sim backend; on the {backend} "
                                         "backend, run each case as a scenario of its own")
    metrics = load_metrics(doc, get["metrics"]) if "metrics" in get else []
    initial_state = _file(doc, "initial_state", get["initial_state"]) \
        if "initial_state" in get else None
    initial_trim = None
    if "initial_state" in get and backend != "sim":
        raise doc.fail(get["initial_state"], f"'initial_state' is for the sim backend; on the "
                                             f"{backend} backend the plant's state is the rig's")
    if initial_state is not None:
        key_spans["initial_state"] = node_span(str(doc.path), get["initial_state"])
        if initial_state.suffix.lower() in (".yaml", ".yml"):  # a trim: run when it is used
            if initial_state == doc.path.resolve():
                raise doc.fail(get["initial_state"], "a scenario cannot start from its own "
                                                     "operating point")
            initial_trim, initial_state = initial_state, None
        elif initial_state.suffix.lower() != ".npz":
            raise doc.fail(get["initial_state"], "'initial_state' is a state file (.npz) or a "
                                                 "trim scenario (.yaml)")
    if "duration" in get:
        key_spans["duration"] = node_span(str(doc.path), get["duration"])
    return Scenario(
        path=doc.path, name=_text(doc, "name", get["name"]),
        plant=_file(doc, "plant", get["plant"]),
        controller=_file(doc, "controller", get["controller"]), backend=backend,
        duration=_seconds(doc, "duration", get["duration"]),
        frame=_seconds(doc, "frame", get["frame"]) if "frame" in get else None,
        params=params, seeds=seeds or [0], seed_param=seed_param, log=log,
        disconnect=disconnect, decimate=decimate,
        out_dir=_path(doc, "dir", outs["dir"]), plot=plot,
        plot_signal=_text(doc, "plot_signal", outs["plot_signal"]) if "plot_signal" in outs
        else None,
        log_format=log_format,
        plot_reference=_text(doc, "plot_reference", outs["plot_reference"])
        if "plot_reference" in outs else None,
        summary=summary, link=link, log_spans=log_spans, key_spans=key_spans, sweep=sweep,
        metrics=metrics, write_logs=write_logs,
        plot_metric=_text(doc, "plot_metric", outs["plot_metric"]) if "plot_metric" in outs
        else None, initial_state=initial_state, initial_trim=initial_trim, trim=trim)
