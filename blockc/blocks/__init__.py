"""The block registry, built from explicit lists: one module per processor family of the AD10
(arithmetic, integration, function generation, decision, discrete, sources, I/O), each ending in
a `BLOCKS` list. Adding a block is adding its class to its family's list."""

from __future__ import annotations

from . import arithmetic, decision, discrete, funcgen, integration, io, sources
from .arithmetic import Expr
from .base import ArgSpec, Block, EmitContext, StateSpec

__all__ = ["REGISTRY", "FAMILIES", "EXPR", "lookup", "Block", "ArgSpec", "EmitContext",
           "StateSpec"]

# Family name -> its blocks, in the order of the AD10's processors.
FAMILIES: dict[str, list[type[Block]]] = {
    "arithmetic": arithmetic.BLOCKS,
    "integration": integration.BLOCKS,
    "function generation": funcgen.BLOCKS,
    "decision": decision.BLOCKS,
    "discrete": discrete.BLOCKS,
    "sources": sources.BLOCKS,
    "I/O": io.BLOCKS,
}

REGISTRY: dict[str, Block] = {cls.name: cls() for blocks in FAMILIES.values() for cls in blocks}
EXPR = Expr()


def lookup(name: str) -> Block | None:
    return REGISTRY.get(name)
