"""Discrete processor: blocks updated once per frame whose output is held for the frame.

Every block here advances by the step `c.h` its code is given: the frame, or inside a multi-rate
or event task that task's own step, so a controller keeps its gains in per-second units whatever
rate it runs at.
"""

from __future__ import annotations

import math

from ..ir import Literal, Node
from ..ir.dims import D, DimQuery, fixed, over, times
from ..units import TIME
from .base import REQUIRED, Block, EmitContext, StateSpec, param, port, static

__all__ = ["Hold", "Delay", "Dpi", "Dpid", "RateLim", "Mavg"]


class Hold(Block):
    """A zero-order hold at the frame rate. Its point is cost: an expression that changes
    little within a frame (a heat-transfer coefficient, a gas property) is then computed once per
    frame instead of at every Runge-Kutta stage."""

    name = "HOLD"
    family = "discrete"
    summary = "zero-order hold: y = u sampled at the start of the frame, held over the frame"
    details = (
        "y is u at t_k, computed once per frame in the outputs phase; it is not re-evaluated "
        "at the intermediate stages of a Runge-Kutta step even when u depends on the "
        "continuous states. Feedthrough: y[k] depends on u[k] (a loop through HOLD alone is "
        "algebraic, as through an expression).")
    sampled = True
    args = (port("u", "the value to hold"),)

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.arg('u')

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.inp('u')}"]


class Delay(Block):
    name = "DELAY"
    family = "discrete"
    summary = "delay by n frames: y[k] = u[k-n], y[k] = ic for k < n"
    sampled = True
    args = (
        port("u", "input", feedthrough=False),
        static("n", 1, "delay in frames", minimum=1, maximum=1_000_000),
        param("ic", 0.0, "output before n frames have passed"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree('u', 'ic')

    def states(self, node: Node) -> list[StateSpec]:
        n = node.statics["n"]
        if n == 1:
            return [StateSpec("z", "disc", "delay state")]
        # A ring buffer: one array and its read/write position (checked by finite_checks).
        return [StateSpec("buf", "disc", "delay buffer", size=n),
                StateSpec("pos", "disc", "delay position", "i8")]

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        n = node.statics["n"]
        if n == 1:
            return [f"{c.state('z')} = {c.par('ic')}"]
        # the buffer is allocated by the code generator; filled in place
        return [f"{c.state('buf')}[:] = {c.par('ic')}", f"{c.state('pos')} = 0"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        if node.statics["n"] == 1:
            return [f"{c.out} = {c.state('z')}"]
        return [f"{c.out} = {c.state('buf')}[{c.state('pos')}]"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        n = node.statics["n"]
        if n == 1:
            return [f"{c.state('z')} = {c.inp('u')}"]
        buf, pos = c.state("buf"), c.state("pos")
        return [
            f"{buf}[{pos}] = {c.inp('u')}",
            f"{pos} = {pos} + 1",
            f"if {pos} == {n}:",
            f"    {pos} = 0",
        ]

    def finite_checks(self, node: Node, c: EmitContext) -> list[str]:
        if node.statics["n"] == 1:
            return [c.state("z")]
        # The element written this frame is the only one that can have changed.
        return [f"{c.state('buf')}[{c.state('pos')} - 1]"]


def _given(node: Node, name: str) -> bool:
    """True unless the argument is its default infinite limit (then no clamp is emitted)."""
    e = node.params[name]
    return not (isinstance(e, Literal) and math.isinf(float(e.value)))


def _saturate(node: Node, c: EmitContext, expr: str) -> str:
    """`expr` limited to [lo, hi]; only the limits that were given are applied."""
    lo = c.par("lo") if _given(node, "lo") else "-math.inf"
    hi = c.par("hi") if _given(node, "hi") else "math.inf"
    if not (_given(node, "lo") or _given(node, "hi")):
        return expr
    return f"clamp_({expr}, {lo}, {hi})"


def _check_controller(block: Block, node: Node, values: dict[str, float],
                      gains: tuple[str, ...]) -> None:
    for name in gains:
        if not math.isfinite(values[name]):
            raise block.fail(node, name, f"gain '{name}' must be finite, got {values[name]:g}")
    lo, hi, ic = values["lo"], values["hi"], values["ic"]
    if not lo <= hi:  # also rejects nan
        raise block.fail(node, "lo", f"lower output limit {lo:g} is above upper limit {hi:g}")
    if not lo <= ic <= hi:
        raise block.fail(node, "ic", f"initial integrator state {ic:g} is outside the output "
                                     f"limits [{lo:g}, {hi:g}]")


# What the outputs phase of a PI or PID hands to its update: the error, the unlimited output and
# the integrator's increment.
_STEP_TEMPS = [StateSpec("e", "temp", "error"), StateSpec("v", "temp", "unlimited output"),
               StateSpec("di", "temp", "integrator increment")]


def _integrate_lines(node: Node, c: EmitContext, e: str, v: str) -> list[str]:
    """Forward-Euler integration of ki*e with anti-windup by conditional integration.

    The integrator stands still in a frame where the unlimited output `v` is beyond a limit and
    the integration would push it further out; otherwise it integrates and is then kept within
    the output limits itself. So the integrator never winds up while the output is saturated,
    and (kp, ki of one sign) the output leaves saturation as soon as the error changes sign.
    """
    i, di = c.state("i"), c.state("di")
    lines = [f"{di} = {c.par('ki')} * {c.h} * {e}"]
    conds = []
    if _given(node, "hi"):
        conds.append(f"({v} > {c.par('hi')} and {di} > 0.0)")
    if _given(node, "lo"):
        conds.append(f"({v} < {c.par('lo')} and {di} < 0.0)")
    if not conds:
        return [*lines, f"{i} = {i} + {di}"]
    return [*lines, f"if not ({' or '.join(conds)}):",
            f"    {i} = {_saturate(node, c, f'{i} + {di}')}"]


_ANTIWINDUP = """
**Anti-windup: conditional integration (clamping).** In the update of frame `k`, with `v[k]` the
unlimited sum, the integrator stands still (`i[k+1] = i[k]`) when `v[k] > hi` and `ki*e[k] > 0`,
or `v[k] < lo` and `ki*e[k] < 0`, i.e. while the output is saturated and integrating would push it
further out; otherwise `i[k+1] = clamp(i[k] + ki*h*e[k], lo, hi)`. So the integrator never winds
up during saturation and never leaves the output range itself, and (for `kp`, `ki` of the same
sign) the output comes off the limit in the first frame in which the error changes sign. `ic`
(the integrator at `t = 0`) must lie within `[lo, hi]`.
"""


class Dpi(Block):
    name = "DPI"
    family = "discrete"
    summary = ("discrete PI controller: y[k] = clamp(kp*e[k] + i[k], lo, hi), "
               "i[k+1] = i[k] + ki*h*e[k] with anti-windup")
    sampled = True
    details = """
Updated once per frame (or per run of its task), the integral by forward Euler with the step `h`
the block runs at (the frame, or its task's step): `i[0] = ic`, `v[k] = kp*e[k] + i[k]`,
`y[k] = clamp(v[k], lo, hi)`. The output depends on `e` in the same frame (the proportional
path): a loop straight around a DPI needs a state (the plant's `INT`/`LAG`, or a `DELAY`).
""" + _ANTIWINDUP
    args = (
        port("e", "error input (setpoint - measurement)"),
        param("kp", REQUIRED, "proportional gain"),
        param("ki", REQUIRED, "integral gain (per second)"),
        param("lo", -math.inf, "lower output limit"),
        param("hi", math.inf, "upper output limit"),
        param("ic", 0.0, "initial integrator state (within [lo, hi])"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        out = times(q.arg('kp'), q.arg('e'))
        per = fixed(TIME, 'the integral')
        integral = times(times(q.arg('ki'), q.arg('e')), per)
        return q.agree(('kp times e', out), ('ki times the integral of e', integral),
                       'lo', 'hi', 'ic')

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("i", "disc", "PI integrator state"), *_STEP_TEMPS]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        _check_controller(self, node, values, ("kp", "ki"))

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('i')} = {c.par('ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        e, v = c.state("e"), c.state("v")
        # The error and the unlimited output are kept for this frame's update.
        return [f"{e} = {c.inp('e')}", f"{v} = {c.par('kp')} * {e} + {c.state('i')}",
                f"{c.out} = {_saturate(node, c, v)}"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        return _integrate_lines(node, c, c.state("e"), c.state("v"))


class Dpid(Block):
    name = "DPID"
    family = "discrete"
    summary = ("discrete PID controller with a filtered derivative (backward Euler), output "
               "limits and anti-windup")
    sampled = True
    details = """
Updated once per frame (or per run of its task) with the step `h` it runs at:
`v[k] = kp*e[k] + i[k] + d[k]`, `y[k] = clamp(v[k], lo, hi)`. The integral is forward Euler,
`i[k+1] = i[k] + ki*h*e[k]`, `i[0] = ic`. The derivative is `kd*s/(tf*s + 1)` discretized by
backward Euler (`s = (1 - 1/z)/h`, stable for every `tf >= 0` and `h`):
`d[k] = (tf*d[k-1] + kd*(e[k] - e[k-1]))/(tf + h)`, with `d[-1] = 0` and `e[-1] = e[0]`, so
the first frame has no derivative kick; `tf = 0` is the unfiltered backward difference
`kd*(e[k] - e[k-1])/h`. The output depends on `e` in the same frame.
""" + _ANTIWINDUP
    args = (
        port("e", "error input (setpoint - measurement)"),
        param("kp", REQUIRED, "proportional gain"),
        param("ki", REQUIRED, "integral gain (per second)"),
        param("kd", REQUIRED, "derivative gain (seconds)"),
        param("tf", REQUIRED, "derivative filter time constant (>= 0; 0: no filter)", dim=TIME),
        param("lo", -math.inf, "lower output limit"),
        param("hi", math.inf, "upper output limit"),
        param("ic", 0.0, "initial integrator state (within [lo, hi])"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        out = times(q.arg('kp'), q.arg('e'))
        per = fixed(TIME, 'the integral')
        integral = times(times(q.arg('ki'), q.arg('e')), per)
        derivative = over(times(q.arg('kd'), q.arg('e')), per)
        return q.agree(('kp times e', out), ('ki times the integral of e', integral),
                       ('kd times the derivative of e', derivative), 'lo', 'hi', 'ic')

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("i", "disc", "PID integrator state"),
                StateSpec("d", "disc", "PID derivative state"),
                StateSpec("ep", "disc", "previous error"),
                StateSpec("started", "disc", "first frame done", "b1"),
                StateSpec("dk", "temp", "derivative this frame"), *_STEP_TEMPS]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        _check_controller(self, node, values, ("kp", "ki", "kd"))
        tf = values["tf"]
        if not (tf >= 0.0 and math.isfinite(tf)):
            raise self.fail(node, "tf", f"derivative filter time constant 'tf' must be >= 0 and "
                                        f"finite, got {tf:g}")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        # `ep` is e[k-1]; `started` is false until the first frame has run (then e[-1] = e[0]).
        return [f"{c.state('i')} = {c.par('ic')}", f"{c.state('d')} = 0.0",
                f"{c.state('ep')} = 0.0", f"{c.state('started')} = False"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        e, ep, dk, v = c.state("e"), c.state("ep"), c.state("dk"), c.state("v")
        tf = c.par("tf")
        return [
            f"{e} = {c.inp('e')}",
            f"if not {c.state('started')}:",
            f"    {ep} = {e}",
            # tf + h > 0 (tf >= 0 is checked, h > 0): the division never raises.
            f"{dk} = ({tf} * {c.state('d')} + {c.par('kd')} * ({e} - {ep})) / ({tf} + {c.h})",
            f"{v} = {c.par('kp')} * {e} + {c.state('i')} + {dk}",
            f"{c.out} = {_saturate(node, c, v)}",
        ]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        e = c.state("e")
        return [*_integrate_lines(node, c, e, c.state("v")),
                f"{c.state('d')} = {c.state('dk')}", f"{c.state('ep')} = {e}",
                f"{c.state('started')} = True"]


class RateLim(Block):
    name = "RATELIM"
    family = "discrete"
    summary = "rate limiter: y[k] = clamp(u[k], y[k-1] - fall*h, y[k-1] + rise*h), y[-1] = ic"
    sampled = True
    details = """
A sampled limiter: in each frame (or run of its task) the output follows the input but moves at
most `rise*h` up and `fall*h` down from its previous value (`h` the step the block runs at), and
is held over the frame. It starts from `ic`: `y[0]` is already at most one step away from `ic`.
`rise` and `fall` are magnitudes per second (both `>= 0`; `inf` is no limit in that direction).
The output depends on `u` in the same frame (feedthrough).
"""
    args = (
        port("u", "input"),
        param("rise", REQUIRED, "largest rate of increase (per second, >= 0)"),
        param("fall", REQUIRED, "largest rate of decrease (per second, >= 0)"),
        param("ic", 0.0, "output before the first frame"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        out = q.agree('u', 'ic')
        step = fixed(TIME, 'a rate times time')
        q.agree(('u', out), ('rise times time', times(q.arg('rise'), step)),
                ('fall times time', times(q.arg('fall'), step)))
        return out

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("z", "disc", "rate limiter state")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        for name in ("rise", "fall"):
            if not values[name] >= 0.0:  # also rejects nan
                raise self.fail(node, name, f"'{name}' is a rate magnitude and must be >= 0, "
                                            f"got {values[name]:g}")
        self.require_finite(node, values, "ic")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('z')} = {c.par('ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        z = c.state("z")
        return [f"{c.out} = clamp_({c.inp('u')}, {z} - {c.par('fall')} * {c.h}, "
                f"{z} + {c.par('rise')} * {c.h})"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('z')} = {c.out}"]


class Mavg(Block):
    name = "MAVG"
    family = "discrete"
    summary = "moving average of the last n samples: y[k] = (u[k] + ... + u[k-n+1])/n"
    sampled = True
    details = """
The window holds the current sample and the `n - 1` before it; before `t = 0` the input is taken
as `ic` (so `y[0] = ((n - 1)*ic + u[0])/n`). The output depends on `u` in the same frame
(feedthrough). The cost per frame is constant and small: a ring buffer of `n` numbers (`n` fixed
at compile time), one read, one write and four additions.

**No drift.** A running sum (add the new sample, subtract the one leaving the window) collects
rounding errors without bound over a long run, and a large transient leaves a permanent offset
after it has left the window. Instead the samples are summed in passes of `n` frames (the turns
of the ring buffer): `c` is the sum of the current pass so far, restarted from 0 at each pass;
the buffer holds at position `j` the prefix sum (positions `0..j`) of the previous pass, and
`total` that pass's full sum. At position `j` the window sum is
`(c + u[k]) + (total - prefix[j])`. Every term is built from the last `2n` samples only, so the
error stays that of summing about `2n` numbers (a few `2n*eps` times the largest of them) however
long the run, and a sample's rounding is forgotten at most `2n` frames after it arrived. A
constant input gives that constant to within `n` rounding errors.
"""
    args = (
        port("u", "input"),
        static("n", REQUIRED, "number of samples averaged", minimum=1, maximum=1_000_000),
        param("ic", 0.0, "input before t = 0 (fills the window)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree('u', 'ic')

    def states(self, node: Node) -> list[StateSpec]:
        # The buffer and its position are checked through `c`, which they are built from.
        return [StateSpec("c", "disc", "moving average sum"),
                StateSpec("tot", "disc", "moving average sum"),
                StateSpec("buf", "disc", "moving average prefix sums", size=node.statics["n"]),
                StateSpec("pos", "disc", "moving average position", "i8")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        self.require_finite(node, values, "ic")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        n = node.statics["n"]
        buf, j, ic = c.state("buf"), c.local("j"), c.par("ic")
        # The "previous pass" before t = 0 is n samples equal to ic.
        return [f"for {j} in range({n}):",
                f"    {buf}[{j}] = ({j} + 1) * {ic}", f"{c.state('tot')} = {float(n)!r} * {ic}",
                f"{c.state('c')} = 0.0", f"{c.state('pos')} = 0"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        n = node.statics["n"]
        buf, pos = c.state("buf"), c.state("pos")
        # float(): a Python float in plain-Python mode, not a numpy scalar (same number)
        return [f"{c.out} = (({c.state('c')} + {c.inp('u')}) + ({c.state('tot')} - "
                f"float({buf}[{pos}]))) / {float(n)!r}"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        n = node.statics["n"]
        buf, pos, s, tot = c.state("buf"), c.state("pos"), c.state("c"), c.state("tot")
        return [
            f"{s} = {s} + {c.inp('u')}",
            f"{buf}[{pos}] = {s}",  # the prefix sum of this pass, read again n frames later
            f"{pos} = {pos} + 1",
            f"if {pos} == {n}:",
            f"    {pos} = 0",
            f"    {tot} = {s}",
            f"    {s} = 0.0",
        ]


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Hold, Delay, Dpi, Dpid, RateLim, Mavg]
