"""Function generation processor: table look-up with linear interpolation."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..ir import Node
from ..tables import check_breakpoints, load_csv_columns
from .base import Block, EmitContext, array, choice, port, string

__all__ = ["Tab1"]

EXTRAP_CODES = {"clamp": 0, "linear": 1}


class Tab1(Block):
    name = "TAB1"
    family = "function generation"
    summary = "1-D table y(u), linear interpolation; clamp or extrapolate beyond the ends"
    args = (
        port("u", "input"),
        array("x", None, "breakpoints (strictly increasing)"),
        array("y", None, "values at the breakpoints"),
        string("file", None, "CSV file with columns x, y (path relative to the diagram)"),
        choice("extrap", ("clamp", "linear"), "clamp", "beyond the ends: hold or extrapolate"),
    )

    def check(self, node: Node) -> None:
        """Load the table (from the file or inline data) and check it; keep it in statics."""
        s = node.statics
        has_inline = s["x"] is not None or s["y"] is not None
        if s["file"] is not None and has_inline:
            raise self.fail(node, "file",
                            "give either file = ... or x = [...], y = [...], not both")
        if s["file"] is not None:
            path = Path(s["file"])
            if not path.is_absolute():
                path = Path(node.span.file).parent / path
            (x, y), rows = load_csv_columns(path, node.arg_spans["file"], 2)
            s["table_path"] = str(path.resolve())  # a dependency of the compiled program
            spans = rows
        else:
            if s["x"] is None or s["y"] is None:
                raise self.fail(node, None, "needs breakpoints x = [...] and values y = [...], "
                                            "or file = \"table.csv\"")
            x = np.asarray(s["x"], dtype=np.float64)
            y = np.asarray(s["y"], dtype=np.float64)
            spans = list(s.get("x_spans", []))
            if len(x) != len(y):
                raise self.fail(node, "y", f"x has {len(x)} breakpoints but y has {len(y)} values")
        check_breakpoints(x, spans, "TAB1", node.arg_spans.get("x", node.span))
        s["table"] = (x, y)

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        n = len(node.statics["table"][0])
        off = node.statics["table_offset"]
        code = EXTRAP_CODES[node.statics["extrap"]]
        return [f"{c.out} = tab1_({c.td}, {off}, {n}, {c.inp('u')}, {code})"]


# The blocks of this family, in the order `blockc blocks` lists them.
BLOCKS = [Tab1]
