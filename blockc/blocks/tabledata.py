"""Table data for the function-generation blocks: inline lists, CSV or YAML files, checked.

Every number keeps where it came from (an element of a list in the diagram, a cell of a CSV file,
a scalar of a YAML file), so that a check that fails points at the number at fault.

File formats (the blocks' `details` in blockc/blocks/funcgen.py document them for users):

- 1-D CSV: two columns x, y, one breakpoint a row; an optional header row; extra columns ignored.
- 2-D CSV: the first row is a corner cell (any text, or empty) then the y breakpoints; each next
  row is an x breakpoint then the values z at (x, y_1), (x, y_2), ...
- YAML: a mapping with the keys x, y (1-D) or x, y, z (2-D; z a list of rows, one per x).
- In CSV files, blank lines and lines starting with `#` are skipped.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from yaml.constructor import SafeConstructor
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from ..errors import BlockcError, Note, Span
from ..syntax.source import check_path, read_text
from ..syntax.yamldoc import compose, node_span, yaml_error

__all__ = ["Axis", "Grid", "file_argument", "load_table_file", "check_table1", "check_table2",
           "YAML_SUFFIXES", "load_csv_columns", "check_breakpoints", "note_file_use"]

YAML_SUFFIXES = (".yaml", ".yml")


@dataclass
class Axis:
    """A list of numbers, the location of each, and the location of the whole list."""

    values: list[float]
    spans: list[Span]
    where: Span


@dataclass
class Grid:
    """The values z of a 2-D table, rows over x, with the location of each value and row."""

    rows: list[list[float]]
    spans: list[list[Span]]
    where: Span
    row_spans: list[Span] = field(default_factory=list)


# ---------------------------------------------------------------------------- checks


def _check_finite(values: list[float], spans: list[Span], where: Span, what: str) -> None:
    for v, sp in zip(values, spans, strict=False):
        if not math.isfinite(v):
            raise BlockcError(f"{what} {v:g} is not finite", sp)
    if len(spans) < len(values):  # no location for some values: check them all the same
        for v in values[len(spans):]:
            if not math.isfinite(v):
                raise BlockcError(f"{what} {v:g} is not finite", where)


def _check_axis(axis: Axis, name: str, block: str) -> np.ndarray:
    """Breakpoints: finite, at least two, strictly increasing."""
    _check_finite(axis.values, axis.spans, axis.where, f"{block}: {name} breakpoint")
    x = axis.values
    if len(x) < 2:
        raise BlockcError(f"{block}: {name} needs at least 2 breakpoints, got {len(x)}",
                          axis.where)
    for i in range(1, len(x)):
        if not x[i] > x[i - 1]:
            where = axis.spans[i] if i < len(axis.spans) else axis.where
            raise BlockcError(f"{block}: {name} breakpoints must be strictly increasing: "
                              f"{x[i]:g} follows {x[i - 1]:g}", where)
    return np.asarray(x, dtype=np.float64)


def check_table1(x: Axis, y: Axis, block: str = "TAB1") -> tuple[np.ndarray, np.ndarray]:
    """A 1-D table: breakpoints x, one finite value y per breakpoint."""
    xs = _check_axis(x, "x", block)
    if len(y.values) != len(xs):
        raise BlockcError(f"{block}: x has {len(xs)} breakpoints but y has {len(y.values)} "
                          "values", y.where)
    _check_finite(y.values, y.spans, y.where, f"{block}: y value")
    return xs, np.asarray(y.values, dtype=np.float64)


def check_table2(x: Axis, y: Axis, z: Grid,
                 block: str = "TAB2") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 2-D table: breakpoints x and y, values z with one row per x and one column per y.

    Returns z flattened row by row (z[i, j] at index i*len(y) + j), as the helpers read it.
    """
    xs = _check_axis(x, "x", block)
    ys = _check_axis(y, "y", block)
    if len(z.rows) != len(xs):
        raise BlockcError(f"{block}: z has {len(z.rows)} rows but x has {len(xs)} breakpoints "
                          "(z has one row per x breakpoint)", z.where)
    for r, row in enumerate(z.rows):
        if len(row) != len(ys):
            where = z.row_spans[r] if r < len(z.row_spans) else z.where
            raise BlockcError(f"{block}: a row of z has {len(row)} values but y has {len(ys)} "
                              "breakpoints (z has one column per y breakpoint)", where)
    for row, spans in zip(z.rows, z.spans, strict=False):
        _check_finite(row, spans, z.where, f"{block}: z value")
    return xs, ys, np.asarray(z.rows, dtype=np.float64).reshape(-1)


# ---------------------------------------------------------------------------- files


def load_table_file(path: Path, span: Span, ndim: int, block: str) -> tuple:
    """Read a table file (YAML by its suffix .yaml/.yml, otherwise CSV).

    Returns (x, y) as `Axis` for ndim 1, (x, y, z) with z a `Grid` for ndim 2; the numbers are not
    checked yet (check_table1/check_table2 do that, for files and inline data alike). An error in
    the file is located in it (see `note_file_use` for the note that points back at `span`).
    """
    text, fname = read_text(path, "table file", span), str(path)
    if path.suffix.lower() in YAML_SUFFIXES:
        return _load_yaml(text, fname, span, ndim, block)
    return _load_csv1(text, fname, span) if ndim == 1 else _load_csv2(text, fname, span)


def file_argument(node) -> Path:
    """The file a block's `file = "..."` argument names; a relative path is relative to the
    diagram that names it."""
    path = check_path(node.statics["file"], "table file", node.arg_spans.get("file", node.span))
    return path if path.is_absolute() else Path(node.span.file).parent / path


def note_file_use(exc: BlockcError, path: Path, span: Span, block: str) -> BlockcError:
    """An error located in the table file gets a note at the diagram's file argument, so that
    the message says which block reads the file (a file may serve several)."""
    if exc.span is not None and exc.span.file == str(path):
        exc.notes.append(Note(f"in the table file of this {block}", span))
    return exc


# ---- CSV


def _cells(line: str) -> list[tuple[str, int]]:
    """(text, column) of each comma-separated cell: the text stripped of blanks and of one pair
    of double quotes, the column (from 1) of its first character, or where it would be."""
    out = []
    start = 0
    for piece in line.split(","):
        lead = len(piece) - len(piece.lstrip())
        text = piece.strip()
        col = start + lead + 1
        if len(text) >= 2 and text[0] == text[-1] == '"':
            text, col = text[1:-1].strip(), col + 1
        out.append((text, col))
        start += len(piece) + 1
    return out


def _number(text: str, col: int, fname: str, lineno: int) -> float:
    if not text:
        raise BlockcError("empty cell where a number is expected",
                          Span(fname, lineno, col, lineno, col + 1))
    try:
        return float(text)
    except ValueError:
        raise BlockcError(f"'{text}' is not a number",
                          Span(fname, lineno, col, lineno, col + len(text))) from None


def _cell_span(fname: str, lineno: int, text: str, col: int) -> Span:
    return Span(fname, lineno, col, lineno, col + max(1, len(text)))


def _data_lines(text: str):
    """(line number, line) of the lines that hold data: not blank, not a `#` comment."""
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if stripped and not stripped.startswith("#"):
            yield lineno, line


def _load_csv1(text: str, fname: str, span: Span) -> tuple[Axis, Axis]:
    x = Axis([], [], span)
    y = Axis([], [], span)
    first = True
    for lineno, line in _data_lines(text):
        cells = _cells(line)[:2]
        if first:
            first = False
            try:  # a first row that is not two numbers is a header
                [float(t) for t, _ in cells]
            except ValueError:
                continue
        row = Span(fname, lineno, 1, lineno, len(line) + 1)
        nums = [_number(t, c, fname, lineno) for t, c in cells]
        if len(nums) < 2:
            raise BlockcError(f"expected 2 columns, found {len(nums)}", row)
        if not x.values:
            x.where = y.where = row  # whole-table errors (too few rows) point at the first row
        for axis, v, (t, c) in zip((x, y), nums, cells, strict=True):
            axis.values.append(v)
            axis.spans.append(_cell_span(fname, lineno, t, c))
    if not x.values:
        raise BlockcError(f"table file {fname} has no data rows", span)
    return x, y


def _load_csv2(text: str, fname: str, span: Span) -> tuple[Axis, Axis, Grid]:
    lines = list(_data_lines(text))
    if not lines:
        raise BlockcError(f"table file {fname} has no data rows", span)
    lineno, line = lines[0]
    head = Span(fname, lineno, 1, lineno, len(line) + 1)
    cells = _cells(line)[1:]  # the corner cell is a label
    y = Axis([_number(t, c, fname, lineno) for t, c in cells],
             [_cell_span(fname, lineno, t, c) for t, c in cells], head)
    x = Axis([], [], head)
    z = Grid([], [], head)
    for lineno, line in lines[1:]:
        row = Span(fname, lineno, 1, lineno, len(line) + 1)
        cells = _cells(line)
        nums = [_number(t, c, fname, lineno) for t, c in cells]
        if len(nums) - 1 != len(y.values):
            got = len(nums) - 1
            raise BlockcError(f"this row has {got} value{'s' if got != 1 else ''} after its x "
                              f"breakpoint, but the first row has {len(y.values)} y breakpoints",
                              row)
        x.values.append(nums[0])
        x.spans.append(_cell_span(fname, lineno, *cells[0]))
        z.rows.append(nums[1:])
        z.spans.append([_cell_span(fname, lineno, t, c) for t, c in cells[1:]])
        z.row_spans.append(row)
    if not x.values:
        raise BlockcError("no rows after the first: a 2-D table needs rows of an x breakpoint "
                          "and its values", head)
    x.where = x.spans[0]
    return x, y, z


# ---- YAML

_CONSTRUCT = SafeConstructor()


def _yaml_number(node: Node, fname: str, what: str) -> float:
    sp = node_span(fname, node)
    if not isinstance(node, ScalarNode):
        kind = "a list" if isinstance(node, SequenceNode) else "a mapping"
        raise BlockcError(f"{what} must be a number, found {kind}", sp)
    tag = node.tag.rsplit(":", 1)[-1]
    try:
        if tag == "int":
            return float(_CONSTRUCT.construct_yaml_int(node))
        if tag == "float":
            return float(_CONSTRUCT.construct_yaml_float(node))
        if tag == "str" and node.style is None:
            # YAML 1.1 reads 1e3 (no dot) as text: a plain scalar Python reads as a number is
            # one (inf and nan included, for the finiteness check to report).
            return float(node.value)
    except OverflowError:  # an integer beyond the float range
        return -math.inf if node.value.lstrip().startswith("-") else math.inf
    except ValueError:
        pass
    raise BlockcError(f"'{node.value}' is not a number", sp)


def _yaml_list(node: Node, fname: str, key: str) -> Axis:
    if not isinstance(node, SequenceNode):
        raise BlockcError(f"'{key}' must be a list of numbers: [1, 2, 3]",
                          node_span(fname, node))
    items = node.value
    return Axis([_yaml_number(i, fname, f"an element of '{key}'") for i in items],
                [node_span(fname, i) for i in items], node_span(fname, node))


def _yaml_grid(node: Node, fname: str) -> Grid:
    where = node_span(fname, node)
    if not isinstance(node, SequenceNode) or not all(isinstance(r, SequenceNode)
                                                     for r in node.value):
        raise BlockcError("'z' must be a list of rows, one per x breakpoint: "
                          "[[1, 2], [3, 4]]", where)
    rows = [_yaml_list(r, fname, "z") for r in node.value]
    return Grid([r.values for r in rows], [r.spans for r in rows], where,
                [r.where for r in rows])


def _load_yaml(text: str, fname: str, span: Span, ndim: int, block: str) -> tuple:
    keys = ("x", "y") if ndim == 1 else ("x", "y", "z")
    shape = ("a mapping with keys x and y" if ndim == 1
             else "a mapping with keys x, y and z")
    try:
        # compose, not safe_load: the same safe parser, stopping at the node tree, which keeps
        # the line and column of every number for the checks. No Python object is constructed
        # from a tag, and numbers are converted by SafeConstructor's own methods.
        root = compose(text, fname, "table file", span)
    except yaml.YAMLError as exc:
        raise yaml_error(exc, text, fname, f"table file {fname}", span) from None
    if root is None:
        raise BlockcError(f"table file {fname} is empty; a {block} file in YAML is {shape}", span)
    if not isinstance(root, MappingNode):
        raise BlockcError(f"a {block} table file in YAML is {shape}", node_span(fname, root))
    found: dict[str, Node] = {}
    key_line: dict[str, int] = {}
    for k, v in root.value:
        name = k.value if isinstance(k, ScalarNode) else None
        ksp = node_span(fname, k)
        if name not in keys:
            shown = f"'{name}'" if name is not None else "this key"
            raise BlockcError(f"unknown key {shown}: a {block} table file in YAML is {shape}",
                              ksp)
        if name in found:  # safe_load would silently keep the last one
            raise BlockcError(f"duplicate key '{name}' (first given on line {key_line[name]})",
                              ksp)
        found[name] = v
        key_line[name] = ksp.line
    for key in keys:
        if key not in found:
            raise BlockcError(f"missing key '{key}': a {block} table file in YAML is {shape}",
                              node_span(fname, root))
    x = _yaml_list(found["x"], fname, "x")
    y = _yaml_list(found["y"], fname, "y")
    if ndim == 1:
        return x, y
    return x, y, _yaml_grid(found["z"], fname)


# ---------------------------------------------------------------------------- columns
# Used by PROFILE (blocks/sources.py): a CSV of columns, checked as it is read.

def load_csv_columns(path: Path, span: Span, ncols: int = 2) -> tuple[list[np.ndarray], list[Span]]:
    """Read the first `ncols` numeric columns of a CSV file (a header row and `#` comments allowed).

    Returns the columns and, for each data row, its span in the CSV file (for error messages).
    """
    text, fname = read_text(path, "table file", span), str(path)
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
