"""The four-cylinder engine on the dynamometer (models/engine/engine4.blk), validated as issue 4
asks: each check against physics, a published range or a reference run, not against the model's
own earlier output. One compiled program serves every run (the operating point, the spark, the
mixture and the frame are run-time parameters)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc
from tests.conftest import ROOT

ENGINE = ROOT / "models" / "engine" / "engine4.blk"
V_D = math.pi / 4 * 0.096**2 * 0.0794  # one cylinder's displacement
LOG = ["theta", "rpm", "p_man", "p_a", "p_b", "p_exh", "mdot_th", "mdot_tail", "torque_ind",
       "t_brake", "t_fric", "t_dyno", "air_in", "fuel_in", "gas_out", "stepper.opening",
       "cyl[*].p", "cyl[*].mdot_in", "cyl[*].burn_cycle", "cyl[0].v", "cyl[0].m_u", "cyl[0].m_b",
       "cyl[0].m_cr", "cyl[0].phi", "cyl[0].x_r", "cyl[0].m_air", "cyl[0].spark_cycle",
       "inj[*].pw", "p_ac[0]", "v_p[0]", "v_angle", "v_map", "port[0].wf"]


@pytest.fixture(scope="module")
def engine() -> blockc.Program:
    return blockc.compile_file(ENGINE, log=LOG)


def _cycles(r: blockc.Result, n: int = 1) -> slice:
    """The last n full engine cycles: from one wrap of theta (cylinder 1's TDC) to another."""
    wraps = np.flatnonzero(np.diff(r["theta"]) < 0) + 1
    return slice(wraps[-1 - n], wraps[-1] + 1)


def _fired_cycle(r: blockc.Result, j: int = 0) -> slice:
    """Cylinder j's last full cycle from gas-exchange TDC to gas-exchange TDC, so that its
    compression, burn and expansion lie inside it."""
    b = np.mod(np.degrees(r["theta"]) - 180.0 * j + 360.0, 720.0)
    wraps = np.flatnonzero(np.diff(b) < 0) + 1
    return slice(wraps[-2], wraps[-1] + 1)


def _about_tdc(r: blockc.Result, seg: slice, j: int = 0) -> np.ndarray:
    """Cylinder j's crank angle from its compression TDC, in degrees (-360..360)."""
    return np.mod(np.degrees(r["theta"][seg]) - 180.0 * j + 360.0, 720.0) - 360.0


def imep(r: blockc.Result, j: int = 0) -> float:
    """Net IMEP of cylinder j over the last cycle (p dV over the displacement), Pa; its volume is
    cylinder 1's at the same angle from its own TDC."""
    seg = _cycles(r)
    theta = r["theta"][seg]
    period = 4 * math.pi
    a_j = np.mod(theta - math.radians(180.0 * j), period)
    v = np.interp(a_j, np.mod(theta, period)[:-1], r["cyl[0].v"][seg][:-1], period=period)
    return float(np.trapezoid(r[f"cyl[{j}].p"][seg], v) / V_D)


def peak(r: blockc.Result) -> tuple[float, float]:
    """Cylinder 1's peak pressure (Pa) and where it is (deg after TDC), last cycle."""
    seg = _fired_cycle(r)
    k = int(np.argmax(r["cyl[0].p"][seg]))
    return float(r["cyl[0].p"][seg][k]), float(_about_tdc(r, seg)[k])


def burn_angles(r: blockc.Result) -> dict[float, float]:
    """The crank angles (deg after TDC) at which 10, 50 and 90% of cylinder 1's charge has
    burned, from the masses of its zones (the crevice gas counted unburned), and the spark's."""
    seg = _fired_cycle(r)
    a = _about_tdc(r, seg)
    m_b = r["cyl[0].m_b"][seg]
    x = m_b / (m_b + r["cyl[0].m_u"][seg] + r["cyl[0].m_cr"][seg])
    out = {0.0: -math.degrees(r["cyl[0].spark_cycle"][seg][-1])}
    for f in (0.1, 0.5, 0.9):
        k = np.flatnonzero((x >= f) & (a > -60) & (a < 120))[0]
        # interpolate between the frames either side of the crossing
        out[f] = float(np.interp(f, x[k - 1:k + 1], a[k - 1:k + 1]))
    return out


def mean(r: blockc.Result, name: str, n: int = 1) -> float:
    return float(np.mean(r[name][_cycles(r, n)][:-1]))


def polytropic_exponent(r: blockc.Result) -> float:
    """Validation 1's fit: the slope of log p against log V from IVC to TDC, cylinder 1."""
    seg = _fired_cycle(r)
    a = np.mod(_about_tdc(r, seg), 720.0)  # 596 deg (IVC) .. 720 (TDC)
    sel = (a > 597.0) & (a < 719.5)
    p, v = r["cyl[0].p"][seg][sel], r["cyl[0].v"][seg][sel]
    return float(-np.polyfit(np.log(v), np.log(p), 1)[0])


_RUNS: dict[tuple, blockc.Result] = {}


def run(engine: blockc.Program, duration: float = 2.0, **params: float) -> blockc.Result:
    """A run at the given parameters (fired at stoichiometric unless told), cached by them."""
    params = {"fired": 1.0, **params}
    key = (duration, *sorted(params.items()))
    if key not in _RUNS:
        _RUNS[key] = engine.run(duration, params=params)
    return _RUNS[key]


def test_the_cylinders_are_one_loop(engine) -> None:
    assert engine.source.count("for i in range(4)") >= 5
    assert [rep.unrolled for rep in engine.ir.replicas] == [""]


def test_the_engine_alone_is_one_part_whose_machine_code_is_the_systems_plant(engine) -> None:
    """Too large for one kernel's compile and not cut (its for loops stay one loop), the engine
    alone is compiled as one part; its text is the paper's system's plant part, so the two
    share one entry of the cache (whichever is compiled first, the other loads it), and so
    does the engine on the hardware backend (the rig's)."""
    from blockc.build.check import check

    assert engine.system is not None and engine.generated.labels == ["the diagram"]
    assert ", compiled as one part\n" in check(ENGINE).summary()
    system = blockc.compile_system(ENGINE, ROOT / "controllers" / "engine_ctl.blk")
    assert engine.system.paths == system.system.paths[:1]
    assert system.generated.parts[0][1].source == engine.generated.parts[0][1].source
    assert blockc.Program(ENGINE, hardware=True).system.paths == engine.system.paths


def test_motored_compression_is_polytropic_with_exponent_1_25_to_1_35(engine) -> None:
    """Validation 1: heat loss to the walls, the crevices and the blow-by bring the exponent of
    a motored compression below air's 1.37-1.40."""
    for throttle in (10.0, 82.0):
        r = run(engine, 1.0, fired=0.0, throttle_deg=throttle)
        assert 1.25 <= polytropic_exponent(r) <= 1.35


def test_the_air_through_the_throttle_leaves_through_the_exhaust(engine) -> None:
    """Validation 2 (mass): over steady cycles, air and fuel in = gas out, within 1%."""
    for params in ({"throttle_deg": 9.0}, {"throttle_deg": 5.0}, {"fired": 0.0}):
        r = run(engine, **params)
        seg = _cycles(r, 2)
        d = {n: r[n][seg][-1] - r[n][seg][0] for n in ("air_in", "fuel_in", "gas_out")}
        assert d["air_in"] > 0
        assert d["gas_out"] == pytest.approx(d["air_in"] + d["fuel_in"], rel=0.01)
        if params.get("fired", 1.0):
            assert d["air_in"] / d["fuel_in"] == pytest.approx(14.6, rel=0.03)


def _mbt(engine: blockc.Program, throttle: float) -> float:
    """The spark advance that gives the most brake torque at this throttle: a sweep in 4 deg
    steps, and the vertex of the parabola through the best point and its neighbours."""
    sparks = np.arange(12.0, 44.0, 4.0)
    torque = [mean(run(engine, throttle_deg=throttle, spark_adv=s), "t_brake", 4) for s in sparks]
    k = int(np.argmax(torque))
    assert 0 < k < len(sparks) - 1  # a maximum inside the sweep, not at its end
    lo, mid, hi = torque[k - 1], torque[k], torque[k + 1]
    return float(sparks[k] + 2.0 * (lo - hi) / (lo - 2 * mid + hi))


def _throttle_for(engine: blockc.Program, torque: float, spark: float) -> float:
    """The throttle opening that gives `torque` (N m) of brake torque, by bisection."""
    lo, hi = 2.0, 30.0
    for _ in range(9):
        mid = 0.5 * (lo + hi)
        if mean(run(engine, throttle_deg=mid, spark_adv=spark), "t_brake", 4) < torque:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("torque, map_lo, map_hi", [(27.0, 0.30e5, 0.45e5),
                                                    (95.0, 0.65e5, 0.85e5)])
def test_operating_points_at_stoichiometric_and_mbt_spark(engine, torque, map_lo, map_hi) -> None:
    """Validation 3: 27 N m (20 ft-lbf) with the manifold at 0.30-0.45 bar and 95 N m (70 ft-lbf)
    at 0.65-0.85 bar, peak pressure 12-20 deg ATDC, 50% burned 6-12 deg ATDC, 0-90% in 40-65 deg
    at part load, at 1500 rpm, stoichiometric, MBT spark."""
    spark = _mbt(engine, 5.0 if torque < 50 else 9.0)
    throttle = _throttle_for(engine, torque, spark)
    assert _mbt(engine, throttle) == pytest.approx(spark, abs=4.0)  # still MBT there
    r = run(engine, throttle_deg=throttle, spark_adv=spark)
    assert mean(r, "t_brake", 4) == pytest.approx(torque, rel=0.02)
    assert map_lo <= mean(r, "p_man", 4) <= map_hi
    assert r["cyl[0].phi"][-1] == pytest.approx(1.0, abs=0.01)  # stoichiometric
    assert 12.0 <= peak(r)[1] <= 20.0
    angles = burn_angles(r)
    assert 6.0 <= angles[0.5] <= 12.0
    if torque < 50:
        assert 40.0 <= angles[0.9] - angles[0.0] <= 65.0


def test_wide_open_throttle_volumetric_efficiency(engine) -> None:
    """Validation 3: air trapped per cylinder and cycle over the ambient air the displacement
    holds, 0.75-0.95 at wide open throttle."""
    r = run(engine, throttle_deg=82.0)
    seg = _cycles(r, 2)
    air_per_cylinder_cycle = (r["air_in"][seg][-1] - r["air_in"][seg][0]) / 8
    ve = air_per_cylinder_cycle / (1e5 / (287.0 * 300.0) * V_D)
    assert 0.75 <= ve <= 0.95
    assert 0.9e5 < mean(r, "p_man") < 1.0e5


def test_trends_of_mixture_spark_and_throttle(engine) -> None:
    """Validation 4: a leaner mixture burns longer; more spark advance gives an earlier, higher
    peak; more throttle gives more manifold pressure and torque."""
    stoich, lean = run(engine, throttle_deg=7.0), run(engine, throttle_deg=7.0, afr=17.5)
    assert lean["cyl[0].phi"][-1] == pytest.approx(14.6 / 17.5, abs=0.01)
    d_stoich = burn_angles(stoich)[0.9] - burn_angles(stoich)[0.0]
    d_lean = burn_angles(lean)[0.9] - burn_angles(lean)[0.0]
    assert d_lean > d_stoich + 2.0
    peaks = [peak(run(engine, throttle_deg=7.0, spark_adv=s)) for s in (15.0, 25.0, 35.0)]
    assert peaks[0][1] > peaks[1][1] > peaks[2][1]  # earlier
    assert peaks[0][0] < peaks[1][0] < peaks[2][0]  # higher
    points = [run(engine, throttle_deg=t) for t in (4.0, 7.0, 10.0, 20.0)]
    maps = [mean(r, "p_man") for r in points]
    torques = [mean(r, "t_brake", 4) for r in points]
    assert maps == sorted(maps) and torques == sorted(torques)


def test_a_ten_times_finer_step_changes_imep_and_peak_little(engine) -> None:
    """Validation 6: at the 100 us frame, IMEP within 1% and peak pressure within 2% of the same
    diagram run at 10 us."""
    coarse = run(engine, 1.0, throttle_deg=7.0)
    fine = engine.run(1.0, frame="10 us", params={"fired": 1.0, "throttle_deg": 7.0})
    for j in range(4):
        assert imep(coarse, j) == pytest.approx(imep(fine, j), rel=0.01)
    assert peak(coarse)[0] == pytest.approx(peak(fine)[0], rel=0.02)


def test_ab2_at_the_frame_is_within_the_same_tolerance(engine) -> None:
    """`method ab2` (one evaluation of the continuous path per frame, docs/engine.md "Accuracy
    and speed"), at the 100 us frame: IMEP within 1% and peak pressure within 2% of the default
    diagram at 10 us, as validation 6 asks of the default."""
    ab2 = blockc.compile_file(ENGINE, log=LOG, method="ab2")
    assert ab2.method == "ab2"
    coarse = ab2.run(1.0, params={"fired": 1.0, "throttle_deg": 7.0})
    fine = engine.run(1.0, frame="10 us", params={"fired": 1.0, "throttle_deg": 7.0})
    for j in range(4):
        assert imep(coarse, j) == pytest.approx(imep(fine, j), rel=0.01)
    assert peak(coarse)[0] == pytest.approx(peak(fine)[0], rel=0.02)


def test_cylinders_repeat_each_other_180_degrees_apart(engine) -> None:
    r = run(engine, fired=0.0, throttle_deg=10.0)
    seg = _cycles(r)
    p = [r[f"cyl[{j}].p"][seg][:-1] for j in range(4)]
    for j in range(1, 4):  # cyl[j]'s TDC is j * 180 deg = j * 200 frames after cyl[0]'s
        np.testing.assert_allclose(p[j], np.roll(p[0], 200 * j), rtol=0, atol=2e-3 * p[0].max())


def test_the_dynamometer_holds_the_speed_and_measures_the_brake_torque(engine) -> None:
    r = run(engine, throttle_deg=8.0, ideal_dyno=0.0)
    seg = _cycles(r)
    rpm = r["rpm"][seg]
    assert rpm.mean() == pytest.approx(1500.0, rel=1e-3)
    assert np.ptp(rpm) > 1.0  # the crankshaft's speed ripples with the firing pulses
    # friction: Heywood's FMEP correlation at 1500 rpm on the 2.3 L displacement
    fmep = (0.97 + 0.15 * 1.5 + 0.05 * 1.5**2) * 1e5
    assert mean(r, "t_fric") == pytest.approx(fmep * 4 * V_D / (4 * np.pi), rel=2e-3)
    # steady state: what the cylinders give, less friction, is what the dynamometer takes
    brake = mean(r, "t_dyno")
    assert brake == pytest.approx(mean(r, "torque_ind") - mean(r, "t_fric"), rel=0.01)
    assert brake == pytest.approx(mean(r, "t_brake"), rel=1e-9)
    assert brake > 0


def test_cycle_to_cycle_variability_is_seeded_and_off_by_default(engine) -> None:
    base = {"throttle_deg": 8.0, "fired": 1.0}
    off = run(engine, 1.6, **base)
    on = engine.run(1.6, params={**base, "ccv": 0.1, "seed": 7})
    again = engine.run(1.6, params={**base, "ccv": 0.1, "seed": 7})
    other = engine.run(1.6, params={**base, "ccv": 0.1, "seed": 8})
    np.testing.assert_array_equal(on.data, again.data)  # replicated bit for bit by its seed
    assert not np.array_equal(on["cyl[0].burn_cycle"], other["cyl[0].burn_cycle"])
    # off: the duration follows the charge (within 2% while the fuelling trim settles); on: a
    # spread of about ccv = 10%
    late = on["t"] > 0.8
    for j in range(4):
        calm = np.unique(off[f"cyl[{j}].burn_cycle"][late])
        assert np.ptp(calm) < 0.02 * calm.mean()
        draws = np.unique(on[f"cyl[{j}].burn_cycle"][late])
        assert len(draws) >= 8  # one draw per cycle
        assert 0.03 < np.std(draws / calm.mean()) < 0.2
    # each cylinder its own stream
    assert len({tuple(np.unique(on[f"cyl[{j}].burn_cycle"][late])) for j in range(4)}) == 4


def test_actuators_and_sensors_on_the_bus(engine) -> None:
    """bus = 1: pulse widths from AO0-AO3 (2 ms/V), the spark from AO4 (6 deg/V); the plant
    writes the cylinder pressure through an AC-coupled charge amplifier (0.2 V/bar), the
    manifold pressure (10 V = 1.1 bar) and the crank angle (10 V = 720 deg) on its outputs."""
    inputs = {"AI0": 2.5, "AI1": 2.5, "AI2": 2.5, "AI3": 3.0, "AI4": 4.0}
    r = engine.run(0.5, params={"bus": 1.0, "fired": 0.0, "throttle_deg": 7.0}, inputs=inputs)
    late = r["t"] > 0.2
    for j, volts in enumerate((2.5, 2.5, 2.5, 3.0)):
        assert r[f"inj[{j}].pw"][late] == pytest.approx(volts * 2e-3, rel=1e-12)
    assert r["cyl[0].spark_cycle"][late] == pytest.approx(math.radians(24.0), rel=1e-12)
    assert np.ptp(r["cyl[0].burn_cycle"][late]) > 0  # fired by the bus: a burn each cycle
    # the charge amplifier loses the slow mean: its output averages to about zero
    np.testing.assert_allclose(r["v_p[0]"], np.clip(r["p_ac[0]"] / 5e5, -10, 10), rtol=1e-12)
    assert abs(np.mean(r["v_p[0]"][late])) < 0.2 * np.ptp(r["v_p[0]"][late])
    np.testing.assert_allclose(r["v_angle"], r["theta"] / math.radians(72.0), rtol=1e-12)
    np.testing.assert_allclose(r["v_map"], r["p_man"] / 0.11e5, rtol=1e-12)
    out = r.outputs
    assert out["AO7"] == pytest.approx(r["v_angle"][-1], rel=1e-12)
    assert out["AO0"] == pytest.approx(r["v_p[0]"][-1], rel=1e-12)
    assert out["DO0"] == float(r["theta"][-1] < math.radians(10.0))


def test_every_signal_of_the_engine_can_be_logged_by_the_same_machine_code(engine) -> None:
    """The log list is data (codegen/image.py): logging every one of the engine's signals,
    scalar or looped, real or boolean, inside tasks or not, runs the module compiled for LOG,
    and each signal the two lists share has the same samples."""
    every = blockc.compile_file(ENGINE, log=engine.signals)
    assert every.content_hash == engine.content_hash
    assert len(every.log_names) == len(engine.signals) > 1000
    a, b = engine.run(0.05), every.run(0.05)
    for label, name in zip(engine.log_labels, engine.log_names, strict=True):
        np.testing.assert_array_equal(a[label], b[name])
    assert np.isfinite(b.data).all()
