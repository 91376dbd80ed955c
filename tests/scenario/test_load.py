"""Scenario files (blockc/scenario.py): the shipped one loads, and each kind of mistake is one
message naming the file, the line and the column of the key."""

from __future__ import annotations

from pathlib import Path

import pytest

import blockc
from blockc.scenario import load as scenario
from tests.cli.test_cli import blockc_cli
from tests.conftest import ROOT, assert_error_at

GOOD = """name: ramp
plant: {plant}
controller: {ctl}
backend: sim
duration: 2 s
frame: 100 us
params:
  plant.bus: 1
  ctl.t_hi: 50 ftlbf
seeds: [1, 2]
seed_param: plant.seed
log: [ctl.torque, "plant.cyl[*].p"]
decimate: 10
outputs:
  dir: out
  plot: ramp.png
"""


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "s.yaml"
    path.write_text(text.format(plant=ROOT / "models" / "engine" / "engine4.blk",
                                ctl=ROOT / "controllers" / "engine_ctl.blk"))
    return path


def test_the_torque_ramp_scenario_loads() -> None:
    s = scenario.load(ROOT / "scenarios" / "torque_ramp.yaml")
    assert s.name == "torque_ramp" and s.backend == "sim" and s.duration == 60.0
    assert s.frame == pytest.approx(1e-4) and s.seeds == list(range(1, 12))
    assert s.plant == ROOT / "models" / "engine" / "engine4.blk"
    assert s.params["plant.bus"] == 1 and s.seed_param == "plant.seed"


def test_a_good_file(tmp_path) -> None:
    s = scenario.load(_write(tmp_path, GOOD))
    assert s.params == {"plant.bus": 1, "ctl.t_hi": "50 ftlbf"}
    assert s.out_dir == (tmp_path / "out").resolve() and s.plot == "ramp.png"


@pytest.mark.parametrize("old, new, where, message", [
    ("duration: 2 s", "duraton: 2 s", "5:1", "unknown key 'duraton' in the scenario (did you "
                                             "mean 'duration'?)"),
    ("duration: 2 s\n", "", "1:1", "missing key 'duration'"),
    ("duration: 2 s", "duration: 2 kg", "5:11", "'duration' must be a time, as '60 s', got "
                                                "'2 kg'"),
    ("duration: 2 s", "duration: -1 s", "5:11", "'duration' must be a positive time"),
    ("backend: sim", "backend: fpga", "4:10", "unknown backend 'fpga'; this version has sim, "
                                              "udp, shm"),
    ("backend: sim", "backend: sim\nlink: {{realtime: true}}", "5:7",
     "'link' is for the hardware backends (backend: udp or shm)"),
    ("backend: sim", "backend: udp\nlink: {{watchdog: -1}}", "5:18",
     "'watchdog' must be a whole number of frames >= 0"),
    ("backend: sim", "backend: udp\nlink: {{realtime: 1}}", "5:18",
     "'realtime' must be true or false"),
    ("backend: sim", "backend: udp\nlink: {{timeout: 2 kg}}", "5:17", "'timeout' must be a time"),
    ("backend: sim", "backend: sim\ninitial_state: none.npz", "5:16",
     "'initial_state': no such file"),
    ("backend: sim", "backend: udp\ninitial_state: s.yaml", "5:16",
     "'initial_state' is for the sim backend"),
    ("backend: sim", "backend: udp\nlink: {{rate: 1}}", "5:8", "unknown key 'rate' in link"),
    ("seeds: [1, 2]", "seeds: [1, two]", "10:8", "'seeds' must be a list of whole numbers"),
    ("seed_param: plant.seed\n", "", "10:8", "'seeds' needs 'seed_param'"),
    ("  plot: ramp.png", "  plot: ramp.jpg", "16:9", "it must end in .png, got 'ramp.jpg'"),
    ("  dir: out\n", "", "15:3", "missing key 'dir' in outputs"),
    ("  plant.bus: 1", "  plant.bus: [1]", "8:14", "parameter 'plant.bus': a number or a "
                                                   "quantity"),
    ("decimate: 10", "decimate: 0", "13:11", "'decimate' must be a whole number >= 1"),
    ("decimate: 10", "decimate: 99999999999999999999", "13:11", "(and at most 2^53)"),
    ("seeds: [1, 2]", "seeds: [1, 99999999999999999999]", "10:8", "at most 2^53"),
    ("  plant.bus: 1", "  plant.bus: " + "9" * 400, "8:14", "is not a finite number"),
    ("duration: 2 s", "duration: " + "9" * 400, "5:11", "'duration' must be a finite time, "
                                                        "got 9999"),
    ("duration: 2 s", "duration: .inf", "5:11", "'duration' must be a finite time, got inf"),
    ("duration: 2 s", "duration: 1e999 s", "5:11", "'1e999' is out of range: not a finite "
                                                   "number"),
    ("frame: 100 us", "frame: " + "9" * 400, "6:8", "'frame' must be a finite time"),
    ("backend: sim", "backend: udp\nlink: {{watchdog: 99999999999999999999}}", "5:18",
     "(and at most 2^53)"),
    ("log: [ctl.torque, \"plant.cyl[*].p\"]", "log: ctl.torque", "12:6",
     "'log' must be a list of signal names"),
    ("frame: 100 us", "frame: 100 us\nframe: 1 ms", "7:1", "key 'frame' is given twice"),
    ("duration: 2 s", "duration: [2 s", "6:6", "invalid YAML"),
    ("plant: {plant}", "plant:", "2:7", "'plant' must be text"),
    ("  dir: out", '  dir: "o\\0x"', "15:8", "the dir name 'o\\0x' holds a NUL character"),
])
def test_each_mistake_is_located(tmp_path, old, new, where, message) -> None:
    assert old in GOOD
    path = _write(tmp_path, GOOD.replace(old, new))
    assert_error_at(scenario.load, path, where, message)


def test_a_missing_diagram_is_named(tmp_path) -> None:
    path = _write(tmp_path, GOOD.replace("plant: {plant}", "plant: nowhere.blk"))
    with pytest.raises(blockc.BlockcError, match=r"s\.yaml:2:8: 'plant': no such file .*nowhere"):
        scenario.load(path)


def test_the_cli_reports_a_bad_scenario_without_a_traceback(tmp_path) -> None:
    path = _write(tmp_path, GOOD.replace("backend: sim", "backend: hw"))
    out = blockc_cli("run", str(path))
    assert out.returncode == 1
    # located as a .blk error is: file:line:col, the line, a caret under the value
    assert out.stderr.strip() == (f"{path}:4:10: error: unknown backend 'hw'; this "
                                  "version has sim, udp, shm\n"
                                  "    4 | backend: hw\n"
                                  "      |          ^^")


def test_the_command_line_can_move_a_scenario_to_a_hardware_backend(tmp_path) -> None:
    """`--backend udp` and `--realtime` apply to a scenario; where they cannot, one message."""
    path = _write(tmp_path, GOOD)
    out = blockc_cli("run", str(path), "--realtime")
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert out.stderr.strip() == ("blockc: error: --realtime is for the hardware backends "
                                  "(--backend udp or shm)")
    unplugged = _write(tmp_path, GOOD.replace("backend: sim", "backend: sim\ndisconnect: "
                                                              "[ctl.AI2]"))
    out = blockc_cli("run", str(unplugged), "--backend", "udp")
    assert out.returncode == 1
    assert out.stderr.strip() == (f"blockc: error: {unplugged}: 'disconnect' is a wiring fault "
                                  "the sim backend simulates; it cannot run on the udp backend")


def test_a_scenario_saved_as_utf16_is_named_as_such(tmp_path) -> None:
    path = tmp_path / "s.yaml"
    path.write_bytes("name: x\n".encode("utf-16"))
    with pytest.raises(blockc.BlockcError, match="is UTF-16 text: save it as UTF-8"):
        scenario.load(path)
