"""CROSS on a wrapped scale (blocks/events.py): its events, and where in the frame each
happened (`frac`), are those of the definition (the change the short way round, the level ahead
of the previous value, each wrapped as x - w * floor(x / w)), computed here in plain Python
frame by frame: for small steps and steps of about half a period, the previous value at a
whole period, a thousandth of one and half of one from the level, over several periods,
backwards, for each direction."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc

W = 4 * math.pi  # 720 deg
LEVEL = 400 / 180 * math.pi

# Frame by frame values of the crossed signal: small steps up and down near the level, steps
# of about half a period either way, the previous value at 0, 0.001 w, 0.999 w, a quarter and
# a half period from the level, whole periods away, and a signal that is not wrapped at all
# (it grows past several periods, then goes back).
_near = [LEVEL - 0.02, LEVEL - 0.001, LEVEL + 0.003, LEVEL + 0.01, LEVEL - 0.004]
_edges = [LEVEL - f * W for f in (0.0, 0.001, 0.0009, 0.0011, 0.999, 0.9989, 0.9991, 0.5,
                                  0.25, 0.75)]
_edges += [LEVEL + f * W for f in (0.001, 0.0009, 0.0011, 0.999, 0.9991, 0.25, 0.75, 0.5)]
_jumps = [0.0, 0.499 * W, 0.4991 * W, 0.4989 * W, -0.499 * W + 1e-9, 0.2, 0.5 * W,
          -0.5 * W, 0.51 * W, 0.0]
SEQUENCE = (_near + [v for e in _edges for v in (e, e + 0.01, e - 0.01)]
            + list(np.cumsum(_jumps) + 1.0)
            + [LEVEL + n * W + s for n in (1, 2, 5, -3) for s in (-0.01, 0.005)]
            + list(np.linspace(0.0, 9 * W, 220)) + list(np.linspace(9 * W, 7.5 * W, 60)))


def _wrapped(x: float, w: float) -> float:
    return x - w * math.floor(x / w)


def _expected(xs: list[float], direction: str) -> tuple[list[int], list[float]]:
    """The frames the event fires at, and its frac there: the definition of docs/language.md
    (the change the short way round; the level ahead of the previous value)."""
    fired, fracs = [], []
    for k in range(1, len(xs)):
        xp = xs[k - 1]
        d = xs[k] - xp
        d = d - W * math.floor((d + 0.5 * W) / W)
        r = _wrapped(LEVEL - xp, W)
        rd = r - W
        if direction in ("up", "either") and d > 0.0 and 0.0 < r <= d:
            fired.append(k)
            fracs.append(r / d)
        elif direction in ("down", "either") and d < 0.0 and d <= rd < 0.0:
            fired.append(k)
            fracs.append(rd / d)
    return fired, fracs


@pytest.fixture(scope="module")
def program(tmp_path_factory) -> blockc.Program:
    """One diagram with a detector of each direction, fed the sequence frame by frame (a table
    read at whole frames: exactly its values)."""
    table = ", ".join(repr(float(v)) for v in SEQUENCE)
    frames = ", ".join(str(k) for k in range(len(SEQUENCE)))
    lines = ["diagram crossing", "  frame 1 ms",
             f"  x = TAB1(FRAME(), x = [{frames}], y = [{table}])"]
    for direction in ("up", "down", "either"):
        lines += [f"  on cross(x, {LEVEL!r}, wrap = {W!r}, dir = {direction})",
                  f"    n_{direction} = DELAY(n_{direction}) + 1",
                  f"    f_{direction} = frac", "  end"]
    lines += ["  log x, n_up, f_up, n_down, f_down, n_either, f_either", "end", ""]
    path = tmp_path_factory.mktemp("cross") / "crossing.blk"
    path.write_text("\n".join(lines))
    return blockc.compile_file(path)


@pytest.mark.parametrize("direction", ["up", "down", "either"])
def test_each_event_and_its_frac_are_the_definitions(program, direction) -> None:
    result = program.run((len(SEQUENCE) - 1) * 1e-3)
    assert np.array_equal(result["x"], np.array(SEQUENCE, dtype=float))  # (read exactly)
    fired, fracs = _expected(SEQUENCE, direction)
    counts = result[f"n_{direction}"]
    seen = [k for k in range(1, len(counts)) if counts[k] != counts[k - 1]]
    assert seen == fired and len(fired) >= 8
    assert [result[f"f_{direction}"][k] for k in seen] == fracs  # (bit for bit)

