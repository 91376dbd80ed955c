"""`blockc profile` (blockc/profiling.py, codegen/profile.py): an instrumented kernel that reads
the cycle counter after every block, its time shared out by block, instance, definition, family
and phase."""

from __future__ import annotations

import matplotlib.image
import numpy as np
import pytest

import blockc
from blockc.codegen.profile import VIEWS
from blockc.profiling import profile_program
from tests.cli.test_cli import blockc_cli

# one block far dearer than the others: thirty transcendental calls in a chain
HEAVY = "u" + "".join(f" + exp(sin(u * {k}.1) * 0.01)" for k in range(30))
DIAGRAM = f"""subsystem cheap
  input u
  output y
  y = u + 1
end
diagram prof
  frame 1 ms
  u = INT(1, ic = 0)
  heavy = LIMIT({HEAVY}, -1e9, 1e9)   # a block: its input computed in its own lines
  a = cheap(u)
  b = cheap(heavy)
  up = u > 0.5                     # a condition: a block whose output is a bool
  c = IF(up, a, b)
  log heavy, b, c
end
"""


@pytest.fixture(scope="module")
def found(tmp_path_factory):
    path = tmp_path_factory.mktemp("prof") / "prof.blk"
    path.write_text(DIAGRAM)
    # (100,000 frames: 60 ms of the dear block's work, so that a preemption of the process,
    # a few ms charged to whichever block it interrupts, cannot outweigh it)
    return path, profile_program(path, 100.0)


def test_the_dear_block_takes_most_of_the_frame(found) -> None:
    _, prof = found
    rows = {r.name: r for r in prof.rows("block")}
    assert rows["heavy"].share > 0.5, prof.table("block")
    assert rows["heavy"].share > 10 * rows["a.y"].share
    assert rows["heavy"].marks_per_frame == 1.0 and rows["u"].marks_per_frame >= 1.0


@pytest.mark.parametrize("view", sorted(VIEWS))
def test_every_view_shares_out_the_whole_frame(found, view) -> None:
    _, prof = found
    rows = prof.rows(view)
    assert sum(r.share for r in rows) == pytest.approx(1.0)
    assert sum(r.us_per_frame for r in rows) == pytest.approx(prof.us_per_frame)
    assert [r.share for r in rows] == sorted((r.share for r in rows), reverse=True)


def test_the_views_group_by_what_they_say(found) -> None:
    _, prof = found
    assert {"a", "b", "(top level)"} <= {r.name for r in prof.rows("instance")}
    assert {"cheap", "prof"} <= {r.name for r in prof.rows("subsystem")}
    assert {"INT", "EXPR"} <= {r.name for r in prof.rows("family")}
    assert {"outputs", "stages", "log", "frame", "checks"} <= {r.name for r in prof.rows("phase")}
    with pytest.raises(blockc.BlockcError, match="unknown view 'blocks'; choose one of"):
        prof.rows("blocks")


def test_the_instrumented_kernel_computes_the_same_numbers(found) -> None:
    path, _ = found
    plain = blockc.compile_file(path).run(1.0)
    timed = blockc.program.Program(path, profile=True).run(1.0)
    np.testing.assert_array_equal(plain.data, timed.data)
    cycles, marks = timed.profile
    assert (cycles >= 0).all() and marks.min() >= 0 and marks.max() >= 1001


def test_the_command_prints_the_table_and_draws_it(found, tmp_path) -> None:
    path, _ = found
    out = blockc_cli("profile", str(path), "--by", "block", "--top", "3", "--out",
                     str(tmp_path / "p.png"), "--duration", "100s")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].startswith("prof: ") and "by block" in lines[0]
    assert lines[2].split()[0] == "heavy"
    assert lines[5].startswith("(") and "more)" in lines[5]  # three rows, then the rest
    assert "by phase of the frame" in out.stdout
    assert out.stdout.endswith(f"wrote {tmp_path}/p.png\n")
    assert matplotlib.image.imread(tmp_path / "p.png").shape[2] in (3, 4)


@pytest.mark.parametrize("args, message", [
    (["--top", "0"], "--top must be a whole number >= 1, got 0"),
    (["--out", "p.svg"], "--out must name a .png file, got 'p.svg'"),
    (["--by", "blocks"], "invalid choice: 'blocks'"),
])
def test_bad_options_are_refused(found, args, message) -> None:
    path, _ = found
    out = blockc_cli("profile", str(path), *args)
    assert out.returncode != 0 and message in out.stderr, out.stderr


def test_a_scenario_is_profiled_as_its_system(parts, tmp_path) -> None:
    """`blockc profile SCENARIO`: the plant and the controller in one kernel, their blocks under
    their parts' names."""
    (tmp_path / "s.yaml").write_text(
        "name: small\nplant: plant.blk\ncontroller: ctl.blk\nduration: 60 s\n"
        "log: [ctl.u, plant.x]\noutputs:\n  dir: out\n")
    out = blockc_cli("profile", str(tmp_path / "s.yaml"), "--by", "block", "--duration", "1s")
    assert out.returncode == 0, out.stderr
    names = {line.split()[0] for line in out.stdout.splitlines()[2:] if line.strip()}
    assert any(n.startswith("plant.") for n in names) and any(n.startswith("ctl.") for n in names)
    assert "(1001 frames profiled" in out.stdout.splitlines()[0]  # the frame of 1 ms, 1 s


def test_method_reaches_the_profiled_system(parts, tmp_path) -> None:
    """`--method rk4` profiles the system as rk4 integrates it: its stages re-evaluate the
    plant's continuous path (the plant's own method, euler, does not)."""
    (tmp_path / "s.yaml").write_text(
        "name: small\nplant: plant.blk\ncontroller: ctl.blk\nduration: 60 s\n"
        "log: [ctl.u, plant.x]\noutputs:\n  dir: out\n")

    def stages(*extra: str) -> list[str]:
        out = blockc_cli("profile", str(tmp_path / "s.yaml"), "--by", "phase", "--duration",
                         "0.2s", *extra)
        assert out.returncode == 0, out.stderr
        return [line for line in out.stdout.splitlines() if line.startswith("stages")]

    (euler,), (rk4,) = stages(), stages("--method", "rk4")
    # blocks per frame in the stages: the derivatives, and with rk4 the path three times more
    assert float(rk4.split()[-1]) > float(euler.split()[-1])
