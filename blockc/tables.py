"""Table data for the function-generation blocks: inline arrays or CSV files, checked."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from .errors import BlockcError, SourceText, Span

__all__ = ["load_csv_columns", "check_breakpoints"]


def load_csv_columns(path: Path, span: Span, ncols: int = 2) -> tuple[list[np.ndarray], list[Span]]:
    """Read the first `ncols` numeric columns of a CSV file (a header row and `#` comments allowed).

    Returns the columns and, for each data row, its span in the CSV file (for error messages).
    """
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise BlockcError(f"table file not found: {path}", span) from None
    except OSError as exc:
        raise BlockcError(f"cannot read table file {path}: {exc.strerror}", span) from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise BlockcError(f"table file {path} is not UTF-8 text", span) from None
    fname = str(path)
    SourceText.register(fname, text)
    cols: list[list[float]] = [[] for _ in range(ncols)]
    rows: list[Span] = []
    saw_data = False
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        cells = next(csv.reader(io.StringIO(line)))
        offsets = _cell_offsets(line)
        values = []
        for i, cell in enumerate(cells[:ncols]):
            try:
                values.append(float(cell))
            except ValueError:
                values = None
                bad_col = offsets[i] + 1 if i < len(offsets) else 1
                bad = cell
                break
        if values is None:
            if not saw_data and not rows:  # a header row
                saw_data = True
                continue
            raise BlockcError(f"'{bad.strip()}' is not a number",
                              Span(fname, lineno, bad_col, lineno, bad_col + max(1, len(bad))))
        saw_data = True
        if len(values) < ncols:
            raise BlockcError(f"expected {ncols} columns, found {len(values)}",
                              Span(fname, lineno, 1, lineno, len(line) + 1))
        for i, v in enumerate(values):
            if not math.isfinite(v):
                raise BlockcError(f"table value '{cells[i].strip()}' is not finite",
                                  Span(fname, lineno, offsets[i] + 1, lineno, offsets[i] + 2))
            cols[i].append(v)
        rows.append(Span(fname, lineno, 1, lineno, len(line) + 1))
    if not rows:
        raise BlockcError(f"table file {path} has no data rows", span)
    return [np.asarray(c, dtype=np.float64) for c in cols], rows


def _cell_offsets(line: str) -> list[int]:
    """Start column (0-based) of each comma-separated cell (quotes are not expected in tables)."""
    return [0] + [i + 1 for i, ch in enumerate(line) if ch == ","]


def check_breakpoints(x: np.ndarray, spans: list[Span], what: str, fallback: Span) -> None:
    """Breakpoints must be finite and strictly increasing, and there must be at least two."""
    if len(x) < 2:
        raise BlockcError(f"{what} needs at least 2 breakpoints, got {len(x)}", fallback)
    for i in range(1, len(x)):
        if not x[i] > x[i - 1]:
            where = spans[i] if i < len(spans) else fallback
            raise BlockcError(
                f"{what} breakpoints must be strictly increasing: {x[i]:g} follows {x[i - 1]:g}",
                where,
            )
