"""The four-cylinder engine, motored on the dynamometer (models/engine/engine4.blk): the air path
conserves mass, the throttle sets the manifold pressure, and the four cylinders (one for loop)
repeat each other 180 deg apart."""

from __future__ import annotations

import numpy as np
import pytest

import blockc

from .conftest import ROOT

ENGINE = ROOT / "models" / "engine" / "engine4.blk"
CYCLE = 800  # frames per engine cycle at 1500 rpm and 100 us


@pytest.fixture(scope="module")
def engine() -> blockc.Program:
    return blockc.compile_file(ENGINE)


@pytest.fixture(scope="module")
def runs(engine) -> dict[float, blockc.Result]:
    # throttle openings are parameters: one compiled program for every run
    return {deg: engine.run(1.2, params={"throttle_deg": deg}) for deg in (5.0, 10.0, 90.0)}


def _last_cycle(r: blockc.Result) -> slice:
    return slice(len(r) - CYCLE - 1, len(r))


def test_the_cylinders_are_one_loop(engine) -> None:
    assert engine.source.count("for i in range(4)") >= 5
    assert [rep.unrolled for rep in engine.ir.replicas] == [""]


def test_air_in_equals_air_out_over_a_steady_cycle(runs) -> None:
    for r in runs.values():
        last = _last_cycle(r)
        t = r["t"][last]
        throttle = np.trapezoid(r["mdot_th"][last], t)
        inducted = sum(np.trapezoid(r[f"cyl[{j}].mdot_in"][last], t) for j in range(4))
        tail = np.trapezoid(r["mdot_tail"][last], t)
        assert throttle > 0
        assert inducted == pytest.approx(throttle, rel=1e-3)
        assert tail == pytest.approx(throttle, rel=1e-3)


def test_more_throttle_more_manifold_pressure_and_air(runs) -> None:
    mean = {deg: r["p_man"][_last_cycle(r)].mean() for deg, r in runs.items()}
    air = {deg: np.trapezoid(r["mdot_th"][_last_cycle(r)], r["t"][_last_cycle(r)])
           for deg, r in runs.items()}
    assert mean[5.0] < mean[10.0] < mean[90.0]
    assert air[5.0] < air[10.0] < air[90.0]
    assert 0.2e5 < mean[5.0] < 0.6e5  # part load: a strongly throttled manifold
    assert 0.95e5 < mean[90.0] < 1.0e5  # wide open: just below ambient


def test_cylinders_repeat_each_other_180_degrees_apart(runs) -> None:
    r = runs[10.0]
    frames = slice(len(r) - CYCLE, len(r))  # exactly one cycle
    p = [r[f"cyl[{j}].p"][frames] for j in range(4)]
    for j in range(1, 4):  # cyl[j]'s TDC is j * 180 deg = j * 200 frames after cyl[0]'s
        np.testing.assert_allclose(p[j], np.roll(p[0], 200 * j), rtol=0, atol=1e-3 * p[0].max())


def test_fired_torque_rises_with_throttle_and_motored_torque_is_a_loss(engine) -> None:
    torque = {}
    for deg in (6.0, 10.0, 90.0):  # `fired` is a parameter: the same compiled program
        r = engine.run(1.2, params={"throttle_deg": deg, "fired": 1})
        torque[deg] = r["torque_ind"][-CYCLE:].mean()
    assert 0 < torque[6.0] < torque[10.0] < torque[90.0]
    motored = engine.run(1.2, params={"throttle_deg": 10.0})
    # pumping and wall heat: the motored cycle takes work from the crankshaft
    assert -20.0 < motored["torque_ind"][-CYCLE:].mean() < 0.0


def test_the_dynamometer_holds_the_speed_and_measures_the_brake_torque(engine) -> None:
    r = engine.run(2.0, params={"throttle_deg": 8.0, "fired": 1, "ideal_dyno": 0})
    last = slice(len(r) - CYCLE, len(r))  # one cycle, after 1.9 s
    rpm = r["rpm"][last]
    assert rpm.mean() == pytest.approx(1500.0, rel=1e-3)
    assert np.ptp(rpm) > 1.0  # the crankshaft's speed ripples with the firing pulses
    # friction: Heywood's FMEP correlation at 1500 rpm on the 2.3 L displacement
    fmep = (0.97 + 0.15 * 1.5 + 0.05 * 1.5**2) * 1e5
    v_disp = 4 * np.pi / 4 * 0.096**2 * 0.0794
    assert r["t_fric"][last].mean() == pytest.approx(fmep * v_disp / (4 * np.pi), rel=2e-3)
    # steady state: what the cylinders give, less friction, is what the dynamometer takes
    brake = r["t_dyno"][last].mean()
    assert brake == pytest.approx(r["torque_ind"][last].mean() - r["t_fric"][last].mean(),
                                  rel=0.01)
    assert brake > 0


def test_cycle_to_cycle_variability_is_seeded_and_off_by_default(engine) -> None:
    base = {"throttle_deg": 8.0, "fired": 1}
    off = engine.run(0.8, params=base)
    assert np.all(off["cyl[0].burn_cycle"] == np.radians(60.0))
    on = engine.run(0.8, params={**base, "ccv": 0.1, "seed": 7})
    again = engine.run(0.8, params={**base, "ccv": 0.1, "seed": 7})
    other = engine.run(0.8, params={**base, "ccv": 0.1, "seed": 8})
    np.testing.assert_array_equal(on.data, again.data)  # replicated bit for bit by its seed
    assert not np.array_equal(on["cyl[0].burn_cycle"], other["cyl[0].burn_cycle"])
    # one draw per cycle, per cylinder, each cylinder its own stream
    draws = {j: np.unique(on[f"cyl[{j}].burn_cycle"]) for j in range(4)}
    assert all(8 <= len(d) <= 12 for d in draws.values())  # 10 cycles, and the initial 60 deg
    assert len({tuple(d) for d in draws.values()}) == 4
    spread = np.std(np.concatenate([d[d != np.radians(60.0)] for d in draws.values()]))
    assert 0.03 * np.radians(60.0) < spread < 0.2 * np.radians(60.0)  # about ccv = 10%
    # and the cycles differ: the peak pressures of cylinder 1 over the cycles spread out
    peaks = on["cyl[0].p"].reshape(-1)[: 10 * CYCLE].reshape(10, CYCLE).max(axis=1)
    assert np.ptp(peaks[3:]) > 0.02 * peaks[3:].mean()
