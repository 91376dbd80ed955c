"""The public API: compile a diagram to a `Program`, run it, get a `Result`."""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .blocks.io import IMAGE_SIZE, N_ANALOG, N_DIGITAL, channel_name, image_slot, input_slot
from .build.cache import load_generated
from .build.front import compile_front
from .codegen.module import GeneratedModule
from .elab.consteval import ParamEvaluator
from .errors import BlockcError, SimulationError
from .ir import DiagramIR, Schedule
from .results.result import Result
from .units import TIME, Quantity, check_dim, parse_quantity_text

__all__ = ["Program", "Result", "compile_file", "compile_string", "compile_system"]

ParamValue = float | int | bool | str | Quantity

# what a kernel without an I/O link is given for its link's arrays (blockc/runtime/hw.py)
_NO_LINK = (np.zeros(64, dtype=np.int64), np.zeros(1, dtype=np.uint8),
            np.zeros(1, dtype=np.uint8), np.zeros((1, 1)), np.zeros(1, dtype=np.int64),
            np.zeros((1, 1), dtype=np.int64))


def _quantity(name: str, value: ParamValue) -> Quantity:
    if isinstance(value, Quantity):
        return value
    if isinstance(value, bool):
        return Quantity(value, None)
    if isinstance(value, int | float):
        return Quantity(float(value), None)
    if isinstance(value, str):
        try:
            return parse_quantity_text(value)
        except ValueError as exc:
            raise BlockcError(f"parameter {name}: {exc}") from None
    raise BlockcError(f"parameter {name}: expected a number, got {type(value).__name__}")


def _seconds(what: str, value: float | str, allow_zero: bool = False) -> float:
    if isinstance(value, str):
        try:
            q = parse_quantity_text(value)
        except ValueError as exc:
            raise BlockcError(f"{what}: {exc}") from None
        msg = check_dim(q.dim, TIME, what)
        if msg:
            raise BlockcError(msg)
        value = q.value
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise BlockcError(f"{what} must be a time in seconds, got {value!r}") from None
    if not (math.isfinite(v) and (v > 0 or (allow_zero and v == 0))):
        word = "a non-negative" if allow_zero else "a positive"
        raise BlockcError(f"{what} must be {word} time, got {value}")
    return v


class Program:
    """A compiled diagram: its IR, schedule, generated module and numba kernel."""

    def __init__(self, source: Path | tuple[str, str],
                 params: Mapping[str, ParamValue] | None = None, *, method: str | None = None,
                 log: list[str] | None = None, frame: float | None = None, loops: bool = True,
                 hardware: bool = False):
        self._source = source
        self._hardware = hardware
        self._loops = loops
        self._method = method
        self._frame = frame
        self._log_request = list(log) if log else None
        self.overrides = {k: _quantity(k, v) for k, v in (params or {}).items()}
        t0 = time.perf_counter()
        front = compile_front(source, self.overrides, method, self._log_request, frame, loops,
                              hardware)
        self.ir: DiagramIR = front.ir
        self.schedule: Schedule = front.schedule
        self.log_labels, self.log_names = front.log_labels, front.log_names
        self.generated: GeneratedModule = front.generated
        self.module, self.module_path = load_generated(self.generated.source)
        self.kernel = self.module.run
        self._P = self._bind({})
        self._call(self._P, self.ir.frame, 0, 1, np.empty((1, len(self.log_names) + 1)),
                   np.zeros(self.image_size), np.zeros(self.image_size))
        self.compile_time = time.perf_counter() - t0

    # ---- facts
    @property
    def image_size(self) -> int:
        """Elements of each I/O image: one bus, or one per part of a system."""
        return IMAGE_SIZE * self.ir.buses

    @property
    def source(self) -> str:
        """The generated Python module (what `blockc codegen` prints)."""
        return self.generated.source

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
    def signals(self) -> list[str]:
        return [n.name for n in self.ir.nodes]

    # ---- parameters
    def _bind(self, params: Mapping[str, ParamValue]) -> np.ndarray:
        """Evaluate every slot of the parameter vector with the given overrides."""
        overrides = dict(self.overrides)
        overrides.update({k: _quantity(k, v) for k, v in params.items()})
        for name in params:
            if name not in self.ir.params:
                from .elab.scope import suggest

                raise BlockcError(f"unknown parameter '{name}'{suggest(name, self.ir.params)}; "
                                  f"parameters: {', '.join(self.ir.params) or '(none)'}")
        ev = ParamEvaluator(self.ir.params, overrides)
        P = np.array([float(ev.value(e)) for e in self.generated.slots] or [0.0], dtype=np.float64)
        for node in self.ir.nodes:
            if node.params:
                node.block.check_values(node, {k: float(ev.value(e))
                                               for k, e in node.params.items()})
        return P

    def check_params(self, params: Mapping[str, ParamValue]) -> None:
        """Raise BlockcError for a parameter the program does not have or a value it rejects."""
        self._bind(params)

    def _structural_change(self, params: Mapping[str, ParamValue]) -> bool:
        for name, value in params.items():
            if name in self.ir.structural:
                q = _quantity(name, value)
                if q.value != self.ir.param_values.get(name):
                    return True
        return False

    def with_params(self, **params: ParamValue) -> Program:
        """A program with new parameter defaults (recompiles only if the code changes)."""
        merged = {**self.overrides, **{k: _quantity(k, v) for k, v in params.items()}}
        return Program(self._source, merged, method=self._method, log=self._log_request,
                       frame=self._frame, loops=self._loops, hardware=self._hardware)

    # ---- running
    def _call(self, P, h, n_frames, decim, LOG, IN, OUT, link=None):
        """Run the kernel; status is the index of the first non-finite state check, -1 (none),
        or the I/O link's reason to stop: -2 the watchdog, -3 an overrun, -4 a stop request,
        -5 the peer's end."""
        CHK = np.zeros(max(1, len(self.generated.checks)))
        LINK = _NO_LINK if link is None else link.arrays(n_frames, h)
        done, n_log, status = self.kernel(P, self.generated.table_data, self.generated.int_data,
                                          float(h), int(n_frames),
                                          int(decim), LOG, IN, OUT, CHK, LINK)
        if status >= 0:
            status = int(np.flatnonzero(~np.isfinite(CHK))[0])
        return done, n_log, status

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
            inputs: Mapping[str, float | bool] | None = None, link=None) -> Result:
        """Run from t = 0 to t = duration (inclusive) at the fixed frame; log every `decimate`
        frames. `inputs` holds the input image for the run (`{"AI3": 2.5}`). `link` (a
        hardware program only, blockc/udp.py) exchanges the images with an I/O unit at every
        frame. Raises SimulationError (with `.result` holding the log so far) on a fault."""
        if link is not None and not self._hardware:
            raise BlockcError("an I/O link needs a hardware kernel: compile with hardware=True")
        if link is None and self._hardware:
            raise BlockcError("a hardware kernel runs on an I/O link (blockc.udp, blockc.shm)")
        params = dict(params or {})
        if self._structural_change(params):
            return self.with_params(**params).run(duration, frame=frame, decimate=decimate,
                                                  inputs=inputs, link=link)
        h = self.ir.frame if frame is None else _seconds("frame", frame)
        if h != self.ir.frame and any(t.period_time is not None or t.offset_time is not None
                                      for t in self.ir.tasks):
            # task periods written as times are whole numbers of frames of the compiled frame
            return Program(self._source, self.overrides, method=self._method,
                           log=self._log_request, frame=h, loops=self._loops,
                           hardware=self._hardware).run(
                duration, params=params, decimate=decimate, inputs=inputs, link=link)
        T = _seconds("duration", duration, allow_zero=True)
        if isinstance(decimate, bool) or not isinstance(decimate, int) or decimate < 1:
            raise BlockcError(f"decimate must be a whole number >= 1, got {decimate!r}")
        n_frames = int(round(T / h)) + 1
        P = self._bind(params) if params else self._P
        rows = (n_frames + decimate - 1) // decimate
        LOG = np.empty((rows, len(self.log_names) + 1), dtype=np.float64)
        IN, OUT = self.input_image(inputs), np.zeros(self.image_size)
        t0 = time.perf_counter()
        done, n_log, status = self._call(P, h, n_frames, decimate, LOG, IN, OUT, link)
        wall = time.perf_counter() - t0
        result = Result(LOG[:n_log], self.log_labels, h, int(done), wall, self.ir.name)
        result.outputs = self._output_channels(OUT)
        if link is not None:
            result.io_counts = link.report()
            result.frame_stats = link.stats[:done]
        where = f"at t = {done * h:.9g} s (frame {done})"
        kept = f"the outputs were set to their safe values, the log up to frame {done - 1} is kept"
        if status == -2:
            raise SimulationError(
                f"the I/O watchdog stopped the run {where}: no input from the peer for "
                f"{link.behaviour.watchdog} frames; {kept}", None, result)
        if status == -3:
            raise SimulationError(
                f"an overrun stopped the run {where}: frame {done - 1} was still running at "
                f"this frame's tick (overrun policy: stop); {kept}", None, result)
        if status == -4:
            result.stopped_at = int(done)
        if status == -5:
            result.peer_ended_at = int(done)
        if status >= 0:
            check = self.generated.checks[status]
            raise SimulationError(
                f"the {check.what} of {check.kind} '{check.node}' became non-finite at "
                f"t = {done * h:.9g} s (frame {done}); the log up to t = {(done - 1) * h:.9g} s "
                "is kept", check.span, result)
        return result

    def _output_channels(self, OUT: np.ndarray) -> dict[str, float]:
        """The final output image, by channel name, for the channels the diagram drives."""
        out = {}
        for node in self.ir.nodes:
            kind = getattr(node.block, "io_kind", None)
            if kind in ("AO", "DO"):
                ch, bus = node.statics["ch"], node.statics.get("bus", 0)
                part = f"{self.ir.bus_names[bus]}." if self.ir.bus_names else ""
                out[part + channel_name(kind, ch)] = float(OUT[image_slot(kind, ch, bus)])
        return out

    # ---- listings
    def dump(self) -> str:
        """A deterministic text dump of the elaborated IR and the schedule (golden tests)."""
        ir, sched = self.ir, self.schedule
        lines = [f"diagram {ir.name}", f"frame {ir.frame!r} s", f"method {ir.method}", "params:"]
        lines += [f"  {n} = {ir.param_values[n]!r}" + ("  (structural)" if n in ir.structural
                                                       else "") for n in ir.params]
        lines.append("order:")
        path = {n.id for n in sched.path}
        for n in sched.order:
            flags = " [path]" if n.id in path else ""
            lines.append(f"  {n.name}: {n.kind} -> {sched.types[n.name]}{flags}    # {n.text}")
        lines.append(f"log: {', '.join(self.log_labels)}")
        return "\n".join(lines) + "\n"


def compile_file(path: str | Path, *, method: str | None = None, log: list[str] | None = None,
                 loops: bool = True, **params: ParamValue) -> Program:
    """Compile a .blk file; keyword arguments override parameters (`kp=2.0`, `m="2 kg"`).
    `loops=False` emits each instance of a for loop as its own code (same numbers)."""
    return Program(Path(path), params, method=method, log=log, loops=loops)


def compile_system(plant: str | Path, controller: str | Path, *, method: str | None = None,
                   log: list[str] | None = None, loops: bool = True,
                   disconnected: tuple[str, ...] = (), **params: ParamValue) -> Program:
    """A plant and a controller in one run loop (the sim backend, blockc/system.py): names and
    parameters get the prefixes `plant.` and `ctl.`, and each channel one drives on its outputs
    the other reads on the same input channel one frame later. Keyword arguments override
    parameters by those names: `compile_system(p, c, **{"plant.speed": "2000 rpm"})`.
    `disconnected` leaves inputs unwired (`("ctl.AI2",)`: a dead pressure channel)."""
    from .passes.merge import SystemSource

    source = SystemSource((("plant", Path(plant)), ("ctl", Path(controller))),
                          tuple(disconnected))
    return Program(source, params, method=method, log=log, loops=loops)


def compile_string(text: str, name: str = "<string>", *, method: str | None = None,
                   log: list[str] | None = None, loops: bool = True,
                   **params: ParamValue) -> Program:
    """Compile diagram text (`name` is used in error messages as the file name)."""
    return Program((text, name), params, method=method, log=log, loops=loops)
