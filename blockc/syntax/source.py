"""Reading a user's text file (a diagram, a table, a scenario, a channel map): every way it can
fail is one located message, and the text is kept so that later errors can show their line."""

from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import BlockcError, SourceText, Span, clip
from ..limits import MAX_TEXT_BYTES

__all__ = ["check_path", "read_text"]


def check_path(path: str | Path, what: str, span: Span | None = None) -> Path:
    """A file name from a user's text as a Path; a NUL character, which no file name may hold,
    is a located error (Python's own is a ValueError from deep inside a call)."""
    if "\0" in str(path):
        shown = clip(str(path).replace("\0", "\\0"))
        raise BlockcError(f"the {what} name '{shown}' holds a NUL character: no file has such "
                          "a name", span)
    return Path(path)


def read_text(path: str | Path, what: str, span: Span | None = None) -> str:
    """The file's text (UTF-8, a byte-order mark allowed). A missing, unreadable or undecodable
    file is a BlockcError: at `span` (where the file is named, if it is) or, for a byte that is
    not UTF-8, at that byte in the file. `what` names the file in messages ("table file")."""
    p = check_path(path, what, span)
    try:
        with p.open("rb") as f:
            st = os.fstat(f.fileno())
            if not stat.S_ISREG(st.st_mode):  # /dev/zero would never end
                raise BlockcError(f"{what} {clip(str(p))} is not a regular file (a device, a "
                                  "pipe or a socket)", span)
            if st.st_size > MAX_TEXT_BYTES:
                raise BlockcError(f"{what} {clip(str(p))} has {st.st_size} bytes; a {what} has "
                                  f"at most {MAX_TEXT_BYTES // 2**20} MiB", span)
            data = f.read(MAX_TEXT_BYTES + 1)
    except FileNotFoundError:
        raise BlockcError(f"{what} not found: {clip(str(p))}", span) from None
    except IsADirectoryError:
        raise BlockcError(f"'{clip(str(p))}' is a directory, not a {what}", span) from None
    except OSError as exc:
        raise BlockcError(f"cannot read {what} {clip(str(p))}: {exc.strerror}", span) from None
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        if span is None:  # located at the file itself: no need to name it again
            raise BlockcError(f"this {what} is UTF-16 text: save it as UTF-8", Span(str(p), 1, 1))
        raise BlockcError(f"{what} {clip(str(p))} is UTF-16 text: save it as UTF-8", span)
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
