"""Numbers beyond what a double holds, unit exponents and frame counts beyond any run: each a
located error, never Python's OverflowError or its limit on the digits of an integer."""

from __future__ import annotations

import pytest

import blockc

LONG = "9" * 5000  # more digits than Python converts from text to an int


def _error(tmp_path, body: str) -> blockc.BlockcError:
    path = tmp_path / "d.blk"
    path.write_text(f"diagram d\n{body}\n  log x\nend\n")
    with pytest.raises(blockc.BlockcError) as info:
        blockc.check(path)
    return info.value


@pytest.mark.parametrize("body, where, message", [
    ("  x = 1e400", "2:7", "this number is out of range: it is not finite"),
    ("  x = 2 km^400", "2:9", "the exponent of 'km' in 'km^400' is out of range: a unit's "
                              "exponent is at most 24"),
    (f"  x = 1 m^{LONG}", "2:9", "(5002 characters)' is out of range"),
    ("  x = 1e300 km^24", "2:7", "1e+300 km^24 is out of range: in SI units it is not a finite"),
    ("  every 1e300 frames\n    x = DELAY(x + 1)\n  end", "2:9",
     "every is at most 9007199254740992 frames (2^53), got 1e+300"),
    ("  every 1e300 s\n    x = DELAY(x + 1)\n  end", "2:9",
     "every 1e+300 s is 1e+304 frames of 0.0001 s; it is at most 9007199254740992 frames"),
    ("  frame 1e-320 us\n  x = TIME()", "2:9", "frame must be a positive time, got 0.0"),
])
def test_a_number_out_of_range_is_located(tmp_path, body, where, message) -> None:
    err = _error(tmp_path, body)
    assert str(err).startswith(f"{tmp_path / 'd.blk'}:{where}: "), str(err)
    assert message in err.message, err.message


def test_a_long_line_is_shown_around_its_caret(tmp_path) -> None:
    """A 5000-character line is not printed whole under its message."""
    err = _error(tmp_path, f"  x = 1 m^{LONG}")
    line, caret = err.render().splitlines()[1:3]
    assert len(line) < 120 and line.endswith("...") and "m^999" in line
    assert caret.index("^") == line.index("m^")
