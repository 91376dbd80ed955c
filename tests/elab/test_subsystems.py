"""Subsystems: hierarchical names, nesting, parameters per instance, imports."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import blockc

LIB = """
subsystem gain
  input u
  output y
  param k = 2.0
  y = k * u
end

subsystem two_stage
  input u
  output y, mid
  param k1 = 1.0, k2 = 1.0
  a = gain(u, k = k1)
  b = gain(a, k = k2)
  mid = a
  y = b + 0 * mid
end
"""


def test_nested_instances_have_hierarchical_names_and_own_parameters() -> None:
    text = LIB + """
diagram top
  frame 1 s
  s = two_stage(u = TIME(), k1 = 3, k2 = 5)
  z = s.y
  log z, s.mid, s.a.y, s.b.y
end
"""
    p = blockc.compile_string(text, "nested.blk")
    assert {"s.a.k", "s.b.k", "s.k1", "s.k2"} <= set(p.params)
    r = p.run(2.0)
    np.testing.assert_allclose(r["z"], [0, 15, 30])
    np.testing.assert_allclose(r["s.mid"], [0, 3, 6])
    np.testing.assert_allclose(r["s.b.y"], r["z"])
    # every instance parameter is tunable on its own, without recompiling
    r2 = p.run(2.0, params={"s.b.k": 10})
    np.testing.assert_allclose(r2["z"], [0, 30, 60])


def test_an_instance_with_several_outputs_must_name_one() -> None:
    text = LIB + "diagram top\n  s = two_stage(u = 1)\n  z = s + 1\nend\n"
    with pytest.raises(blockc.BlockcError, match="has outputs y, mid"):
        blockc.compile_string(text, "multi.blk")


def test_internal_signal_is_not_an_output() -> None:
    text = LIB + "diagram top\n  s = two_stage(u = 1)\n  z = s.a\nend\n"
    with pytest.raises(blockc.BlockcError, match="'a' is not an output"):
        blockc.compile_string(text, "internal.blk")


def test_feedback_around_a_subsystem_through_a_state_is_not_a_loop() -> None:
    text = """
subsystem lag
  input u
  output y
  param tau = 1.0
  y = INT((u - y) / tau)
end

diagram top
  frame 10 ms
  l = lag(u = 1 - 2 * l, tau = 0.5)
  log l
end
"""
    r = blockc.compile_string(text, "fb.blk").run(5.0)
    assert r["l"][-1] == pytest.approx(1 / 3, abs=1e-3)


def test_import_from_another_file_and_directory(tmp_path: Path) -> None:
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "gains.blk").write_text(LIB)
    (tmp_path / "top.blk").write_text(
        'import "lib/gains.blk"\ndiagram top\n  frame 1 s\n  g = gain(TIME(), k = 7)\n'
        "  log g\nend\n")
    r = blockc.compile_file(tmp_path / "top.blk").run(1.0)
    np.testing.assert_allclose(r["g"], [0, 7])


def test_subsystem_parameter_defaults_can_use_other_parameters() -> None:
    text = """
subsystem s
  input u
  output y
  param a = 2, b = 3 * a
  y = b * u
end
diagram top
  frame 1 s
  param g = 4
  x = s(u = 1, a = g)
  log x
end
"""
    p = blockc.compile_string(text, "defaults.blk")
    assert p.run(0.0)["x"][0] == 12.0
    assert p.run(0.0, params={"g": 1})["x"][0] == 3.0


def test_imports_are_not_transitive(tmp_path: Path) -> None:
    (tmp_path / "c.blk").write_text("subsystem gain\n  input u\n  output y\n  y = 2 * u\nend\n")
    (tmp_path / "b.blk").write_text('import "c.blk"\nsubsystem twice\n  input u\n  output y\n'
                                    "  g = gain(u)\n  y = g\nend\n")
    (tmp_path / "a.blk").write_text('import "b.blk"\ndiagram a\n  frame 1 s\n'
                                    "  t = twice(1)\n  g = gain(1)\n  log t\nend\n")
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_file(tmp_path / "a.blk")
    assert "unknown block or function 'gain'" in info.value.message
    assert (info.value.span.line, info.value.span.col) == (5, 7)
    # b.blk itself sees gain through its own import, so `twice` works from a.blk
    (tmp_path / "a.blk").write_text('import "b.blk"\ndiagram a\n  frame 1 s\n'
                                    "  t = twice(3)\n  log t\nend\n")
    assert blockc.compile_file(tmp_path / "a.blk").run(0.0)["t"][0] == 6.0
