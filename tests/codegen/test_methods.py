"""Each integration method shows its order of accuracy on problems with known solutions.

The observed order is the slope of log(error) against log(h) over a range of frames where the
error is far above rounding and far below 1. The frame is a run option, so one compiled program
serves every h of a method.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc

OSCILLATOR = """
diagram oscillator
  method {method}
  param w = 2.0
  v = INT(-w^2 * x, ic = 0)
  x = INT(v, ic = 1)
  log x
end
"""

# x' = cos(t) through a time source: the stages must see the source at their own times for a
# Runge-Kutta method to keep its order on a forced problem.
FORCED = """
diagram forced
  method {method}
  f = SINE(amp = 1, freq = 1 / (2 * pi), phase = 90 deg)
  x = INT(f - 0.5 * x + 0.5 * sin(TIME()), ic = 0)
  log x
end
"""

EXPECTED = {"euler": 1, "ab2": 2, "rk2": 2, "rk4": 4}
FRAMES = {"euler": [0.02, 0.01, 0.005, 0.0025], "ab2": [0.02, 0.01, 0.005, 0.0025],
          "rk2": [0.02, 0.01, 0.005, 0.0025], "rk4": [0.1, 0.05, 0.025, 0.0125]}


def _observed_order(program: blockc.Program, exact, T: float, frames: list[float]) -> float:
    errors = []
    for h in frames:
        r = program.run(T, frame=h)
        assert r.t[-1] == pytest.approx(T, abs=1e-12)
        errors.append(abs(r["x"][-1] - exact(T)))
    slope = np.polyfit(np.log(frames), np.log(errors), 1)[0]
    return float(slope)


@pytest.mark.parametrize("method", list(EXPECTED))
def test_order_on_oscillator(method: str) -> None:
    program = blockc.compile_string(OSCILLATOR.format(method=method), f"osc_{method}.blk")
    order = _observed_order(program, lambda t: math.cos(2.0 * t), 2.0, FRAMES[method])
    assert abs(order - EXPECTED[method]) < 0.15, f"{method}: observed order {order:.3f}"


def _forced_exact(t: float) -> float:
    # x' + x/2 = cos t + sin(t)/2, x(0) = 0  ->  x = sin t
    return math.sin(t)


@pytest.mark.parametrize("method", list(EXPECTED))
def test_order_with_time_source(method: str) -> None:
    program = blockc.compile_string(FORCED.format(method=method), f"forced_{method}.blk")
    order = _observed_order(program, _forced_exact, 2.0, FRAMES[method])
    assert abs(order - EXPECTED[method]) < 0.15, f"{method}: observed order {order:.3f}"


def test_rk4_is_more_accurate_than_euler_at_the_same_frame() -> None:
    errs = {}
    for method in ("euler", "rk4"):
        p = blockc.compile_string(OSCILLATOR.format(method=method), f"cmp_{method}.blk")
        errs[method] = abs(p.run(1.0, frame=0.01)["x"][-1] - math.cos(2.0))
    assert errs["rk4"] < 1e-6 * errs["euler"]
