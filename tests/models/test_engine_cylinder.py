"""One cylinder of the engine model (models/engine/cylinder.blk) between fixed port conditions:
the first law closes with the model's own species properties, mass is conserved, and the two
zones and the Wiebe burn behave as the equations in docs/engine.md say."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc
from tests.conftest import ROOT

CYLINDER = ROOT / "models" / "engine" / "cylinder.blk"
W_FUEL = 1 / 15.6  # fuel mass fraction of a stoichiometric gasoline-air charge (A/F 14.6)
LOG = ("theta, c.p, c.v, c.m, c.m_u, c.m_b, c.m_cr, c.u_tot, c.q_wall, c.h_c, c.q_comb, c.x_b, "
       "c.mdot_in, c.mdot_ex, c.mdot_bb, c.h_leak, c.t_u, c.t_b, c.wf, c.wb, c.phi, c.x_r, "
       "c.burn_cycle, c.spark_cycle")


@pytest.fixture(scope="module")
def program() -> blockc.Program:
    """The cylinder at 1500 rpm behind a 0.5 bar, 300 K port; `fired` switches fuel and spark."""
    text = f"""import "{CYLINDER}"
diagram one
    frame 100 us
    param speed = 1500 rpm
    param fired = 0
    param adv = 25 deg
    theta = INT(speed, wrap = 720 deg)
    c = cylinder(theta = theta, omega = speed, sin_th = sin(theta), cos_th = cos(theta),
                 p_in = 0.5 bar, t_in = 300 K, wf_in = {W_FUEL} * fired, wb_in = 0,
                 p_ex = 1.05 bar, t_ex = 900 K, wb_ex = fired, spark_adv = adv, fired = fired)
    log {LOG}
end
"""
    return blockc.compile_string(text, "one.blk")


@pytest.fixture(scope="module")
def motored(program) -> blockc.Result:
    return program.run(0.4)  # five cycles at 1500 rpm


@pytest.fixture(scope="module")
def fired(program) -> blockc.Result:
    return program.run(0.4, params={"fired": 1})


def _closed_part(r: blockc.Result) -> np.ndarray:
    """Frames of the last closed part before the end: IVC (596 deg) to EVO (124 deg next)."""
    a = np.degrees(r["theta"])
    k = np.flatnonzero((r["t"] > 0.24) & (a > 597.0))[0]
    end = k + np.flatnonzero((a[k:] > 120.0) & (a[k:] < 124.0))[0]
    return np.arange(k, end + 1)


def _balance(r: blockc.Result, seg: np.ndarray) -> dict[str, float]:
    t = r["t"][seg]
    return {
        "released": float(np.trapezoid(r["c.q_comb"][seg], t)),
        "d_u": float(r["c.u_tot"][seg][-1] - r["c.u_tot"][seg][0]),
        "work": float(np.trapezoid(r["c.p"][seg], r["c.v"][seg])),
        "heat": float(np.trapezoid(r["c.q_wall"][seg], t)),
        "leak": float(np.trapezoid(r["c.h_leak"][seg], t)),
    }


def test_motored_closed_part_conserves_energy_and_mass(motored) -> None:
    r = motored
    seg = _closed_part(r)
    assert np.all(r["c.mdot_in"][seg] == 0) and np.all(r["c.mdot_ex"][seg] == 0)
    # mass: what leaves is the blow-by past the rings, nothing else (the crevice gas is counted)
    lost = np.trapezoid(r["c.mdot_bb"][seg], r["t"][seg])
    m = r["c.m"][seg]
    assert m[0] - m[-1] == pytest.approx(lost, rel=1e-3)
    assert 0.003 < lost / m[0] < 0.02  # blow-by of about 1% of the charge
    # first law: change of internal energy = -(piston work) - (wall heat) - (blow-by enthalpy)
    b = _balance(r, seg)
    assert b["released"] == 0.0
    assert b["d_u"] == pytest.approx(-b["work"] - b["heat"] - b["leak"], rel=2e-3)
    assert abs(b["heat"]) > 1e-2 * abs(b["work"])  # the wall loss is there, and not negligible


def test_motored_cylinder_holds_one_zone_of_air(motored) -> None:
    r = motored
    assert np.all(r["c.m_b"] == 0) and np.all(r["c.wb"] == 0) and np.all(r["c.wf"] == 0)
    # ideal gas: the zone's pressure from its own state, with air's gas constant
    seg = _closed_part(r)
    m_gas = r["c.m"][seg] - r["c.m_cr"][seg]
    np.testing.assert_allclose(r["c.p"][seg], m_gas * 287.0 * r["c.t_u"][seg] / r["c.v"][seg],
                               rtol=1e-12)
    # the crevice holds its gas at the wall temperature (365 K motored) and the cylinder's
    # pressure (2% of the clearance volume): its state converges to that from an empty start
    # and stays there
    v_crevice = 0.02 * math.pi / 4 * 0.096**2 * 0.0794 / 8
    m_crevice = r["c.p"][seg] * v_crevice / (287.0 * 365.0)
    np.testing.assert_allclose(r["c.m_cr"][seg], m_crevice, rtol=1e-4)
    # the motored peak pressure is at TDC or just before it (heat loss, blow-by), never after
    a = np.degrees(r["theta"][seg])
    peak = np.argmax(r["c.p"][seg])
    lead = np.mod(a[peak] + 360.0, 720.0) - 360.0
    assert -3.0 <= lead <= 0.5
    # the late intake closing (56 deg ABDC) pushes some charge back into the port
    assert r["c.mdot_in"].max() > 0 > r["c.mdot_in"].min()


def test_steady_cycles_pass_as_much_gas_in_as_out(motored) -> None:
    r = motored
    cycle = r["t"] >= 0.32 - 1e-9  # the fifth cycle: 0.08 s at 1500 rpm
    t = r["t"][cycle]
    into = np.trapezoid(r["c.mdot_in"][cycle], t)
    out = np.trapezoid(r["c.mdot_ex"][cycle] + r["c.mdot_bb"][cycle], t)
    assert into > 0.2e-3  # about the trapped charge per cycle at 0.5 bar, in kg
    assert out == pytest.approx(into, rel=0.01)


def test_fired_closed_cycle_energy_balance(fired) -> None:
    """Validation 2: released fuel energy = change of internal energy + piston work + wall heat
    (+ the blow-by's enthalpy), from IVC to EVO, within 1%."""
    r = fired
    seg = _closed_part(r)
    b = _balance(r, seg)
    assert b["released"] == pytest.approx(b["d_u"] + b["work"] + b["heat"] + b["leak"], rel=0.01)
    # the energy released is the trapped fuel's (the charge's fuel at IVC, less the blow-by's)
    m_fuel = r["c.m"][seg][0] * W_FUEL * (1 - r["c.x_r"][seg][0])
    assert 0.97 < b["released"] / (0.96 * 43.5e6 * m_fuel) < 1.0
    assert b["work"] > 0.25 * b["released"]  # a positive cycle, at part load


def test_two_zones_during_the_burn(fired) -> None:
    r = fired
    seg = _closed_part(r)
    a = np.mod(np.degrees(r["theta"][seg]) + 360.0, 720.0) - 360.0  # about TDC
    x = r["c.m_b"][seg] / (r["c.m_b"][seg] + r["c.m_u"][seg])
    # nothing burns before the spark (the last cycle's burned zone has long mixed away); by
    # 90 deg after TDC the charge has burned, and so has the crevice gas that came back into
    # the burned zone during the expansion
    assert np.all(x[a < -25.5] < 1e-12)
    assert x[np.argmin(np.abs(a - 90.0))] > 0.999
    # what the crevice held at the peak went into the burned zone, not into zone u
    k_peak = np.argmax(r["c.p"][seg])
    assert r["c.m_cr"][seg][k_peak] > 0.03 * r["c.m"][seg][k_peak]
    # the burned zone is far hotter than the unburned zone it grows out of
    mid = np.argmin(np.abs(x - 0.5))
    assert r["c.t_b"][seg][mid] > 2000.0 and r["c.t_u"][seg][mid] < 1000.0
    assert r["c.t_b"][seg][mid] > 2.5 * r["c.t_u"][seg][mid]
    # from 110 deg ATDC zone b mixes back into zone u (with a 3 deg time constant): by the end
    # of the segment, 4 deg before the exhaust valve opens, all but a few percent
    assert r["c.m_b"][seg][-1] < 0.05 * r["c.m"][seg][-1]
    # the charge: stoichiometric fuel in it, and residual from the overlap's backflow
    assert r["c.phi"][seg][0] == pytest.approx(1.0, abs=0.02)
    assert 0.03 < r["c.x_r"][seg][0] < 0.2


def test_burn_follows_the_wiebe_law_from_the_spark(program) -> None:
    """The logged x_b is 1 - exp(-5 y^3), y the angle from the spark over the cycle's duration;
    the burned zone's share of the mass follows it (less what the crevices keep unburned)."""
    for adv in (15.0, 35.0):
        r = program.run(0.4, params={"fired": 1, "adv": f"{adv} deg"})
        seg = _closed_part(r)
        a = np.mod(np.degrees(r["theta"][seg]) + 360.0, 720.0) - 360.0
        burn = np.degrees(r["c.burn_cycle"][seg][0])
        y = np.clip((a + adv) / burn, 0.0, None)
        wiebe = np.where(y < 1.4, 1 - np.exp(-5 * y**3), 1.0)
        np.testing.assert_allclose(r["c.x_b"][seg], wiebe, rtol=0, atol=1e-9)
        assert r["c.spark_cycle"][seg][0] == pytest.approx(math.radians(adv))
        x = r["c.m_b"][seg] / (r["c.m_b"][seg] + r["c.m_u"][seg] + r["c.m_cr"][seg])
        early = (y > 0.3) & (y < 0.8)
        np.testing.assert_allclose(x[early], wiebe[early], rtol=0.1)
