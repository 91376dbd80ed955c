"""Sources: functions of time, evaluated at stage times when they feed a continuous state.

A source that is continuous in time (TIME, RAMP, SINE, PROFILE) is a `time_source`: on the
continuous path it is evaluated at each Runge-Kutta stage's own time, so a forced problem keeps the
method's order. A discontinuous one (STEP, PULSE) or one that is a sample by nature (NOISE, FRAME)
is `sampled`: held over the frame, so a jump never falls inside an integration step.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from ..errors import BlockcError
from ..ir import Node
from ..ir.dims import FREE, D, DimQuery, dimensionless, fixed, times
from ..units import ANGLE, FREQUENCY, TIME
from .base import Block, EmitContext, StateSpec, array, choice, param, port, string
from .tabledata import check_breakpoints, file_argument, load_csv_columns

__all__ = ["Time", "Step", "Ramp", "Sine", "Pulse", "Profile", "Noise", "Frame", "Duty"]

# A step at time T fires on the first frame with t_k >= T. t_k = k*h is rounded, so a switching
# time that is a whole number of frames is compared with a tolerance of a millionth of a frame.
_EPS_FRAMES = 1e-6


class Time(Block):
    name = "TIME"
    family = "sources"
    summary = "simulation time: y = t"
    time_source = True

    def output_dim(self, node: Node, q: DimQuery) -> D:
        # (a time in strict mode; else, like a bare number, anything: TIME() is the usual
        # stand-in for a test signal, as in sin(TIME()))
        return fixed(TIME, 'the time') if q.strict else FREE

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.t}"]


class Step(Block):
    """A discontinuity is never placed inside an integration step: like a sampled source, the
    step is held over each frame and switches at the first frame boundary t_k >= at (so a
    Runge-Kutta method keeps its order on the response to it)."""

    name = "STEP"
    family = "sources"
    summary = "step: y = from before time at, to from then on (switches at a frame boundary)"
    sampled = True
    args = (
        param("at", 0.0, "switching time", dim=TIME),
        param("to", 1.0, "value after the step"),
        param("from", 0.0, "value before the step"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree('to', 'from')

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.par('to')} if {c.t} + {_EPS_FRAMES} * {c.h} >= {c.par('at')} "
                f"else {c.par('from')}"]


class Ramp(Block):
    name = "RAMP"
    family = "sources"
    summary = "ramp: y = initial + slope*max(0, t - start)"
    time_source = True
    args = (
        param("slope", 1.0, "slope per second"),
        param("start", 0.0, "start time", dim=TIME),
        param("initial", 0.0, "value before the start"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree(('slope times time', times(q.arg('slope'), fixed(TIME, 'time'))), 'initial')

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.par('initial')} + {c.par('slope')} * "
                f"max(0.0, {c.t} - {c.par('start')})"]


class Sine(Block):
    name = "SINE"
    family = "sources"
    summary = "sine wave: y = bias + amp*sin(2*pi*freq*t + phase)"
    time_source = True
    args = (
        param("amp", 1.0, "amplitude"),
        param("freq", 1.0, "frequency (Hz)", dim=FREQUENCY),
        param("phase", 0.0, "phase (rad, or with a unit: 90 deg)", dim=ANGLE),
        param("bias", 0.0, "offset"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree('amp', 'bias')

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        if values["freq"] < 0:
            raise self.fail(node, "freq", f"frequency must not be negative, got {values['freq']:g}")

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.par('bias')} + {c.par('amp')} * "
                f"math.sin(6.283185307179586 * {c.par('freq')} * {c.t} + {c.par('phase')})"]


class Pulse(Block):
    name = "PULSE"
    family = "sources"
    summary = "pulse train: y = amp for width seconds every period seconds from delay, else 0"
    details = (
        "y(t) = amp when t >= delay and (t - delay) mod period < width, else 0: the pulses "
        "start at delay, delay + period, ... and last width each. Like STEP the output is held "
        "over the frame, and each edge falls on the first frame boundary at or after its time "
        "(times are compared with a tolerance of 1e-6 frame, so edges at whole numbers of "
        "frames land on those frames although k*h is rounded). width = 0 gives no pulse, "
        "width = period a constant amp from delay on. A negative delay is a train that "
        "started before t = 0. Checked: period > 0, 0 <= width <= period.")
    sampled = True
    args = (
        param("period", doc="time from the start of one pulse to the next", dim=TIME),
        param("width", doc="duration of each pulse", dim=TIME),
        param("amp", 1.0, "value during a pulse"),
        param("delay", 0.0, "start of the first pulse", dim=TIME),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.arg('amp')

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        period, width, delay = values["period"], values["width"], values["delay"]
        if not (period > 0 and math.isfinite(period)):
            raise self.fail(node, "period", f"period must be a positive time, got {period:g} s")
        if not 0 <= width <= period:
            raise self.fail(node, "width", f"width must be between 0 and the period "
                                           f"({period:g} s), got {width:g} s")
        if not math.isfinite(delay):
            raise self.fail(node, "delay", f"delay must be finite, got {delay:g} s")

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        ph = c.local("ph")  # time since the first pulse's start, with the frame tolerance
        return [f"{ph} = {c.t} - {c.par('delay')} + {_EPS_FRAMES} * {c.h}",
                f"{c.out} = {c.par('amp')} if {ph} >= 0.0 and "
                f"mod_({ph}, {c.par('period')}) < {c.par('width')} else 0.0"]


class Profile(Block):
    """A piecewise-linear function of time is continuous, so like RAMP it is a time source:
    evaluated at the stage times of a Runge-Kutta step, its integral is exact on each segment
    (only a step that straddles a breakpoint loses the method's order). Holding it over the frame
    would cost an O(h) error in everything it drives."""

    name = "PROFILE"
    family = "sources"
    summary = "piecewise-linear profile of time from points (t, y), held at the ends"
    details = (
        "y(t) interpolates linearly between the points (t_i, y_i), given inline "
        "(PROFILE(t = [0, 5, 10], y = [20, 20, 70])) or as a CSV file with columns t, y (a "
        "header row and # comments allowed; the path is relative to the diagram). The times "
        "must be strictly increasing; before the first and after the last, y holds the end "
        "value. A profile is continuous, so on the continuous path it is evaluated at each "
        "integration stage's time, like RAMP; a jump is a steep segment, or a STEP. The "
        "points are compile-time data: changing them recompiles (from the cache if that "
        "profile was compiled before).")
    time_source = True
    args = (
        array("t", None, "times of the points (strictly increasing)", dim=TIME),
        array("y", None, "values at those times"),
        string("file", None, "CSV file with columns t, y (path relative to the diagram)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.array('y')

    def check(self, node: Node) -> None:
        """Load the points (from the file or inline) and check them; keep them in statics."""
        s = node.statics
        if s["file"] is not None and (s["t"] is not None or s["y"] is not None):
            raise self.fail(node, "file", "give either file = ... or t = [...], y = [...], "
                                          "not both")
        if s["file"] is not None:
            path = file_argument(node)
            (t, y), spans = load_csv_columns(path, node.arg_spans["file"], 2)
            s["table_path"] = str(path.resolve())  # a dependency of the compiled program
        else:
            if s["t"] is None or s["y"] is None:
                raise self.fail(node, None, "needs times t = [...] and values y = [...], or "
                                            "file = \"profile.csv\"")
            t = np.asarray(s["t"], dtype=np.float64)
            y = np.asarray(s["y"], dtype=np.float64)
            spans = list(s.get("t_spans", []))
            if len(t) != len(y):
                raise self.fail(node, "y", f"t has {len(t)} times but y has {len(y)} values")
            for name, values in (("t", t), ("y", y)):
                for v, sp in zip(values, s.get(f"{name}_spans", []), strict=True):
                    if not math.isfinite(v):
                        raise BlockcError(f"PROFILE: {name} values must be finite, got {v:g}",
                                          sp)
        check_breakpoints(t, spans, "PROFILE", node.arg_spans.get("t", node.span))
        s["table"] = (t, y)

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        # 0: hold the end values
        return [f"{c.out} = tab1_({c.td}, {c.table_int(0)}, {c.table_int(1)}, {c.t}, 0)"]


# Seeds are whole numbers that a float64 parameter holds exactly.
_MAX_SEED = 2**53


def stream_key(name: str) -> int:
    """The part of a NOISE block's stream that comes from its full signal name (63 bits)."""
    return int.from_bytes(hashlib.sha256(name.encode("utf-8")).digest()[:8], "little") >> 1


class Noise(Block):
    name = "NOISE"
    family = "sources"
    summary = "seeded noise, uniform in [-amp, amp) or gaussian with deviation sigma, per frame"
    details = (
        "One draw per frame, held over the frame. The generator is splitmix64 "
        "(blockc/runtime/signals.py), not numpy's: a run is the same numbers compiled and as "
        "plain Python, on any machine. Each NOISE block has its own stream, started from its "
        "`seed` and its full signal name (`ctl.sensor.n`): two blocks with the same seed, such "
        "as one NOISE in two instances of a subsystem, are independent, and adding or "
        "removing a block never changes another block's numbers. Name a NOISE (`n = "
        "NOISE(...)`) for a stream that stays the same when the diagram is edited: the name of "
        "a NOISE nested in an expression carries a counter of the blocks before it. `seed` "
        "is a parameter: another seed is another run without recompiling, and the stream "
        "follows the seed in force: a run from a saved state, or a live write of the seed, "
        "goes on with the numbers that seed's stream has at that count of draws. `uniform`: "
        "y = amp*(2u - 1), u uniform on [0, 1) in steps of 2^-53. `gaussian`: y = sigma*z, z "
        "standard normal by Box-Muller from two draws.")
    sampled = True
    args = (
        choice("kind", ("uniform", "gaussian"), "uniform", "distribution"),
        param("amp", 1.0, "half-width of the uniform distribution (kind = uniform)"),
        param("sigma", 1.0, "standard deviation (kind = gaussian)"),
        param("seed", 0.0, "a whole number 0 .. 2^53 selecting the run's realization"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        # (the one of amp and sigma that the kind uses: the other is not given)
        return q.arg('sigma' if node.statics.get('kind') == 'gaussian' else 'amp')

    def states(self, node: Node) -> list[StateSpec]:
        # s: the counter; start: where the seed in force started it (s - start: the draws)
        return [StateSpec("s", "disc", "generator state", "u8"),
                StateSpec("start", "disc", "the stream's start for its seed", "u8")]

    def check(self, node: Node) -> None:
        wrong = "sigma" if node.statics["kind"] == "uniform" else "amp"
        if wrong in node.arg_spans:
            right = "amp" if wrong == "sigma" else "sigma"
            raise self.fail(node, wrong, f"{wrong} is not used by kind = {node.statics['kind']} "
                                         f"noise; give {right}")

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        for name in ("amp", "sigma"):
            v = values[name]
            if not (v >= 0 and math.isfinite(v)):
                raise self.fail(node, name, f"{name} must be a finite value >= 0, got {v:g}")
        seed = values["seed"]
        if not (0 <= seed <= _MAX_SEED and float(seed).is_integer()):
            raise self.fail(node, "seed", f"seed must be a whole number from 0 to 2^53, "
                                          f"got {seed:g}")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('start')} = noise_seed_({c.par('seed')}, {c.const('stream')})",
                f"{c.state('s')} = {c.state('start')}"]

    def emit_retune(self, node: Node, c: EmitContext) -> list[str]:
        # the same count of draws on the stream of the seed in force (runtime/signals.py)
        s, start, now = c.state("s"), c.state("start"), c.local("start")
        return [f"{now} = noise_seed_({c.par('seed')}, {c.const('stream')})",
                f"{s} = noise_rebase_({s}, {start}, {now})", f"{start} = {now}"]

    def instance_constants(self, node: Node) -> dict[str, int]:
        # the name within its own diagram: a system's part draws the numbers it draws alone
        return {"stream": stream_key(node.name.removeprefix(node.home))}

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        s = c.state("s")
        if node.statics["kind"] == "uniform":
            return [f"{c.out} = {c.par('amp')} * (2.0 * noise_uniform_({s}) - 1.0)"]
        return [f"{c.out} = {c.par('sigma')} * noise_gauss_({s})"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        draws = 1 if node.statics["kind"] == "uniform" else 2  # Box-Muller uses two
        return [f"{c.state('s')} = noise_next_({c.state('s')}, {draws})"]


class Frame(Block):
    name = "FRAME"
    family = "sources"
    summary = "the frame counter: y = k (0, 1, 2, ...) as a real"
    details = ("The index of the frame, t_k = k*h: a whole number, exact up to 2^53. The "
               "same for the whole frame (sampled).")
    sampled = True

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return dimensionless()

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.k} * 1.0"]  # k is an integer; * 1.0 makes a real in both modes


class Duty(Block):
    """A pulse whose edges fall between frame boundaries, such as an injector's 5 ms opening or
    a stepper's step, averaged over each frame: the quantity a pulse delivers (fuel, charge) is
    then exact, where a pulse quantized to frames would be off by up to a frame at each edge
    (2% of a 5 ms pulse at 100 us)."""

    name = "DUTY"
    family = "sources"
    summary = "the fraction of this frame inside the pulse [start, start + width): 0..1"
    details = ("y = clamp((min(t_k + h, start + width) - max(t_k, start)) / h, 0, 1) for the "
               "frame [t_k, t_k + h): 1 for a frame wholly inside the pulse, 0 outside it, the "
               "covered fraction for a frame an edge falls in. `start` and `width` are "
               "signals (times in seconds), usually latched by an event task; a width <= 0 is "
               "no pulse. `rate * DUTY(...)` integrates to exactly `rate * width` over the "
               "pulse. Like STEP it is held over the frame.")
    sampled = True
    args = (
        port("start", "pulse start time (s)"),
        port("width", "pulse width (s)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        q.agree('start', 'width')
        return dimensionless()

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        s, w = c.inp("start"), c.inp("width")
        return [f"{c.out} = clamp_((min({c.t} + {c.h}, {s} + {w}) - max({c.t}, {s})) / {c.h}, "
                "0.0, 1.0)"]


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Time, Step, Ramp, Sine, Pulse, Profile, Noise, Frame, Duty]
