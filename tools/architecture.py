"""The package's structure, read from its code: modules, the imports between them, the layers.

    python tools/architecture.py        # writes docs/img/architecture.dot and .svg (graphviz)

docs/architecture.md shows the picture; tests/test_architecture.py fails when the picture's
modules or arrows are stale, when an import runs up the layers, or when imports form a circle.
An import inside `if TYPE_CHECKING:` is a type annotation's, not a dependency, and is left out.
"""

from __future__ import annotations

import ast
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "blockc"
DOT = ROOT / "docs" / "img" / "architecture.dot"

# The layers, bottom up: a module may import from its own layer and the ones below, never above.
# The core (up to results) never imports a backend; a backend never imports the API, the
# scenarios or the command line.
LAYERS: list[tuple[str, ...]] = [
    ("errors", "limits", "terminal", "units", "version"),
    ("syntax",),
    ("ir", "fmi"),
    ("blocks", "runtime"),
    ("elab", "passes"),
    ("codegen",),
    ("build", "results"),
    ("backends",),
    ("program",),
    ("scenario", "profiling", "xcp"),
    ("console",),
    ("cli",),
    ("__init__", "__main__"),
]

# What each part of the pipeline is, for the picture.
ROLES = {
    "errors": "spans, errors", "units": "physical units", "version": "version, code hash",
    "terminal": "status lines on a terminal",
    "syntax": "text -> AST", "ir": "the IR and its operators", "fmi": "FMUs read (fmpy)",
    "blocks": "the block library",
    "runtime": "what kernels call (numba)", "elab": "AST -> IR", "passes": "IR -> IR",
    "codegen": "IR -> Python module", "build": "source -> loaded kernel, caches",
    "results": "logs, files, plots", "backends": "where a kernel runs",
    "program": "the API: Program", "scenario": "experiments", "cli": "the command",
    "xcp": "XCP memory map, A2L", "console": "the operator's web page",
    "__init__": "the package", "__main__": "python -m blockc",
}


def modules() -> list[str]:
    """Every module of the package, dotted, without the `blockc.` prefix (a package by its
    name, its __init__ as the package itself)."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__" and len(parts) > 1:
            parts = parts[:-1]
        out.append(".".join(parts))
    return out


def part(module: str) -> str:
    """The part of the pipeline a module belongs to (its top-level package or module)."""
    return module.split(".")[0]


def layer(module: str) -> int:
    top = part(module)
    for i, names in enumerate(LAYERS):
        if top in names:
            return i
    raise KeyError(f"module {module} is in no layer: add its package to LAYERS")


def _is_package(module: str) -> bool:
    return (PACKAGE / module.replace(".", "/") / "__init__.py").exists() or module == "__init__"


def _resolve(module: str, level: int, name: str | None) -> str:
    base = module.split(".") if _is_package(module) and module != "__init__" else \
        module.split(".")[:-1]
    if module == "__init__":
        base = []
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join([*base, *([name] if name else [])])


def _type_only(tree: ast.Module) -> set[int]:
    """The line numbers of imports under `if TYPE_CHECKING:`."""
    lines = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING":
            for inner in ast.walk(node):
                if isinstance(inner, ast.Import | ast.ImportFrom):
                    lines.add(inner.lineno)
    return lines


def imports() -> dict[str, set[str]]:
    """module -> the modules of the package it imports (at the top or inside functions)."""
    known = set(modules())
    out: dict[str, set[str]] = {m: set() for m in known}
    for m in known:
        path = PACKAGE / (m.replace(".", "/") + ("/__init__.py" if _is_package(m)
                                                 and m != "__init__" else ".py"))
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip = _type_only(tree)
        for node in ast.walk(tree):
            if not isinstance(node, ast.ImportFrom) or node.lineno in skip:
                continue
            if node.level == 0:
                if not (node.module or "").startswith("blockc"):
                    continue
                target = node.module[len("blockc"):].lstrip(".") or "__init__"
            else:
                target = _resolve(m, node.level, node.module)
            for alias in node.names:  # `from . import ast`: a module, or a name of one
                full = f"{target}.{alias.name}" if target else alias.name
                found = full if full in known else (target or "__init__")
                if found in known and found != m:
                    out[m].add(found)
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The import circles (strongly connected groups of more than one module)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:  # Tarjan's algorithm
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                on.discard(w)
                group.append(w)
                if w == v:
                    break
            if len(group) > 1:
                found.append(sorted(group))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def part_arrows(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """The imports between the parts of the pipeline (the picture's arrows), but for those
    into the foundation (errors, units, version), which every part uses."""
    return {(part(a), part(b)) for a, targets in graph.items() for b in targets
            if part(a) != part(b) and layer(b) > 0}


def dot() -> str:
    """The picture: a box per part of the pipeline listing its modules, the command line at the
    top and the foundation at the bottom; an arrow from a part to each part it imports."""
    graph = imports()
    by_part: dict[str, list[str]] = {}
    for m in modules():
        by_part.setdefault(part(m), []).append(m)
    lines = ["digraph blockc {", "  rankdir=TB; nodesep=0.25; ranksep=0.45;",
             '  node [shape=box, style="rounded,filled", fillcolor="#f4f4f4", '
             'fontname="Helvetica", fontsize=10];', '  edge [color="#888888", arrowsize=0.6];',
             '  label="blockc: each box a part of the package and its modules, each arrow an '
             'import; every part uses the bottom row (errors, units, version)"; '
             'fontname="Helvetica"; fontsize=11;']
    for i, names in enumerate(LAYERS):
        members = [p for p in names if p in by_part]
        for p in members:
            mods = by_part[p]
            lines += [f"  // module {m}" for m in mods]
            leaves = [m.split(".", 1)[1] for m in mods if "." in m]
            rows = [", ".join(leaves[k:k + 4]) for k in range(0, len(leaves), 4)]
            label = "\\n".join([f"{p}/" if leaves else p, ROLES.get(p, ""), *rows])
            lines.append(f'  "{p}" [label="{label}"];')
        if len(members) > 1:
            same = " ".join(f'"{p}";' for p in members)
            rank = "sink" if i == 0 else "source" if i == len(LAYERS) - 1 else "same"
            lines.append(f"  {{ rank={rank}; {same} }}")
    for a, b in sorted(part_arrows(graph)):
        lines.append(f'  "{a}" -> "{b}";')
    lines.append("}")
    return "\n".join(lines) + "\n"


def read_dot(text: str) -> tuple[list[str], set[tuple[str, str]]]:
    """The modules and the part arrows a picture's DOT text shows."""
    mods, arrows = [], set()
    for line in text.splitlines():
        line = line.strip()
        if line.startswith("// module "):
            mods.append(line[len("// module "):])
        elif m := re.fullmatch(r'"([^"]+)" -> "([^"]+)";', line):
            arrows.add((m.group(1), m.group(2)))
    return mods, arrows


def main() -> int:
    DOT.parent.mkdir(parents=True, exist_ok=True)
    DOT.write_text(dot(), encoding="utf-8")
    print(f"wrote {DOT.relative_to(ROOT)}")
    if shutil.which("dot") is None:
        print("graphviz's dot is not installed: the .svg was not drawn", file=sys.stderr)
        return 1
    svg = DOT.with_suffix(".svg")
    subprocess.run(["dot", "-Tsvg", str(DOT), "-o", str(svg)], check=True)
    print(f"wrote {svg.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
