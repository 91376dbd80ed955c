"""What bench/fuzz.py found, each input pinned to its message and position (the inputs are the
fuzzer's, reduced by hand)."""

from __future__ import annotations

import pytest

import blockc
from blockc.backends.hw import channel_map
from blockc.scenario import load as scenario


def _diagram_error(tmp_path, data: bytes) -> str:
    path = tmp_path / "d.blk"
    path.write_bytes(data)
    with pytest.raises(blockc.BlockcError) as info:
        blockc.check(path)
    return str(info.value).replace(str(path), "d.blk")


@pytest.mark.parametrize("data, message", [
    (b"", "d.blk:1:1: this file defines no diagram (it is empty); a file to run needs "
          "'diagram NAME ... end'"),
    (b'import "lib.blk"\n', "d.blk:1:1: this file defines no diagram (only imports)"),
    (b"\xfe\xff", "d.blk:1:1: this diagram file is UTF-16 text: save it as UTF-8"),
    # a second definition of an instance's name: reported once, not an AssertionError
    (b"subsystem c\nend\ndiagram d\n  v = c()\n  v = 1\nend\n", "d.blk:5:3: 'v' is defined "
                                                                 "twice"),
    # a block call as a parameter's value, before or after the parameter it reads: not a
    # KeyError, and not the name of an internal node
    (b"diagram d\n  param p = STEP(a), a = 1\nend\n",
     "d.blk:2:13: parameter 'p' must be a constant expression; STEP(...) is a block"),
    (b"diagram d\n  param a = 1, p = STEP(a)\nend\n",
     "d.blk:2:20: parameter 'p' must be a constant expression; STEP(...) is a block"),
])
def test_a_diagram_the_fuzzer_broke_is_a_located_error(tmp_path, data, message) -> None:
    (tmp_path / "lib.blk").write_text("subsystem s\n  input u\n  output y\n  y = u\nend\n")
    assert _diagram_error(tmp_path, data).startswith(message)


@pytest.mark.parametrize("value, where, message", [
    ("!m", "1:7", "this value is not plain YAML data: could not determine a constructor for the "
                  "tag '!m'"),
    ("!!python/name:os.system", "1:7", "this value is not plain YAML data"),
    ("9" * 4301, "1:7", "this value cannot be read: '9999"),
    ("!!int x", "1:7", "this value cannot be read: 'x' (not a whole number within range)"),
    ("!!timestamp x", "1:7", "this value cannot be read: 'x' (not a date)"),
])
def test_a_yaml_value_that_is_not_plain_data_is_located(tmp_path, value, where, message) -> None:
    path = tmp_path / "map.yaml"
    path.write_text(f"unit: {value}\n")
    with pytest.raises(blockc.BlockcError) as info:
        channel_map.load(path)
    assert str(info.value).startswith(f"{path}:{where}: {message}"), str(info.value)


def test_a_tagged_scenario_parameter_and_a_too_long_file_name_are_located(tmp_path) -> None:
    path = tmp_path / "s.yaml"
    path.write_text("name: n\nplant: p.blk\ncontroller: c.blk\nduration: 1 s\nparams:\n t: !m\n"
                    "log: [x]\noutputs: {dir: o}\n")
    with pytest.raises(blockc.BlockcError) as info:
        scenario.load(path)
    assert str(info.value).startswith(f"{path}:6:5: this value is not plain YAML data")
    path.write_text("name: n\nplant: " + "a" * 256 + "\ncontroller: c\nduration: 1 s\n"
                    "log: [x]\noutputs: {dir: o}\n")
    with pytest.raises(blockc.BlockcError) as info:
        scenario.load(path)
    assert str(info.value).startswith(f"{path}:2:8: 'plant': File name too long: ")
