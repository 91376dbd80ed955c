"""The engine model's parts (models/engine/parts.blk) against their textbook formulas, written
here independently with numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc
from tests.conftest import ROOT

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
    r = _sweep("    c = slider_crank(sin_a = sin(a), cos_a = cos(a))", "c.v, c.dvda")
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
        lift = np.where(x < 1, 0.010 * 16 * (x * (1 - x)) ** 2, 0.0)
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


def _film_exact(t: np.ndarray, starts: np.ndarray, widths: np.ndarray, rate: float, x: float,
                tau: float) -> np.ndarray:
    """The x-tau film mass for rectangular injection pulses, in closed form: during a pulse
    m -> X rate tau + (m - X rate tau) exp(-dt/tau), between pulses m -> m exp(-dt/tau)."""
    ends = [(s + w, -1) for s, w in zip(starts, widths, strict=True)]
    edges = sorted([(s, 1) for s in starts] + ends)
    out = np.empty_like(t)
    m, now, on, i = 0.0, 0.0, 0, 0
    for k, tk in enumerate(t):
        while i < len(edges) and edges[i][0] <= tk:
            te, kind = edges[i]
            m = x * rate * tau * on + (m - x * rate * tau * on) * math.exp(-(te - now) / tau)
            now, on, i = te, on + kind, i + 1
        out[k] = x * rate * tau * on + (m - x * rate * tau * on) * math.exp(-(tk - now) / tau)
    return out


def test_injector_pulses_through_the_fuel_film_give_the_x_tau_response() -> None:
    """Validation 5: a step of the injector's pulse width (4 to 7 ms at 0.4 s) at 1500 rpm. The
    fuel reaching the cylinder is the injected fuel less what the film holds; the film follows
    the analytic x-tau response to the pulse train, and per cycle the delivered fuel approaches
    its new value as the first-order law says."""
    text = f"""import "{PARTS}"
diagram film
    frame 100 us
    theta = INT(1500 rpm, wrap = 720 deg)
    inj = injector(a = theta, pw_cmd = STEP(at = 0.4 s, from = 4 ms, to = 7 ms))
    f = fuel_film(mdot_inj = inj.mdot, x_frac = 0.3, tau = 0.15 s)
    injected = INT(inj.mdot)
    delivered = INT(f.mdot_fuel)
    log theta, inj.mdot, inj.pw, inj.t_soi, f.m_film, injected, delivered
end
"""
    r = blockc.compile_string(text, "film.blk").run(1.6)
    rate, x, tau = 3e-3, 0.3, 0.15
    n = np.arange(20)
    # 120 deg into each cycle (9000 deg/s at 1500 rpm), from the first frame after the crossing
    starts = np.ceil((120.0 + 720.0 * n) / 9000.0 / 1e-4) * 1e-4
    widths = np.where(starts < 0.4, 4e-3, 7e-3)
    soi = np.unique(r["inj.t_soi"][r["inj.t_soi"] > 0])
    np.testing.assert_allclose(soi, starts, rtol=0, atol=1e-9)
    # every pulse delivered rate * width exactly (DUTY averages each edge frame)
    assert r["injected"][-1] == pytest.approx(rate * widths[starts < 1.6].sum(), rel=1e-9)
    film = _film_exact(r["t"], starts, widths, rate, x, tau)
    np.testing.assert_allclose(r["f.m_film"], film, rtol=0, atol=2e-3 * film.max())
    np.testing.assert_allclose(r["delivered"], r["injected"] - r["f.m_film"], rtol=0, atol=1e-12)
    # per cycle (from one start of injection to the next): the delivered fuel is the analytic
    # response's, and after the step its deficit to the new value shrinks by exp(-T/tau) a cycle
    k = np.searchsorted(r["t"], starts - 1e-9)
    per_cycle = np.diff(r["delivered"][k])
    exact = np.diff(np.array([rate * widths[starts < tk - 1e-9].sum() for tk in r["t"][k]])
                    - film[k])
    np.testing.assert_allclose(per_cycle, exact, rtol=5e-3)
    b_ss, a_ss = rate * 7e-3, rate * 4e-3
    deficit = b_ss - per_cycle[starts[:-1] > 0.4]
    # the film holds back part of the increment at first (X of it, less what evaporates within
    # the cycle), then gives it up: the deficit shrinks by exp(-T/tau) a cycle
    assert 0.05 * (b_ss - a_ss) < deficit[0] < x * (b_ss - a_ss)
    np.testing.assert_allclose(deficit[1:8] / deficit[:7], math.exp(-0.08 / tau), rtol=0.02)


def test_throttle_stepper_counts_steps_up_to_its_rate_and_loses_faster_ones() -> None:
    text = f"""import "{PARTS}"
diagram stepper
    frame 100 us
    param period = 1 ms
    step = PULSE(period = period, width = 0.1 ms, delay = 0.05 ms) > 0.5
    s = throttle_stepper(step = step, dir = TIME() < 0.1 s, start = 10 deg)
    log s.opening, s.steps, s.lost
end
"""
    prog = blockc.compile_string(text, "stepper.blk")
    r = prog.run(0.15)  # 1000 steps/s: 100 up, then 50 down
    assert r["s.steps"][-1] == 50 and r["s.lost"][-1] == 0
    assert r["s.opening"][-1] == pytest.approx(math.radians(10.0 + 50 * 1.8 / 5), rel=1e-12)
    assert r["s.opening"][np.searchsorted(r["t"], 0.1)] == pytest.approx(
        math.radians(10.0 + 100 * 0.36), rel=1e-12)
    fast = prog.run(0.1, params={"period": "0.5 ms"})  # 2000 steps/s: the limit, all taken
    assert fast["s.steps"][-1] == 200 and fast["s.lost"][-1] == 0
    stall = prog.run(0.1, params={"period": "0.25 ms"})  # 4000 steps/s: pulled out of sync,
    assert stall["s.steps"][-1] == 1 and stall["s.lost"][-1] == 399  # after the first step
