"""Integration processor: INT (continuous state, integrated by the diagram's method) and DINT."""

from __future__ import annotations

import math

from ..ir import Const, Node
from .base import Block, EmitContext, StateSpec, param, port

__all__ = ["Int", "Dint"]


def _given(node: Node, name: str) -> bool:
    """True unless the argument is its default infinite limit (then no clamp is emitted)."""
    e = node.params[name]
    return not (isinstance(e, Const) and math.isinf(float(e.value)))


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


class Int(Block):
    name = "INT"
    family = "integration"
    summary = "continuous integrator: y = x, dx/dt = u, x(0) = ic, x held within [lower, upper]"
    args = (
        port("u", "derivative input", feedthrough=False),
        param("ic", 0.0, "initial condition"),
        param("lower", -math.inf, "lower limit of the state"),
        param("upper", math.inf, "upper limit of the state"),
    )

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("x", "cont", "integrator state")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        _check_limits(self, node, values)

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('x')} = {c.par('ic')}"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.state('x')}"]

    def derivatives(self, node: Node, c: EmitContext) -> dict[str, str]:
        return {"x": c.inp("u")}

    def clamp(self, node: Node, c: EmitContext, key: str) -> list[str]:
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


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Int, Dint]
