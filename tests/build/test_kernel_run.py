"""A run in several calls of its kernel (Program.run with `out=`: the log written as the run
goes, build/kernel.py) computes what one call computes, bit for bit: for single kernels of every
kind of value (states, buffers, for loops, event and periodic tasks, noise), for a system's
parts and its merged kernel, with a decimation that does not divide a stretch, on a fault and on
a stop."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc.backends.sim import SimBackend
from tests.build.test_parts import CONTROLLER, FAULTY, PLANT
from tests.conftest import EXAMPLES

DIAGRAMS = ["spring_pi", "four_cylinders", "crank_events", "tank_level", "dc_motor",
            "first_order_lag"]


def _logged(path: Path, names: list[str]) -> np.ndarray:
    """The rows of an NPZ log, time first, as a Result's data."""
    with np.load(path) as z:
        return np.column_stack([z["t"], *(z[n] for n in names)])


@pytest.mark.parametrize("name", DIAGRAMS)
def test_a_run_in_stretches_is_the_run_in_one_call(name, tmp_path) -> None:
    program = blockc.compile_file(EXAMPLES / f"{name}.blk")
    program = blockc.compile_file(EXAMPLES / f"{name}.blk", log=program.signals)
    whole = program.run(0.7, decimate=3)
    assert len(whole) > 50 and len(whole.names) >= 2
    for rows in (1, 7, 64):
        r = program.run(0.7, decimate=3, out=tmp_path / "log.npz", chunk_rows=rows)
        np.testing.assert_array_equal(_logged(tmp_path / "log.npz", r.names), whole.data)
        assert r.rows == len(whole) and r.frames == whole.frames
        assert 1 <= len(r) <= rows  # only the last stretch is held
        np.testing.assert_array_equal(r.data, whole.data[-len(r):])
        assert r.outputs == whole.outputs and r.file == tmp_path / "log.npz"


def _system(d: Path, controller: str, parts: bool) -> blockc.Program:
    (d / "plant.blk").write_text(PLANT)
    (d / "ctl.blk").write_text(controller)
    merged = blockc.compile_system(d / "plant.blk", d / "ctl.blk", parts=False)
    return blockc.compile_system(d / "plant.blk", d / "ctl.blk", log=merged.signals,
                                 parts=parts)


@pytest.fixture(scope="module")
def systems(tmp_path_factory) -> list[blockc.Program]:
    return [_system(tmp_path_factory.mktemp("sys"), CONTROLLER, parts) for parts in (True, False)]


def test_a_system_run_in_stretches_is_the_run_in_one_call(systems, tmp_path) -> None:
    split, merged = systems
    assert split.system is not None and merged.system is None
    for program in systems:
        whole = program.run(0.2, decimate=2, params={"ctl.kp": 2.5})
        # the run did something in every kind of value it carries across a call
        assert whole["plant.wh[2].count"][-1] >= 1 and np.ptp(whole["ctl.slow"]) > 0
        r = program.run(0.2, decimate=2, params={"ctl.kp": 2.5}, out=tmp_path / "s.npz",
                        chunk_rows=9)
        np.testing.assert_array_equal(_logged(tmp_path / "s.npz", r.names), whole.data)
        assert r.outputs == whole.outputs and r.frames == whole.frames == 201


def test_each_run_in_stretches_starts_from_the_initial_states(systems, tmp_path) -> None:
    split, _ = systems
    first = split.run(0.05)
    split.run(0.13, out=tmp_path / "a.npz", chunk_rows=4)  # (leaves its values in the parts)
    split.run(0.05, out=tmp_path / "b.npz", chunk_rows=4)
    np.testing.assert_array_equal(_logged(tmp_path / "b.npz", first.names), first.data)


@pytest.mark.parametrize("parts", [True, False])
def test_a_fault_in_a_stretched_run_keeps_the_file_up_to_the_fault(parts, tmp_path) -> None:
    program = _system(tmp_path, FAULTY, parts)
    with pytest.raises(blockc.SimulationError) as whole:
        program.run(0.1)
    with pytest.raises(blockc.SimulationError) as stretched:
        program.run(0.1, out=tmp_path / "f.npz", chunk_rows=5)
    assert str(stretched.value) == str(whole.value)
    assert "became non-finite at t = 0.022 s (frame 22)" in str(stretched.value)
    kept = stretched.value.result
    assert kept.rows == 22 and len(kept) == 2 and kept.frames == 22
    np.testing.assert_array_equal(_logged(tmp_path / "f.npz", kept.names),
                                  whole.value.result.data)
    assert kept.outputs == whole.value.result.outputs


def test_a_stop_before_the_first_frame_leaves_a_file_of_no_rows(spring_pi, tmp_path) -> None:
    backend = SimBackend()
    backend.stop()
    r = spring_pi.run(1.0, backend=backend, out=tmp_path / "s.csv", chunk_rows=10)
    assert r.frames == 0 and r.rows == 0 and r.run_info.stopped_at == 0
    lines = (tmp_path / "s.csv").read_text().splitlines()
    assert len(lines) == 1 and lines[0].startswith("t [s],")
    assert '"stopped_at_frame": 0' in (tmp_path / "s.report.json").read_text()
