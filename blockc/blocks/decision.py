"""Decision processor: selection on a condition."""

from __future__ import annotations

from ..errors import BlockcError
from ..ir import BOOL, REAL, Node
from .base import Block, EmitContext, port

__all__ = ["If"]


class If(Block):
    name = "IF"
    family = "decision"
    summary = "select: y = a if cond else b"
    args = (
        port("cond", "condition (boolean)", type=BOOL),
        port("a", "value when cond is true", type="any"),
        port("b", "value when cond is false", type="any"),
    )

    def out_type(self, node: Node, in_types: dict[str, str]) -> str:
        a, b = in_types["a"], in_types["b"]
        if a == b:
            return a
        if BOOL in (a, b) and REAL in (a, b):
            return REAL
        raise BlockcError(f"IF: branches have types {a} and {b}", node.span)

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {c.inp('a')} if {c.inp('cond')} else {c.inp('b')}"]


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [If]
