"""The house (docs/architecture.md): imports run one way, down the layers of the pipeline, in no
circle; the front end never loads numba; the picture of the package is not stale."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

from tests.conftest import EXAMPLES, ROOT


def _architecture():
    spec = importlib.util.spec_from_file_location("architecture", ROOT / "tools" /
                                                  "architecture.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_imports_run_down_the_layers() -> None:
    arch = _architecture()
    graph = arch.imports()
    upward = sorted((m, t) for m, targets in graph.items() for t in targets
                    if arch.layer(t) > arch.layer(m))
    assert upward == [], "imports up the layers (tools/architecture.py, LAYERS): " + \
        ", ".join(f"{m} -> {t}" for m, t in upward)


def test_no_import_circles() -> None:
    arch = _architecture()
    assert arch.cycles(arch.imports()) == []


def test_the_core_imports_no_backend_and_no_backend_the_api() -> None:
    """The rule the layers give, said in the issue's words: what a backend is, the core does
    not know; a backend is given a compiled program, it does not make one."""
    arch = _architecture()
    graph = arch.imports()
    core = {"syntax", "ir", "blocks", "runtime", "elab", "passes", "codegen", "build",
            "results", "errors", "units", "version"}
    for m, targets in graph.items():
        parts = {arch.part(t) for t in targets}
        if arch.part(m) in core:
            assert parts.isdisjoint({"backends", "program", "scenario", "cli"}), m
        if arch.part(m) == "backends":
            assert parts.isdisjoint({"program", "scenario", "cli"}), m


def test_the_architecture_picture_is_not_stale() -> None:
    """docs/img/architecture.dot shows every module of the package and every import between its
    parts (regenerate with `python tools/architecture.py`)."""
    arch = _architecture()
    shown, arrows = arch.read_dot(arch.DOT.read_text(encoding="utf-8"))
    assert sorted(shown) == sorted(arch.modules()), "run: python tools/architecture.py"
    assert arrows == arch.part_arrows(arch.imports()), "run: python tools/architecture.py"
    svg = arch.DOT.with_suffix(".svg").read_text(encoding="utf-8")
    assert all(f">{p}/<" in svg or f">{p}<" in svg for p in {arch.part(m) for m in shown})


def test_checking_a_diagram_loads_neither_numba_nor_llvm() -> None:
    """`blockc.check` is the front end alone: parse, elaborate, sort."""
    code = ("import sys, blockc\n"
            f"report = blockc.check({str(EXAMPLES / 'four_cylinders.blk')!r})\n"
            "assert report.blocks > 0 and report.loops, report\n"
            "loaded = sorted(m for m in sys.modules if m.split('.')[0] in ('numba', 'llvmlite'))\n"
            "print(','.join(loaded))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True)
    assert out.stdout.strip() == "", out.stdout


def test_the_check_command_loads_neither_numba_nor_llvm() -> None:
    code = ("import sys\n"
            "from blockc.cli.main import main\n"
            f"assert main(['check', {str(EXAMPLES / 'spring_pi.blk')!r}]) == 0\n"
            "print(','.join(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('numba', 'llvmlite'))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, check=True)
    assert out.stdout.strip().endswith("of known dimension"), out.stdout  # (and no module)


def test_the_check_api_reports_what_the_command_prints() -> None:
    import blockc

    report = blockc.check(EXAMPLES / "spring_pi.blk", {"kp": "3"})
    assert (report.name, report.blocks, report.params) == ("spring_pi", 7, 5)
    assert report.summary().startswith(f"{EXAMPLES / 'spring_pi.blk'}: ok: diagram 'spring_pi'")
