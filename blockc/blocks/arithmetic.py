"""Arithmetic processor: expressions (one EXPR node per equation), LIMIT, CONST, DEADBAND and
QUANT."""

from __future__ import annotations

import math

from ..ir import Literal, Node
from ..ir.dims import D, DimQuery
from .base import Block, EmitContext, param, port

__all__ = ["Expr", "Limit", "Const", "Deadband", "Quant"]


def _literal(node: Node, name: str) -> float | None:
    """The value of a parameter argument written as a number, else None (known at run time)."""
    e = node.params.get(name)
    return float(e.value) if isinstance(e, Literal) else None


def _known(node: Node, names: tuple[str, ...]) -> dict[str, float] | None:
    """The values of `names` if all are literal numbers: checked at compile time already."""
    values: dict[str, float] = {}
    for n in names:
        v = _literal(node, n)
        if v is None:
            return None
        values[n] = v
    return values


class Expr(Block):
    """The node behind `y = <expression>`; its type is the expression's type."""

    name = "EXPR"
    family = "arithmetic"
    summary = "an arithmetic expression: y = value"
    args = (port("value", "the expression", type="any"),)

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.arg('value')

    def out_type(self, node: Node, in_types: dict[str, str]) -> str:
        return in_types["value"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.inp('value')}"]


class Limit(Block):
    name = "LIMIT"
    family = "arithmetic"
    summary = "saturation: y = min(max(u, lo), hi)"
    args = (
        port("u", "input"),
        port("lo", "lower bound"),
        port("hi", "upper bound"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree('u', 'lo', 'hi')

    def check(self, node: Node) -> None:
        lo, hi = node.inputs["lo"], node.inputs["hi"]
        if isinstance(lo, Literal) and isinstance(hi, Literal) and \
                float(lo.value) > float(hi.value):
            raise self.fail(node, "lo", f"lower bound {float(lo.value):g} is above upper bound "
                                        f"{float(hi.value):g}")

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = clamp_({c.inp('u')}, {c.inp('lo')}, {c.inp('hi')})"]


class Const(Block):
    name = "CONST"
    family = "arithmetic"
    summary = "a constant: y = value (a parameter, tunable without recompiling)"
    args = (param("value", doc="the value"),)

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.arg('value')

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.par('value')}"]


class Deadband(Block):
    name = "DEADBAND"
    family = "arithmetic"
    summary = "dead zone: y = 0 for lo <= u <= hi, u - hi above, u - lo below"
    details = """
Zero inside the band `[lo, hi]` (both ends included) and shifted outside it, so the output is
continuous: `y = u - hi` for `u > hi`, `y = u - lo` for `u < lo`, `y = 0` otherwise. The band
need not contain 0 (`lo = 1, hi = 2` gives `y = u - 1` below 1). `lo = hi` is allowed (then
`y = u - lo`). A `nan` input passes through. `lo` and `hi` are parameters: `lo <= hi` is checked
at compile time for numbers and whenever the parameters change; an infinite bound leaves that
side without a band edge (`hi = inf` gives 0 for every `u >= lo`).
"""
    args = (
        port("u", "input"),
        param("lo", doc="lower end of the band (lo <= hi)"),
        param("hi", doc="upper end of the band"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree('u', 'lo', 'hi')

    def check(self, node: Node) -> None:
        values = _known(node, ("lo", "hi"))
        if values is not None:
            self.check_values(node, values)

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        lo, hi = values["lo"], values["hi"]
        if math.isnan(lo) or math.isnan(hi):
            raise self.fail(node, "lo" if math.isnan(lo) else "hi", "band ends must be numbers, "
                                                                     "got nan")
        if lo > hi:
            raise self.fail(node, "lo", f"lower end {lo:g} of the band is above its upper end "
                                        f"{hi:g}")

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = deadband_({c.inp('u')}, {c.par('lo')}, {c.par('hi')})"]


class Quant(Block):
    name = "QUANT"
    family = "arithmetic"
    summary = "quantizer: y = the multiple of step nearest to u (ties to the even multiple)"
    details = """
`y = step * n` with `n` the whole number nearest to `u/step`; a tie (`u/step` exactly halfway,
as computed in floating point) goes to the even `n` (IEEE round half to even: unbiased, no drift
on a signal that crosses half steps symmetrically). So `QUANT(0.25, 0.1)` is 0.2 and
`QUANT(0.35, 0.1)` is `3*0.1` (0.35/0.1 is just below 3.5 in binary). The result is within `step/2`
of `u` (up to the rounding of the product) and idempotent: `QUANT(QUANT(u, s), s) == QUANT(u, s)`
exactly. Where `|u/step| >= 2^50` the floats around `u` are already more than `step/8` apart
and `u` passes unchanged; `nan` and `inf` pass through. `step` is a parameter: it must be positive
and finite (checked at compile time for a number, and whenever the parameters change).
"""
    args = (
        port("u", "input"),
        param("step", doc="quantization step (positive)"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return q.agree('u', 'step')

    def check(self, node: Node) -> None:
        values = _known(node, ("step",))
        if values is not None:
            self.check_values(node, values)

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        step = values["step"]
        if not (step > 0 and math.isfinite(step)):
            raise self.fail(node, "step", f"step must be positive and finite, got {step:g}")

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = quant_({c.inp('u')}, {c.par('step')})"]


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Limit, Const, Deadband, Quant]
