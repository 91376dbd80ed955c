"""Multi-rate and event tasks against sequences computed by hand."""

from __future__ import annotations

import numpy as np
import pytest

import blockc
from tests.test_errors import check_text


def errors_of(text: str) -> list[blockc.BlockcError]:
    try:
        check_text(text)
    except blockc.CompileErrors as exc:
        return exc.errors
    except blockc.BlockcError as exc:
        return [exc]
    return []

RATES = """
diagram rates
  frame 1 ms
  method euler
  x = TIME()
  every 3 frames offset 1 frames
    y = 10 * x            # sampled at k = 1, 4, 7, ... and held
    n = DINT(1)           # steps by the task's own period, 3 ms
    c = DELAY(c + 1)      # counts task runs
  end
  every 2 ms
    z = x
  end
  log x, y, n, c, z
end
"""


@pytest.fixture(scope="module")
def rates() -> blockc.Program:
    return blockc.compile_string(RATES, "rates.blk")


def test_every_n_frames_with_offset_holds_between_runs(rates) -> None:
    r = rates.run(0.009)
    k = np.arange(10)
    last_run = np.where(k >= 1, 1 + 3 * ((k - 1) // 3), -1)  # frame of the latest run
    np.testing.assert_allclose(r["y"], np.where(last_run >= 0, 10 * last_run * 1e-3, 0.0),
                               atol=1e-12)
    runs = np.where(k >= 1, (k - 1) // 3 + 1, 0)  # task runs so far, this one included
    np.testing.assert_allclose(r["n"], np.maximum(runs - 1, 0) * 3e-3, atol=1e-12)
    np.testing.assert_array_equal(r["c"], np.maximum(runs - 1, 0))


def test_period_given_as_a_time_is_whole_frames(rates) -> None:
    r = rates.run(0.006)
    np.testing.assert_allclose(r["z"], [0, 0, 2e-3, 2e-3, 4e-3, 4e-3, 6e-3], atol=1e-12)


def test_a_new_frame_rescales_a_period_given_as_a_time(rates) -> None:
    r = rates.run(0.006, frame="0.5 ms")  # 2 ms is now 4 frames; `3 frames` stays 3 frames
    np.testing.assert_allclose(r["z"][:9], [0, 0, 0, 0, 2e-3, 2e-3, 2e-3, 2e-3, 4e-3],
                               atol=1e-12)


EVENTS = """
diagram events
  frame 1 ms
  method euler
  theta = INT(100)                      # 0.1 per frame: crosses 0.25 (mod 1) at 2.5 frames
  on cross(theta, 0.25, wrap = 1.0)
    count = DELAY(count + 1)            # states keep their values between events
    f = frac
    since = DINT(1)                     # integrates the time since the previous event
  end
  on rise(TIME() > 4.5 ms)
    armed = 1 + 0 * theta
  end
  on fall(TIME() < 7.5 ms)
    late = theta
  end
  log count, f, since, armed, late
end
"""


def test_crossing_event_with_sub_frame_fraction_and_held_states() -> None:
    r = blockc.compile_string(EVENTS, "events.blk").run(0.03)
    k = np.arange(31)
    # events at frames 3, 13, 23 (theta passes 0.25, 1.25, 2.25 half-way through the frame)
    events = np.searchsorted([3, 13, 23], k, side="right")
    np.testing.assert_array_equal(r["count"], np.maximum(events - 1, 0))
    np.testing.assert_allclose(r["f"], np.where(k >= 3, 0.5, 0.0), atol=1e-9)
    # the events happen at 2.5, 12.5, 22.5 ms: DINT steps by the time between them
    since = np.select([k >= 23, k >= 13], [0.0125, 0.0025], 0.0)
    np.testing.assert_allclose(r["since"], since, atol=1e-12)
    np.testing.assert_array_equal(r["armed"], (k >= 5).astype(float))
    np.testing.assert_allclose(r["late"], np.where(k >= 8, 0.8, 0.0), atol=1e-9)


def test_crossing_downwards_and_either_way() -> None:
    text = """
diagram down
  frame 1 ms
  method euler
  x = SINE(amp = 1, freq = 50)          # 20 frames per period
  on cross(x, 0.5, dir = down)
    nd = DELAY(nd + 1)
  end
  on cross(x, 0.5, dir = either)
    ne = DELAY(ne + 1)
  end
  log x, nd, ne
end
"""
    r = blockc.compile_string(text, "down.blk").run(0.1)
    x = r["x"]
    up = (x[:-1] < 0.5) & (x[1:] >= 0.5)
    down = (x[:-1] > 0.5) & (x[1:] <= 0.5)
    assert down.sum() == 5 and up.sum() == 5  # the run holds both crossings 5 times
    # an event at frame j (the crossing lies between frames j-1 and j) runs the task there, and
    # the counter shows the events before it; between events it holds
    for count, crossed in ((r["nd"], down), (r["ne"], up | down)):
        events = np.cumsum(np.concatenate([[False], crossed]))
        np.testing.assert_array_equal(count, np.maximum(events - 1, 0))


@pytest.mark.parametrize(("text", "where", "words"), [
    ("diagram d\n  x = TIME()\n  on rise(x)\n    y = 1\n  end\nend\n", (3, 11),
     ["must be a condition"]),
    ("diagram d\n  frame 100 us\n  every 0.25 ms\n    y = 1\n  end\nend\n", (3, 9),
     ["not a whole number of frames", "2.5 frames"]),
    ("diagram d\n  every 3\n    y = 1\n  end\nend\n", (2, 9), ["needs a unit", "3 frames"]),
    ("diagram d\n  every 2.5 frames\n    y = 1\n  end\nend\n", (2, 9), ["whole number"]),
    ("diagram d\n  every 0 frames\n    y = 1\n  end\nend\n", (2, 3), ["at least 1 frame"]),
    ("diagram d\n  every 2 frames\n    x = INT(1)\n  end\nend\n", (3, 9),
     ["INT integrates continuously", "cannot be inside a task"]),
    ("diagram d\n  every 2 frames\n    every 4 frames\n      y = 1\n    end\n  end\nend\n",
     (3, 5), ["cannot be nested"]),
    ("diagram d\n  every 2 frames\n    param a = 1\n  end\nend\n", (3, 5),
     ["a task holds equations"]),
    ("diagram d\n  on bump(TIME() > 1)\n    y = 1\n  end\nend\n", (2, 6),
     ["an event is rise(condition)"]),
    ("diagram d\n  y = frac\nend\n", (2, 7), ["unknown name 'frac'"]),
])
def test_bad_tasks(text: str, where: tuple[int, int], words: list[str]) -> None:
    errors = errors_of(text)
    assert len(errors) == 1, [e.message for e in errors]
    err = errors[0]
    assert (err.span.line, err.span.col) == where, err.render()
    for w in words:
        assert w in err.message, err.message


def test_task_in_a_subsystem_and_generated_guards() -> None:
    text = """
subsystem sampler
  input u
  output y
  param n = 4
  every 4 frames
    y = u
  end
end
diagram top
  frame 1 ms
  s = sampler(u = TIME())
  log s
end
"""
    p = blockc.compile_string(text, "sub_task.blk")
    assert "if fire0:" in p.source
    np.testing.assert_allclose(p.run(0.009)["s"], [0, 0, 0, 0, 4e-3, 4e-3, 4e-3, 4e-3, 8e-3, 8e-3],
                               atol=1e-12)
