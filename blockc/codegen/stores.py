"""Which stores of a for loop's rows a frame needs.

A for loop's template output is computed into a local, which the rest of the iteration reads,
and stored to its row of the loop's signal array (Layout: F4's rows). Most of the engine's rows
are read by nothing but the log: its instances feed only blocks of the same iteration. Such a
row needs its store only in a frame that is logged, and never in a Runge-Kutta stage (which
comes after the log). So the generator writes the stores with a mark of their phase
(`STORE_MARK`), and they are resolved once the whole function is known (a row's reads come
after its store in the text).
"""

from __future__ import annotations

import ast
import re
import textwrap

from .emitter import Emitter

__all__ = ["STORE_MARK", "resolve_stores"]

STORE_MARK = "  # (store: {phase})"
_MARKED = re.compile(r"^(\s*)(s\d+)\[i\] = (o\d+)  # \(store: (logged|stage)\)$")


def arrays_read(code: str) -> set[str]:
    """The names `code` reads, not counting an array element's store (`s3[i] = o3`: the
    array's name is loaded to store into it); an augmented store reads the element."""
    tree = ast.parse(textwrap.dedent(code))
    stored = {id(n.value) for n in ast.walk(tree)
              if isinstance(n, ast.Subscript) and isinstance(n.ctx, ast.Store)}
    stored -= {id(n.target.value) for n in ast.walk(tree)
               if isinstance(n, ast.AugAssign) and isinstance(n.target, ast.Subscript)}
    return {n.id for n in ast.walk(tree)
            if isinstance(n, ast.Name) and isinstance(n.ctx, ast.Load) and id(n) not in stored}


def resolve_stores(emitters: list[Emitter], logged: str) -> None:
    """The marked stores of `emitters`' lines (one function's code) resolved: kept where the
    function reads the array anywhere; else under `logged` (the condition of a logged frame)
    in the outputs phase, and left out in a stage. The log reads its rows by address
    (`image.gather`), so every logged frame still logs this frame's values; at the end of a
    run such a row holds its last logged frame's values, which no frame reads before it
    stores them again (a resumed run, a saved state's, logs what the run in one piece does;
    the state file's bytes of the row are those of its last logged frame)."""
    if not any(_MARKED.match(line) for e in emitters for line in e.lines):
        return
    reads = arrays_read("\n".join(line for e in emitters for line in e.lines))
    for e in emitters:
        lines = []
        for line in e.lines:
            m = _MARKED.match(line)
            if m is None:
                lines.append(line)
                continue
            indent, array, local, phase = m.groups()
            if array in reads:
                lines.append(f"{indent}{array}[i] = {local}")
            elif phase == "logged":
                lines.append(f"{indent}if {logged}: {array}[i] = {local}")
        e.lines = lines
