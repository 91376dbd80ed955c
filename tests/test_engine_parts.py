"""The engine model's parts (models/engine/parts.blk) against their textbook formulas, written
here independently with numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc

from .conftest import ROOT

PARTS = ROOT / "models" / "engine" / "parts.blk"
BORE, STROKE, ROD, CR = 0.096, 0.0794, 0.132, 9.0


def _sweep(body: str, logs: str, duration: float = 1.0) -> blockc.Result:
    """Run `body` with a = 0..720 deg over `duration` (1 ms frames)."""
    text = f"""import "{PARTS}"
diagram sweep
    frame 1 ms
    method euler
    a = 720 deg * TIME() / {duration} s
{body}
    log a, {logs}
end
"""
    return blockc.compile_string(text, "sweep.blk").run(duration)


def test_slider_crank_volume_and_its_rate() -> None:
    r = _sweep("    c = slider_crank(a = a)", "c.v, c.dvda")
    a = r["a"]
    crank, area = STROKE / 2, math.pi / 4 * BORE**2
    v_d = area * STROKE
    v_c = v_d / (CR - 1)
    s = crank * np.cos(a) + np.sqrt(ROD**2 - (crank * np.sin(a)) ** 2)  # pin to crank axis
    v = v_c + area * (ROD + crank - s)
    np.testing.assert_allclose(r["c.v"], v, rtol=1e-12)
    # clearance volume at TDC, displacement plus clearance at BDC: the compression ratio
    assert r["c.v"][0] == pytest.approx(v_c, rel=1e-12)
    at_bdc = r["c.v"][np.argmin(np.abs(a - math.pi))]
    assert at_bdc / r["c.v"][0] == pytest.approx(CR, rel=1e-6)
    assert 4 * v_d == pytest.approx(2.3e-3, rel=0.01)  # a 2.3 L four
    # dV/da against a central difference of the volume
    num = np.gradient(r["c.v"], a)
    np.testing.assert_allclose(r["c.dvda"][1:-1], num[1:-1], rtol=0, atol=2e-4 * v_d)


def test_valve_lift_and_flow_area() -> None:
    r = _sweep("    iv = valve(a = a)\n    ev = valve(a = a, opens = 124 deg, d = 38 mm)",
               "iv.lift, iv.area, ev.lift, ev.area")
    deg = np.degrees(r["a"])
    for name, opens, d in (("iv", 348.0, 0.044), ("ev", 124.0, 0.038)):
        x = np.mod(deg - opens, 720.0) / 248.0
        lift = np.where(x < 1, 0.010 * np.sin(np.pi * x) ** 2, 0.0)
        np.testing.assert_allclose(r[f"{name}.lift"], lift, rtol=1e-12, atol=1e-15)
        area = 0.7 * np.minimum(np.pi * d * lift, np.pi / 4 * d**2)
        np.testing.assert_allclose(r[f"{name}.area"], area, rtol=1e-12, atol=1e-15)
        # full lift halfway through the opening, closed outside it
        mid = np.argmax(r[f"{name}.lift"])
        assert abs(np.mod(deg[mid] - opens, 720.0) - 124.0) <= 0.75
        assert r[f"{name}.lift"][mid] == pytest.approx(0.010, rel=1e-4)
    # valve overlap around the gas-exchange TDC (360 deg): both open from 348 to 372 deg
    both = (r["iv.lift"] > 0) & (r["ev.lift"] > 0)
    assert 348.0 <= deg[both].min() < 349.0 and 371.0 < deg[both].max() <= 372.0


def _psi(pr: np.ndarray, gamma: float = 1.4) -> np.ndarray:
    """The isentropic orifice flow function (Heywood C.8-C.9): choked below the critical ratio."""
    crit = (2 / (gamma + 1)) ** (gamma / (gamma - 1))
    prc = np.maximum(pr, crit)
    return np.sqrt(2 * gamma / (gamma - 1) * (prc ** (2 / gamma) - prc ** ((gamma + 1) / gamma)))


def test_orifice_flow_both_ways_with_the_linear_range_near_ratio_one() -> None:
    r = _sweep("    p2 = 0.2 bar + 1.8 bar * TIME() / 1 s\n"
               "    o = orifice(p1 = 1 bar, t1 = 300 K, p2 = p2, t2 = 350 K, area = 1 cm^2)",
               "p2, o.mdot")
    p1, t1, t2, area, r_gas = 1e5, 300.0, 350.0, 1e-4, 287.0
    p2 = r["p2"]
    fwd = p2 <= p1
    pr = np.where(fwd, p2 / p1, p1 / p2)
    p_up, t_up = np.where(fwd, p1, p2), np.where(fwd, t1, t2)
    scale = area * p_up / np.sqrt(r_gas * t_up)
    lin = pr >= 0.98
    expected = scale * _psi(pr)
    np.testing.assert_allclose(np.abs(r["o.mdot"][~lin]), expected[~lin], rtol=1e-12)
    assert np.all(r["o.mdot"][fwd] >= 0) and np.all(r["o.mdot"][~fwd] <= 0)
    # choked: the flow no longer depends on the downstream pressure
    crit = (2 / 2.4) ** 3.5
    choked = p2 / p1 < crit
    assert np.ptp(r["o.mdot"][choked]) == 0
    assert r["o.mdot"][choked][0] == pytest.approx(
        scale[0] * math.sqrt(1.4) * (2 / 2.4) ** (2.4 / 0.8), rel=1e-12)
    # near ratio 1: a straight line through zero flow, continuous with the isentropic law
    psi_lin = _psi(np.array([0.98]))[0]
    np.testing.assert_allclose(np.abs(r["o.mdot"][lin]),
                               scale[lin] * psi_lin * (1 - pr[lin]) / 0.02, rtol=1e-12)
    edge = np.argmin(np.abs(p2 - 0.98 * p1))
    assert abs(r["o.mdot"][edge]) == pytest.approx(scale[edge] * _psi(np.array([p2[edge] / p1]))[0],
                                                   rel=2e-3)


def test_fuel_film_step_response_is_the_analytic_x_tau_response() -> None:
    """A step of the injected flow from a to b at t0: the fuel reaching the cylinder jumps to
    a + (1 - X)(b - a) and approaches b as b - X (b - a) exp(-(t - t0)/tau)."""
    text = f"""import "{PARTS}"
diagram film
    frame 100 us
    inj = 1 g/s + 1 g/s * STEP(0.1 s)
    f = fuel_film(mdot_inj = inj, x_frac = 0.3, tau = 0.15 s, m0 = 0.3 * 1 g/s * 0.15 s)
    log inj, f.mdot_fuel, f.m_film
end
"""
    r = blockc.compile_string(text, "film.blk").run(1.0)
    a, b, x, tau, t0 = 1e-3, 2e-3, 0.3, 0.15, 0.1
    t = r["t"]
    expected = np.where(t < t0 - 1e-9, a, b - x * (b - a) * np.exp(-(t - t0) / tau))
    np.testing.assert_allclose(r["f.mdot_fuel"], expected, rtol=1e-9)
    # the film starts at its equilibrium for a (X a tau) and ends near that for b
    assert r["f.m_film"][0] == pytest.approx(x * a * tau, rel=1e-12)
    assert r["f.m_film"][-1] == pytest.approx(x * b * tau, rel=1e-2)
