"""Discrete blocks and sources against sequences computed by hand (frame h = 0.1 s)."""

from __future__ import annotations

import numpy as np
import pytest

import blockc

H = 0.1


def run(body: str, duration: float = 0.6, **params) -> blockc.Result:
    text = f"diagram d\n  frame 100 ms\n  method euler\n{body}\nend\n"
    return blockc.compile_string(text, "discrete.blk", **params).run(duration)


def test_time_and_frames() -> None:
    r = run("  t = TIME()\n  log t")
    np.testing.assert_allclose(r.t, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(r["t"], r.t)


def test_dint_is_forward_euler_from_ic() -> None:
    # y[k] = z[k]; z[k+1] = z[k] + h*u[k]; with u = 2: y = 0.5, 0.7, 0.9, ...
    r = run("  y = DINT(2, ic = 0.5)\n  log y")
    np.testing.assert_allclose(r["y"], [0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7], atol=1e-12)


def test_dint_limits_clamp_the_state() -> None:
    r = run("  y = DINT(4, upper = 1)\n  log y")
    np.testing.assert_allclose(r["y"], [0.0, 0.4, 0.8, 1.0, 1.0, 1.0, 1.0], atol=1e-12)


def test_delay_by_one_frame_of_a_ramp() -> None:
    # y[k] = u[k-1], y[0] = ic
    r = run("  u = TIME()\n  y = DELAY(u, ic = -1)\n  log y")
    np.testing.assert_allclose(r["y"], [-1.0, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5], atol=1e-12)


def test_delay_by_three_frames_holds_ic_then_repeats_input() -> None:
    r = run("  u = TIME()\n  y = DELAY(u, n = 3, ic = 7)\n  log y", duration=0.9)
    expected = [7, 7, 7, 0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    np.testing.assert_allclose(r["y"], expected, atol=1e-12)


def test_counter_through_delay_feedback() -> None:
    # n[k+1] = n[k] + 1: a frame counter made of a DELAY in a feedback loop (no algebraic loop)
    r = run("  n = DELAY(n + 1)\n  log n")
    np.testing.assert_array_equal(r["n"], [0, 1, 2, 3, 4, 5, 6])


def test_first_order_discrete_filter() -> None:
    # y[k+1] = a*y[k] + (1-a)*u[k], u = 1, a = 0.5: 0, 0.5, 0.75, 0.875, ...
    r = run("  param a = 0.5\n  y = DELAY(a * y + (1 - a) * 1)\n  log y")
    np.testing.assert_allclose(r["y"], [0, 0.5, 0.75, 0.875, 0.9375, 0.96875, 0.984375])


def test_step_switches_on_the_frame_at_its_time() -> None:
    # 0.3 is not exactly 3*0.1 in binary; the step still fires on frame 3
    r = run("  s = STEP(at = 0.3, from = -1, to = 2)\n  log s")
    np.testing.assert_array_equal(r["s"], [-1, -1, -1, 2, 2, 2, 2])


def test_ramp_and_sine() -> None:
    r = run("  r = RAMP(slope = 2, start = 0.2, initial = 1)\n"
            "  s = SINE(amp = 2, freq = 1.25, phase = 0, bias = 1)\n  log r, s")
    t = np.arange(7) * H
    np.testing.assert_allclose(r["r"], 1 + 2 * np.maximum(0, t - 0.2), atol=1e-12)
    np.testing.assert_allclose(r["s"], 1 + 2 * np.sin(2 * np.pi * 1.25 * t), atol=1e-12)


def test_limit_if_const_and_comparisons() -> None:
    # u = -2.5, -1.5, ... 3.5: no sample sits on a comparison threshold
    r = run("  u = 10 * TIME() - 2.5\n  y = LIMIT(u, -1, 2)\n  c = CONST(4)\n"
            "  s = IF(u > 0 and not u > 2, c, -c)\n  b = u >= 0\n  log y, s, b")
    u = 10 * np.arange(7) * H - 2.5
    np.testing.assert_allclose(r["y"], np.clip(u, -1, 2), atol=1e-12)
    np.testing.assert_allclose(r["s"], np.where((u > 0) & ~(u > 2), 4, -4))
    np.testing.assert_array_equal(r["b"], (u >= 0).astype(float))


@pytest.mark.parametrize("extrap, expected", [
    ("clamp", [0.0, 0.0, 1.0, 2.0, 2.5, 3.0, 3.0]),
    ("linear", [-2.0, 0.0, 1.0, 2.0, 2.5, 3.0, 3.5]),
])
def test_tab1_interpolates_and_clamps_or_extrapolates(extrap: str, expected: list[float]) -> None:
    # breakpoints 1, 2, 3, 5 -> values 0, 2, 2.5, 3 ... u = -0.0 .. 6 in steps of 1
    body = (f"  u = 10 * TIME()\n  y = TAB1(u - 0 * u, x = [1, 2, 4, 5], y = [0, 2, 3, 3.5], "
            f"extrap = {extrap})\n  log y")
    r = run(body)
    u = 10 * np.arange(7) * H
    xs, ys = [1, 2, 4, 5], [0, 2, 3, 3.5]
    if extrap == "clamp":
        want = np.interp(u, xs, ys)
    else:
        want = np.interp(u, xs, ys)
        want = np.where(u < 1, ys[0] + (u - 1) * 2, want)
        want = np.where(u > 5, ys[-1] + (u - 5) * 0.5, want)
    np.testing.assert_allclose(r["y"], want, atol=1e-12)


def test_int_state_is_output_at_frame_start_and_limits_hold() -> None:
    # Euler: x[k+1] = x[k] + h*u; output at t_k is x[k]; upper limit 0.25
    r = run("  x = INT(1, ic = 0, upper = 0.25)\n  log x")
    np.testing.assert_allclose(r["x"], [0, 0.1, 0.2, 0.25, 0.25, 0.25, 0.25], atol=1e-12)


def test_decimation_keeps_every_nth_frame() -> None:
    p = blockc.compile_string("diagram d\n frame 100 ms\n t = TIME()\n log t\nend\n", "dec.blk")
    r = p.run(1.0, decimate=3)
    np.testing.assert_allclose(r.t, [0.0, 0.3, 0.6, 0.9], atol=1e-12)
    assert r.frames == 11


def test_a_condition_used_as_a_number_is_one_or_zero() -> None:
    r = run("  b = TIME() > 0.25\n  y = DINT(b)\n  z = 2 * b + 1\n  w = INT(b)\n  log y, z, w")
    b = (np.arange(7) * H > 0.25).astype(float)
    np.testing.assert_allclose(r["z"], 2 * b + 1)
    np.testing.assert_allclose(r["y"], np.concatenate([[0], np.cumsum(H * b)[:-1]]), atol=1e-12)
    np.testing.assert_allclose(r["w"], r["y"], atol=1e-12)  # Euler INT = DINT here


def test_power_follows_ieee_rules() -> None:
    r = run("  s = 1 + 0 * TIME()\n  a = (-2 * s)^3\n  b = (-2 * s)^0.5\n  c = (-10 * s)^309\n"
            "  d = (10 * s)^309\n  e = (0 * s)^(-1)\n  log a, b, c, d, e", duration=0.0)
    assert r["a"][0] == -8.0
    assert np.isnan(r["b"][0])
    assert r["c"][0] == -np.inf and r["d"][0] == np.inf and r["e"][0] == np.inf
