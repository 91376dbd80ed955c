"""Integration processor: INT (continuous state, integrated by the diagram's method), DINT, and the
continuous linear filters LAG, LEADLAG, TF2 and DERIV (states integrated like INT's)."""

from __future__ import annotations

import math

from ..ir import BOOL, Literal, Node
from ..ir.dims import D, DimQuery, fixed, over, times
from ..units import ANGULAR_SPEED, TIME
from .base import REQUIRED, Block, EmitContext, StateSpec, param, port

__all__ = ["Int", "Dint", "Lag", "LeadLag", "Tf2", "Deriv"]


def _given(node: Node, name: str) -> bool:
    """True unless the argument is its default infinite limit (then no clamp is emitted)."""
    e = node.params[name]
    return not (isinstance(e, Literal) and math.isinf(float(e.value)))


def _is_literal(node: Node, name: str, value: float | bool, *, port_arg: bool = False) -> bool:
    """True if the argument is the literal `value` (its default when not given): the code for the
    feature it enables is then left out, so a plain INT generates exactly the code it always did."""
    e = node.inputs[name] if port_arg else node.params[name]
    return isinstance(e, Literal) and e.value == value


def _check_limits(block: Block, node: Node, values: dict[str, float]) -> None:
    lo, hi, ic = values["lower"], values["upper"], values["ic"]
    if lo > hi:
        raise block.fail(node, "lower", f"lower limit {lo:g} is above upper limit {hi:g}")
    if not lo <= ic <= hi:
        raise block.fail(node, "ic", f"initial condition {ic:g} is outside the limits "
                                     f"[{lo:g}, {hi:g}]")


def _clamp_lines(node: Node, c: EmitContext, var: str) -> list[str]:
    lo, hi = _given(node, "lower"), _given(node, "upper")
    if lo and hi:
        return [f"{var} = clamp_({var}, {c.par('lower')}, {c.par('upper')})"]
    if lo:
        return [f"{var} = clamp_({var}, {c.par('lower')}, math.inf)"]
    if hi:
        return [f"{var} = clamp_({var}, -math.inf, {c.par('upper')})"]
    return []


def _wrap_lines(var: str, period: str) -> list[str]:
    """Bring a finite `var` into [0, period) when period > 0 (period 0: no wrap).

    fmod is exact in IEEE arithmetic (the remainder is representable), so the wrapped state loses
    nothing beyond the rounding of the integration itself, and it gives the same number compiled
    and in plain Python. numba has np.fmod but not math.fmod; float() keeps a Python float in
    plain-Python mode. The isfinite guard leaves an inf or nan state alone for the fault check to
    report (and keeps numpy quiet). A remainder of a tiny negative number plus the period can
    round up to the period itself: that is 0.
    """
    return [
        f"if {period} > 0.0 and math.isfinite({var}) and ({var} < 0.0 or {var} >= {period}):",
        f"    {var} = float(np.fmod({var}, {period}))",
        f"    if {var} < 0.0:",
        f"        {var} = {var} + {period}",
        f"        if {var} >= {period}:",
        f"            {var} = 0.0",
    ]


def _outputs_phase(c: EmitContext) -> bool:
    """True when emitting the outputs phase at t_k, False at a Runge-Kutta stage.

    A reset acts on the state at frame boundaries only: at a stage the output is the stage's
    state, whatever the reset input is then (re-applying the reset there would throw the stage
    away).
    """
    return not c.stage


class Int(Block):
    name = "INT"
    family = "integration"
    summary = ("continuous integrator: y = x, dx/dt = u, x(0) = ic, x held within [lower, upper] "
               "or wrapped into [0, wrap), reset to reset_value while reset is true")
    details = """
The state `x` is integrated by the diagram's method; the output is the state, so `u` is not
feedthrough and feedback through `u` never forms an algebraic loop. After each integration stage
and after the step, a state with limits is clamped to `[lower, upper]`.

**Reset.** `reset` is sampled at the frame times `t_k`. If it is true in frame `k`, the state is
set to `reset_value` at `t_k` before anything reads it: the output at `t_k` is already
`reset_value` (the reset is feedthrough: `x = INT(1, reset = x > 1)` is an algebraic loop; to
restart an integrator from its own value, use `wrap`, or test the value of the frame before,
`reset = DELAY(x) > 1`), and the integration over `[t_k, t_k + h]` starts from `reset_value`.
While `reset` stays true the output is `reset_value` at every `t_k`; in the frame after it
becomes false the output is `reset_value + integral of u over the last reset frame`. The
integration stages inside a frame never look at `reset` (a reset happens at a frame boundary,
like a `STEP`). `reset_value` must lie within the limits (and in `[0, wrap)`).

**Wrap.** With `wrap > 0` the state is kept in `[0, wrap)` after every stage and step by an exact
floating-point remainder (`x - wrap*floor(x/wrap)`, computed with `fmod` so no rounding is
added): an angle integrated modulo a cycle, `phi = INT(omega, wrap = 720 deg)`. `wrap = 0` (the
default) does not wrap. `wrap` cannot be combined with `lower`/`upper`, and `ic` must lie in
`[0, wrap)`. Downstream blocks see the wrapped value at every stage, so the jump from `wrap` back
to 0 happens inside the step in which the angle crosses it.
"""
    args = (
        port("u", "derivative input", feedthrough=False),
        param("ic", 0.0, "initial condition"),
        param("lower", -math.inf, "lower limit of the state"),
        param("upper", math.inf, "upper limit of the state"),
        port("reset", "while true at a frame time, the state (and output) is reset_value",
             type=BOOL, default=False),
        param("reset_value", 0.0, "value the state is reset to"),
        param("wrap", 0.0, "period: the state is kept in [0, wrap) (0: no wrap)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        out = times(q.arg('u'), fixed(TIME, 'the integral of u'))
        return q.agree(('the integral of u', out), 'ic', 'lower', 'upper', 'reset_value', 'wrap')

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("x", "cont", "integrator state")]

    def _resets(self, node: Node) -> bool:
        return not _is_literal(node, "reset", False, port_arg=True)

    def _wraps(self, node: Node) -> bool:
        return not _is_literal(node, "wrap", 0.0)

    def check(self, node: Node) -> None:
        if self._wraps(node) and (_given(node, "lower") or _given(node, "upper")):
            raise self.fail(node, "wrap", "wrap cannot be combined with lower/upper limits "
                                          "(a wrapped state always lies in [0, wrap))")

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        _check_limits(self, node, values)
        w = values["wrap"]
        if not (w >= 0.0 and math.isfinite(w)):
            raise self.fail(node, "wrap", f"wrap must be a finite period >= 0 (0: no wrap), "
                                          f"got {w:g}")
        rv = values["reset_value"]
        if w > 0.0 and not 0.0 <= values["ic"] < w:
            raise self.fail(node, "ic", f"initial condition {values['ic']:g} is outside "
                                        f"[0, wrap) = [0, {w:g})")
        if self._resets(node):
            if w > 0.0 and not 0.0 <= rv < w:
                raise self.fail(node, "reset_value", f"reset value {rv:g} is outside "
                                                     f"[0, wrap) = [0, {w:g})")
            lo, hi = values["lower"], values["upper"]
            if not lo <= rv <= hi:
                raise self.fail(node, "reset_value", f"reset value {rv:g} is outside the "
                                                     f"limits [{lo:g}, {hi:g}]")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('x')} = {c.par('ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        x = c.state("x")
        lines = []
        if self._resets(node) and _outputs_phase(c):
            lines += [f"if {c.inp('reset')}:", f"    {x} = {c.par('reset_value')}"]
        return [*lines, f"{c.out} = {x}"]

    def derivatives(self, node: Node, c: EmitContext) -> dict[str, str]:
        return {"x": c.inp("u")}

    def clamp(self, node: Node, c: EmitContext, key: str) -> list[str]:
        if self._wraps(node):
            return _wrap_lines(c.state(key), c.par("wrap"))
        return _clamp_lines(node, c, c.state(key))


class Dint(Block):
    name = "DINT"
    family = "integration"
    summary = "discrete integrator (forward Euler): y[k] = z[k], z[k+1] = z[k] + h*u[k]"
    sampled = True
    args = (
        port("u", "input", feedthrough=False),
        param("ic", 0.0, "initial state"),
        param("lower", -math.inf, "lower limit of the state (anti-windup)"),
        param("upper", math.inf, "upper limit of the state (anti-windup)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        out = times(q.arg('u'), fixed(TIME, 'the sum of u times the frame'))
        return q.agree(('the sum of u times the frame', out), 'ic', 'lower', 'upper')

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("z", "disc", "discrete integrator state")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        _check_limits(self, node, values)

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('z')} = {c.par('ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.state('z')}"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        z = c.state("z")
        return [f"{z} = {z} + {c.h} * {c.inp('u')}", *_clamp_lines(node, c, z)]


class Lag(Block):
    name = "LAG"
    family = "integration"
    summary = "first-order lag gain/(tau*s + 1): tau*dy/dt + y = gain*u, y(0) = ic"
    details = """
One continuous state `x`, integrated by the diagram's method: `dx/dt = (gain*u - x)/tau`, and the
output is the state (`y = x`), so `u` is not feedthrough: `y = LAG(r - y, ...)` is no algebraic
loop. The step response from rest is `gain*(1 - exp(-t/tau))`. `tau` must be positive; an
explicit method is stable only for `tau` above a fraction of the frame (`h/2` for euler,
about `h/2.8` for rk4), so keep `tau` a few frames long.
"""
    args = (
        port("u", "input", feedthrough=False),
        param("tau", REQUIRED, "time constant (> 0)", dim=TIME),
        param("gain", 1.0, "static gain"),
        param("ic", 0.0, "initial output (the state)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree(('gain times u', times(q.arg('gain'), q.arg('u'))), 'ic')

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("x", "cont", "lag state")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        self.require_positive(node, values, "tau", "time constant")
        self.require_finite(node, values, "gain", "ic")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('x')} = {c.par('ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.state('x')}"]

    def derivatives(self, node: Node, c: EmitContext) -> dict[str, str]:
        # tau > 0 is checked before every run: a plain division never raises here.
        return {"x": f"({c.par('gain')} * {c.inp('u')} - {c.state('x')}) / {c.par('tau')}"}


class LeadLag(Block):
    name = "LEADLAG"
    family = "integration"
    summary = "lead-lag gain*(t_lead*s + 1)/(t_lag*s + 1), continuous, y depends directly on u"
    details = """
One continuous state `x`, the input lagged by `t_lag`: `dx/dt = (u - x)/t_lag`, `x(0) = u0`. The
output is `y = gain*(x + (t_lead/t_lag)*(u - x))`, which has the transfer function
`gain*(t_lead*s + 1)/(t_lag*s + 1)`. The output depends on `u` in the same frame (feedthrough):
feedback straight around a LEADLAG is an algebraic loop; put a state (`LAG`, `INT`, `DELAY`) in
the loop. Starting at rest with a constant input `u0` gives the constant output `gain*u0`; the
step response from rest is `gain*(1 + (t_lead/t_lag - 1)*exp(-t/t_lag))`. `t_lag` must be
positive; `t_lead` may be any finite time (0 gives a lag, a negative one a right-half-plane zero).
"""
    args = (
        port("u", "input"),
        param("t_lead", REQUIRED, "lead time constant", dim=TIME),
        param("t_lag", REQUIRED, "lag time constant (> 0)", dim=TIME),
        param("gain", 1.0, "static gain"),
        param("u0", 0.0, "input before t = 0 (the state starts at rest there)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        q.agree('u', 'u0')
        return times(q.arg('gain'), q.arg('u'))

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("x", "cont", "lead-lag state")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        self.require_positive(node, values, "t_lag", "lag time constant")
        self.require_finite(node, values, "t_lead", "gain", "u0")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('x')} = {c.par('u0')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        x = c.state("x")
        return [f"{c.out} = {c.par('gain')} * ({x} + {c.par('t_lead')} / {c.par('t_lag')} * "
                f"({c.inp('u')} - {x}))"]

    def derivatives(self, node: Node, c: EmitContext) -> dict[str, str]:
        return {"x": f"({c.inp('u')} - {c.state('x')}) / {c.par('t_lag')}"}


class Tf2(Block):
    name = "TF2"
    family = "integration"
    summary = "second-order low pass gain*wn^2/(s^2 + 2*zeta*wn*s + wn^2), continuous"
    details = """
Two continuous states, the output `y = x` and its rate `v = dy/dt`, integrated by the diagram's
method: `dx/dt = v`, `dv/dt = wn^2*(gain*u - x) - 2*zeta*wn*v`, starting from `x = ic`, `v = 0`
(at rest if `gain*u(0) = ic`). The output is a state, so `u` is not feedthrough. `wn` is an
angular frequency (rad/s: `wn = 2*pi*50 rad/s`, a number is taken in rad/s; `50 Hz` is refused
because it is a frequency, not an angular speed); it must be positive, and `zeta >= 0` (0 is an
undamped oscillator). For `zeta < 1` the step response from rest is
`gain*(1 - exp(-zeta*wn*t)*(cos(wd*t) + zeta*wn/wd*sin(wd*t)))`, `wd = wn*sqrt(1 - zeta^2)`.
Keep `wn*h` (and `2*zeta*wn*h`) well below 1: an explicit method goes unstable once a pole
times `h` leaves its stability region (at about 2.8 for rk4, 2 for euler).
"""
    args = (
        port("u", "input", feedthrough=False),
        param("wn", REQUIRED, "natural angular frequency (rad/s, > 0)", dim=ANGULAR_SPEED),
        param("zeta", REQUIRED, "damping ratio (>= 0)"),
        param("gain", 1.0, "static gain"),
        param("ic", 0.0, "initial output (its rate starts at 0)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree(('gain times u', times(q.arg('gain'), q.arg('u'))), 'ic')

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("x", "cont", "second-order filter output state"),
                StateSpec("v", "cont", "second-order filter rate state")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        self.require_positive(node, values, "wn", "natural frequency")
        z = values["zeta"]
        if not (z >= 0.0 and math.isfinite(z)):
            raise self.fail(node, "zeta", f"damping ratio 'zeta' must be >= 0 and finite, "
                                          f"got {z:g}")
        self.require_finite(node, values, "gain", "ic")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('x')} = {c.par('ic')}", f"{c.state('v')} = 0.0"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.state('x')}"]

    def derivatives(self, node: Node, c: EmitContext) -> dict[str, str]:
        x, v, wn = c.state("x"), c.state("v"), c.par("wn")
        return {"x": v,
                "v": f"{wn} * {wn} * ({c.par('gain')} * {c.inp('u')} - {x}) - "
                     f"2.0 * {c.par('zeta')} * {wn} * {v}"}


class Deriv(Block):
    name = "DERIV"
    family = "integration"
    summary = "filtered derivative s/(tau*s + 1), continuous, y depends directly on u"
    details = """
One continuous state `x`, the input lagged by `tau`: `dx/dt = (u - x)/tau`, `x(0) = u0`, and the
output `y = (u - x)/tau`, which has the transfer function `s/(tau*s + 1)`: the derivative of `u`
seen through a first-order filter (`y` tends to `du/dt` for a ramp, after a few `tau`). The
output depends on `u` in the same frame (feedthrough). `u0` is the input before `t = 0`: the
output at `t = 0` is `(u(0) - u0)/tau`, so give `u0 = u(0)` to start without a kick. `tau` must
be positive (and a few frames long: the filter pole is at `-1/tau`).
"""
    args = (
        port("u", "input"),
        param("tau", REQUIRED, "filter time constant (> 0)", dim=TIME),
        param("u0", 0.0, "input before t = 0 (the state starts at rest there)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        q.agree('u', 'u0')
        return over(q.arg('u'), fixed(TIME, 'the derivative of u'))

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("x", "cont", "derivative filter state")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        self.require_positive(node, values, "tau", "time constant")
        self.require_finite(node, values, "u0")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('x')} = {c.par('u0')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = ({c.inp('u')} - {c.state('x')}) / {c.par('tau')}"]

    def derivatives(self, node: Node, c: EmitContext) -> dict[str, str]:
        return {"x": f"({c.inp('u')} - {c.state('x')}) / {c.par('tau')}"}


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Int, Dint, Lag, LeadLag, Tf2, Deriv]
