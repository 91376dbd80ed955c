"""The summary's windows follow the scenario's parameters (blockc/scenario/windows.py)."""

from __future__ import annotations

import pytest

from blockc.errors import BlockcError
from blockc.scenario import load as scenario
from blockc.scenario.windows import bounds_of, check_bounds, resolved
from tests.conftest import ROOT

DEFAULTS = {"ctl.up_start": 10.0, "ctl.up_end": 20.0, "ctl.down_start": 35.0,
            "ctl.down_end": 50.0}


def test_the_torque_ramps_windows_follow_a_moved_ramp() -> None:
    scn = scenario.load(ROOT / "scenarios" / "torque_ramp.yaml")
    as_written = resolved(scn.summary, DEFAULTS, scn.params)
    assert as_written["rise"] == [10.0, 20.0]
    assert as_written["holds"] == [[5.0, 10.0], [25.0, 35.0], [55.0, 60.0]]
    moved = resolved(scn.summary, DEFAULTS, {**scn.params, "ctl.up_start": "5 s",
                                             "ctl.up_end": 8000.0 * 1e-3})
    assert moved["rise"] == [5.0, 8.0]
    assert moved["holds"] == [[5.0, 5.0], [13.0, 35.0], [55.0, 60.0]]


def _scenario(tmp_path, summary: str):
    for name in ("plant.blk", "ctl.blk"):
        (tmp_path / name).write_text("diagram d\n  x = 1\n  log x\nend\n")
    (tmp_path / "s.yaml").write_text(
        "name: s\nplant: plant.blk\ncontroller: ctl.blk\nduration: 1 s\nlog: [ctl.x]\n"
        f"outputs:\n  dir: out\nsummary:\n  demand: ctl.x\n  response: ctl.x\n{summary}")
    return tmp_path / "s.yaml"


@pytest.mark.parametrize("line, where, message", [
    ("  rise: [1]\n", "11:9", "'rise' is a window [from, to]: two times or parameters"),
    ("  rise: [1, 2 kg]\n", "11:13", "a window's end must be a time, got '2 kg'"),
    ("  rise: [1, ctl.x + 2 furlongs]\n", "11:13", "a window's end must be a time or a "
                                                   "parameter: unknown unit 'furlongs'"),
    ("  rise: [1, .nan]\n", "11:13", "a window's end must be finite"),
    ("  holds: 5\n", "11:10", "'holds' is a list of windows [from, to]"),
    ("  holds: [[1, true]]\n", "11:15", "a window's end must be a time (as 10 or '10 s')"),
])
def test_a_bad_window_is_located_at_its_end(tmp_path, line, where, message) -> None:
    path = _scenario(tmp_path, line)
    with pytest.raises(BlockcError) as info:
        scenario.load(path)
    assert str(info.value).startswith(f"{path}:{where}: {message}"), str(info.value)


def test_an_unknown_parameter_in_a_window_is_located_with_a_suggestion(tmp_path) -> None:
    path = _scenario(tmp_path, "  rise: [ctl.up_strat, 20]\n")
    scn = scenario.load(path)
    with pytest.raises(BlockcError) as info:
        check_bounds(bounds_of(scn.summary), DEFAULTS)
    assert str(info.value).startswith(f"{path}:11:10: unknown parameter 'ctl.up_strat' in a "
                                      "summary window (did you mean 'ctl.up_start'")
