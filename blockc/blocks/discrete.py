"""Discrete processor: blocks updated once per frame whose output is held for the frame."""

from __future__ import annotations

from ..ir import Node
from .base import Block, EmitContext, StateSpec, param, port, static

__all__ = ["Delay"]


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

    def states(self, node: Node) -> list[StateSpec]:
        if node.statics["n"] == 1:
            return [StateSpec("z", "disc", "delay state")]
        # A ring buffer: one array and its read/write position.
        return []

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        n = node.statics["n"]
        if n == 1:
            return [f"{c.state('z')} = {c.par('ic')}"]
        return [f"{c.state('buf')} = np.full({n}, {c.par('ic')})", f"{c.state('pos')} = 0"]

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


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Delay]
