"""`blockc check SCENARIO.yaml` (blockc/scenario/check.py): the scenario, both diagrams and the
system, in seconds and without machine code; each mistake at its key."""

from __future__ import annotations

import pytest

from blockc.errors import BlockcError
from blockc.scenario.check import check_scenario
from tests.cli.test_cli import blockc_cli
from tests.conftest import ROOT

TORQUE_RAMP = ROOT / "scenarios" / "torque_ramp.yaml"


def test_the_torque_ramp_checks_with_both_diagrams() -> None:
    out = blockc_cli("check", str(TORQUE_RAMP))
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0].endswith("engine4.blk: ok: diagram 'engine4', 1070 blocks, 96 states, 411 "
                             "parameters, 846 on the continuous path, 1060 of known dimension "
                             "(units strict), compiled as one part")
    assert any("engine_ctl.blk: ok: diagram 'engine_ctl'" in line for line in lines)
    assert lines[-1] == (f"{TORQUE_RAMP}: ok: scenario 'torque_ramp', 11 runs of 60 s from the "
                         "operating point of torque_20.yaml on the sim backend, 28 signals "
                         "logged, 1427 blocks in the system")
    assert "numba" not in out.stderr


def _mutated(tmp_path, old: str, new: str):
    text = TORQUE_RAMP.read_text().replace("../", f"{ROOT}/").replace(
        "initial_state: torque_20.yaml", f"initial_state: {ROOT}/scenarios/torque_20.yaml")
    assert old in text
    path = tmp_path / "s.yaml"
    path.write_text(text.replace(old, new))
    return path


@pytest.mark.parametrize("old, new, where, message", [
    ("ctl.torque, ctl.throttle", "ctl.torqe, ctl.throttle", "22:19",
     "log: unknown signal 'ctl.torqe' (did you mean 'ctl.torque'"),
    ('"plant.cyl[*].phi"]', '"plant.cyl[*].phi in bar"]', "24:7",
     "log: 'plant.cyl[0].phi' is a number; it cannot be shown in bar (a pressure)"),
    ("seed_param: plant.seed", "seed_param: plant.sead", "21:13",
     "seed_param: unknown parameter 'plant.sead' (did you mean 'plant.seed'"),
    ("plot_signal: ctl.torque", "plot_signal: ctl.torq", "29:16",
     "outputs.plot_signal reads 'ctl.torq', which the scenario does not log"),
    ("rise: [ctl.up_start", "rise: [ctl.up_strat", "34:10",
     "unknown parameter 'ctl.up_strat' in a summary window"),
    ("ctl.up_end: 20 s", "ctl.up_end: 20 kg", "", "engine_ctl.blk:36:28: parameter up_end is a "
     "time, the value given for it a mass"),
    ("ctl.up_end: 20 s", "ctl.up_ed: 20 s", "17:14", "unknown parameter 'up_ed' (did you mean "
                                                      "'up_end'"),
])
def test_a_scenario_mistake_is_found_by_check_at_its_key(tmp_path, old, new, where,
                                                         message) -> None:
    path = _mutated(tmp_path, old, new)
    with pytest.raises(BlockcError) as info:
        check_scenario(path)
    text = str(info.value)
    if where:
        assert text.startswith(f"{path}:{where}: {message}"), text
    else:
        assert message in text, text


def test_a_bad_value_in_the_diagram_notes_the_scenarios_key(tmp_path) -> None:
    path = _mutated(tmp_path, "ctl.up_end: 20 s", "ctl.up_end: 20 kg")
    with pytest.raises(BlockcError) as info:
        check_scenario(path)
    assert [(n.message, n.span.line, n.span.col) for n in info.value.notes] == [
        ("the scenario gives ctl.up_end = 20 kg here", 17, 15)]
