"""Source spans and every exception blockc raises for a user's mistake.

A `Span` is created once from the parser's positions; nothing after the parser depends on lark.
Every user error is a `BlockcError` (or a `CompileErrors` holding several) and renders as

    file:line:col: error: message
       12 |   e = r - xx
          |           ^^
    file:line:col: note: ...
"""

from __future__ import annotations

import difflib
import signal
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

__all__ = [
    "Span",
    "Note",
    "BlockcError",
    "CompileErrors",
    "Interrupted",
    "exit_status",
    "internal_error",
    "SimulationError",
    "SourceText",
    "did_you_mean",
    "clip",
]

EXCERPT_WIDTH = 100  # of a source line shown under a message: a longer line is shown around
# the caret


class SourceText:
    """Registry of source texts, so a span can show its line without rereading the file."""

    _texts: dict[str, list[str]] = {}

    @classmethod
    def register(cls, file: str, text: str) -> None:
        cls._texts[file] = text.splitlines()

    @classmethod
    def line(cls, file: str, line: int) -> str | None:
        lines = cls._texts.get(file)
        if lines is None:  # a program loaded from the cache: read the file when needed
            try:
                lines = Path(file).read_bytes().decode("utf-8", errors="replace").splitlines()
            except OSError:
                return None
            cls._texts[file] = lines
        if lines is None or not 1 <= line <= len(lines):
            return None
        return lines[line - 1]


@dataclass(frozen=True)
class Span:
    """A region of a source file; lines and columns count from 1, `end_col` is exclusive."""

    file: str
    line: int
    col: int
    end_line: int = 0
    end_col: int = 0

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"

    @property
    def short(self) -> str:
        """`name.blk:line:col`, for comments and compact listings."""
        return f"{Path(self.file).name}:{self.line}:{self.col}"

    def excerpt(self) -> str:
        """The source line and a caret under the span, or '' if the text is unknown. A line
        longer than EXCERPT_WIDTH is shown around the caret, cut ends marked with '...'."""
        text = SourceText.line(self.file, self.line)
        if text is None:
            return ""
        # one character shown for each: a control character (a NUL) would not show, or would
        # move the caret
        text = "".join(ch if ch.isprintable() else "?" for ch in text.expandtabs(1))
        width = 1
        if self.end_line == self.line and self.end_col > self.col:
            width = self.end_col - self.col
        width = max(1, min(width, len(text) - self.col + 1))
        start = self.col - 1
        if len(text) > EXCERPT_WIDTH:
            left = max(0, min(start - 20, len(text) - EXCERPT_WIDTH))
            shown = text[left:left + EXCERPT_WIDTH]
            head = "..." if left > 0 else ""
            tail = "..." if left + EXCERPT_WIDTH < len(text) else ""
            text, start = head + shown + tail, start - left + len(head)
            width = max(1, min(width, len(head) + len(shown) - start))
        gutter = f"{self.line:5d} | "
        pad = " " * (len(gutter) - 2) + "| "
        return f"{gutter}{text}\n{pad}{' ' * start}{'^' * width}"


@dataclass(frozen=True)
class Note:
    message: str
    span: Span | None = None


class BlockcError(Exception):
    """A user error: one message, an optional source span and optional notes."""

    def __init__(self, message: str, span: Span | None = None, notes: list[Note] | None = None):
        super().__init__(message)
        self.message = message
        self.span = span
        self.notes: list[Note] = list(notes or [])

    def render(self) -> str:
        parts = [_render_one("error", self.message, self.span)]
        parts += [_render_one("note", n.message, n.span) for n in self.notes]
        return "\n".join(parts)

    def __str__(self) -> str:
        where = f"{self.span}: " if self.span else ""
        return f"{where}{self.message}"


class CompileErrors(BlockcError):
    """Several independent errors found in one pass (reported together, like a compiler)."""

    def __init__(self, errors: list[BlockcError]):
        flat: list[BlockcError] = []
        seen: set[tuple[str, Span | None]] = set()
        for e in errors:
            for one in e.errors if isinstance(e, CompileErrors) else [e]:
                if (one.message, one.span) not in seen:  # one mistake, one message
                    seen.add((one.message, one.span))
                    flat.append(one)
        self.errors = flat
        first = flat[0]
        super().__init__(first.message, first.span, first.notes)

    def render(self) -> str:
        body = "\n".join(e.render() for e in self.errors)
        n = len(self.errors)
        return body + (f"\n{n} errors" if n > 1 else "")

    def __str__(self) -> str:
        return "\n".join(str(e) for e in self.errors)


def exit_status(signal_name: str) -> int:
    """The exit status of a command a signal stopped: 128 + its number (130 for SIGINT)."""
    return 128 + signal.Signals[signal_name].value


def internal_error(exc: Exception) -> str:
    """What a bug of blockc's is said as (the command line, a rig's report, the console)."""
    return f"internal error: {type(exc).__name__}: {exc}"


class Interrupted(Exception):
    """A signal (SIGINT, SIGTERM) stopped work before it had a result to go on with; the
    command exits 128 + the signal's number."""

    def __init__(self, signal_name: str) -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name


class SimulationError(BlockcError):
    """A run stopped on a fault (a non-finite state); `result` holds the log up to that frame."""

    def __init__(self, message: str, span: Span | None, result: object, notes=None):
        super().__init__(message, span, notes)
        self.result = result


def _render_one(kind: str, message: str, span: Span | None) -> str:
    if span is None:
        return f"{kind}: {message}" if kind == "note" else f"blockc: {kind}: {message}"
    head = f"{span}: {kind}: {message}"
    excerpt = span.excerpt()
    return f"{head}\n{excerpt}" if excerpt else head


def clip(text: str, limit: int = 60) -> str:
    """A user's text for a message: itself, or its ends and its length when it is long."""
    if len(text) <= limit:
        return text
    return f"{text[:limit // 2]}...{text[-limit // 4:]} ({len(text)} characters)"


def unknown_parameter(name: str, params: Iterable[str]) -> str:
    """`unknown parameter 'kq' (did you mean 'kp'?)`, with the parameters listed when they are
    few; the engine has about 600, which no one reads on one line."""
    names = list(params)
    text = f"unknown parameter '{clip(name)}'{did_you_mean(name, names)}"
    if not names:
        return text + "; this diagram has no parameters"
    if len(names) <= 12:
        return text + f"; parameters: {', '.join(names)}"
    return text + (f"; the diagram has {len(names)} parameters ('blockc dump FILE' lists "
                   "them)")


def did_you_mean(name: str, candidates: Iterable[str], n: int = 3) -> str:
    """` (did you mean 'kp', 'ki'?)` for the candidates close to `name`, else ''."""
    close = difflib.get_close_matches(name, list(candidates), n=n, cutoff=0.6)
    return f" (did you mean {', '.join(repr(c) for c in close)}?)" if close else ""
