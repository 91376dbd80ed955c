"""Function generation processor: table look-up, 1-D (TAB1) and 2-D bilinear (TAB2).

The table data (inline lists or a CSV/YAML file) is loaded and checked at compile time and placed
in the kernel's table array TD. Each block keeps the interval of its previous look-up as an
integer state and searches from it (runtime/tables.py), so a slowly varying input costs O(1).
"""

from __future__ import annotations

from pathlib import Path

from ..errors import BlockcError, Span
from ..ir import Node
from ..ir.dims import D, DimQuery
from .base import Block, EmitContext, StateSpec, array, choice, matrix, port, string
from .tabledata import (
    Axis,
    Grid,
    check_table1,
    check_table2,
    file_argument,
    load_table_file,
    note_file_use,
)

__all__ = ["Tab1", "Tab2"]

EXTRAP_CODES = {"clamp": 0, "linear": 1}

_EXTRAP_DOC = "beyond the ends: clamp holds the end value, linear extends the end segment"


def _table_path(node: Node) -> Path:
    """A table file's path; a relative path is relative to the diagram that names it."""
    return file_argument(node)


def _inline(node: Node, name: str) -> Axis:
    s = node.statics
    where = node.arg_spans.get(name, node.span)
    return Axis(list(s[name]), list(s.get(f"{name}_spans", [])), where)


class _Table(Block):
    """What TAB1 and TAB2 share: where the data comes from, and the cached intervals.

    The interval of the previous look-up on each axis is an integer variable of the run loop
    (named like a state, x<id>_i), but not declared in `states()`: the output never depends on
    it (any start gives the same interval), so it is not a state of the model: it is not counted
    as one, checked for finiteness, or anything else a real (float) state is.
    """

    family = "function generation"
    data_args: tuple[str, ...] = ()
    index_keys: tuple[str, ...] = ()

    def _load(self, node: Node, ndim: int) -> tuple | None:
        """The data from the file (then also a dependency of the compiled program), or None
        for inline data; errors if both or neither are given."""
        s = node.statics
        given = [a for a in self.data_args if s[a] is not None]
        if s["file"] is not None:
            if given:
                raise self.fail(node, "file", f"give either file = ... or "
                                              f"{_listing(self.data_args)}, not both")
            path = _table_path(node)
            data = load_table_file(path, node.arg_spans["file"], ndim, self.name)
            s["table_path"] = str(path.resolve())  # the front-end cache watches this file
            return data
        missing = [a for a in self.data_args if s[a] is None]
        if missing:
            raise self.fail(node, None, f"needs {_listing(self.data_args)} (missing "
                                        f"{_listing(missing)}), or file = \"table.csv\"")
        return None

    def check(self, node: Node) -> None:
        """Load the table (from the file or inline data), check it, keep it in statics."""
        try:
            node.statics["table"] = self._table(node)
        except BlockcError as exc:
            if node.statics["file"] is not None:
                raise note_file_use(exc, _table_path(node), node.arg_spans["file"],
                                    self.name) from None
            raise

    def _table(self, node: Node) -> tuple:
        raise NotImplementedError

    def states(self, node: Node) -> list[StateSpec]:
        # the interval found last time: where the next search starts
        return [StateSpec(k, "disc", "table interval", "i8") for k in self.index_keys]

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        # Any valid interval is a correct start: the search result does not depend on it.
        # np.int64: a literal 0 would be typed Literal[int](0) and specialize the helper
        return [f"{c.state(k)} = np.int64(0)" for k in self.index_keys]


def _listing(names) -> str:
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1]


class Tab1(_Table):
    name = "TAB1"
    summary = "1-D table y(u), linear interpolation; clamp or extrapolate beyond the ends"
    details = """
Linear interpolation between breakpoints `x[i] <= u < x[i+1]`; at a breakpoint the output is
exactly its value. Beyond the ends, `extrap = clamp` holds the first or last value and
`extrap = linear` extends the first or last segment. On non-decreasing (non-increasing) values
the output never decreases (never increases) as `u` grows, to the last bit, extrapolation
included. A `nan` input gives `nan`.

The data is inline (`x = [...]`, `y = [...]`) or in a file (`file = "t.csv"`, relative to the
diagram; it is read at compile time, and a change to it recompiles), never both. The breakpoints
must be finite, strictly increasing and at least 2; the values finite and one per breakpoint. An
error in a file is reported at its line and column.

- **CSV** (any suffix but `.yaml`/`.yml`): one breakpoint per row, `x,y`; columns after the
  second are ignored; the first row may be a header (`x,y`); blank lines and lines starting with
  `#` are skipped.
- **YAML** (`.yaml` or `.yml`): a mapping with the keys `x` and `y`, each a list of numbers:
  `x: [0, 1000, 2000]` and `y: [0.0, 1.5, 2.0]` on two lines (block lists work too). Any other
  key is an error (notes go in `#` comments); `1e3` is a number, a quoted `"1"` is not.

The block keeps the interval of its previous look-up (an integer state) and searches from it: the
same or an adjacent interval costs one or two comparisons, a jump a binary search. The result is
the same as a binary search from scratch.
"""
    args = (
        port("u", "input"),
        array("x", None, "breakpoints (strictly increasing)"),
        array("y", None, "values at the breakpoints"),
        string("file", None, "CSV or YAML file with the table (path relative to the diagram)"),
        choice("extrap", ("clamp", "linear"), "clamp", _EXTRAP_DOC),
    )
    data_args = ("x", "y")
    index_keys = ("i",)

    def output_dim(self, node: Node, q: DimQuery) -> D:
        q.agree('u', ('the x list', q.array('x')))
        return q.array('y')

    def _table(self, node: Node) -> tuple:
        data = self._load(node, 1)
        x, y = data if data is not None else (_inline(node, "x"), _inline(node, "y"))
        return check_table1(x, y, self.name)

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        code = EXTRAP_CODES[node.statics["extrap"]]
        i = c.state("i")
        return [f"{c.out}, {i} = tab1c_({c.td}, {c.table_int(0)}, {c.table_int(1)}, "
                f"{c.inp('u')}, {i}, {code})"]


class Tab2(_Table):
    name = "TAB2"
    summary = "2-D table z(u1, u2), bilinear interpolation; clamp or extrapolate beyond the ends"
    details = """
Orientation: `z` has one **row per `x` breakpoint** and one **column per `y` breakpoint**;
`z[i][j]` is the value at `(x[i], y[j])`, with `u1` looked up in `x` and `u2` in `y`. So
`TAB2(speed, load, x = [1000, 2000, 3000], y = [0, 50, 100], z = [[...], [...], [...]])` has
three rows (one per speed) of three values (one per load).

Bilinear interpolation: linear along `y` on the two rows around `u1`, then linear along `x`
between them (the same, to rounding, as `scipy.interpolate.RegularGridInterpolator` with
`method="linear"` inside the grid). At a grid point the output is exactly its value. Beyond the
ends each axis is treated on its own: `extrap = clamp` holds the input at the end breakpoint,
`extrap = linear` extends the end segment, so beyond a corner the extension is bilinear in the
corner cell. A `nan` input gives `nan`.

The data is inline (`x`, `y`, `z`) or in a file (`file = ...`, relative to the diagram, read at
compile time; a change to it recompiles), never both. Each axis needs at least 2 finite, strictly
increasing breakpoints; `z` must have as many rows as `x` and as many columns as `y`, all
finite. An error in a file is reported at its line and column.

- **CSV** (any suffix but `.yaml`/`.yml`): the first row is a corner cell (any text, or empty)
  followed by the `y` breakpoints; every further row is an `x` breakpoint followed by its row of
  `z`. Blank lines and lines starting with `#` are skipped.

      x\\y,  0,   50,  100
      1000, 1.0, 2.0, 3.0
      2000, 1.5, 2.5, 3.5
      3000, 2.0, 3.0, 4.0

- **YAML** (`.yaml` or `.yml`): a mapping with the keys `x`, `y` (lists of numbers) and `z` (a list
  of rows, one per `x` breakpoint):

      x: [1000, 2000, 3000]
      y: [0, 50, 100]
      z:
        - [1.0, 2.0, 3.0]   # x = 1000
        - [1.5, 2.5, 3.5]
        - [2.0, 3.0, 4.0]

  Any other key is an error (notes go in `#` comments).

The block keeps the intervals of its previous look-up on both axes (integer states) and searches
from them, as TAB1 does: the result is the same as binary searches from scratch.
"""
    args = (
        port("u1", "input looked up in the x breakpoints (rows of z)"),
        port("u2", "input looked up in the y breakpoints (columns of z)"),
        array("x", None, "breakpoints for u1 (strictly increasing)"),
        array("y", None, "breakpoints for u2 (strictly increasing)"),
        matrix("z", None, "values: one row per x breakpoint, one column per y breakpoint"),
        string("file", None, "CSV or YAML file with the table (path relative to the diagram)"),
        choice("extrap", ("clamp", "linear"), "clamp", _EXTRAP_DOC + " (each axis)"),
    )
    data_args = ("x", "y", "z")
    index_keys = ("i", "j")

    def output_dim(self, node: Node, q: DimQuery) -> D:
        q.agree('u1', ('the x list', q.array('x')))
        q.agree('u2', ('the y list', q.array('y')))
        return q.array('z')

    def _table(self, node: Node) -> tuple:
        data = self._load(node, 2)
        if data is None:
            s = node.statics
            z_spans: list[list[Span]] = s.get("z_spans", [])
            # No row locations: every row has the first row's length (the elaborator checks
            # it), so a row-length error is about z as a whole and points at it.
            data = (_inline(node, "x"), _inline(node, "y"),
                    Grid([list(r) for r in s["z"]], z_spans, node.arg_spans["z"]))
        return check_table2(*data, self.name)

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        code = EXTRAP_CODES[node.statics["extrap"]]
        i, j = c.state("i"), c.state("j")
        return [f"{c.out}, {i}, {j} = tab2c_({c.td}, {c.table_int(0)}, {c.table_int(1)}, "
                f"{c.table_int(2)}, "
                f"{c.inp('u1')}, {c.inp('u2')}, {i}, {j}, {code})"]


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Tab1, Tab2]
