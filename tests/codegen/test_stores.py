"""The stores of a for loop's rows (codegen/stores.py): a row that the function
reads anywhere is stored in every frame; a row only the log reads, in a logged frame only, and
never in a Runge-Kutta stage."""

from __future__ import annotations

import re

from blockc.build.front import Options, compile_front
from blockc.codegen.emitter import Emitter
from blockc.codegen.stores import STORE_MARK, resolve_stores

LOGGED, STAGE = STORE_MARK.format(phase="logged"), STORE_MARK.format(phase="stage")


def _resolved(*lines: str) -> list[str]:
    e = Emitter()
    e("for i in range(4):")
    with e.indent():
        e(*lines)
    resolve_stores([e], "log_now")
    return [line.strip() for line in e.lines[1:]]


def test_a_row_read_anywhere_is_stored_in_every_frame_and_stage() -> None:
    assert _resolved("o1 = 2.0", f"s1[i] = o1{LOGGED}", "x = s1[2]",
                     f"s1[i] = o1{STAGE}") == ["o1 = 2.0", "s1[i] = o1", "x = s1[2]",
                                               "s1[i] = o1"]


def test_an_augmented_store_reads_its_row() -> None:
    assert _resolved(f"s1[i] = o1{LOGGED}", "s1[i] += 1.0")[0] == "s1[i] = o1"


def test_a_row_only_stored_is_stored_in_logged_frames_and_not_in_a_stage() -> None:
    assert _resolved("o1 = 2.0", f"s1[i] = o1{LOGGED}", "o2 = o1 + 1.0", f"s1[i] = o1{STAGE}",
                     "s2[i] = o2", "y = s2[0]") == [
        "o1 = 2.0", "if log_now: s1[i] = o1", "o2 = o1 + 1.0", "s2[i] = o2", "y = s2[0]"]


def _source(**options) -> str:
    from tests.passes.test_replication import CYL

    return compile_front((CYL, "engine.blk"), {}, Options(**options)).generated.source


def _stores(source: str) -> list[str]:
    return sorted(line.strip() for line in source.splitlines()
                  if re.fullmatch(r"\s*(if countdown == 0: )?s\d+\[i\] = o\d+", line))


def test_a_served_kernel_stores_every_row_in_every_frame() -> None:
    """Its samples read any signal at any frame: its stores are not marked, and not guarded."""
    plain, served = _source(live=False), _source(live=True)
    assert "if countdown == 0: s" in plain and "(store:" not in plain
    assert "if countdown == 0: s" not in served and "(store:" not in served


def test_a_profiled_kernel_stores_the_rows_the_real_kernel_stores() -> None:
    """`blockc profile` times the frame's own stores: its marks read a block's local output,
    not the row (which would keep every row's store)."""
    plain = _stores(_source())
    assert plain == _stores(_source(profile=True))
    assert any(line.startswith("if countdown == 0: ") for line in plain)
