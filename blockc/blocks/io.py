"""I/O processor: A/D and D/A converters and digital lines on the I/O bus images."""

from __future__ import annotations

__all__ = ["BLOCKS"]

# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS: list = []
