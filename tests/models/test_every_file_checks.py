"""Every diagram and library the project ships passes `blockc check` on its own: a library is
checked by instantiating each subsystem (build/check.py), so a part that only compiles inside
the engine is caught here (issue 13: models/engine/parts.blk failed alone)."""

from __future__ import annotations

import subprocess
import sys

import pytest

import blockc
from tests.conftest import ROOT

SHIPPED = sorted(p.relative_to(ROOT).as_posix() for d in ("models", "controllers")
                 for p in (ROOT / d).rglob("*.blk"))


def test_the_project_ships_diagrams_and_libraries() -> None:
    assert "models/engine/parts.blk" in SHIPPED and "controllers/engine_ctl.blk" in SHIPPED


@pytest.mark.parametrize("name", SHIPPED)
def test_a_shipped_file_checks(name: str) -> None:
    report = blockc.check(ROOT / name)
    assert report.blocks > 0
    if report.is_library:
        assert report.subsystems


def test_check_of_the_parts_library_on_the_command_line() -> None:
    out = subprocess.run([sys.executable, "-m", "blockc", "check", "models/engine/parts.blk"],
                         cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("models/engine/parts.blk: ok: library of 9 subsystems")
