"""The compiler's front half (parse, elaborate, schedule, generate) and its cache.

A warm start should cost little more than importing numba and loading the cached kernel, so the
result of the front half is cached too: keyed by the hash of the top file (or text) and the
options, and valid while every file it read (imported diagrams, table files) has the same content.
The parser (lark) and the scheduler (networkx) are imported only on a miss.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import re
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..codegen.module import GeneratedModule
from ..errors import BlockcError, SourceText
from ..ir import DiagramIR, Schedule
from ..passes.merge import SystemSource
from ..units import Quantity
from .cache import build_id, cache_dir

__all__ = ["Compiled", "compile_front"]

_FORMAT = 2  # bump when the pickled layout changes

# What a program is compiled from: a diagram file, diagram text (text, name), or a system
Source = Path | tuple[str, str] | SystemSource


@dataclass
class Compiled:
    ir: DiagramIR
    schedule: Schedule
    log_labels: list[str]
    log_names: list[str]
    generated: GeneratedModule
    deps: list[tuple[str, str]]  # (path, sha256 of its bytes) of every file read


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _file_digest(path: str) -> str | None:
    try:
        return _digest(Path(path).read_bytes())
    except OSError:
        return None


def _key(source: Source, overrides: Mapping[str, Quantity], method: str | None,
         log: list[str] | None, frame: float | None, loops: bool,
         hardware: bool = False) -> str | None:
    if isinstance(source, SystemSource):
        tops = [_file_digest(str(path)) for _, path in source.parts]
        if None in tops:
            return None
        top = repr(tops)
        where = repr(([(p, str(f.resolve())) for p, f in source.parts], source.disconnected))
    elif isinstance(source, Path):
        top = _file_digest(str(source))
        if top is None:
            return None  # let the real compile report the missing file
        where = str(source.resolve())
    else:
        top, where = _digest(source[0].encode("utf-8")), source[1]
    opts = sorted((k, repr(q.value), str(q.dim)) for k, q in overrides.items())
    material = repr((_FORMAT, __version__, build_id(), where, top, opts, method, log, frame,
                     loops, hardware))
    return _digest(material.encode("utf-8"))[:32]


def _load(path: Path) -> Compiled | None:
    try:
        with path.open("rb") as f:
            entry = pickle.load(f)
    except Exception:  # a damaged or outdated entry is a miss, never an error
        return None
    if not isinstance(entry, Compiled):
        return None
    for dep, digest in entry.deps:
        if _file_digest(dep) != digest:
            return None
    return entry


def _store(path: Path, entry: Compiled) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp_", suffix=".pkl")
        with os.fdopen(fd, "wb") as f:
            pickle.dump(entry, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except OSError:
        pass  # a read-only cache only costs speed


def _expand_all_instances(ir: DiagramIR, request: list[str]) -> list[str]:
    """`cyl[*].p` in a log request stands for every instance, `cyl[0].p, cyl[1].p, ...` in index
    order, as in a log statement; a pattern that matches nothing is kept, to be reported."""
    out: list[str] = []
    for label in request:
        if "[*]" not in label:
            out.append(label)
            continue
        pattern = re.compile(re.escape(label).replace(r"\[\*\]", r"\[(-?\d+)\]") + "$")
        found = sorted((tuple(int(g) for g in m.groups()), name)
                       for name in ir.signals if (m := pattern.match(name)))
        out.extend([name for _, name in found] or [label])
    return out


def _resolve_logs(ir: DiagramIR, request: list[str] | None) -> tuple[list[str], list[str]]:
    """(labels, signals) to record: the request, else the log statements, else every named
    top-level signal."""
    if request is not None:
        from ..elab.scope import suggest

        labels, names = [], []
        for label in dict.fromkeys(_expand_all_instances(ir, request)):
            name = ir.resolve(label)
            if name is None:
                raise BlockcError(f"--log: unknown signal '{label}'{suggest(label, ir.signals)}")
            labels.append(label)
            names.append(name)
        return labels, names
    if ir.logs:
        return [i.label or i.name for i in ir.logs], [i.name for i in ir.logs]
    names = [n.name for n in ir.nodes if "." not in n.name and not n.anonymous]
    return names, names


def _build(source: Source, overrides: Mapping[str, Quantity],
           method: str | None, log: list[str] | None, frame: float | None,
           loops: bool, hardware: bool = False) -> Compiled:
    from ..codegen import generate
    from ..elab.elaborate import METHODS, elaborate
    from ..passes.schedule import schedule
    from ..syntax.loader import Loader

    loader = Loader()
    if isinstance(source, SystemSource):
        from ..passes.merge import merge_parts, split_overrides

        by_part = split_overrides(source, overrides)
        ir = merge_parts([(prefix, elaborate(loader.load(path), loader, by_part[prefix], frame))
                          for prefix, path in source.parts], source.disconnected)
    else:
        files = (loader.load(source) if isinstance(source, Path)
                 else loader.load_text(source[0], source[1]))
        ir = elaborate(files, loader, overrides, frame)
    if method is not None:
        if method not in METHODS:
            raise BlockcError(f"unknown method '{method}'; choose one of {', '.join(METHODS)}")
        ir.method = method
    ir.hardware = hardware
    sched = schedule(ir, loops)
    sched.graph = None  # not needed after sorting (and not worth pickling)
    labels, names = _resolve_logs(ir, log)
    generated = generate(ir, sched, names)
    read = list(loader.files_read())
    read += [n.statics["table_path"] for n in ir.nodes if n.statics.get("table_path")]
    deps = [(p, d) for p in dict.fromkeys(read) if (d := _file_digest(p)) is not None]
    return Compiled(ir, sched, labels, names, generated, deps)


def compile_front(source: Source, overrides: Mapping[str, Quantity],
                  method: str | None, log: list[str] | None,
                  frame: float | None = None, loops: bool = True,
                  hardware: bool = False) -> Compiled:
    key = None if os.environ.get("BLOCKC_NO_FRONT_CACHE") else _key(source, overrides, method,
                                                                       log, frame, loops,
                                                                       hardware)
    path = cache_dir() / f"front_{key}.pkl" if key else None
    if path is not None and path.exists():
        entry = _load(path)
        if entry is not None:
            if isinstance(source, tuple):
                SourceText.register(source[1], source[0])
            return entry
    entry = _build(source, overrides, method, log, frame, loops, hardware)
    if path is not None:
        _store(path, entry)
    return entry
