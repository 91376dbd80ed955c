"""A system's parts compiled on their own (codegen/part.py, build/parts.py): the same numbers as
the one merged kernel, frame for frame, in every phase a part has (tasks, events, for loops,
booleans, noise, buffers, the integration method's own values), on a fault and on a stop; and an
edited controller leaves the plant's machine code as it was."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc.backends.sim import SimBackend
from blockc.build.front import Options, compile_front
from blockc.build.sources import SystemSource
from blockc.codegen.hooks import COMPLETED, STOPPED
from blockc.runtime import parts as runtime_parts
from tests.conftest import ROOT
from tests.test_errors import assert_clean_module

# Everything a part keeps from frame to frame: states of two methods' kinds, a for loop whose
# instances have an event task of their own, booleans inside and outside loops, a periodic
# task's held output, a noise stream, a delay line.
PLANT = """
subsystem wheel
    input drive
    output w, hit, count
    param k = 1
    w = INT(drive - k * w)
    hit = w > 0.5
    on rise(hit)
        count = DELAY(count) + 1
    end
end

diagram plant
    frame 1 ms
    method ab2
    u = ADC(ch = 0, bits = 0)
    for j in 0..2
        wh[j] = wheel(drive = u * (j + 1), k = 1 + j)
    end
    z = INT(u - z)
    n = NOISE(seed = 4)
    late = DELAY(u, n = 7)
    any = wh[0].hit or wh[2].hit
    y = DAC(wh[1].w + 0.01 * n + 0.1 * z, ch = 1, bits = 0)
    d = DOUT(any, ch = 2)
end
"""

CONTROLLER = """
diagram ctl
    frame 1 ms
    param r = 1, kp = 3, ki = 2
    x = ADC(ch = 1, bits = 0)
    e = r - x
    i = DINT(ki * e)
    every 5 ms
        slow = DELAY(slow) + e
    end
    flag = DIN(ch = 2)
    u = DAC(kp * e + i + IF(flag, 0.1, 0) + 0.001 * slow, ch = 0, bits = 0, safe = -1)
end
"""

# the square root of a negative number from t = 0.021 s on: the integrator's state is NaN after
# that frame's update
FAULTY = CONTROLLER.replace("i = DINT(ki * e)", "i = DINT(ki * e + sqrt(0.0205 - TIME()))")


def _files(d: Path, controller: str = CONTROLLER) -> tuple[Path, Path]:
    (d / "plant.blk").write_text(PLANT)
    (d / "ctl.blk").write_text(controller)
    return d / "plant.blk", d / "ctl.blk"


@pytest.fixture(scope="module")
def pair(tmp_path_factory) -> tuple[blockc.Program, blockc.Program]:
    """The system as parts, and as one merged kernel, every signal logged."""
    plant, ctl = _files(tmp_path_factory.mktemp("parts"))
    merged = blockc.compile_system(plant, ctl, parts=False)
    signals = merged.signals
    return (blockc.compile_system(plant, ctl, log=signals),
            blockc.compile_system(plant, ctl, log=signals, parts=False))


def test_the_parts_compute_what_the_merged_kernel_computes(pair) -> None:
    split, merged = pair
    assert split.system is not None and merged.system is None
    for decimate in (1, 3):
        a = split.run(0.2, decimate=decimate, params={"ctl.kp": 2.5})
        b = merged.run(0.2, decimate=decimate, params={"ctl.kp": 2.5})
        assert a.names == b.names and len(a.names) > 30
        np.testing.assert_array_equal(a.data, b.data)
        assert a.frames == b.frames == 201
        assert a.outputs == b.outputs
    # the run did something in every kind of value: the event task counted, the slow task
    # held, the noise moved
    assert a["plant.wh[2].count"][-1] >= 1 and np.ptp(a["ctl.slow"]) > 0
    assert np.ptp(a["plant.n"]) > 0


def test_each_run_starts_from_the_initial_states(pair) -> None:
    split, _ = pair
    first = split.run(0.05)
    split.run(0.13)
    np.testing.assert_array_equal(split.run(0.05).data, first.data)


def test_a_fault_in_one_part_stops_both_as_the_merged_kernel_does(tmp_path) -> None:
    plant, ctl = _files(tmp_path, FAULTY)
    outcomes = []
    for parts in (True, False):
        program = blockc.compile_system(plant, ctl, log=["ctl.i", "plant.wh[1].w", "ctl.u"],
                                        parts=parts)
        with pytest.raises(blockc.SimulationError) as info:
            program.run(0.1)
        outcomes.append((str(info.value), info.value.result))
    (said, a), (said_merged, b) = outcomes
    assert said == said_merged
    assert "DINT 'ctl.i' became non-finite at t = 0.022 s (frame 22)" in said
    np.testing.assert_array_equal(a.data, b.data)
    assert a.frames == b.frames == 22 and len(a) == 22
    assert a.outputs == b.outputs and a.outputs["ctl.AO0"] == -1.0  # its safe value


def test_a_stop_request_ends_the_run_of_parts_at_a_frame_boundary(pair) -> None:
    split, _ = pair
    backend = SimBackend()
    backend.stop()
    r = split.run(0.1, backend=backend)
    assert r.frames == 0 and len(r) == 0
    assert r.run_info.stopped_at == 0


def test_the_loop_and_the_kernels_agree_on_the_statuses() -> None:
    assert (runtime_parts.COMPLETED, runtime_parts.STOPPED) == (COMPLETED, STOPPED)


def test_an_edited_controller_compiles_only_the_controller(tmp_path) -> None:
    plant, ctl = _files(tmp_path)
    before = blockc.compile_system(plant, ctl)
    assert before.system is not None
    plant_module, ctl_module = before.system.paths
    machine_code = sorted((plant_module.parent / "__pycache__").glob(f"{plant_module.stem}.*"))
    assert machine_code
    stamps = [p.stat().st_mtime_ns for p in machine_code]
    ctl.write_text(CONTROLLER.replace("    flag = DIN", "    extra = 2 * e\n    flag = DIN"))
    after = blockc.compile_system(plant, ctl, log=["ctl.extra", "ctl.e"])
    assert after.system is not None
    assert after.system.paths[0] == plant_module  # the same text, so the same file
    assert after.system.paths[1] != ctl_module
    assert [p.stat().st_mtime_ns for p in machine_code] == stamps  # loaded, not compiled
    r = after.run(0.01)
    np.testing.assert_array_equal(r["ctl.extra"], 2 * r["ctl.e"])


def test_a_parts_module_imports_only_the_runtime_and_names_what_it_carries(tmp_path) -> None:
    plant, ctl = _files(tmp_path)
    front = compile_front(SystemSource((("plant", plant), ("ctl", ctl))), {},
                          Options(parts=True))
    for prefix, module in front.generated.parts:
        assert_clean_module(module.source)
        tree = ast.parse(module.source)
        part = next(n for n in tree.body if isinstance(n, ast.FunctionDef))
        assert part.name == "part"
        # the carried values are stored back at the exits of a frame, of the initial code and
        # of a resumed run's call (its NOISE streams re-based on their seeds)
        stores = [line.strip() for line in module.source.splitlines()
                  if line.strip().startswith("Xf8[0] = ")]
        assert len(stores) == 3, (prefix, stores)
    plant_module = dict(front.generated.parts)["plant"]
    # the plant carries z and ab2's previous derivative of it (the wheels' values are arrays),
    # the noise generator's counter and its seed's start, and the delay line's position
    assert plant_module.carried == {"f8": 2, "i8": 1, "u8": 2, "b1": 0}


class _Watcher:
    def __init__(self) -> None:
        self.said: list[tuple[str, str]] = []

    def started(self, what: str, size: str, last: float | None) -> None:
        self.said.append((what, size))

    def finished(self, seconds: float) -> None:
        pass


def test_the_progress_names_the_parts_that_compile(tmp_path) -> None:
    # (the diagrams two lines lower: modules of their own, not the ones this process loaded)
    (tmp_path / "plant.blk").write_text("\n\n" + PLANT)
    ctl = tmp_path / "ctl.blk"
    ctl.write_text("\n\n" + CONTROLLER)
    plant = tmp_path / "plant.blk"
    cold = _Watcher()
    blockc.compile_system(plant, ctl, progress=cold)
    assert [what for what, _ in cold.said] == ["plant+ctl"]
    ctl.write_text("\n\n" + CONTROLLER.replace("    flag = DIN",
                                                "    extra = 2 * e\n    flag = DIN"))
    edited = _Watcher()
    blockc.compile_system(plant, ctl, progress=edited)
    (what, size), = edited.said
    assert what == "plant+ctl (part ctl)"
    blocks = int(size.split()[0])
    assert 0 < blocks < int(cold.said[0][1].split()[0]) / 2  # the controller's blocks only
    warm = _Watcher()
    blockc.compile_system(plant, ctl, progress=warm)
    assert warm.said == []


WARM = """
import sys, blockc
class Watcher:
    def started(self, what, size, last): print("compiling", what)
    def finished(self, seconds): pass
blockc.compile_system(sys.argv[1], sys.argv[2], progress=Watcher()).run(0.01)
"""


def test_a_warm_start_finds_the_parts_under_numba_cache_dir(tmp_path) -> None:
    """With NUMBA_CACHE_DIR numba keeps the machine code there, not beside the module: a
    second process still finds every part compiled."""
    plant, ctl = _files(tmp_path)
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
           "BLOCKC_CACHE_DIR": str(tmp_path / "cache")}
    said = [subprocess.run([sys.executable, "-c", WARM, str(plant), str(ctl)], env=env,
                           capture_output=True, text=True, timeout=300, cwd=ROOT)
            for _ in range(2)]
    assert [s.returncode for s in said] == [0, 0], said[0].stderr + said[1].stderr
    assert "compiling plant+ctl" in said[0].stdout
    assert said[1].stdout == ""
    assert any((tmp_path / "numba").rglob("*.nbi"))


def test_a_part_whose_compile_process_fails_compiles_here(tmp_path, monkeypatch) -> None:
    """The parallel compile is an optimization: a process that fails costs only time."""
    from blockc.build import parts as build_parts

    monkeypatch.setattr(build_parts, "_COMPILE", "raise SystemExit(3)\n")
    monkeypatch.setattr(build_parts, "_cores", lambda: 2)  # (a lane of its own: a process)
    started: list[list[str]] = []
    original = build_parts._compile_process

    def failing(path):
        started.append([str(path)])
        return original(path)

    monkeypatch.setattr(build_parts, "_compile_process", failing)
    (tmp_path / "plant.blk").write_text("\n\n\n" + PLANT)  # (modules of their own)
    (tmp_path / "ctl.blk").write_text("\n\n\n" + CONTROLLER)
    program = blockc.compile_system(tmp_path / "plant.blk", tmp_path / "ctl.blk")
    assert len(started) == 1  # the second part went to a process, which failed
    assert program.system is not None and program.system.compiled()
    r = program.run(0.05)
    assert r.frames == 51 and np.all(np.isfinite(r.data))


def test_cold_parts_share_one_compiling_process_per_core(tmp_path, monkeypatch) -> None:
    """A process costs a second or two to start: the cold parts go to one lane per core,
    balanced by their text, and one process compiles its lane's parts one after the other."""
    from blockc.build import parts as build_parts
    from blockc.build.cache import is_compiled, write_generated

    sized = []
    for size in (5, 9, 1, 7, 3, 8):
        sized.append(tmp_path / f"m{size}.py")
        sized[-1].write_text("#" * size)
    lanes = build_parts._lanes(sized, 2)
    assert [[p.name for p in lane] for lane in lanes] == [["m9.py", "m5.py", "m3.py"],
                                                          ["m8.py", "m7.py", "m1.py"]]
    assert [len(lane) for lane in build_parts._lanes(sized[:2], 8)] == [1, 1]
    assert build_parts._lanes([], 2) == [[]]
    # one process, two parts: both compiled into the cache
    monkeypatch.setenv("BLOCKC_CACHE_DIR", str(tmp_path / "cache"))
    plant, ctl = _files(tmp_path)
    front = compile_front(SystemSource((("plant", plant), ("ctl", ctl))), {},
                          Options(parts=True))
    paths = [write_generated(module.source) for _, module in front.generated.parts]
    assert len(paths) == 2 and not any(is_compiled(p) for p in paths)
    process = build_parts._compile_process(paths)
    assert process.wait(timeout=300) == 0
    assert all(is_compiled(p) for p in paths)


def test_processes_that_compile_one_system_at_once_share_the_cache(tmp_path) -> None:
    """Study workers racing on a cold cache (issue 19): each of two processes writes the
    modules by write-then-rename and numba its machine code as it does; both run, and a
    later process finds every part compiled."""
    plant, ctl = _files(tmp_path)
    env = {**os.environ, "BLOCKC_CACHE_DIR": str(tmp_path / "cache")}
    racing = [subprocess.Popen([sys.executable, "-c", WARM, str(plant), str(ctl)], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               cwd=ROOT) for _ in range(2)]
    said = [p.communicate(timeout=300) for p in racing]
    assert [p.returncode for p in racing] == [0, 0], [err for _, err in said]
    assert any("compiling plant+ctl" in out for out, _ in said)
    later = subprocess.run([sys.executable, "-c", WARM, str(plant), str(ctl)], env=env,
                           capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert later.returncode == 0 and later.stdout == "", later.stderr
    assert not list((tmp_path / "cache").glob(".tmp_*"))  # (no half-written module left)
