"""The block reference, generated from the registry: `blockc blocks` and docs/blocks.md.

tests/blocks/test_reference.py fails when docs/blocks.md is not what this module generates, so
the reference can never fall behind the code. Regenerate with:

    python -m blockc blocks --markdown > docs/blocks.md
"""

from __future__ import annotations

import math

from . import FAMILIES
from .base import REQUIRED, ArgSpec, Block

__all__ = ["blocks_text", "blocks_markdown"]


def _default(a: ArgSpec) -> str:
    d = a.default
    if d is REQUIRED:
        return "required"
    if d is None:
        return "-"
    if isinstance(d, bool):
        return "true" if d else "false"
    if isinstance(d, float) and math.isinf(d):
        return "inf" if d > 0 else "-inf"
    if isinstance(d, float) and d.is_integer():
        return str(int(d))
    return str(d)


def _kind(a: ArgSpec) -> str:
    if a.kind == "port":
        t = "" if a.type == "real" else f" ({a.type})"
        return ("input" if a.feedthrough else "input, state only") + t
    if a.kind == "choice":
        return " \\| ".join(a.choices)
    if a.kind == "static":
        return "compile-time integer" if a.integer else "compile-time number"
    return {"param": "parameter", "array": "list", "matrix": "list of rows",
            "string": "string"}[a.kind]


def _signature(b: Block) -> str:
    return f"{b.name}({', '.join(a.name for a in b.args)})"


def blocks_text() -> str:
    """A terse listing for the terminal."""
    lines = []
    for family, classes in FAMILIES.items():
        if not classes:
            continue
        lines.append(f"{family}:")
        for cls in classes:
            b = cls()
            lines.append(f"  {_signature(b):<44} {b.summary}")
            for a in b.args:
                lines.append(f"      {a.name:<10} {_kind(a):<26} {_default(a):<9} {a.doc}")
        lines.append("")
    return "\n".join(lines)


def blocks_markdown() -> str:
    out = ["# Blocks", "",
           "Generated from the block registry by `python -m blockc blocks --markdown`; do not "
           "edit (a test fails when this file is stale). Argument kinds: an *input* is a "
           "signal (any expression); *input, state only* feeds a state and never forms an "
           "algebraic loop; a *parameter* is a constant expression, tunable with `--set` "
           "without recompiling; a *compile-time* value shapes the generated code.", ""]
    for family, classes in FAMILIES.items():
        if not classes:
            continue
        out += [f"## {family[0].upper()}{family[1:]}", ""]
        for cls in classes:
            b = cls()
            out += [f"### {b.name}", "", f"`{_signature(b)}`: {b.summary}.", ""]
            if b.details:
                out += [b.details.strip(), ""]
            flags = []
            if b.sampled:
                flags.append("held over the frame (never re-evaluated at integration stages)")
            if b.time_source:
                flags.append("a function of time, evaluated at integration stage times")
            if flags:
                out += ["Timing: " + "; ".join(flags) + ".", ""]
            if b.args:
                out += ["| argument | kind | default | meaning |", "|---|---|---|---|"]
                out += [f"| `{a.name}` | {_kind(a)} | {_default(a)} | {a.doc} |" for a in b.args]
                out.append("")
    return "\n".join(out).rstrip() + "\n"
