"""I/O blocks: converters, digital lines, the images, safe values, channel checks."""

from __future__ import annotations

import numpy as np
import pytest

import blockc
from tests.elab.test_tasks import errors_of

IO = """
diagram io
  frame 1 ms
  p = ADC(ch = 3, range = 10 V, bits = 12, scale = 2.0, offset = 1.0)
  ideal = ADC(3, bits = 0)
  uni = ADC(4, range = 5 V, bits = 4, polarity = unipolar)
  sw = DIN(ch = 1)
  cmd = IF(sw, p, 0)
  v = DAC(cmd, ch = 0, range = 5 V, bits = 8, safe = -1)
  lamp = DOUT(sw, ch = 2, safe = high)
  log p, ideal, uni, sw, v, lamp
end
"""


@pytest.fixture(scope="module")
def io() -> blockc.Program:
    return blockc.compile_string(IO, "io.blk")


def _quantize(v: float, lo: float, hi: float, bits: int) -> float:
    lsb = (hi - lo) / 2**bits
    v = min(max(v, lo), hi)
    return lo + lsb * min(max(np.floor((v - lo) / lsb), 0), 2**bits - 1)


@pytest.mark.parametrize("volts", [1.2345, -3.3, 0.0, 9.9999, 25.0, -25.0])
def test_adc_saturates_quantizes_and_scales(io, volts: float) -> None:
    r = io.run(0.001, inputs={"AI3": volts, "AI4": volts, "DI1": 1})
    assert r["ideal"][-1] == min(max(volts, -10.0), 10.0)  # ideal: no codes, same range
    assert r["p"][-1] == 2.0 * _quantize(volts, -10, 10, 12) + 1.0
    assert r["uni"][-1] == _quantize(volts, 0, 5, 4)
    # the DAC converts back and quantizes again on its own range
    assert r["v"][-1] == _quantize(r["p"][-1], -5, 5, 8)
    assert r.outputs == {"AO0": r["v"][-1], "DO2": 1.0}


def test_digital_lines(io) -> None:
    r = io.run(0.001, inputs={"AI3": 2.0})
    assert r["sw"][-1] == 0 and r["lamp"][-1] == 0 and r["v"][-1] == 0.0
    assert r.outputs["DO2"] == 0.0


def test_a_fault_writes_the_safe_outputs() -> None:
    text = IO.replace("  log p", "  x = INT(1 / (TIME() - 0.002))\n  log p")
    p = blockc.compile_string(text, "io_fault.blk")
    with pytest.raises(blockc.SimulationError) as info:
        p.run(0.01, inputs={"AI3": 1.0, "DI1": 1})
    # the DAC's safe value -1 on its 8-bit +-5 V range, the lamp's safe level high
    out = info.value.result.outputs
    assert out == {"AO0": _quantize(-1.0, -5, 5, 8), "DO2": 1.0}


def test_bad_input_names_are_clear(io) -> None:
    with pytest.raises(blockc.BlockcError, match="expected AI0..AI63"):
        io.run(0.001, inputs={"AI99": 1})
    with pytest.raises(blockc.BlockcError, match="expected a number"):
        io.run(0.001, inputs={"AI1": "high"})


@pytest.mark.parametrize(("line", "col", "words"), [
    ("y = ADC(ch = 64)", 16, ["at most 63"]),
    ("y = ADC(ch = -1)", 16, ["at least 0"]),
    ("y = ADC(ch = 1.5)", 16, ["whole number"]),
    ("y = ADC(1, bits = 30)", 21, ["at most 24"]),
    ("y = ADC(1, range = 3 s)", 22, ["expects a voltage"]),
    ("y = DAC(1, ch = 2)\n  z = DAC(2, ch = 2)", 7, ["AO2 is written by two blocks"]),
    ("y = DOUT(1 > 0, ch = 0)\n  z = DOUT(true, ch = 0)", 7, ["DO0 is written by two blocks"]),
    ("y = DOUT(3, ch = 0)", 12, ["must be a condition"]),
])
def test_bad_io_arguments(line: str, col: int, words: list[str]) -> None:
    errors = errors_of(f"diagram d\n  {line}\nend\n")
    assert len(errors) == 1, [e.message for e in errors]
    err = errors[0]
    assert err.span.col == col, err.render()
    for w in words:
        assert w in err.message


def test_two_readers_of_one_input_are_fine() -> None:
    assert errors_of("diagram d\n  a = ADC(1)\n  b = ADC(1, bits = 8)\nend\n") == []


def test_adc_range_checked_at_run_time(io) -> None:
    with pytest.raises(blockc.BlockcError, match="range must be positive"):
        blockc.compile_string(IO.replace("range = 10 V", "range = rg").replace(
            "frame 1 ms", "frame 1 ms\n  param rg = 10"), "io_rg.blk").run(0.001, params={"rg": 0})


def test_cli_input_option(tmp_path) -> None:
    import subprocess
    import sys

    model = tmp_path / "io.blk"
    model.write_text(IO)
    out = subprocess.run([sys.executable, "-m", "blockc", "run", str(model), "--duration", "1ms",
                          "--input", "AI3=1.5", "--input", "DI1=1", "--log", "ideal,sw"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "ideal = 1.5, sw = 1" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "blockc", "run", str(model), "--input", "AX1=2"],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 1 and "expected AI0..AI63" in bad.stderr
