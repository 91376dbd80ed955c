"""Everyday messages of the command line: short, located where there is a place, and what a user
asked for (issue 13's smaller findings)."""

from __future__ import annotations

import numpy as np
import pytest

import blockc
from tests.cli.test_cli import blockc_cli
from tests.conftest import EXAMPLES, ROOT

NAN = """diagram nan
  frame 1 ms
  t = TIME()
  r = sqrt(1 - t)
  y = INT(1, ic = 0)
  log r, y
end
"""


def test_a_nan_outside_the_states_stops_the_run_only_when_asked(tmp_path) -> None:
    path = tmp_path / "nan.blk"
    path.write_text(NAN)
    quiet = blockc_cli("run", str(path), "--duration", "2s", "--out", str(tmp_path / "a.npz"))
    assert quiet.returncode == 0, quiet.stderr  # states only: r's NaN goes by
    assert np.isnan(np.load(tmp_path / "a.npz")["r"][-1])
    out = blockc_cli("run", str(path), "--duration", "2s", "--check-finite", "all", "--out",
                     str(tmp_path / "b.npz"))
    assert out.returncode == 1
    assert (f"{path}:4:3: error: the output of EXPR 'r' became non-finite at t = 1.001 s "
            "(frame 1001); the log up to and with that frame is kept") in out.stderr
    log = np.load(tmp_path / "b.npz")
    assert log["t"][-1] == 1001 * 1e-3 and np.isnan(log["r"][-1]) and not np.isnan(log["r"][-2])


def test_checking_every_signal_changes_no_number(spring_pi) -> None:
    checked = blockc.compile_file(EXAMPLES / "spring_pi.blk", check_finite="all")
    assert len(checked.generated.checks) > len(spring_pi.generated.checks)
    np.testing.assert_array_equal(checked.run(1.0).data, spring_pi.run(1.0).data)
    with pytest.raises(blockc.BlockcError, match="check_finite must be one of states, all"):
        blockc.compile_file(EXAMPLES / "spring_pi.blk", check_finite="some")


def test_a_mistyped_set_name_is_one_short_line() -> None:
    out = blockc_cli("check", str(ROOT / "models" / "engine" / "engine4.blk"), "--set",
                     "sped=2000rpm")
    assert out.returncode == 1
    assert out.stderr == ("blockc: error: unknown parameter 'sped' (did you mean 'speed', "
                          "'seed'?); the diagram has 411 parameters ('blockc dump FILE' lists "
                          "them)\n")


def test_a_few_parameters_are_listed() -> None:
    out = blockc_cli("check", str(EXAMPLES / "spring_pi.blk"), "--set", "kq=1")
    assert out.stderr.endswith("unknown parameter 'kq' (did you mean 'k'?); parameters: m, c, "
                               "k, kp, ki\n")


def test_help_names_what_check_and_run_take() -> None:
    for command in ("check", "run"):
        out = blockc_cli(command, "--help")
        assert "a .blk diagram file, or a scenario (.yaml)" in out.stdout, out.stdout
    assert "--check-finite {states,all}" in blockc_cli("run", "--help").stdout


def test_fast_math_is_close_and_still_stops_at_a_nan(tmp_path, spring_pi) -> None:
    """--fast-math: the compiler's looser rules, never those that would hide a NaN from the
    finiteness check (docs/semantics.md, "Fast math")."""
    from blockc.codegen.module import FAST_MATH, fast_math_literal

    fast = blockc.compile_file(EXAMPLES / "spring_pi.blk", fast_math=True)
    assert f"fastmath={fast_math_literal()})" in fast.source and "nnan" not in FAST_MATH
    a, b = spring_pi.run(10.0), fast.run(10.0)
    np.testing.assert_allclose(b["x"], a["x"], rtol=0, atol=1e-9)
    path = tmp_path / "nan.blk"
    path.write_text("diagram nan\n  frame 1 ms\n  y = INT(sqrt(0.5 - TIME()), ic = 0)\n"
                    "  log y\nend\n")
    messages = []
    for fast_math in (False, True):  # the same fault, the same frame, the same message
        with pytest.raises(blockc.SimulationError) as info:
            blockc.compile_file(path, fast_math=fast_math).run(1.0)
        messages.append(str(info.value))
    assert messages[0] == messages[1] and "became non-finite at t = 0.501 s" in messages[0]
