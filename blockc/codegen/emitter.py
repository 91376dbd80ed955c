"""A small line emitter with an indentation context manager."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["Emitter", "safe_comment"]


class Emitter:
    def __init__(self) -> None:
        self.lines: list[str] = []
        self.level = 0

    def __call__(self, *lines: str) -> None:
        for line in lines:
            self.lines.append("    " * self.level + line if line else "")

    @contextmanager
    def indent(self) -> Iterator[None]:
        self.level += 1
        try:
            yield
        finally:
            self.level -= 1

    def text(self) -> str:
        return "\n".join(self.lines) + "\n"


_SAFE = set("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
            " _.,:;=+-*/^<>!()[]@\"'<>")


def safe_comment(text: str) -> str:
    """Keep a comment on one line of plain ASCII: anything else becomes '?'."""
    return "".join(ch if ch in _SAFE else "?" for ch in text)
