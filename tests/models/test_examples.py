"""The example models, each checked against physics or an independent implementation."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

import blockc
from tests.conftest import EXAMPLES


def _reference_spring_pi(duration: float, h: float) -> np.ndarray:
    """spring_pi.blk written by hand: RK4 over the continuous part, DINT by forward Euler,
    STEP held over the frame. Independent of blockc's code generator."""
    m, c, k, kp, ki = 1.0, 0.5, 4.0, 2.0, 1.0
    xs, ys = [-5.0, 0.0, 5.0], [-4.0, 0.0, 6.0]

    def force(x: float, i: float, r: float) -> float:
        u = min(max(kp * (r - x) + i, -5.0), 5.0)
        return float(np.interp(u, xs, ys))

    def f(x: float, v: float, i: float, r: float) -> tuple[float, float]:
        return v, (force(x, i, r) - c * v - k * x) / m

    n = int(round(duration / h)) + 1
    out = np.empty(n)
    x = v = i = 0.0
    for j in range(n):
        t = j * h
        r = 1.0 if t + 1e-6 * h >= 0.1 else 0.0
        out[j] = x
        e = r - x
        k1 = f(x, v, i, r)
        k2 = f(x + h / 2 * k1[0], v + h / 2 * k1[1], i, r)
        k3 = f(x + h / 2 * k2[0], v + h / 2 * k2[1], i, r)
        k4 = f(x + h * k3[0], v + h * k3[1], i, r)
        i = i + h * ki * e
        x, v = (x + h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0]),
                v + h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1]))
    return out


def test_spring_pi_matches_an_independent_implementation(spring_pi) -> None:
    r = spring_pi.run(2.0, frame=1e-3)
    ref = _reference_spring_pi(2.0, 1e-3)
    np.testing.assert_allclose(r["x"], ref, rtol=0, atol=1e-12)


def test_spring_pi_settles_on_its_set_point_with_limited_command(spring_pi) -> None:
    r = spring_pi.run(60.0)
    assert abs(r["x"][-1] - 1.0) < 1e-3  # integral action removes the error
    assert r["u"].min() >= -5.0 and r["u"].max() <= 5.0
    # at rest the spring force k*x = 4 N comes from the table: 6/5 * u = 4
    assert r["u"][-1] == pytest.approx(4.0 * 5.0 / 6.0, abs=1e-3)


def test_first_order_lag_matches_the_analytic_response() -> None:
    p = blockc.compile_file(EXAMPLES / "first_order_lag.blk")
    r = p.run(0.5)
    tau, gain, t0 = 0.05, 2.0, 0.1
    exact = np.where(r.t >= t0 - 1e-9, gain * (1 - np.exp(-(r.t - t0) / tau)), 0.0)
    np.testing.assert_allclose(r["y"], exact, atol=1e-9)


def test_first_order_lag_parameters_change_without_recompiling() -> None:
    p = blockc.compile_file(EXAMPLES / "first_order_lag.blk")
    r = p.run(0.3, params={"tau": "20 ms", "gain": 3})
    exact = 3 * (1 - math.exp(-(0.3 - 0.1) / 0.02))
    assert r["y"][-1] == pytest.approx(exact, abs=1e-8)


def _valve_table() -> tuple[np.ndarray, np.ndarray]:
    with open(EXAMPLES / "valve_flow.csv", encoding="utf-8") as f:
        rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")][1:]
    return np.array([float(r[0]) for r in rows]), np.array([float(r[1]) for r in rows])


def test_tank_level_reaches_set_point_and_uses_the_csv_table() -> None:
    p = blockc.compile_file(EXAMPLES / "tank_level.blk", log=["h", "opening", "cv", "q_out"])
    r = p.run(1500.0, decimate=100)
    assert abs(r["h"][-1] - 0.8) < 1e-6
    assert abs(r["q_out"][-1] - 0.002) < 1e-8  # outflow balances the inflow
    assert r["opening"].min() >= 0.0 and r["opening"].max() <= 1.0
    xs, ys = _valve_table()
    # the opening at rest is the one the measured characteristic needs: cv * sqrt(h) = q_in
    assert np.interp(r["opening"][-1], xs, ys) * math.sqrt(0.8) == pytest.approx(0.002, rel=1e-5)
    np.testing.assert_allclose(r["cv"], np.interp(r["opening"], xs, ys), rtol=1e-12, atol=1e-15)


def test_dc_motor_speed_loop_from_imported_nested_subsystems() -> None:
    p = blockc.compile_file(EXAMPLES / "dc_motor.blk")
    assert "loop.ctl.i" in p.log_names and "loop.f.y" in p.signals
    r = p.run(3.0)
    w_ref = 100 * 2 * math.pi / 60
    assert r["w_set"][-1] == pytest.approx(w_ref)
    assert abs(r["w"][-1] - w_ref) < 0.01 * w_ref
    assert r["loop"].max() <= 12.0 and r["loop"].min() >= 0.0


def test_crank_events_measure_the_cycle_from_sub_frame_event_times() -> None:
    p = blockc.compile_file(EXAMPLES / "crank_events.blk")
    r = p.run(0.5)
    # 1500 rpm: 0.9 deg per 100 us frame, a cycle (720 deg) every 80 ms; the event at 90.45 deg
    # falls half-way through frame 101, then every 800 frames
    assert r["cycles"][-1] == 6
    assert r["late"][-1] == pytest.approx(0.5, abs=1e-9)
    assert r["period"][-1] == pytest.approx(0.08, abs=1e-12)
    assert r["rpm_est"][-1] == pytest.approx(1500.0, rel=1e-9)
    theta = r["theta"]
    assert theta.min() >= 0 and theta.max() < 4 * math.pi
    # at another speed, without recompiling: events follow the speed
    r2 = p.run(0.5, params={"speed": "1000 rpm"})
    assert r2["period"][-1] == pytest.approx(0.12, abs=1e-12)


def _cylinder_pressure(ang_deg: np.ndarray) -> np.ndarray:
    """four_cylinders.blk's cylinder by hand: slider-crank volume, polytropic compression with
    the valves closed (within 180 deg of compression TDC), the intake pressure otherwise."""
    bore, stroke, rod, cr, p_bdc, n = 0.096, 0.0794, 0.132, 9.0, 1e5, 1.3
    a, area = stroke / 2, math.pi / 4 * bore**2
    v_c = area * stroke / (cr - 1)
    ang = np.radians(ang_deg)
    s = a * np.cos(ang) + np.sqrt(rod**2 - (a * np.sin(ang)) ** 2)
    v = v_c + area * (rod + a - s)
    closed = (ang_deg < 180.0) | (ang_deg > 540.0)
    return np.where(closed, p_bdc * ((v_c + area * stroke) / v) ** n, p_bdc)


def test_four_cylinders_fire_in_turn_with_the_slider_crank_pressure() -> None:
    prog = blockc.compile_file(EXAMPLES / "four_cylinders.blk")
    assert "for i in range(4)" in prog.source  # one loop, not four copies
    r = prog.run(0.2)  # 2.5 cycles at 1500 rpm, 0.9 deg per frame
    theta = np.degrees(r["theta"])
    for j in range(4):
        ang = np.mod(theta - 180.0 * j, 720.0)
        p = r[f"cyl[{j}].p"]
        np.testing.assert_allclose(p, _cylinder_pressure(ang), rtol=1e-12)
        # the peak is the compression pressure p_bdc * cr^n, at this cylinder's own TDC
        assert p.max() == pytest.approx(1e5 * 9.0**1.3, rel=1e-3)
        at = np.mod(theta[np.argmax(p)] - 180.0 * j + 1.0, 720.0) - 1.0
        assert abs(at) <= 0.9
        # sampled by the event task in the frame after the angle passes 10 deg ATDC
        sampled = r[f"cyl[{j}].p_atdc"][-1]
        assert _cylinder_pressure(np.array([10.9]))[0] <= sampled
        assert sampled <= _cylinder_pressure(np.array([10.0]))[0]
    np.testing.assert_array_equal(r["p_max"], np.max([r[f"cyl[{j}].p"] for j in range(4)],
                                                     axis=0))
