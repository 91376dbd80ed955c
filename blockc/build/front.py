"""The compiler's front half (parse, elaborate, schedule, generate) and its cache.

A warm start should cost little more than importing numba and loading the cached kernel, so the
result of the front half is cached too: keyed by the hash of the top file (or text) and the
options, and valid while every file it read (imported diagrams, table files) has the same content.
The parser (lark) and the scheduler (networkx) are imported only on a miss.
"""

from __future__ import annotations

import os
import pickle
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..codegen.hooks import SIM_HOOKS, KernelHooks
from ..codegen.module import GeneratedModule
from ..codegen.part import PartModule, SystemModule
from ..errors import BlockcError, SourceText, Span, clip, did_you_mean
from ..ir import DiagramIR, Schedule
from ..ir.names import expand_star, split_shown
from ..limits import deep
from ..units import Quantity, display_unit, shown_in
from ..version import __version__, build_id
from .cache import cache_dir
from .sources import Source, SystemSource, digest, file_digest, identity, split_overrides

__all__ = ["Compiled", "Options", "UnknownLogSignal", "compile_front", "elaborate_source"]

_FORMAT = 10  # bump when the pickled layout changes


@dataclass(frozen=True)
class Options:
    """How a source is compiled, beyond its parameters."""

    method: str | None = None  # the integration method, instead of the diagram's
    log: tuple[str, ...] | None = None  # the signals to record, instead of the log statements
    frame: float | None = None  # the frame, instead of the diagram's (s)
    loops: bool = True  # a for loop's instances as one loop of the generated code
    lanes: bool = True  # such a loop's body vectorized, its instances as lanes (codegen/lanes.py)
    hooks: KernelHooks = SIM_HOOKS  # what the backend the kernel is for adds to its frame
    check_all: bool = False  # every real signal checked finite each frame, not only states
    profile: bool = False  # a kernel instrumented for `blockc profile` (codegen/profile.py)
    fast_math: bool = False  # looser arithmetic, opt-in (codegen.module.FAST_MATH)
    # a system's parts compiled on their own (codegen/part.py), a large diagram's segments too
    # (passes/partition.py)
    parts: bool = False
    segment_blocks: int | None = None  # blocks per segment (None: partition.SEGMENT_BLOCKS)
    # a kernel to be served (XCP, the console): with the live run's sampling and staged
    # writes (codegen/sampling.py), which cost an unserved kernel's compile about 0.5 s
    live: bool = False


@dataclass
class Compiled:
    ir: DiagramIR
    schedule: Schedule | None  # (None for a system of parts until `sorted` is asked)
    log_labels: list[str]
    log_names: list[str]
    generated: GeneratedModule | SystemModule  # one kernel, or a system's parts
    deps: list[tuple[str, str]]  # (path, sha256 of its bytes) of every file read
    log_units: list[str] = field(default_factory=list)  # the unit each is shown in

    def sorted(self, loops: bool = True) -> Schedule:
        """The schedule of the IR (a system of parts makes its merged schedule only here: its
        parts have their own, and only a listing needs this one)."""
        if self.schedule is None:
            from ..passes.schedule import schedule

            self.schedule = schedule(self.ir, loops)
            self.schedule.graph = None
        return self.schedule


def _key(source: Source, overrides: Mapping[str, Quantity], options: Options,
         extra: tuple = ()) -> str | None:
    ident = identity(source)
    if ident is None:
        return None  # let the real compile report the missing file
    opts = sorted((k, repr(q.value), str(q.dim)) for k, q in overrides.items())
    # (not the log request: what a kernel logs is data, codegen/image.py)
    material = repr((_FORMAT, __version__, build_id(), ident, opts, replace(options, log=None),
                     *extra))
    return digest(material.encode("utf-8"))[:32]


def _load(path: Path, kind: type = Compiled):
    """The entry at `path` if it is a `kind` whose files are unchanged, else None."""
    try:
        with path.open("rb") as f:
            entry = pickle.load(f)
    except Exception:  # a damaged or outdated entry is a miss, never an error
        return None
    if not isinstance(entry, kind):
        return None
    for dep, dig in entry.deps:
        if file_digest(dep) != dig:
            return None
    return entry


def _store(path: Path, entry: object) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_", suffix=".pkl")
        with os.fdopen(fd, "wb") as f:
            pickle.dump(entry, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache only costs speed


class UnknownLogSignal(BlockcError):
    """A signal asked for in a log request (--log, log=, a scenario's log:) that the diagram
    does not have. `label` is the request's text, for a caller that knows where it is written
    (a scenario's YAML) to place the message there."""

    def __init__(self, label: str, suggestion: str, span: Span | None = None,
                 message: str | None = None):
        super().__init__(message or f"log: unknown signal '{clip(label)}'{suggestion}", span)
        self.label, self.suggestion, self.text = label, suggestion, message

    def at(self, span: Span) -> UnknownLogSignal:
        return UnknownLogSignal(self.label, self.suggestion, span, self.text)


def _resolve_logs(ir: DiagramIR, request: tuple[str, ...] | None
                  ) -> tuple[list[str], list[str], list[str]]:
    """(labels, signals, units) to record: the request, else the log statements, else every
    named top-level signal; each one's unit is the one it is shown in (`p in bar`), else its
    dimension's default. `cyl[*].p` in a request stands for every instance, as in a log
    statement."""
    if request is not None:
        labels, names, units = [], [], []
        for text in request:
            label, unit = split_shown(text)
            for one in expand_star(label, ir.signals):
                name = ir.resolve(one)
                if name is None:
                    raise UnknownLogSignal(one, did_you_mean(one, ir.signals))
                if one in labels:
                    continue
                if unit and (msg := shown_in(one, unit, ir.dims.get(name))) is not None:
                    # (the request's own text, `cyl[*].p`: where a scenario writes it)
                    raise UnknownLogSignal(label, "", message=f"log: {msg}")
                labels.append(one)
                names.append(name)
                units.append(unit or display_unit(ir.dims.get(name)))
        return labels, names, units
    if ir.logs:
        return ([i.label or i.name for i in ir.logs], [i.name for i in ir.logs],
                [i.unit or display_unit(ir.dims.get(i.name)) for i in ir.logs])
    names = [n.name for n in ir.nodes if "." not in n.name and not n.anonymous]
    return names, names, [display_unit(ir.dims.get(n)) for n in names]


def elaborate_source(source: Source, overrides: Mapping[str, Quantity],
                     frame: float | None = None):
    """The IR of a source (a system's parts merged) and the loader that read its files."""
    from ..elab.elaborate import elaborate
    from ..passes.merge import merge_parts
    from ..syntax.loader import Loader

    loader = Loader()
    if isinstance(source, SystemSource):
        ir = merge_parts(elaborate_parts(source, overrides, loader, frame), source.disconnected)
    else:
        files = (loader.load(source) if isinstance(source, Path)
                 else loader.load_text(source[0], source[1]))
        ir = elaborate(files, loader, overrides, frame)
    return ir, loader


def elaborate_parts(source: SystemSource, overrides: Mapping[str, Quantity], loader,
                    frame: float | None = None) -> list[tuple[str, DiagramIR]]:
    """The IR of each part of a system, as it would be alone: (prefix, IR) in bus order."""
    from ..elab.elaborate import elaborate

    by_part = split_overrides(source, overrides)
    return [(prefix, elaborate(loader.load(path), loader, by_part[prefix], frame))
            for prefix, path in source.parts]


def _method(options: Options, ir: DiagramIR) -> None:
    from ..ir import METHODS

    if options.method is not None:
        if options.method not in METHODS:
            raise BlockcError(f"unknown method '{options.method}'; choose one of "
                              f"{', '.join(METHODS)}")
        ir.method = options.method


def _build(source: Source, overrides: Mapping[str, Quantity], options: Options) -> Compiled:
    from ..codegen import generate
    from ..passes.schedule import schedule

    if options.parts and isinstance(source, SystemSource):
        # (a part has no hooks and no instrumentation: Program asks for parts only without)
        assert options.hooks is SIM_HOOKS and not options.profile, "parts of a sim system only"
        return _build_parts(source, overrides, options)
    ir, loader = elaborate_source(source, overrides, options.frame)
    _method(options, ir)
    sched = schedule(ir, options.loops)
    sched.graph = None  # not needed after sorting (and not worth pickling)
    generated = _segments(ir, sched, options) if options.parts else None
    if generated is None:
        generated = generate(ir, sched, options.hooks, options.check_all, options.profile,
                             options.fast_math, sampling=options.live, lanes=options.lanes)
    return Compiled(ir, sched, [], [], generated, _deps(loader, ir))


def _segments(ir: DiagramIR, sched: Schedule, options: Options) -> SystemModule | None:
    """A large diagram's segments, each a part compiled on its own; a large diagram that
    cannot be cut (its for loops, its FMUs), or a small one on the hardware backend, one part
    (None, a small diagram on the sim backend: one kernel)."""
    from ..codegen.segments import generate_segments, generate_whole
    from ..passes.partition import WHOLE, shape

    assert not options.profile, "no segments of an instrumented kernel"
    pieces = shape(ir, sched, options.segment_blocks)
    if pieces is None and options.hooks is not SIM_HOOKS:
        # a small diagram on the hardware backend: one part, the text of it as a system's part,
        # so that a controller run on the model and then on a rig is compiled once (its frame's
        # work takes about 0.3 us more than the one kernel's, bench/hw_part.py: little against
        # a frame's I/O, and a 100 us frame)
        pieces = WHOLE
    if pieces is None:
        return None
    if pieces == WHOLE:
        return generate_whole(ir, sched, options.check_all, options.fast_math, options.lanes)
    return generate_segments(ir, sched, pieces, options.check_all, options.fast_math,
                             options.lanes)


def _build_parts(source: SystemSource, overrides: Mapping[str, Quantity],
                 options: Options) -> Compiled:
    """A system whose parts are compiled on their own: each part's module is generated from
    its own IR, with its I/O on its own bus, and cached on its own (an edited controller
    leaves the engine's entry valid); the merged IR is the program's facts (names, parameters,
    the dump), its schedule is made when asked for (`Compiled.sorted`)."""
    from ..passes.merge import merge_parts

    by_part = split_overrides(source, overrides)
    fronts = [_part_front(bus, path, by_part[prefix], options)
              for bus, (prefix, path) in enumerate(source.parts)]
    ir = merge_parts([(prefix, front.ir) for (prefix, _), front in zip(source.parts, fronts,
                                                                          strict=True)],
                     source.disconnected)
    _method(options, ir)
    modules = [(prefix, front.module) for (prefix, _), front in zip(source.parts, fronts,
                                                                    strict=True)]
    deps = [dep for front in fronts for dep in front.deps]
    return Compiled(ir, None, [], [], SystemModule(modules, list(ir.links)), deps)


@dataclass
class PartFront:
    """The front half's result for one part of a system, cached on its own."""

    ir: DiagramIR  # the part's own IR, its I/O on its bus
    module: PartModule
    deps: list[tuple[str, str]]


def _part_front(bus: int, path: Path, overrides: Mapping[str, Quantity],
                options: Options) -> PartFront:
    """One part's front half, cached by its file, its parameters, its bus and the options."""
    key = _key(path, overrides, options, ("part", bus))
    return _cached(f"part_{key}" if key else None, PartFront,
                   lambda: _build_part(bus, path, overrides, options))


def _build_part(bus: int, path: Path, overrides: Mapping[str, Quantity],
                options: Options) -> PartFront:
    from ..codegen.part import generate_part
    from ..elab.elaborate import elaborate
    from ..passes.merge import on_bus
    from ..passes.schedule import schedule
    from ..syntax.loader import Loader

    loader = Loader()
    ir = elaborate(loader.load(path), loader, overrides, options.frame)
    _method(options, ir)
    sched = schedule(ir, options.loops)
    # the code addresses the part's own bus (the loop hands it its region of the images), so
    # it is the diagram's one part on any bus: a controller compiled as a system's part is the
    # machine code it runs alone on the hardware backend (`_segments`); the IR then says which
    # bus is the part's, for the system's links and channel names
    module = generate_part(ir, sched, options.check_all, options.fast_math, options.lanes)
    for node in ir.nodes:
        node.statics = on_bus(node, bus)
    return PartFront(ir, module, _deps(loader, ir))


def _deps(loader, ir: DiagramIR) -> list[tuple[str, str]]:
    """(path, digest) of every file a compile read: the diagrams and the table files."""
    read = list(loader.files_read())
    read += [n.statics["table_path"] for n in ir.nodes if n.statics.get("table_path")]
    read += [n.statics["fmu_path"] for n in ir.nodes if n.statics.get("fmu_path")]
    return [(p, d) for p in dict.fromkeys(read) if (d := file_digest(p)) is not None]


def compile_front(source: Source, overrides: Mapping[str, Quantity],
                  options: Options = Options()) -> Compiled:
    """The front half's result for `source`, from the cache when nothing it read has changed;
    the log request is resolved on it afterwards (it changes neither the code nor the key)."""
    entry = _front(source, overrides, options)
    labels, names, units = deep(lambda: _resolve_logs(entry.ir, options.log))
    return replace(entry, log_labels=labels, log_names=names, log_units=units)


def _front(source: Source, overrides: Mapping[str, Quantity], options: Options) -> Compiled:
    key = _key(source, overrides, options)
    entry = _cached(f"front_{key}" if key else None, Compiled,
                    lambda: _build(source, overrides, options))
    if isinstance(source, tuple):
        SourceText.register(source[1], source[0])
    return entry


def _cached(name: str | None, kind: type, build):
    """The cache's entry `name` (a `kind`, valid while its files are unchanged), else `build()`
    stored under that name; no cache for a name of None or with BLOCKC_NO_FRONT_CACHE."""
    path = cache_dir() / f"{name}.pkl" if name and not os.environ.get(
        "BLOCKC_NO_FRONT_CACHE") else None
    if path is not None and path.exists():
        entry = deep(lambda: _load(path, kind))
        if entry is not None:
            return entry
    entry = deep(build)
    if path is not None:
        deep(lambda: _store(path, entry))  # pickling walks the IR's trees recursively too
    return entry
