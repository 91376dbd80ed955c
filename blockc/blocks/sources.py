"""Sources: functions of time, evaluated at stage times when they feed a continuous state."""

from __future__ import annotations

from ..ir import Node
from ..units import ANGLE, FREQUENCY, TIME
from .base import Block, EmitContext, param

__all__ = ["Time", "Step", "Ramp", "Sine"]

# A step at time T fires on the first frame with t_k >= T. t_k = k*h is rounded, so a switching
# time that is a whole number of frames is compared with a tolerance of a millionth of a frame.
_EPS_FRAMES = 1e-6


class Time(Block):
    name = "TIME"
    family = "sources"
    summary = "simulation time: y = t"
    time_source = True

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

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        if values["freq"] < 0:
            raise self.fail(node, "freq", f"frequency must not be negative, got {values['freq']:g}")

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.par('bias')} + {c.par('amp')} * "
                f"math.sin(6.283185307179586 * {c.par('freq')} * {c.t} + {c.par('phase')})"]


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Time, Step, Ramp, Sine]
