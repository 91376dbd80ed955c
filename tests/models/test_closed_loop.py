"""The controller (controllers/engine_ctl.blk) closing the loop on the engine model through the
I/O bus only, on shortened torque ramps: torque follows the demand, the burn duration holds its
set point, runs replicate by their seed, and a sensor fault makes the controller fall back to
its scheduled values and say so."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

import blockc
from tests.conftest import ROOT

PLANT = ROOT / "models" / "engine" / "engine4.blk"
CONTROLLER = ROOT / "controllers" / "engine_ctl.blk"
LOG = ["ctl.demand", "ctl.torque", "ctl.throttle", "ctl.spark", "ctl.status", "ctl.pw[*]",
       "ctl.an[*].d90", "ctl.d90_set", "ctl.an[*].a50", "ctl.fuel[*].trim", "ctl.drive.pos",
       "plant.t_brake", "plant.cyl[*].phi", "plant.stepper.opening", "plant.stepper.lost",
       "plant.inj[*].pw", "plant.cyl[0].spark_cycle"]
# 20 ft-lbf, a ramp to 70 from 2 to 4 s, held, and back from 6 to 8 s
SHORT = {"ctl.up_start": "2 s", "ctl.up_end": "4 s", "ctl.down_start": "6 s",
         "ctl.down_end": "8 s", "plant.bus": 1, "plant.throttle_deg": 5}
HOLDS = [(1.5, 2.0), (4.8, 6.0), (9.0, 10.0)]


@pytest.fixture(scope="module")
def system() -> blockc.Program:
    # no overrides at compile time: the parameters go to each run (the scenario runner's way,
    # so that tests/scenario/test_run.py finds this compiled system in the cache)
    return blockc.compile_system(PLANT, CONTROLLER, log=LOG)


_RUNS: dict[tuple, blockc.Result] = {}


def run(system: blockc.Program, duration: float = 10.0, **params: float) -> blockc.Result:
    key = (duration, *sorted(params.items()))
    if key not in _RUNS:
        _RUNS[key] = system.run(duration, params={**SHORT, **params}, decimate=10)
    return _RUNS[key]


def _in(r: blockc.Result, spans) -> np.ndarray:
    mask = np.zeros(len(r), dtype=bool)
    for a, b in spans:
        mask |= (r.t >= a) & (r.t <= b)
    return mask


@pytest.mark.parametrize("ccv", [0.0, 0.05])
def test_torque_reaches_and_holds_its_demand(system, ccv) -> None:
    r = run(system, **{"plant.ccv": ccv, "plant.seed": 3})
    hold = _in(r, HOLDS)
    err = r["ctl.torque"][hold] - r["ctl.demand"][hold]
    assert abs(np.mean(err)) < 1.5  # N m
    assert np.sqrt(np.mean(err**2)) < (2.0 if ccv == 0 else 4.0)
    # the ramp is followed within 10 N m, half a second behind at most
    ramp = _in(r, [(2.5, 4.0), (6.5, 8.0)])
    lagged = np.interp(r.t[ramp] - 0.5, r.t, r["ctl.demand"])
    assert np.all(np.abs(r["ctl.torque"][ramp] - r["ctl.demand"][ramp]) < 10.0)
    assert np.all(np.minimum(np.abs(r["ctl.torque"][ramp] - r["ctl.demand"][ramp]),
                             np.abs(r["ctl.torque"][ramp] - lagged)) < 6.0)
    # the brake torque of the plant, not only the controller's measurement of it
    steady = _in(r, [HOLDS[1]])
    assert np.mean(r["plant.t_brake"][steady]) == pytest.approx(70 * 1.3558179483314004, rel=0.03)
    # the stepper was driven within its rate: no step lost
    assert r["plant.stepper.lost"][-1] == 0
    assert np.degrees(r["plant.stepper.opening"][-1]) == pytest.approx(
        5.0 + 0.36 * r["ctl.drive.pos"][-1], abs=1e-9)


def test_burn_duration_holds_its_set_point(system) -> None:
    """Within 5% in steady state (each cylinder's mean over the holds), and the mixture that
    gives it is about stoichiometric, as the set points were measured."""
    r = run(system, **{"plant.ccv": 0.0})
    hold = _in(r, HOLDS[1:])
    for j in range(4):
        rel = (r[f"ctl.an[{j}].d90"][hold] - r["ctl.d90_set"][hold]) / r["ctl.d90_set"][hold]
        assert abs(np.mean(rel)) < 0.05
        assert np.mean(np.abs(rel)) < 0.05
        assert 0.95 < np.mean(r[f"plant.cyl[{j}].phi"][hold]) < 1.05
    # the spark moved towards MBT: the mean 50% angle near its target
    a50 = np.mean([np.degrees(r[f"ctl.an[{j}].a50"][hold]).mean() for j in range(4)])
    assert a50 == pytest.approx(11.0, abs=1.5)
    assert np.ptp(r["ctl.spark"]) > 0  # the loop worked


def test_no_non_finite_value_and_runs_replicate_by_seed(system) -> None:
    a = run(system, **{"plant.ccv": 0.05, "plant.seed": 3})
    assert np.all(np.isfinite(a.data))
    again = system.run(10.0, params={**SHORT, "plant.ccv": 0.05, "plant.seed": 3}, decimate=10)
    np.testing.assert_array_equal(again.data, a.data)
    other = run(system, **{"plant.ccv": 0.05, "plant.seed": 4})
    assert not np.array_equal(other["ctl.torque"], a["ctl.torque"])
    assert np.all(np.isfinite(other.data))


def test_a_dead_pressure_channel_falls_back_to_scheduled_values(system) -> None:
    """Cylinder 3's transducer dies (its channel reads 0 V): the controller says so (status 1)
    within two cycles, freezes the fuel trims (speed-density fuel only), puts the spark back on
    its schedule, and keeps following the torque demand with the air loop."""
    r = run(system, **{"plant.dead_pressure": 2.0, "plant.ccv": 0.0})
    late = r.t > 0.5
    assert np.all(r["ctl.status"][late] == 1)
    assert np.all(np.degrees(r["ctl.spark"][late]) == pytest.approx(24.0))
    for j in range(4):
        assert np.all(r[f"ctl.pw[{j}]"][late] == r["ctl.pw[0]"][late])  # no trim anywhere
    hold = _in(r, HOLDS)
    err = r["ctl.torque"][hold] - r["ctl.demand"][hold]
    assert abs(np.mean(err)) < 2.0 and np.all(np.isfinite(r.data))


def test_a_missing_tdc_reference_falls_back_too(system) -> None:
    r = run(system, 3.0, **{"plant.tdc_lost": 1.0})
    late = r.t > 1.0  # three cycles without the reference
    assert np.all(r["ctl.status"][late] >= 8)
    assert np.all(np.degrees(r["ctl.spark"][late]) == pytest.approx(24.0))
    assert np.all(r["ctl.status"][r.t < 0.2] < 8)  # before three cycles have passed, not yet
    assert math.isfinite(float(r["ctl.torque"][-1]))


PLAIN = """
import sys, numpy as np, blockc
from tests.models.test_closed_loop import CONTROLLER, PLANT, SHORT
program = blockc.compile_system(PLANT, CONTROLLER, log=sys.argv[2:])
assert program.system is None  # plain Python runs the one merged kernel
np.save(sys.argv[1], program.run(0.01, params=SHORT).data)
"""


def test_the_parts_compute_what_the_merged_kernel_computes_as_plain_python(system, tmp_path
                                                                           ) -> None:
    """The paper's system as parts, each compiled on its own, against its one merged kernel run
    as plain Python (NUMBA_DISABLE_JIT=1): every signal of both parts, frame for frame."""
    every = blockc.compile_system(PLANT, CONTROLLER, log=system.signals)  # (a log is data)
    assert every.system is not None and len(every.log_names) > 1400
    parts = every.run(0.01, params=SHORT)
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "BLOCKC_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", PLAIN, str(tmp_path / "plain.npy"),
                           *system.signals], env=env, capture_output=True, text=True,
                          timeout=600, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    np.testing.assert_array_equal(parts.data, np.load(tmp_path / "plain.npy"))
    assert parts.data.shape[0] == 101


def test_the_paper_system_run_in_stretches_is_the_run_in_one_call(system, tmp_path) -> None:
    """Every value the engine and the controller carry from frame to frame survives the calls
    of a run whose log is written as it goes: every signal of both, frame for frame."""
    every = blockc.compile_system(PLANT, CONTROLLER, log=system.signals)
    whole = every.run(0.03, params=SHORT)
    stretched = every.run(0.03, params=SHORT, out=tmp_path / "all.npz", chunk_rows=7)
    assert stretched.rows == len(whole) == 301 == 43 * 7 and len(stretched) == 7
    with np.load(tmp_path / "all.npz") as z:
        for j, name in enumerate(whole.names, start=1):
            np.testing.assert_array_equal(z[name], whole.data[:, j], err_msg=name)
    np.testing.assert_array_equal(stretched.data, whole.data[-len(stretched):])
