"""`blockc check LIBRARY.blk`: each subsystem instantiated once, its inputs of the type it uses
them as (a condition's input tied to false, the others to 0)."""

from __future__ import annotations

import pytest

import blockc
from tests.conftest import ROOT


def test_the_engines_parts_library_checks() -> None:
    report = blockc.check(ROOT / "models" / "engine" / "parts.blk")
    assert report.is_library and "throttle_stepper" in report.subsystems
    assert len(report.subsystems) == 9


def test_an_input_used_as_a_condition_is_given_a_condition(tmp_path) -> None:
    path = tmp_path / "lib.blk"
    path.write_text("subsystem stepper\n  input step, dir\n  output n\n  on rise(step)\n"
                    "    n = DELAY(n) + IF(dir, 1, -1)\n  end\nend\n")
    assert blockc.check(path).subsystems == ["stepper"]


def test_a_library_mistake_is_still_reported(tmp_path) -> None:
    path = tmp_path / "lib.blk"
    path.write_text("subsystem s\n  input dir\n  output y\n  y = IF(dir, 1, -1) + zz\nend\n")
    with pytest.raises(blockc.BlockcError) as info:
        blockc.check(path)
    assert str(info.value).startswith(f"{path}:4:24: unknown name 'zz'"), str(info.value)
