"""Channel maps (blockc/channel_map.py, docs/io.md): a diagram's channels to a unit's, with
calibration; every mistake at its line and column."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from blockc.backends.hw import channel_map
from tests.conftest import assert_error_at

GOOD = """unit: rig-a
inputs:
  AI0: {from: AI3, gain: 2.0, offset: -1}
  DI0: {from: DI5, invert: true}
outputs:
  AO0: {to: AO2, gain: 0.5, offset: 0.25}
  DO1: {to: DO7}
"""


def _load(tmp_path: Path, text: str) -> channel_map.ChannelMap:
    path = tmp_path / "map.yaml"
    path.write_text(text)
    return channel_map.load(path)


def test_inputs_and_outputs_are_moved_and_calibrated(tmp_path) -> None:
    m = _load(tmp_path, GOOD)
    assert m.unit == "rig-a"
    unit = np.zeros(128)
    unit[3], unit[64 + 5], unit[1] = 1.5, 1.0, 4.0
    d = m.to_diagram(unit)
    assert d[0] == 2.0 * 1.5 - 1  # calibrated
    assert d[64] == 0.0  # DI0 <- DI5, inverted
    assert d[1] == 4.0  # an unnamed channel: the unit's channel of the same name
    img = np.zeros(128)
    img[0], img[2], img[64 + 1], img[5] = 4.0, 9.0, 1.0, 3.0
    out = m.to_unit(img)
    assert out[2] == 0.5 * 4.0 + 0.25  # AO0 -> AO2
    assert out[0] == 0.0  # nobody drives the unit's AO0 now
    assert out[64 + 7] == 1.0 and out[64 + 1] == 0.0  # DO1 -> DO7
    assert out[5] == 3.0  # unnamed: the same channel
    # the diagram's own AO2 would collide with AO0's new place: it is not sent
    assert m.out_dst[2] == -1


def test_the_identity_map_changes_nothing() -> None:
    m = channel_map.identity()
    img = np.concatenate([np.linspace(-9, 9, 64), np.tile([0.0, 1.0], 32)])
    np.testing.assert_array_equal(m.to_diagram(img), img)
    np.testing.assert_array_equal(m.to_unit(img), img)


@pytest.mark.parametrize("old, new, where, message", [
    ("unit: rig-a", "uint: rig-a", "1:1", "unknown key 'uint' in the channel map (did you "
                                         "mean 'unit'?)"),
    ("  AI0: {from: AI3", "  AI70: {from: AI3", "3:3", "input 'AI70' is not a channel"),
    ("  AI0: {from: AI3", "  AO0: {from: AI3", "3:3", "input 'AO0' must be AIn or DIn"),
    ("{from: AI3, gain: 2.0", "{from: DI3, gain: 2.0", "3:15", "from 'DI3' must be AIn"),
    ("gain: 2.0,", "gain: 0,", "3:26", "gain must be a number other than 0, got 0"),
    ("offset: -1}", "offset: low}", "3:39", "offset must be a number, got 'low'"),
    ("{from: DI5, invert: true}", "{from: DI5, invert: maybe}", "4:28",
     "invert must be true or false"),
    ("{from: DI5, invert: true}", "{from: DI5, gain: 2}", "4:20", "a digital line has no gain"),
    ("{to: AO2, gain: 0.5, offset: 0.25}", "{to: AO2, invert: true}", "6:18",
     "invert is for digital lines"),
    ("  DO1: {to: DO7}", "  DO1: {to: DO7}\n  DO2: {to: DO7}", "8:13",
     "the unit's channel 'DO7' is already driven (line 7)"),
    ("  DO1: {to: DO7}", "  DO1: {to: DO7, gain: 1}", "7:18", "a digital line has no gain"),
    ("  DO1: {to: DO7}", "  DO1: {invert: true}", "7:8", "outputs.DO1: missing 'to'"),
    ("  DO1: {to: DO7}", "  DO1: {to: DO7, speed: 3}", "7:18", "unknown key 'speed'"),
    # numbers no float holds, and a channel number too long for Python's int from text
    ("gain: 2.0,", "gain: .nan,", "3:26", "gain must be a finite number, got nan"),
    ("gain: 2.0,", "gain: " + "9" * 400 + ",", "3:26", "gain must be a finite number, got 999"),
    ("offset: -1}", "offset: -.inf}", "3:39", "offset must be a finite number, got -inf"),
    ("{from: AI3", "{from: AI" + "9" * 5000, "3:15", "(5002 characters)' is not a channel"),
])
def test_each_mistake_is_located(tmp_path, old, new, where, message) -> None:
    assert old in GOOD
    path = tmp_path / "map.yaml"
    path.write_text(GOOD.replace(old, new))
    assert_error_at(channel_map.load, path, where, message)
