"""The controller's cylinder-pressure processing (controllers/combustion.blk) against a synthetic
pressure trace built from a known Wiebe burn: a closed cycle with a constant gamma, whose heat
release is the Wiebe law, so that the burn angles, IMEP and peak are known independently."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc
from tests.conftest import ROOT

COMBUSTION = ROOT / "controllers" / "combustion.blk"
PARTS = ROOT / "models" / "engine" / "parts.blk"
BORE, STROKE, ROD, CR = 0.096, 0.0794, 0.132, 9.0

SYNTH = f"""import "{COMBUSTION}"
import "{PARTS}"
diagram synth
    frame 100 us
    method rk4
    param speed = 1500 rpm, spark = 20 deg, burn = 60 deg, q_tot = 800 J, p_map = 0.5 bar
    param gamma = 1.32, offset = -0.7 bar
    theta = INT(speed, wrap = 720 deg)
    b = wrap(theta + 360 deg, 0 deg, 720 deg) - 360 deg
    geo = slider_crank(sin_a = sin(theta), cos_a = cos(theta))
    # Wiebe (a = 5, m = 2) from the spark: the heat release rate
    y = max(b + spark, 0) / burn
    dxdt = IF(y > 0 and y < 3, 15 * y ^ 2 / burn * exp(-5 * y ^ 3) * speed, 0)
    # a closed cycle from intake BDC: dp = -gamma p dV / V + (gamma - 1) dQ / V; the manifold's
    # pressure while the valves would be open
    open = theta > 180 deg and theta < 540 deg
    p = INT(-gamma * p / geo.v * geo.dvda * speed + (gamma - 1) / geo.v * q_tot * dxdt,
            ic = p_map, reset = open, reset_value = p_map)
    an = burn_analysis(p_rel = p + offset, theta = theta, sin_th = sin(theta),
                       cos_th = cos(theta), p_ref = p_map, spark = spark)
    log theta, p, an.p, an.a10, an.a50, an.a90, an.a99, an.d10, an.d90, an.imep, an.p_max, \\
        an.a_pmax, an.q_total, an.cycles
end
"""


@pytest.fixture(scope="module")
def synth() -> blockc.Program:
    return blockc.compile_string(SYNTH, "synth.blk")


def wiebe_angle(fraction: float, spark: float, burn: float) -> float:
    """Degrees after TDC at which the Wiebe law has burned `fraction`."""
    return -spark + burn * (math.log(1 / (1 - fraction)) / 5) ** (1 / 3)


@pytest.mark.parametrize("spark, burn", [(20.0, 60.0), (30.0, 45.0), (10.0, 70.0)])
def test_burn_angles_come_back_from_the_pressure(synth, spark, burn) -> None:
    r = synth.run(0.5, params={"spark": f"{spark} deg", "burn": f"{burn} deg"})
    for f, name in ((0.1, "an.a10"), (0.5, "an.a50"), (0.9, "an.a90"), (0.99, "an.a99")):
        got = math.degrees(r[name][-1])
        assert got == pytest.approx(wiebe_angle(f, spark, burn), abs=0.5), name
    # the 0-90% duration from the spark, within 0.5 deg (1% of the duration)
    d90 = math.degrees(r["an.d90"][-1])
    assert d90 == pytest.approx(wiebe_angle(0.9, spark, burn) + spark, abs=0.5)


def test_pegging_imep_and_peak(synth) -> None:
    r = synth.run(0.5)
    # pegged: the trace minus its 0.7 bar offset is the cylinder's pressure, to the 2.5 Pa the
    # synthetic trace rises within the frame of the BDC crossing (it reads 0.5 bar at BDC)
    late = r["t"] > 0.1
    np.testing.assert_allclose(r["an.p"][late], r["p"][late], rtol=0, atol=5.0)
    # IMEP against p dV of the logged trace over the last cycle, with the volume from the angle
    theta = r["theta"]
    wraps = np.flatnonzero(np.diff(theta) < 0) + 1
    seg = slice(wraps[-2], wraps[-1] + 1)
    crank, area = STROKE / 2, math.pi / 4 * BORE**2
    a = theta[seg]
    v = area * STROKE / (CR - 1) + area * (ROD + crank - crank * np.cos(a)
                                           - np.sqrt(ROD**2 - (crank * np.sin(a)) ** 2))
    v[-1] = v[0]  # the cycle closes at TDC
    imep = np.trapezoid(r["p"][seg], v) / (area * STROKE)
    assert r["an.imep"][wraps[-1]] == pytest.approx(imep, rel=1e-3)
    # the peak of the window and where it is
    k = seg.start + int(np.argmax(r["p"][seg]))
    b = (math.degrees(theta[k]) + 360) % 720 - 360
    assert r["an.p_max"][-1] == pytest.approx(r["p"][k], abs=5.0)  # (the pegging, above)
    assert math.degrees(r["an.a_pmax"][-1]) == pytest.approx(b, abs=1e-6)
    assert r["an.cycles"][-1] == len(wraps)
