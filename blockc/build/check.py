"""`blockc.check`: parse, elaborate and sort a diagram (or a library of subsystems) without
generating or compiling code, and say what it holds.

This is the whole front end and nothing after it: it never loads numba or LLVM, so a check
costs the parse and the sort only.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import BlockcError, CompileErrors, Span
from ..limits import deep
from ..units import Quantity, quantity

__all__ = ["CheckReport", "LoopReport", "check"]


@dataclass(frozen=True)
class LoopReport:
    """A for loop of the diagram: its instances, and how the generated code emits them."""

    span: Span
    var: str
    first: int
    last: int
    instances: int
    emitted: str  # "one loop in the generated code", or why its instances are emitted one by one


@dataclass(frozen=True)
class FmuReport:
    """An FMU instance of the diagram: what it is and how the diagram uses it."""

    span: Span
    name: str  # the instance's
    model: str  # the FMU's model name
    fmi_version: str
    interface: str
    inputs: int
    outputs: int
    params: int
    states: int  # model exchange: its continuous states


@dataclass
class CheckReport:
    """What a checked file holds. A library (subsystems only) is checked by instantiating each
    subsystem once, its inputs tied to 0."""

    path: str
    name: str  # the diagram's name ("library_check" for a library)
    blocks: int
    states: int
    params: int
    continuous_path: int  # blocks re-evaluated at each Runge-Kutta stage
    loops: list[LoopReport] = field(default_factory=list)
    subsystems: list[str] = field(default_factory=list)  # of a library
    dimensioned: int = 0  # signals whose dimension is known (passes/dims.py)
    strict: bool = False  # every file read says `units strict`
    fmus: list[FmuReport] = field(default_factory=list)
    # the segments a sim run compiles it in (0: one kernel; 1: one part; passes/partition)
    segments: int = 0

    @property
    def is_library(self) -> bool:
        return bool(self.subsystems)

    def summary(self) -> str:
        """The lines `blockc check` prints."""
        if self.is_library:
            return (f"{self.path}: ok: library of {len(self.subsystems)} subsystems "
                    f"({', '.join(self.subsystems)}), {self.blocks} blocks when each is "
                    "instantiated once\n")
        lines = [f"{self.path}: ok: diagram '{self.name}', {self.blocks} blocks, {self.states} "
                 f"states, {self.params} parameters, {self.continuous_path} on the continuous "
                 f"path, {self.dimensioned} of known dimension"
                 + (" (units strict)" if self.strict else "")
                 + (", compiled as one part" if self.segments == 1 else
                    f", compiled in {self.segments} segments" if self.segments else "")]
        lines += [f"  {r.span}: for {r.var} in {r.first}..{r.last}: {r.instances} instances, "
                  f"{r.emitted}" for r in self.loops]
        lines += [f"  {f.span}: FMU {f.name}: '{f.model}', FMI {f.fmi_version} {f.interface}, "
                  f"{_count(f.inputs, 'input')}, {_count(f.outputs, 'output')}, "
                  f"{_count(f.params, 'parameter')}"
                  + (f", {_count(f.states, 'continuous state')}" if f.states else "")
                  for f in self.fmus]
        return "\n".join(lines) + "\n"


def _count(n: int, what: str) -> str:
    return f"{n} {what}{'' if n == 1 else 's'}"


def _inputs(definition) -> list[tuple[str, Span]]:
    from ..syntax import ast

    return [(name, span) for s in definition.body
            if isinstance(s, ast.PortStmt) and s.kind == "input" for name, span in s.names]


def _library_harness(files, conditions: frozenset[tuple[str, str]] = frozenset()):
    """A diagram instantiating every subsystem of a library once, so that each one is
    elaborated and sorted (errors point into the library). Inputs are tied to 0, those in
    `conditions` ((subsystem, input) used as a condition) to false."""
    from ..syntax import ast
    body = []
    for name, definition in files.own.items():
        span = definition.name_span
        args = tuple(ast.Arg(None, ast.Bool(span, False) if (name, port) in conditions
                             else ast.Number(span, 0.0), span)
                     for port, _ in _inputs(definition))
        body.append(ast.Assign(span, f"check_{name}", span, ast.Call(span, name, args, span)))
    first = next(iter(files.own.values()))
    return ast.Definition("diagram", "library_check", first.name_span, tuple(body), first.span,
                          files.path)


def _elaborate_library(files, loader, overrides, unroll: bool):
    """Elaborate and sort a library's harness; an input that a subsystem uses as a condition
    (`on rise(step)`, `IF(dir, ...)`) is tied to false instead of 0 and the harness tried again,
    so that the library's own types are what is checked."""
    from ..elab.elaborate import elaborate
    from ..passes.schedule import schedule

    conditions: frozenset[tuple[str, str]] = frozenset()
    while True:
        files.diagrams = [_library_harness(files, conditions)]
        try:
            ir = elaborate(files, loader, overrides)
            return ir, schedule(ir, loops=not unroll)
        except BlockcError as exc:
            found = conditions | _conditions_in(exc, files)
            if found == conditions:
                raise
            conditions = found


def _conditions_in(exc: BlockcError, files) -> frozenset[tuple[str, str]]:
    """(subsystem, input) of each "must be a condition" error that points at an input's name
    in the subsystem's own text."""
    found = set()
    for one in exc.errors if isinstance(exc, CompileErrors) else [exc]:
        span = one.span
        if span is None or "must be a condition (boolean)" not in one.message:
            continue
        for name, definition in files.own.items():
            where = definition.span
            if where.file == span.file and where.line <= span.line <= (where.end_line or
                                                                       span.line):
                word = _word_at(span)
                found |= {(name, port) for port, _ in _inputs(definition) if port == word}
    return frozenset(found)


def _word_at(span: Span) -> str:
    try:
        line = Path(span.file).read_text(encoding="utf-8").splitlines()[span.line - 1]
    except (OSError, IndexError, UnicodeDecodeError):
        return ""
    end = span.end_col if span.end_line == span.line and span.end_col else len(line) + 1
    return line[span.col - 1:end - 1].strip()


def check(path: str | Path, params: Mapping[str, float | str | Quantity] | None = None, *,
          unroll: bool = False) -> CheckReport:
    """Check a .blk file: every mistake raises a BlockcError (a CompileErrors for several);
    `params` override parameters as `--set` does; `unroll` reports the for loops as
    `--unroll` emits them."""
    return deep(lambda: _check(Path(path), params, unroll))


def _check(path: Path, params: Mapping[str, float | str | Quantity] | None,
           unroll: bool) -> CheckReport:
    from ..elab.elaborate import elaborate
    from ..passes.partition import WHOLE, shape
    from ..passes.schedule import schedule
    from ..syntax.loader import Loader

    overrides = {k: quantity(k, v) for k, v in (params or {}).items()}
    loader = Loader()
    files = loader.load(path)
    library = not files.diagrams and bool(files.own)
    if library:
        ir, sched = _elaborate_library(files, loader, overrides, unroll)
    else:
        ir = elaborate(files, loader, overrides)
        sched = schedule(ir, loops=not unroll)
    states = sum(1 for n in ir.nodes for s in n.block.states(n) if s.kind != "temp")
    loops = []
    for rep in ir.replicas:
        how = ("unrolled (--unroll)" if unroll else f"unrolled: {rep.unrolled}"
               if rep.unrolled else "one loop in the generated code")
        loops.append(LoopReport(rep.span, rep.var, rep.indices[0], rep.indices[-1],
                                len(rep.indices), how))
    dimensioned = sum(1 for n in ir.nodes if ir.dims.get(n.name) is not None)
    strict = all(f.source.units == "strict" for f in loader.scopes())
    fmus = [FmuReport(n.span, n.name, n.statics["fmu_name"], n.statics["fmi_version"],
                      n.statics["fmu_interface"], len(n.statics["fmu_inputs"]),
                      len(n.statics["fmu_outputs"]), len(n.statics["fmu_params"]),
                      n.statics.get("fmu_nx", 0))
            for n in ir.nodes if n.kind in ("FMU", "FMU_ME")]
    pieces = None if library else shape(ir, sched)  # (what a run compiles: build/front.py)
    segments = 1 if pieces == WHOLE else len(pieces.segments) if pieces else 0
    return CheckReport(str(path), ir.name, len(ir.nodes), states, len(ir.params),
                       len(sched.path), loops, list(files.own) if library else [],
                       dimensioned, strict, fmus, segments)
