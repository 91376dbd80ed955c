"""Reading a user's text file (a diagram, a table, a scenario, a channel map): every way it can
fail is one located message, and the text is kept so that later errors can show their line."""

from __future__ import annotations

from pathlib import Path

from ..errors import BlockcError, SourceText, Span

__all__ = ["read_text"]


def read_text(path: str | Path, what: str, span: Span | None = None) -> str:
    """The file's text (UTF-8, a byte-order mark allowed). A missing, unreadable or undecodable
    file is a BlockcError: at `span` (where the file is named, if it is) or, for a byte that is
    not UTF-8, at that byte in the file. `what` names the file in messages ("table file")."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise BlockcError(f"{what} not found: {p}", span) from None
    except IsADirectoryError:
        raise BlockcError(f"'{p}' is a directory, not a {what}", span) from None
    except OSError as exc:
        raise BlockcError(f"cannot read {what} {p}: {exc.strerror}", span) from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        before = data[: exc.start]
        line = before.count(b"\n") + 1
        line_start = before.rfind(b"\n") + 1
        col = len(data[line_start: exc.start].decode("utf-8", errors="replace")) + 1
        SourceText.register(str(p), data.decode("utf-8", errors="replace"))
        raise BlockcError(f"{what} is not valid UTF-8 text (byte 0x{data[exc.start]:02x})",
                          Span(str(p), line, col, line, col + 1)) from None
    SourceText.register(str(p), text)
    return text
