"""Event detectors: the hidden nodes behind `on rise(...)`, `on fall(...)`, `on cross(...)`.

A detector's output is the event's sub-frame position: -1.0 in a frame without the event, else
`frac` in (0, 1], the event having happened at t_{k-1} + frac*h (1.0 for rise and fall, which are
only known at t_k). No event is reported on frame 0: an event is a change, and frame 0 has no
previous frame. The task's statements see `frac` by that name.
"""

from __future__ import annotations

from ..ir import BOOL, Node
from ..ir.dims import D, DimQuery, dimensionless
from .base import Block, EmitContext, StateSpec, choice, param, port

__all__ = ["EdgeEvent", "CrossEvent", "EVENT_BLOCKS"]


class EdgeEvent(Block):
    name = "EVENT"
    family = "events"
    summary = "event detector: a condition became true (rise) or false (fall)"
    sampled = True
    args = (
        port("cond", "the condition", type=BOOL),
        choice("edge", ("rise", "fall"), "rise", "which change"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return dimensionless()  # the fraction of the frame before the edge

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("prev", "disc", "previous condition", "b1")]

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('prev')} = False"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        cond, prev = c.inp("cond"), c.state("prev")
        change = f"({cond}) and not {prev}" if node.statics["edge"] == "rise" \
            else f"not ({cond}) and {prev}"
        return [f"{c.out} = 1.0 if {c.k} > 0 and {change} else -1.0"]

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('prev')} = {c.inp('cond')}"]


class CrossEvent(Block):
    name = "CROSS"
    family = "events"
    summary = "event detector: a signal crossed a level, optionally on a wrapped scale"
    sampled = True
    args = (
        port("x", "the signal (such as a crank angle)"),
        param("level", doc="the level to cross"),
        param("wrap", 0.0, "the period of a wrapped signal (720 deg for a crank angle), 0: none"),
        choice("dir", ("up", "down", "either"), "up", "which direction counts"),
    )

    def output_dim(self, node: Node, q: DimQuery) -> D:
        q.agree("x", "level", "wrap")
        return dimensionless()  # the fraction of the frame before the crossing

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("xp", "disc", "previous value")]

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        if values["wrap"] < 0:
            raise self.fail(node, "wrap", f"wrap must be 0 or positive, got {values['wrap']:g}")

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('xp')} = 0.0"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        # d: the change over the frame (on a wrapped scale, the short way round); r: how far the
        # level lies ahead of the previous value in the direction of the change.
        x, xp, w = c.inp("x"), c.state("xp"), c.par("wrap")
        d, r, rd = c.local("d"), c.local("r"), c.local("rd")
        lines = [
            f"{d} = {x} - {xp}",
            f"{r} = {c.par('level')} - {xp}",
            f"if {w} > 0.0:",
            f"    {d} = {d} - {w} * floor_(({d} + 0.5 * {w}) / {w})",
            f"    {r} = {r} - {w} * floor_({r} / {w})",
            f"    {rd} = {r} - {w}",
            "else:",
            f"    {rd} = {r}",
        ]
        direction = node.statics["dir"]
        up = f"({d} > 0.0 and {r} > 0.0 and {r} <= {d})"
        down = f"({d} < 0.0 and {rd} < 0.0 and {rd} >= {d})"
        if direction == "up":
            lines.append(f"{c.out} = {r} / {d} if {c.k} > 0 and {up} else -1.0")
        elif direction == "down":
            lines.append(f"{c.out} = {rd} / {d} if {c.k} > 0 and {down} else -1.0")
        else:
            lines += [f"{c.out} = -1.0",
                      f"if {c.k} > 0 and {up}:", f"    {c.out} = {r} / {d}",
                      f"elif {c.k} > 0 and {down}:", f"    {c.out} = {rd} / {d}"]
        return lines

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('xp')} = {c.inp('x')}"]


EVENT_BLOCKS = {"rise": EdgeEvent(), "fall": EdgeEvent(), "cross": CrossEvent()}
