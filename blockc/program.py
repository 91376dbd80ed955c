"""The public API: compile a diagram to a `Program`, run it on a backend, get a `Result`.

This module sits above the backends: a program is compiled for the sim backend, or with
`hardware=True` for the hardware backend (blockc/backends/hw), and `run` hands the kernel to the
backend of the run (`link=`: an open I/O link, else the sim backend).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Protocol

import numpy as np

from .backends.base import Backend
from .backends.live import Live
from .backends.samples import SampleRing
from .backends.sim import SIM, SimBackend
from .blocks.fmu import WHY_INTEGER
from .blocks.fmu_exchange import EVENT_ITERATIONS, WHY_FAILED, WHY_ITERATIONS, WHY_TERMINATE
from .blocks.fmu_exchange import FAILED as FMU_EVALUATION
from .blocks.io import IMAGE_SIZE, N_ANALOG, N_DIGITAL, channel_name, image_slot, input_slot
from .build.cache import (
    content_hash,
    is_compiled,
    last_compile_time,
    load_generated,
    record_compile_time,
)
from .build.front import Compiled, Options, compile_front
from .build.kernel import KernelRun
from .build.parts import SystemKernel, SystemRun
from .build.sources import Source, SystemSource
from .build.state import State, load_state, restore
from .build.state import save_state as save_state_file
from .codegen.hooks import COMPLETED, SIM_HOOKS, KernelHooks
from .codegen.image import log_addresses
from .codegen.module import GeneratedModule, fixed_while_running, generate
from .codegen.part import SystemModule
from .codegen.sampling import SampleEvent
from .elab.consteval import ParamEvaluator
from .errors import BlockcError, SimulationError, clip, unknown_parameter
from .ir import CHECK_FINITE, DiagramIR, Schedule
from .ir.names import with_part
from .limits import MAX_FRAMES, deep
from .results import Result
from .results.writers import LogWriter, open_log
from .units import Quantity, quantity, seconds, unit_factor

__all__ = ["Program", "Result", "check_log_size", "compile_file", "compile_string",
           "compile_system"]

ParamValue = float | int | bool | str | Quantity


class CompileWatcher(Protocol):
    """Told when a program's machine code is compiled rather than loaded from the cache (the
    command line shows it: a cold compile of the paper's system takes 20 s or more)."""

    def started(self, what: str, size: str, last: float | None) -> None:
        """`what` (the diagram's name) of `size` starts compiling; it took `last` s before."""
        ...

    def finished(self, seconds: float) -> None:
        ...


def _source_key(source: Source, options: Options) -> str:
    """What a compile time is remembered by: the file(s), or the text's name, and the options
    that change the code's size (an instrumented or a hardware kernel takes longer)."""
    if isinstance(source, SystemSource):
        key = source.describe()
    elif isinstance(source, tuple):
        key = f"text:{source[1]}"
    else:
        key = str(Path(source).resolve())
    flags = [name for name, on in (("profile", options.profile), ("check all", options.check_all),
                                   ("hardware", options.hooks is not SIM_HOOKS),
                                   ("fast math", options.fast_math),
                                   ("live", options.live),
                                   ("scalar loops", not options.lanes)) if on]
    return f"{key} [{', '.join(flags)}]" if flags else key


def _hardware_hooks() -> KernelHooks:
    from .backends.hw.hooks import HOOKS  # loads libc's bindings: only for such a program

    return HOOKS


class Program:
    """A compiled diagram: its IR, schedule, generated module and numba kernel."""

    def __init__(self, source: Source, params: Mapping[str, ParamValue] | None = None, *,
                 method: str | None = None, log: list[str] | None = None,
                 frame: float | None = None, loops: bool = True, hardware: bool = False,
                 progress: CompileWatcher | None = None, check_finite: str = "states",
                 profile: bool = False, fast_math: bool = False, parts: bool = True,
                 segment_blocks: int | None = None, live: bool = False, lanes: bool = True):
        if isinstance(source, str):  # (a path written as text, as compile_file takes it)
            source = Path(source)
        elif not isinstance(source, Path | SystemSource) and not (
                isinstance(source, tuple) and len(source) == 2
                and all(isinstance(x, str) for x in source)):
            raise BlockcError("a program's source is a .blk file's path, (text, name) or a "
                              f"SystemSource, got {clip(repr(source))}")
        self._source = source
        self._hardware = hardware
        if check_finite not in CHECK_FINITE:
            raise BlockcError(f"check_finite must be one of {', '.join(CHECK_FINITE)}, got "
                              f"{clip(repr(check_finite))}")
        import numba  # (plain Python, NUMBA_DISABLE_JIT=1, has nothing to compile)

        # A system's parts, and a large diagram's segments, are compiled on their own
        # (build/parts.py): a system on the sim backend, a large diagram on either, a small one
        # on the hardware backend as one part (its system's part's code); as plain Python
        # or instrumented, one kernel. A program compiled to be served (`live`: XCP, the
        # console) is one kernel with the live run's sampling code (codegen/sampling.py); any
        # other leaves that code out, a third of a small kernel's compile (`for_live` makes
        # the served twin of one when a live run asks for it).
        parts = parts and not live and not profile and not numba.config.DISABLE_JIT and not (
            hardware and isinstance(source, SystemSource))
        self.options = Options(method=method, log=tuple(log) if log else None, frame=frame,
                               loops=loops, hooks=_hardware_hooks() if hardware else SIM_HOOKS,
                               check_all=check_finite == "all", profile=profile,
                               fast_math=fast_math, parts=parts,
                               segment_blocks=segment_blocks, live=live, lanes=lanes)
        self._progress = progress
        self._served: Program | None = None  # (made by `for_live`)
        self._plain_hash: str | None = None  # (a served program's content_hash)
        self.overrides = {k: quantity(k, v) for k, v in (params or {}).items()}
        t0 = time.perf_counter()
        front = compile_front(source, self.overrides, self.options)
        self.ir: DiagramIR = front.ir
        self._front = front
        self.log_labels, self.log_names = front.log_labels, front.log_names
        self.log_units = front.log_units  # the unit each is shown in (`p in bar`, or rpm)
        self._log_sources: dict[str, str] | None = None  # (made by the first run)
        self.generated: GeneratedModule | SystemModule = front.generated
        self.system: SystemKernel | None = None
        key = _source_key(source, self.options)
        if isinstance(self.generated, SystemModule):
            self.system = SystemKernel(self.generated, self.hooks.parts_loop)
            self._LI = self.generated.log_addresses(self.log_names)
            self.module_path = self.system.paths[0]  # (the first part's module)
            cold_parts = self.system.cold_parts()
            cold = bool(cold_parts)
            key += f" [parts {', '.join(cold_parts)}]"  # (what compiles says how long it takes)
        else:
            self._LI = log_addresses(self.generated.image, self.log_names)
            self.module, self.module_path = load_generated(self.generated.source)
            self.kernel = self.module.run
            cold = not numba.config.DISABLE_JIT and not is_compiled(self.module_path)
            cold_parts = []
        self._P = self._bind({})
        shown = progress if cold else None
        if shown is not None:
            self._announce(shown, cold_parts, last_compile_time(key))
        t1 = time.perf_counter()
        try:
            if self.system is not None:
                self.system.load()
            self._warm_up()
        finally:
            if shown is not None:
                shown.finished(time.perf_counter() - t1)
        if cold and (self.system.compiled() if self.system is not None
                     else is_compiled(self.module_path)):
            record_compile_time(key, time.perf_counter() - t1)
        self.compile_time = time.perf_counter() - t0

    def _announce(self, progress: CompileWatcher, cold_parts: list[str],
                  last: float | None) -> None:
        """Tell `progress` what compiles: the diagram, or the parts of a system not in the
        cache, and its size."""
        nodes = self.ir.nodes
        sources = [self.generated.source]
        what = self.ir.name
        if isinstance(self.generated, SystemModule):
            g = self.generated
            cold = {g.labels.index(label) for label in cold_parts}
            nodes = [n for n in nodes if g.part_of(n.name) in cold]
            sources = [m.source for p, (_, m) in enumerate(g.parts) if p in cold]
            if g.segments == 1:
                what += " (as one part)"
            elif g.segments:
                what += f" (in {g.segments} segments, {len(cold)} to compile)"
            elif len(cold_parts) < len(g.parts):
                what += f" (part {', '.join(cold_parts)})"
        states = sum(1 for n in nodes for st in n.block.states(n) if st.kind != "temp")
        lines = sum(text.count("\n") for text in sources)
        progress.started(what, f"{len(nodes)} blocks, {states} states, {lines} lines of Python",
                         last)

    def _warm_up(self) -> None:
        """Compile (or load) the kernel now: a call of no frames, with arrays of its types."""
        run = self.start_run(self._P, float(self.ir.frame), np.zeros(self.image_size),
                             np.zeros(self.image_size), self.hooks.idle_args(),
                             self._profile_arrays())
        run.call(0, 0, 1, np.empty((1, len(self.log_names) + 1)))

    def start_run(self, P: np.ndarray, h: float, IN: np.ndarray, OUT: np.ndarray,
                  extra: tuple = (), counters: tuple = (),
                  fmu_values: Mapping[str, float] | None = None,
                  LI: np.ndarray | None = None,
                  samples: SampleRing | None = None) -> KernelRun | SystemRun:
        """A run of the kernel, which `call(k0, n_frames, decimate, LOG)` runs frames of (one
        call, or several that resume each other), then `close()`. The arguments every backend
        gives it are made here (KERNEL_ARGS), a backend's own are `extra`; the run's FMU
        instances are made with their parameters' `fmu_values`; `samples`, what a live run's
        master samples (backends/samples.py)."""
        if self.system is not None:  # (extra: the sim's stop flag, or a link)
            return self.system.start(P, h, self._LI, IN, OUT, *extra, fmu_values=fmu_values)
        assert isinstance(self.generated, GeneratedModule)
        return KernelRun(self.kernel, self.generated, P, h, self._LI if LI is None else LI, IN,
                         OUT, extra, counters, fmu_values,
                         (samples.DQ, samples.DR) if samples is not None else None,
                         bus=bool(self.ir.links))

    def _profile_arrays(self) -> tuple[np.ndarray, ...]:
        """A profiled kernel's counters (cycles and marks per section), zeroed; else none."""
        n = len(self.generated.profile)
        return (np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.int64)) if n else ()

    # ---- facts
    @property
    def schedule(self) -> Schedule:
        """The sorted diagram (a system of parts sorts its merged IR only when asked)."""
        return self._front.sorted(self.options.loops)

    @property
    def hooks(self) -> KernelHooks:
        """What the backend this program is compiled for adds to its kernel."""
        return self.options.hooks

    @property
    def image_size(self) -> int:
        """Elements of each I/O image: one bus, or one per part of a system."""
        return IMAGE_SIZE * self.ir.buses

    @property
    def source(self) -> str:
        """The generated Python module (what `blockc codegen` prints)."""
        return self.generated.source

    @property
    def content_hash(self) -> str:
        """The hash of the generated module (its cache name; a system's parts: of all their
        modules): it changes with the diagram, its compile options and blockc's own code, not
        with the values of tunable parameters. A served program has its unserved twin's: the
        live run's sampling code changes no state (so an operating point saved by a plain run
        starts a served one, and the other way round)."""
        if self.system is not None:
            return content_hash(self.generated.source)
        if self.options.live:
            if self._plain_hash is None:
                o = self.options
                plain = generate(self.ir, self.schedule, o.hooks, o.check_all, o.profile,
                                 o.fast_math, lanes=o.lanes)
                self._plain_hash = content_hash(plain.source)
            return self._plain_hash
        return self.module_path.stem.removeprefix("blockc_")

    @property
    def frame(self) -> float:
        return self.ir.frame

    @property
    def method(self) -> str:
        return self.ir.method

    @property
    def params(self) -> dict[str, float]:
        return dict(self.ir.param_values)

    @property
    def param_units(self) -> dict[str, str]:
        """The unit each parameter is shown in (`in bar`, else its value's written unit, else
        its dimension's default; '' a number); `params` holds the SI values."""
        return {name: self.ir.param_unit(name) for name in self.ir.params}

    @property
    def signals(self) -> list[str]:
        return [n.name for n in self.ir.nodes]

    @property
    def events(self) -> list[SampleEvent]:
        """What a live run's sample lists can be bound to: the frame, then each task (of a
        system of parts: none yet)."""
        g = self.generated
        return list(g.events) if isinstance(g, GeneratedModule) else []

    # ---- parameters
    def _bind(self, params: Mapping[str, ParamValue]) -> np.ndarray:
        """Evaluate every slot of the parameter vector with the given overrides."""
        return deep(lambda: self._bind_values(params))

    def _bind_values(self, params: Mapping[str, ParamValue]) -> np.ndarray:
        overrides = dict(self.overrides)
        overrides.update({k: quantity(k, v) for k, v in params.items()})
        for name in params:
            if name not in self.ir.params:
                raise BlockcError(unknown_parameter(name, self.ir.params))
        ev = ParamEvaluator(self.ir.params, overrides)
        P = np.array([float(ev.value(e)) for e in self.generated.slots] or [0.0], dtype=np.float64)
        for node in self.ir.nodes:
            if node.params:
                node.block.check_values(node, {k: float(ev.value(e))
                                               for k, e in node.params.items()})
        return P

    def _fmu_values(self, params: Mapping[str, ParamValue]) -> dict[str, float]:
        """The value in this run of each parameter an FMU is instantiated with."""
        names = [with_part(prefix, param) if prefix else param
                 for prefix, module in self._modules()
                 for slot in module.fmus for _, param in slot.params]
        if not names:
            return {}
        ev = ParamEvaluator(self.ir.params, {**self.overrides,
                                             **{k: quantity(k, v) for k, v in params.items()}})
        return {name: float(ev.param(name)[0]) for name in names}

    def _sources(self) -> dict[str, str]:
        """Where each logged signal is defined (`file:line:col`), for a log's channels (made
        once: every run of the program logs the same signals)."""
        if self._log_sources is None:
            spans = {n.name: n.span for n in self.ir.nodes}
            self._log_sources = {label: str(spans[name]) for label, name
                                 in zip(self.log_labels, self.log_names, strict=True)
                                 if spans.get(name) is not None}
        return self._log_sources

    def _provenance(self, params: Mapping[str, ParamValue]) -> dict:
        """What a run's log says it came from: every file the program was compiled from with
        the hash of its content, and the value of every parameter in the run."""
        overrides = {**self.overrides, **{k: quantity(k, v) for k, v in params.items()}}
        ev = ParamEvaluator(self.ir.params, overrides)
        values = {}
        for name in self.ir.params:
            value = ev.param(name)[0]
            values[name] = value if isinstance(value, bool) else float(value)
        return {"files": {path: digest for path, digest in self._front.deps}, "params": values,
                "param_units": {n: u for n, u in self.param_units.items() if u}}

    def _live(self, live: Live, params: Mapping[str, ParamValue], P: np.ndarray,
              h: float, backend: Backend, first: int) -> tuple[np.ndarray, SampleRing]:
        """A live run's arrays (backends/live.py): the parameter vector with room for a
        staged write after it (runtime/sampling.py), and the ring of samples. A write is
        checked as --set checks it; a structural parameter or an FMU's (set when the FMU is
        instantiated) is read-only while running."""
        assert isinstance(self.generated, GeneratedModule)
        fixed = fixed_while_running(self.ir, self.generated)
        P2 = np.concatenate([P, P])
        n = len(P)
        ring = SampleRing(self.generated.image.address, len(self.events))

        def check(values: Mapping[str, float], merged: Mapping[str, ParamValue]) -> np.ndarray:
            _refuse_fixed(values, fixed)
            return self._bind(merged)  # (raises for a refused value)

        def write(vector: np.ndarray) -> None:
            P2[n:] = vector

        named = [node.name for node in self.ir.nodes if not node.anonymous and
                 node.name in self.generated.image.address]
        live.begin(params, lambda given: self._provenance(given)["params"], check, write, ring,
                   named, h, getattr(backend, "stop", None), pausable=self.hooks is SIM_HOOKS,
                   link_view=getattr(backend, "live_view", None), first_frame=first)
        return P2, ring

    def check_params(self, params: Mapping[str, ParamValue]) -> None:
        """Raise BlockcError for a parameter the program does not have or a value it rejects."""
        self._bind(params)

    def _structural_change(self, params: Mapping[str, ParamValue]) -> bool:
        for name, value in params.items():
            if name in self.ir.structural:
                q = quantity(name, value)
                if q.value != self.ir.param_values.get(name):
                    return True
        return False

    def _recompiled(self, params: Mapping[str, ParamValue], frame: float | None,
                    live: bool | None = None) -> Program:
        return Program(self._source, params, method=self.options.method,
                       log=list(self.options.log) if self.options.log else None, frame=frame,
                       loops=self.options.loops, hardware=self._hardware,
                       progress=self._progress,
                       check_finite="all" if self.options.check_all else "states",
                       profile=self.options.profile, fast_math=self.options.fast_math,
                       parts=self.options.parts, segment_blocks=self.options.segment_blocks,
                       live=self.options.live if live is None else live,
                       lanes=self.options.lanes)

    def for_live(self) -> Program:
        """This program as a live run (XCP, the console) runs it: itself if it was compiled
        with `live=True`, else its served twin, compiled once when first asked for (the same
        diagram and options as one kernel with the live run's sampling code: the same numbers
        and states). A live run of a program runs its twin, and a server of it (`serve`, the
        console) describes the twin."""
        if self.options.live:
            return self
        if self._served is None:
            self._served = self._recompiled(self.overrides, self.options.frame, live=True)
        return self._served

    def with_params(self, **params: ParamValue) -> Program:
        """A program with new parameter defaults (recompiles only if the code changes)."""
        merged = {**self.overrides, **{k: quantity(k, v) for k, v in params.items()}}
        return self._recompiled(merged, self.options.frame)

    # ---- running
    def input_image(self, inputs: Mapping[str, float | bool] | None) -> np.ndarray:
        """The input image for a run of the diagram alone: `{"AI3": 2.5, "DI0": True}`; for a
        system, a part's unconnected inputs by its prefix: `{"ctl.AI9": 1.0}`."""
        image = np.zeros(self.image_size)
        buses = self.ir.bus_names
        for name, value in (inputs or {}).items():
            slot = input_slot(name, buses)
            if slot is None:
                where = f"a part ({', '.join(buses)}) and " if buses else ""
                raise BlockcError(f"input '{name}': expected {where}AI0..AI{N_ANALOG - 1} (volts) "
                                  f"or DI0..DI{N_DIGITAL - 1} (0 or 1)"
                                  + (", as in 'ctl.AI3'" if buses else ""))
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise BlockcError(f"input {name}: expected a number, got {value!r}") from None
            image[slot] = v
        return image

    def run(self, duration: float | str, *, frame: float | str | None = None,
            params: Mapping[str, ParamValue] | None = None, decimate: int = 1,
            inputs: Mapping[str, float | bool] | None = None,
            link: Backend | None = None, backend: Backend | None = None,
            out: str | Path | None = None, chunk_rows: int | None = None,
            live: Live | None = None, save_state: str | Path | None = None,
            initial_state: str | Path | None = None) -> Result:
        """Run from t = 0 to t = duration (inclusive) at the fixed frame; log every `decimate`
        frames. `inputs` holds the input image for the run (`{"AI3": 2.5}`). `link` (an open
        I/O link of the hardware backend, for a program compiled with `hardware=True`)
        exchanges the images with an I/O unit at every frame; without it the run is on the
        sim backend; `backend` is any backend, such as a `SimBackend()` whose `stop()` another
        thread may call to end the run at a frame boundary (`result.run_info.stopped_at`).
        `out` names a log file (.mf4, .csv, .npz) written as a sim run goes, `chunk_rows` rows
        at a time (by default 2 MiB of them): the result then holds only the last of those
        stretches, `result.rows` says how many the file has. Raises SimulationError (with
        `.result` holding the log so far, and the file written up to there) on a fault.
        `live` makes the run watchable and tunable while it goes (backends/live.py: the XCP
        server's interface to it). `save_state` writes the state the run ends in (an .npz);
        `initial_state` starts the run from one, at the frame after the saved run's last, for
        `duration` more (build/state.py: a run split so is the run in one piece)."""
        if link is not None and backend is not None:
            raise BlockcError("give run() a link= or a backend=, not both")
        if live is not None and not self.options.live:  # (the kernel with the sampling code)
            return self.for_live().run(duration, frame=frame, params=params, decimate=decimate,
                                       inputs=inputs, link=link, backend=backend, out=out,
                                       chunk_rows=chunk_rows, live=live,
                                       save_state=save_state, initial_state=initial_state)
        # (a live run's own sim backend: a client's stop must not stop the default's runs)
        backend = backend or link or (SimBackend() if live is not None else SIM)
        if getattr(backend, "hooks", None) != self.hooks:
            raise BlockcError(self._wrong_backend(link))
        params = dict(params or {})
        h = self.ir.frame if frame is None else seconds("frame", frame)
        if self._structural_change(params) or (h != self.ir.frame and any(
                t.period_time is not None or t.offset_time is not None for t in self.ir.tasks)):
            # new code: a structural parameter, or task periods written as times, which are
            # whole numbers of frames of the compiled frame
            if live is not None:  # (its master has the map and events of this program)
                raise BlockcError("a live run cannot change its program's code (a structural "
                                  "parameter, or a frame that moves its tasks): compile the "
                                  "program with them and serve that one")
            program = self._recompiled({**self.overrides, **params},
                                       h if h != self.ir.frame else self.options.frame)
            return program.run(duration, frame=frame, params=params, decimate=decimate,
                               inputs=inputs, backend=backend, out=out, chunk_rows=chunk_rows,
                               live=live, save_state=save_state, initial_state=initial_state)
        T = seconds("duration", duration, allow_zero=True)
        if isinstance(decimate, bool) or not isinstance(decimate, int) or \
                not 1 <= decimate <= MAX_FRAMES:
            raise BlockcError(f"decimate must be a whole number from 1 to {MAX_FRAMES} (2^53), "
                              f"got {clip(repr(decimate))}")
        if not T / h < MAX_FRAMES:
            raise BlockcError(f"a run of {T:g} s in frames of {h:g} s is {T / h:.3g} frames; a "
                              f"run has at most {MAX_FRAMES} (2^53)")
        n_frames = int(round(T / h)) + 1
        start = None
        if initial_state is not None or save_state is not None:
            start = self._state_start(initial_state, h)
            if start is not None:  # (frames after the saved ones: the saved run's last is not
                n_frames -= 1      # run again)
        P = self._bind(params) if params else self._P
        rows = (n_frames + decimate - 1) // decimate
        columns = len(self.log_names) + 1
        # a log file of a sim run is written as the run goes, a stretch of rows at a time (a
        # hardware kernel runs in one call: its link paces every frame of it)
        stretch = rows if out is None or self.hooks is not SIM_HOOKS else \
            min(rows, max(1, chunk_rows or _STRETCH_BYTES // (8 * columns)))
        if out is None:
            check_log_size(rows, columns)
        LOG = np.empty((max(1, stretch), columns), dtype=np.float64)
        between, ring = None, None
        if live is not None and self.hooks is SIM_HOOKS:  # (calls of live.seconds_per_call)
            stretch = min(stretch, max(1, round(live.seconds_per_call / h) // decimate))
            between = partial(live.boundary, h=h)
        IN, OUT = self.input_image(inputs), np.zeros(self.image_size)
        result = Result(LOG[:0], self.log_labels, h, 0, 0.0, self.ir.name,
                        units=dict(zip(self.log_labels, self.log_units, strict=True)))
        result.sources = self._sources()
        result.provenance_of = lambda: self._provenance(params)
        log = open_log(out, result) if out is not None else None
        run: KernelRun | SystemRun | None = None
        try:
            if live is not None:  # (begun here: ended in `finally`, however this goes)
                P, ring = self._live(live, params, P, h, backend,
                                     start.frames if start is not None else 0)
            extra = backend.kernel_args(n_frames, h, LOG)
            counters = self._profile_arrays()
            run = self.start_run(P, h, IN, OUT, extra, counters, self._fmu_values(params),
                                 None, ring)
            first = 0
            if start is not None:
                restore(run, start, initial_state, decimate)
                first = start.frames
            call = _run_in_stretches(run, first + n_frames, decimate, LOG, stretch, log,
                                     between, first)
            fmu_messages = _fmu_messages(run)
            if save_state is not None:
                save_state_file(save_state, self, run, call.done, h, decimate)
        except BaseException:
            if log is not None:  # the rows so far are kept, if the file can still be written
                try:
                    log.close()
                except Exception:
                    log.abandon()
            raise
        finally:
            if run is not None:
                run.close()  # (the run's FMU instances freed)
            if live is not None:
                live.end()
        done, status, CHK = call.done, call.status, call.CHK
        result.data, result.frames, result.wall_time = LOG[:call.rows], done, call.wall
        result.start_frame = start.frames if start is not None else 0
        result.rows = call.total_rows
        result.outputs = self._output_channels(OUT)
        result.profile = counters  # (cycles, marks) per section of a profiled kernel, else ()
        try:
            backend.finish(result, int(status))
        except SimulationError as exc:  # (a hardware run's watchdog, an overrun)
            if live is not None:
                live.failed(str(exc))
            raise
        finally:  # (a hardware run's report goes beside its file, even when finish raises)
            if log is not None:
                log.close(result.run_info)
                result.file = log.path
        error = self._fault(status, CHK, done, h, fmu_messages, result)
        if error is not None:
            if live is not None:  # (what a live run's clients are told)
                live.failed(str(error))
            raise error
        return result

    def _state_start(self, initial_state: str | Path | None, h: float) -> State | None:
        """The state a run starts from (None: from t = 0), once the run may have one."""
        if self.hooks is not SIM_HOOKS:
            raise BlockcError("a state is saved and loaded by a sim run (a hardware run's "
                              "state is its plant's)")
        if any(slot for _, g in self._modules() for slot in g.fmus):
            raise BlockcError("a program with FMUs keeps state inside them that a state file "
                              "cannot hold: its state is not saved or loaded")
        return load_state(initial_state, self, h) if initial_state is not None else None

    def _modules(self) -> list:
        g = self.generated
        return list(g.parts) if isinstance(g, SystemModule) else [("", g)]

    def _fault(self, status: int, CHK: np.ndarray, done: int, h: float,
               fmu_messages: dict, result: Result) -> SimulationError | None:
        """The error of a run that a fault ended (status >= 0: the checked value that became
        non-finite, or an FMU's failure), with its location and the log so far."""
        if status < 0:
            return None
        failed = [int(j) for j in np.flatnonzero(~np.isfinite(CHK))]
        g = self.generated
        check = g.checks[g.first_fault(failed) if isinstance(g, SystemModule) else failed[0]]
        if check.kind == "FMU":  # its step from t_k failed (blocks/fmu.py)
            said = _fmu_said(*fmu_messages.get(check.node, ([], 0)))
            return SimulationError(
                f"FMU '{check.node}' failed its step from t = {(done - 1) * h:.9g} s "
                f"(frame {done - 1}): {said}; the log up to t = {(done - 1) * h:.9g} s is "
                "kept", check.span, result)
        if check.what == FMU_EVALUATION:  # a model-exchange FMU (blocks/fmu_exchange.py)
            messages, why = fmu_messages.get(check.node, ([], WHY_FAILED))
            said = _fmu_said(messages, why)
            t0, t1 = (done - 1) * h, done * h
            stopped = (f"asked to end the simulation at t = {t0:.9g} s (frame {done - 1})"
                       if why == WHY_TERMINATE else
                       f"did not settle its discrete states at t = {t0:.9g} s (frame "
                       f"{done - 1}) in {EVENT_ITERATIONS} updates" if why == WHY_ITERATIONS
                       else f"failed in frame {done - 1}, between t = {t0:.9g} s and "
                       f"{t1:.9g} s")
            return SimulationError(
                f"FMU '{check.node}' {stopped}: {said}; the log up to t = {t0:.9g} s is "
                "kept", check.span, result)
        if check.what == "output":  # (--check-finite all) its value at t_k, now logged
            return SimulationError(
                f"the output of {check.kind} '{check.node}' became non-finite at "
                f"t = {(done - 1) * h:.9g} s (frame {done - 1}); the log up to and with "
                "that frame is kept", check.span, result)
        return SimulationError(  # a state updated in frame k is its value at t_(k+1)
            f"the {check.what} of {check.kind} '{check.node}' became non-finite at "
            f"t = {done * h:.9g} s (frame {done}); the log up to t = {(done - 1) * h:.9g} s "
            "is kept", check.span, result)

    def _wrong_backend(self, link) -> str:
        """Why `link` (or no link) is not the backend this program is compiled for."""
        if self.hooks is SIM_HOOKS:
            return ("an I/O link needs a hardware kernel: this program is compiled for the sim "
                    "backend; compile it with hardware=True")
        if link is None:
            return (f"this program is compiled for the {self.hooks.backend} backend: a hardware "
                    "kernel runs on an I/O link (link=blockc.udp.connect(...) or "
                    "blockc.shm.open_link(...))")
        return (f"link= takes an open I/O link of the {self.hooks.backend} backend, got "
                f"{type(link).__name__}")

    def _output_channels(self, OUT: np.ndarray) -> dict[str, float]:
        """The final output image, by channel name, for the channels the diagram drives."""
        return {name: float(OUT[slot]) for name, slot in self._driven}

    @property
    def _driven(self) -> list[tuple[str, int]]:
        """(channel name, image slot) of every output channel the diagram drives (once: a run
        must not pay for a walk over every block)."""
        driven = self.__dict__.get("_driven_channels")
        if driven is None:
            driven = []
            for node in self.ir.nodes:
                kind = getattr(node.block, "io_kind", None)
                if kind in ("AO", "DO"):
                    ch, bus = node.statics["ch"], node.statics.get("bus", 0)
                    part = f"{self.ir.bus_names[bus]}." if self.ir.bus_names else ""
                    driven.append((part + channel_name(kind, ch), image_slot(kind, ch, bus)))
            self.__dict__["_driven_channels"] = driven
        return driven

    # ---- listings
    def dump(self) -> str:
        """A deterministic text dump of the elaborated IR and the schedule (golden tests)."""
        return dump_text(self.ir, self.schedule, self.log_labels)


def dump_text(ir: DiagramIR, sched: Schedule, log_labels: list[str]) -> str:
    """The dump of `blockc dump` and `Program.dump`."""
    lines = [f"diagram {ir.name}", f"frame {ir.frame!r} s", f"method {ir.method}", "params:"]
    lines += [f"  {n} = {ir.param_values[n]!r}" + _shown_value(ir, n)
              + ("  (structural)" if n in ir.structural else "") for n in ir.params]
    lines.append("order:")
    path = {n.id for n in sched.path}
    for n in sched.order:
        flags = " [path]" if n.id in path else ""
        lines.append(f"  {n.name}: {n.kind} -> {sched.types[n.name]}{flags}    # {n.text}")
    lines.append(f"log: {', '.join(log_labels)}")
    return "\n".join(lines) + "\n"


def _shown_value(ir: DiagramIR, name: str) -> str:
    """` (1500 rpm)`: a parameter's value in the unit it is shown in, if it has one."""
    unit, value = ir.param_unit(name), ir.param_values[name]
    if not unit or isinstance(value, bool):
        return ""
    return f" ({value / unit_factor(unit):.10g} {unit})"


def listing(path: str | Path, params: Mapping[str, ParamValue] | None = None, *,
            method: str | None = None, log: list[str] | None = None, loops: bool = True,
            hardware: bool = False, live: bool = False) -> Compiled:
    """The front half of a compile, without machine code: the IR, the schedule and the
    generated module (what `blockc codegen` and `blockc dump` print, in a second); `live`,
    the served kernel's (what `blockc a2l` describes)."""
    options = Options(method=method, log=tuple(log) if log else None, loops=loops,
                      hooks=_hardware_hooks() if hardware else SIM_HOOKS, live=live)
    return compile_front(Path(path), {k: quantity(k, v) for k, v in (params or {}).items()},
                         options)


def _refuse_fixed(values: Mapping[str, float], fixed: set[str]) -> None:
    """A live write of a parameter that cannot change while running."""
    for name in values:
        if name in fixed:
            raise BlockcError(f"parameter '{name}' cannot change while the run goes (it "
                              "shapes the code, or an FMU took it when it was made)")


def _fmu_said(messages: list[str], why: int) -> str:
    """What a failed FMU's message says after its name and time: its own log text, and an
    integer input's fault, which is blockc's."""
    said = list(messages)
    if why == WHY_INTEGER:
        said.insert(0, "an input of an integer variable was not a finite number within a C "
                       "int's range")
    return "; ".join(said) or "no message"


def _fmu_messages(run: KernelRun | SystemRun) -> dict[str, tuple[list[str], int]]:
    """What each FMU instance of the run logged, and why the kernel stopped calling it (0: it
    did not), by its node (read before they are freed)."""
    return {fmu.name: (list(fmu.messages), fmu.why) for fmu in run.fmus}


_STRETCH_BYTES = 2 << 20  # the log of one call of a run that writes its file as it goes


@dataclass(frozen=True)
class _Ran:
    """A run's calls, summed: the last call's, with the rows and the kernel's time of all."""

    done: int
    rows: int  # logged by the last call (in LOG)
    total_rows: int
    status: int
    CHK: np.ndarray
    wall: float


def _run_in_stretches(run: KernelRun | SystemRun, n_frames: int, decimate: int,
                      LOG: np.ndarray, stretch: int, log: LogWriter | None,
                      between: Callable[[int], None] | None = None, first: int = 0) -> _Ran:
    """Run frames `first` to n_frames - 1 in calls of `stretch` logged rows each (one call
    if that is the whole log): with `log`, each call's rows handed to it before the next
    overwrites them; without it, LOG holds every row (each call writes after the last).
    `between(k)` is called at each boundary between two calls (before frame k)."""
    k, total = first, 0
    wall = 0.0
    keep = log is None
    if between is not None:  # (a live run may wait before its first frame: paused to start)
        between(first)
    while True:
        # a whole number of decimation periods a call: each starts on a logged frame
        end = min(n_frames, k + stretch * decimate)
        call = run.call(k, end, decimate, LOG[total:] if keep else LOG)
        wall += call.wall
        total += call.rows
        if log is not None:
            log.append(LOG[:call.rows])
        k = call.done
        if call.status != COMPLETED or k >= n_frames:
            return _Ran(k, total if keep else call.rows, total, call.status, call.CHK, wall)
        if between is not None:
            between(k)
        if not keep and not np.isnan(LOG[0, 0]):
            LOG[:, 0] = np.nan  # (a watched run's progress reads the time column: unwritten)


def check_log_size(rows: int, columns: int) -> None:
    """Refuse, before allocating it, a log larger than the machine's memory."""
    need = rows * columns * 8
    try:
        memory = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError):  # pragma: no cover - a platform without these
        return
    if need > memory:
        raise BlockcError(
            f"the log of this run would need {_bytes(need)} ({rows} rows of {columns} "
            f"columns), more than this machine's {_bytes(memory)}: log fewer signals (--log), "
            "every n-th frame (--decimate), or a shorter run")


def _bytes(n: float) -> str:
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    return f"{n:.3g} PiB"  # pragma: no cover


def compile_file(path: str | Path, *, method: str | None = None, log: list[str] | None = None,
                 loops: bool = True, hardware: bool = False,
                 progress: CompileWatcher | None = None, check_finite: str = "states",
                 fast_math: bool = False, live: bool = False, lanes: bool = True,
                 **params: ParamValue) -> Program:
    """Compile a .blk file; keyword arguments override parameters (`kp=2.0`, `m="2 kg"`).
    `loops=False` emits each instance of a for loop as its own code (same numbers);
    `lanes=False` keeps a for loop's body scalar, one instance after the other, instead of
    vectorized (codegen/lanes.py; same numbers);
    `hardware=True` compiles it for the hardware backend (run it with `link=`); `live=True`
    compiles it to be served (XCP, the console: `Program.for_live`)."""
    return Program(Path(path), params, method=method, log=log, loops=loops, hardware=hardware,
                   progress=progress, check_finite=check_finite, fast_math=fast_math,
                   live=live, lanes=lanes)


def compile_system(plant: str | Path, controller: str | Path, *, method: str | None = None,
                   log: list[str] | None = None, loops: bool = True,
                   disconnected: tuple[str, ...] = (), progress: CompileWatcher | None = None,
                   check_finite: str = "states", fast_math: bool = False, parts: bool = True,
                   live: bool = False, lanes: bool = True, **params: ParamValue) -> Program:
    """A plant and a controller in one run loop (the sim backend, blockc/passes/merge.py):
    names and parameters get the prefixes `plant.` and `ctl.`, and each channel one drives on
    its outputs the other reads on the same input channel one frame later. Keyword arguments
    override parameters by those names: `compile_system(p, c, **{"plant.speed": "2000 rpm"})`.
    `disconnected` leaves inputs unwired (`("ctl.AI2",)`: a dead pressure channel).
    Each part is compiled on its own and cached (an edited controller compiles only the
    controller); `parts=False` compiles the system as one merged kernel instead (the same
    numbers; what plain Python, `--profile` and benchmarks run), and so does `live=True`,
    a system compiled to be served (XCP, the console)."""
    source = SystemSource((("plant", Path(plant)), ("ctl", Path(controller))),
                          tuple(disconnected))
    return Program(source, params, method=method, log=log, loops=loops, progress=progress,
                   check_finite=check_finite, fast_math=fast_math, parts=parts, live=live,
                   lanes=lanes)


def compile_string(text: str, name: str = "<string>", *, method: str | None = None,
                   log: list[str] | None = None, loops: bool = True, lanes: bool = True,
                   **params: ParamValue) -> Program:
    """Compile diagram text (`name` is used in error messages as the file name)."""
    return Program((text, name), params, method=method, log=log, loops=loops, lanes=lanes)
