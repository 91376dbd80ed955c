"""Whether a stream is a terminal, where a status line is redrawn in place (`\\r`, then the
line cleared after it), rather than a pipe or a log, which gets a line at a time."""

from __future__ import annotations

from typing import TextIO

__all__ = ["REDRAW", "is_terminal"]

REDRAW = "\r{}\x1b[K"  # the line again from its start, what the last one left after it cleared


def is_terminal(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):  # (no isatty, or a closed stream)
        return False
