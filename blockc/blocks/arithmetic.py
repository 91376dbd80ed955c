"""Arithmetic processor: expressions (one EXPR node per equation), LIMIT and CONST."""

from __future__ import annotations

from ..ir import Node
from .base import Block, EmitContext, param, port

__all__ = ["Expr", "Limit", "Const"]


class Expr(Block):
    """The node behind `y = <expression>`; its type is the expression's type."""

    name = "EXPR"
    family = "arithmetic"
    summary = "an arithmetic expression: y = value"
    args = (port("value", "the expression", type="any"),)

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

    def check(self, node: Node) -> None:
        from ..ir import Const as C

        lo, hi = node.inputs["lo"], node.inputs["hi"]
        if isinstance(lo, C) and isinstance(hi, C) and float(lo.value) > float(hi.value):
            raise self.fail(node, "lo", f"lower bound {float(lo.value):g} is above upper bound "
                                        f"{float(hi.value):g}")

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = clamp_({c.inp('u')}, {c.inp('lo')}, {c.inp('hi')})"]


class Const(Block):
    name = "CONST"
    family = "arithmetic"
    summary = "a constant: y = value (a parameter, tunable without recompiling)"
    args = (param("value", doc="the value"),)

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.par('value')}"]


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Limit, Const]
