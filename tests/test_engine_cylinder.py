"""One motored cylinder of the engine model (models/engine/cylinder.blk): the first law closes,
mass is conserved, and the gas exchange and the compression behave as an engine's do."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc

from .conftest import ROOT

CYLINDER = ROOT / "models" / "engine" / "cylinder.blk"
CV0, DCV, R = 718.0, 0.19, 287.0


@pytest.fixture(scope="module")
def motored() -> blockc.Result:
    text = f"""import "{CYLINDER}"
diagram motored
    frame 100 us
    param speed = 1500 rpm
    theta = INT(speed, wrap = 720 deg)
    c = cylinder(theta = theta, omega = speed, p_in = 1 bar, t_in = 300 K, p_ex = 1.05 bar,
                 t_ex = 600 K)
    log theta, c.p, c.t, c.m, c.v, c.mdot_in, c.mdot_ex, c.q_wall, c.h_c
end
"""
    return blockc.compile_string(text, "motored.blk").run(0.32)  # four cycles at 1500 rpm


def _wall_heat(r: blockc.Result, seg: np.ndarray) -> float:
    """The wall heat over `seg` as the model integrates it: Woschni's coefficient is held over
    each frame (a HOLD), the rest of q_wall varies within it: the trapezoid rule on the varying
    part, times each frame's held coefficient."""
    q, h_c, t = r["c.q_wall"][seg], r["c.h_c"][seg], r["t"][seg]
    g = q / h_c
    return float(np.sum(0.5 * np.diff(t) * h_c[:-1] * (g[:-1] + g[1:])))


def _closed_part(r: blockc.Result) -> np.ndarray:
    """Frames of the last full closed part (IVC 596 deg to EVO 124 deg of the next cycle)."""
    a = np.degrees(r["theta"])
    k = np.flatnonzero((r["t"] > 0.16) & (a > 600.0))[0]  # into the third cycle's compression
    end = k + np.flatnonzero((a[k:] > 120.0) & (a[k:] < 124.0))[0]
    return np.arange(k, end + 1)


def test_closed_part_conserves_mass_and_energy(motored) -> None:
    r = motored
    seg = _closed_part(r)
    m, temp = r["c.m"][seg], r["c.t"][seg]
    assert np.all(r["c.mdot_in"][seg] == 0) and np.all(r["c.mdot_ex"][seg] == 0)
    assert np.ptp(m) == 0.0
    # first law between IVC and EVO: change of internal energy = -(piston work) - (wall heat),
    # with u(T) of the model's air and the integrals taken by the trapezoid rule on the log
    u = (CV0 - 300 * DCV) * temp + DCV / 2 * temp**2
    work = np.trapezoid(r["c.p"][seg], r["c.v"][seg])
    heat = _wall_heat(r, seg)
    d_u = m[-1] * u[-1] - m[0] * u[0]
    assert d_u == pytest.approx(-work - heat, rel=1e-3)
    assert abs(heat) > 1e-3 * abs(work)  # the wall loss is there, and is not negligible
    # the ideal gas law holds for the logged state
    np.testing.assert_allclose(r["c.p"][seg], m * R * temp / r["c.v"][seg], rtol=1e-12)


def test_gas_exchange_and_compression_look_like_an_engine(motored) -> None:
    r = motored
    a = np.degrees(r["theta"])
    seg = _closed_part(r)
    # trapped mass against the displaced volume of intake air: volumetric efficiency of a
    # motored engine at wide open throttle (1 bar, 300 K)
    v_d = math.pi / 4 * 0.096**2 * 0.0794
    ve = r["c.m"][seg][0] / (1e5 / (R * 300.0) * v_d)
    assert 0.8 < ve < 1.05
    # the motored peak pressure is at TDC or just before it (heat loss), never after
    peak = seg[np.argmax(r["c.p"][seg])]
    lead = np.mod(a[peak] + 360.0, 720.0) - 360.0
    assert -3.0 <= lead <= 0.5
    # compression ratio 9: peak pressure well above 9 bar, below the adiabatic 9^1.4 bar
    assert 15e5 < r["c.p"][peak] < 9.0**1.4 * 1e5
    # the late intake closing (56 deg ABDC) pushes some charge back into the port
    assert r["c.mdot_in"].max() > 0 > r["c.mdot_in"].min()


def test_steady_cycles_pass_as_much_air_in_as_out(motored) -> None:
    r = motored
    cycle = (r["t"] >= 0.24 - 1e-9)  # the fourth cycle: 0.08 s at 1500 rpm
    t = r["t"][cycle]
    into = np.trapezoid(r["c.mdot_in"][cycle], t)
    out = np.trapezoid(r["c.mdot_ex"][cycle], t)
    assert into > 0.5e-3  # about the trapped charge per cycle, in kg
    assert out == pytest.approx(into, rel=0.01)


@pytest.fixture(scope="module")
def fired_program() -> blockc.Program:
    text = f"""import "{CYLINDER}"
diagram fired
    frame 100 us
    param speed = 1500 rpm
    theta = INT(speed, wrap = 720 deg)
    c = cylinder(theta = theta, omega = speed, p_in = 0.5 bar, t_in = 300 K, p_ex = 1.05 bar,
                 t_ex = 800 K, fired = 1)
    log theta, c.p, c.t, c.m, c.v, c.q_wall, c.h_c, c.q_comb, c.x_b, c.mdot_in, c.mdot_ex
end
"""
    return blockc.compile_string(text, "fired.blk")


def test_fired_closed_cycle_energy_balance(fired_program) -> None:
    """Released fuel energy = change of internal energy + piston work + wall heat (IVC to EVO)."""
    r = fired_program.run(0.32)
    seg = _closed_part(r)
    m, temp, t = r["c.m"][seg], r["c.t"][seg], r["t"][seg]
    assert np.ptp(m) == 0.0
    u = (CV0 - 300 * DCV) * temp + DCV / 2 * temp**2
    released = np.trapezoid(r["c.q_comb"][seg], t)
    work = np.trapezoid(r["c.p"][seg], r["c.v"][seg])
    heat = _wall_heat(r, seg)
    d_u = m[-1] * (u[-1] - u[0])
    assert released == pytest.approx(d_u + work + heat, rel=0.01)
    # the energy released is the trapped fuel's, burned to completion by EVO
    assert released == pytest.approx(0.96 * 43.5e6 * m[0] / 15.6 * r["c.x_b"][seg][-1], rel=1e-3)
    assert r["c.x_b"][seg][-1] > 0.99
    assert work > 0.25 * released  # a positive cycle, at part load


def test_more_spark_advance_burns_and_peaks_earlier(fired_program) -> None:
    peaks = {}
    for adv in (15.0, 25.0, 35.0):
        r = fired_program.run(0.32, params={"c.spark_adv": f"{adv} deg"})
        seg = _closed_part(r)
        p = r["c.p"][seg]
        a = np.mod(np.degrees(r["theta"][seg]) + 360.0, 720.0) - 360.0  # -180..180 about TDC
        peaks[adv] = (a[np.argmax(p)], p.max())
        half = a[np.argmax(r["c.x_b"][seg] >= 0.5)]
        # Wiebe with a = 5, m = 2 over 60 deg: half burned (ln 2 / 5)^(1/3) of the way, within a
        # frame (0.9 deg)
        assert half == pytest.approx(-adv + 60.0 * (math.log(2) / 5) ** (1 / 3), abs=0.9)
    locations = [peaks[adv][0] for adv in (15.0, 25.0, 35.0)]
    heights = [peaks[adv][1] for adv in (15.0, 25.0, 35.0)]
    assert locations[0] > locations[1] > locations[2]
    assert heights[0] < heights[1] < heights[2]
    assert 10.0 <= peaks[25.0][0] <= 20.0  # near MBT the peak is 10-20 deg after TDC
