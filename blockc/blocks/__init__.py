"""The block registry, built from explicit lists (one module per processor family)."""

from __future__ import annotations

from .arithmetic import Const, Expr, Limit
from .base import ArgSpec, Block, EmitContext, StateSpec
from .decision import If
from .discrete import Delay
from .funcgen import Tab1
from .integration import Dint, Int
from .sources import Ramp, Sine, Step, Time

__all__ = ["REGISTRY", "EXPR", "lookup", "Block", "ArgSpec", "EmitContext", "StateSpec"]

_BLOCK_CLASSES: list[type[Block]] = [
    Int, Dint,  # integration
    Delay,  # discrete
    Tab1,  # function generation
    Limit, Const,  # arithmetic
    If,  # decision
    Time, Step, Ramp, Sine,  # sources
]

REGISTRY: dict[str, Block] = {cls.name: cls() for cls in _BLOCK_CLASSES}
EXPR = Expr()


def lookup(name: str) -> Block | None:
    return REGISTRY.get(name)
