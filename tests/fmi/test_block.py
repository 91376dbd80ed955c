"""An FMU in a diagram (`lag = FMU("lag2.fmu", u = u, T = 0.05)`, blocks/fmu.py, elab/fmu.py),
FMI 2.0 and 3.0:
stepped once a frame from the compiled kernel, its outputs one frame behind its inputs, its
parameters the diagram's, two instances apart, a feedback through it without an algebraic
loop, a failed step a located stop with the FMU's message and the log kept, every instance
freed; each mistake in the statement one located message."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import blockc
from tests.fmus.build import build
from tests.test_errors import assert_at, assert_says


@pytest.fixture(scope="module", params=["lag2", "lag3"])
def lag(request, tmp_path_factory) -> Path:
    """The lag FMU of FMI 2.0, then of FMI 3.0: every test here runs with each."""
    return build(request.param, tmp_path_factory.mktemp("fmus"))


def _diagram(lag: Path, body: str) -> str:
    return f'diagram d\n  frame 1 ms\n  {body}\nend\n'.replace("LAG", str(lag))


def _held(u: np.ndarray, T: float, h: float, y0: float = 0.0) -> np.ndarray:
    """The lag's exact solution for an input held over each frame, one frame behind it:
    y[0] = y0, y[k + 1] = u[k] + (y[k] - u[k]) exp(-h / T) (written here, not read from the
    FMU)."""
    y = np.empty(len(u))
    y[0] = y0
    for k in range(len(u) - 1):
        y[k + 1] = u[k] + (y[k] - u[k]) * np.exp(-h / T)
    return y


@pytest.fixture(scope="module")
def stepped(lag) -> blockc.Program:
    return blockc.compile_string(_diagram(lag, 'u = STEP(at = 0.1 s, to = 2)\n'
                                               '  g = FMU("LAG", u = u, T = 0.05)\n'
                                               '  y = g.y\n  log u, y'), "d.blk")


def test_an_fmu_is_stepped_each_frame_one_frame_behind_its_input(stepped) -> None:
    r = stepped.run(0.5)
    assert len(r) == 501 and r["u"][100] == 2.0 and r["u"][99] == 0.0
    np.testing.assert_array_equal(r["y"], _held(r["u"], 0.05, 1e-3))
    assert r["y"][100] == 0.0 and r["y"][101] > 0.0  # the step at t = 0.1 s is seen at 0.101


def test_an_fmus_parameters_are_the_diagrams(stepped) -> None:
    assert stepped.params == {"g.T": 0.05, "g.y0": 0.0}  # given, and the FMU's start value
    r = stepped.run(0.3, params={"g.T": 0.2, "g.y0": 1.5})
    np.testing.assert_array_equal(r["y"], _held(r["u"], 0.2, 1e-3, y0=1.5))


def test_two_instances_of_an_fmu_and_a_feedback_through_one(lag) -> None:
    """`fast` follows its own output fed back (u = 1 - y: no algebraic loop, the FMU's step
    delays it), `slow` a constant; each keeps its own state."""
    program = blockc.compile_string(_diagram(
        lag, 'fast = FMU("LAG", u = 1 - fast.y, T = 0.01)\n'
             '  slow = FMU("LAG", u = 1, T = 1)\n'
             '  a = fast.y\n  b = slow.y\n  log a, b'), "d.blk")
    r = program.run(0.2)
    a = np.zeros(len(r))
    for k in range(len(r) - 1):
        u = 1.0 - a[k]
        a[k + 1] = u + (a[k] - u) * np.exp(-1e-3 / 0.01)
    np.testing.assert_array_equal(r["a"], a)
    np.testing.assert_array_equal(r["b"], _held(np.ones(len(r)), 1.0, 1e-3))


def test_a_failed_step_stops_the_run_with_the_fmus_message_and_keeps_the_log(lag,
                                                                           fmu_folders) -> None:
    program = blockc.compile_string(_diagram(
        lag, 'u = sqrt(0.0505 - TIME())\n  g = FMU("LAG", u = u, T = 0.05)\n'
             '  y = g.y\n  log u, y'), "d.blk")
    with pytest.raises(blockc.SimulationError) as info:
        program.run(0.2)
    assert info.value.message == (
        "FMU 'g' failed its step from t = 0.051 s (frame 51): the input u is not a number; "
        "the log up to t = 0.051 s is kept")
    assert_at(info.value, 4, 3, "d.blk")
    kept = info.value.result
    assert len(kept) == 52 and kept.t[-1] == 51 * 1e-3 and np.isnan(kept["u"][-1])
    np.testing.assert_array_equal(kept["y"][:51], _held(kept["u"][:51], 0.05, 1e-3))
    assert fmu_folders() == []  # the instance freed, its folder removed


def test_a_failed_initialization_is_one_message(stepped) -> None:
    with pytest.raises(blockc.BlockcError) as info:
        stepped.run(0.1, params={"g.T": -1.0})
    assert_says(info.value, "FMU 'lag' (g) failed to initialize", "T must be positive")


@pytest.mark.parametrize(("body", "line", "at", "words"), [
    ('y = 2 * FMU("LAG", u = 1)', 3, "FMU", "an FMU is instantiated by a statement of its own"),
    ('g = FMU("LAG", uu = 1)\n  y = g.y', 3, "uu", "FMU 'lag' has no variable 'uu' (did you "
                                                  "mean 'u'?)"),
    ('g = FMU("LAG", y = 1)\n  x = g.y', 3, "y = 1", "'y' is an output of FMU 'lag', not an "
                                                    "input"),
    ('g = FMU("LAG", 1)\n  y = g.y', 3, "1)", "FMU takes its file first, then its interface "
                                              "if it chooses one, then the FMU's inputs"),
    ('g = FMU(u = 1)\n  y = g.y', 3, "u = 1", "FMU takes its file first, as a string"),
    ('g = FMU("nope.fmu", u = 1)\n  y = g.y', 3, '"nope', "FMU file not found: nope.fmu"),
    ('g = FMU("LAG", u = 1)\n  y = g.z', 4, "g.z", "'z' is not an output of instance 'g' (FMU "
                                                  "'lag'); outputs: y"),
    ('g = FMU("LAG", u = 1, T = TIME())\n  y = g.y', 3, "TIME()", "parameter 'T' of FMU 'lag' "
                                                                 "must be a constant"),
])
def test_each_mistake_in_an_fmu_statement_is_one_located_message(lag, body, line, at,
                                                                 words) -> None:
    text = _diagram(lag, body)
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(text, "d.blk")
    errors = getattr(info.value, "errors", [info.value])
    assert len(errors) == 1, [str(e) for e in errors]
    assert_at(errors[0], line, text.splitlines()[line - 1].index(at) + 1, "d.blk")
    assert_says(errors[0], words)


def test_a_system_whose_plant_holds_an_fmu_runs_part_by_part(lag, tmp_path) -> None:
    """The plant's part steps its FMU (its instance made by the system's run), the controller
    reads the FMU's output through the bus one frame later; the merged kernel computes the
    same, bit for bit."""
    (tmp_path / "plant.blk").write_text(
        f'diagram plant\n  frame 1 ms\n  g = FMU("{lag}", u = 1, T = 0.05)\n'
        '  out = DAC(g.y, ch = 0, bits = 0)\nend\n')
    (tmp_path / "ctl.blk").write_text('diagram ctl\n  frame 1 ms\n  x = ADC(ch = 0, bits = 0)\n'
                                      '  log x\nend\n')
    program, merged = (blockc.compile_system(tmp_path / "plant.blk", tmp_path / "ctl.blk",
                                             log=["plant.g.y", "ctl.x"], parts=parts)
                       for parts in (True, False))
    assert program.system is not None and merged.system is None
    r = program.run(0.1, params={"plant.g.T": 0.04})
    y = _held(np.ones(len(r)), 0.04, 1e-3)
    np.testing.assert_array_equal(r["plant.g.y"], y)
    np.testing.assert_array_equal(r["ctl.x"][1:], y[:-1])
    np.testing.assert_array_equal(merged.run(0.1, params={"plant.g.T": 0.04}).data, r.data)


def test_runs_in_threads_have_their_own_instances(stepped) -> None:
    """Each run its own instance, and the process keeps its working folder (fmpy changes it
    while it loads a library: two loads at once left a worker of this suite in a removed
    FMU folder)."""
    import os
    from concurrent.futures import ThreadPoolExecutor

    folder = os.getcwd()
    values = [0.02, 0.05, 0.1, 0.2] * 3
    alone = [stepped.run(0.3, params={"g.T": T}).data for T in values]
    with ThreadPoolExecutor(4) as pool:
        together = list(pool.map(lambda T: stepped.run(0.3, params={"g.T": T}).data, values))
    for a, b in zip(alone, together, strict=True):
        np.testing.assert_array_equal(a, b)
    assert os.getcwd() == folder


def test_a_library_that_does_not_load_is_a_located_error(lag, tmp_path) -> None:
    """A damaged library in the FMU is one message at its block, and the process's working
    folder stays (fmpy leaves it in the library's folder when the load fails)."""
    import os
    import zipfile

    damaged = tmp_path / "damaged.fmu"
    with zipfile.ZipFile(lag) as zin, zipfile.ZipFile(damaged, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, b"not a library" if item.filename.endswith(".so") else data)
    path = tmp_path / "d.blk"
    path.write_text(_diagram(damaged, 'g = FMU("LAG", u = 1)\n  y = g.y'))
    program = blockc.compile_file(path)
    folder = os.getcwd()
    with pytest.raises(blockc.BlockcError) as info:
        program.run(0.01)
    assert os.getcwd() == folder
    said = info.value.render()
    assert said.startswith(f"{path}:3:3: ") and "its library does not load" in said, said
    assert "binaries/" in said and "blockc-fmu-" not in said  # (the library inside the FMU)


def test_an_edited_fmu_is_read_again(lag, tmp_path) -> None:
    """The compile's cache knows the FMU's content: a new start value of T is seen."""
    import zipfile

    fmu = tmp_path / "lag.fmu"
    fmu.write_bytes(lag.read_bytes())
    (tmp_path / "d.blk").write_text('diagram d\n  frame 1 ms\n  g = FMU("lag.fmu", u = 1)\n'
                                    '  y = g.y\nend\n')
    assert blockc.compile_file(tmp_path / "d.blk").params["g.T"] == 0.1
    with zipfile.ZipFile(lag) as src:
        items = {name: src.read(name) for name in src.namelist()}
    assert items["modelDescription.xml"].count(b'start="0.1"') == 1  # (T's, the only one)
    items["modelDescription.xml"] = items["modelDescription.xml"].replace(b'start="0.1"',
                                                                          b'start="0.3"')
    with zipfile.ZipFile(fmu, "w") as dst:
        for name, data in items.items():
            dst.writestr(name, data)
    assert blockc.compile_file(tmp_path / "d.blk").params["g.T"] == 0.3


@pytest.mark.parametrize("interface", ["co-simulation", "model exchange"])
def test_an_fmu_plant_behind_the_rig_is_the_sim_backend_bit_for_bit(lag, interface,
                                                                      tmp_path) -> None:
    """`backend: udp`: the plant with its FMU in the rig emulator's process, the controller
    here on a hardware kernel, lock-step over loopback; every logged signal is the sim
    backend's (where the system runs as one merged kernel)."""
    from blockc.scenario import load as scenario
    from blockc.scenario import run as experiment

    (tmp_path / "plant.blk").write_text(
        f'diagram plant\n  frame 1 ms\n  drive = ADC(ch = 1, bits = 0)\n'
        f'  g = FMU("{lag}", "{interface}", u = drive, T = 0.05)\n'
        '  out = DAC(g.y, ch = 0, bits = 0)\nend\n')
    (tmp_path / "ctl.blk").write_text(
        'diagram ctl\n  frame 1 ms\n  x = ADC(ch = 0, bits = 0)\n'
        '  u = DAC(1 - 0.5 * x, ch = 1, bits = 0)\nend\n')
    (tmp_path / "s.yaml").write_text(
        "name: fmu_rig\nplant: plant.blk\ncontroller: ctl.blk\nduration: 0.2 s\n"
        "log: [ctl.x, ctl.u, plant.g.y]\noutputs:\n  dir: out\n")
    runs = {}
    for backend in ("sim", "udp"):
        scn = scenario.load(tmp_path / "s.yaml")
        scn.backend, scn.out_dir = backend, tmp_path / backend
        scn.link["timeout"] = 10.0  # (a loaded CI machine)
        runs[backend] = experiment.run(scn, runs=1, progress=False).results[0]
    sim, hw = runs["sim"], runs["udp"]
    assert len(hw) == len(sim) == 201 and set(hw.names) == set(sim.names)
    for name in hw.names:
        np.testing.assert_array_equal(hw[name], sim[name], err_msg=name)
    assert np.ptp(sim["plant.g.y"]) > 0.1  # (the loop did something)


def test_a_failed_step_in_a_systems_part_stops_the_system(lag, tmp_path, fmu_folders) -> None:
    (tmp_path / "plant.blk").write_text(
        f'diagram plant\n  frame 1 ms\n  g = FMU("{lag}", u = sqrt(0.0505 - TIME()))\n'
        '  out = DAC(g.y, ch = 0, bits = 0)\nend\n')
    (tmp_path / "ctl.blk").write_text('diagram ctl\n  frame 1 ms\n  x = ADC(ch = 0, bits = 0)\n'
                                      '  log x\nend\n')
    program = blockc.compile_system(tmp_path / "plant.blk", tmp_path / "ctl.blk")
    assert program.system is not None
    with pytest.raises(blockc.SimulationError) as info:
        program.run(0.2)
    assert info.value.message.startswith(
        "FMU 'plant.g' failed its step from t = 0.051 s (frame 51): the input u is not a "
        "number")
    assert len(info.value.result) == 52 and fmu_folders() == []


def test_a_frame_an_fmu_cannot_step_at_is_a_located_error(tmp_path) -> None:
    """An FMI 3.0 FMU that steps internally by 3 ms: a frame of 1 ms is refused at the compile,
    a run at 1 ms of a program compiled at 6 ms before it starts; 6 ms is stepped."""
    import zipfile

    built = build("lag3", tmp_path / "built")
    fmu = tmp_path / "fixed.fmu"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(fmu, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "modelDescription.xml":
                data = data.replace(b'modelIdentifier="lag3"',
                                    b'modelIdentifier="lag3" fixedInternalStepSize="0.003"')
            dst.writestr(name, data)
    text = f'diagram d\n  frame FRAME\n  g = FMU("{fmu}", u = 1)\n  y = g.y\nend\n'
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(text.replace("FRAME", "1 ms"), "d.blk")
    errors = getattr(info.value, "errors", [info.value])
    assert len(errors) == 1
    assert_at(errors[0], 3, 3, "d.blk")
    assert errors[0].message == ("FMU 'lag' steps internally by 0.003 s: the frame (0.001 s) "
                                 "must be a whole multiple of it")
    program = blockc.compile_string(text.replace("FRAME", "6 ms"), "d.blk")
    assert program.run(0.06)["y"][-1] > 0.0
    with pytest.raises(blockc.BlockcError, match="the frame \\(0.001 s\\) must be a whole"):
        program.run(0.06, frame="1 ms")


def test_an_fmu_of_two_states_and_two_outputs_follows_its_exact_solution(tmp_path) -> None:
    """The suite's mass-spring-damper (FMI 2.0, RK4 within each step) in a diagram, its
    stiffness set by the diagram: x and v against the exact discrete solution of the linear
    system with the force held over each frame (scipy's matrix exponential)."""
    from scipy.linalg import expm

    osc = build("osc2", tmp_path)
    program = blockc.compile_string(
        f'diagram d\n  frame 1 ms\n  f = STEP(at = 0.1 s, to = 2)\n'
        f'  osc = FMU("{osc}", f = f, k = 50)\n  x = osc.x\n  v = osc.v\n  log f, x, v\nend\n',
        "d.blk")
    assert program.params == {"osc.k": 50.0, "osc.c": 0.5, "osc.m": 1.0, "osc.x0": 0.0}
    r = program.run(2.0, params={"osc.x0": 0.01})
    h, k, c = 1e-3, 50.0, 0.5
    # d/dt [x, v, f] = [[0, 1, 0], [-k, -c, 1], [0, 0, 0]] [x, v, f]: f held over the frame
    step = expm(np.array([[0.0, 1.0, 0.0], [-k, -c, 1.0], [0.0, 0.0, 0.0]]) * h)
    state = np.array([0.01, 0.0])
    exact = np.empty((len(r), 2))
    for j in range(len(r)):
        exact[j] = state
        state = (step @ np.array([*state, r["f"][j]]))[:2]
    np.testing.assert_allclose(r["x"], exact[:, 0], rtol=0, atol=1e-11)
    np.testing.assert_allclose(r["v"], exact[:, 1], rtol=0, atol=1e-10)
    assert np.ptp(r["x"]) > 0.05  # (it swung: the step of 2 N on 50 N/m)


def test_a_large_diagram_with_an_fmu_runs_as_one_part_as_its_one_kernel(lag) -> None:
    """A diagram that cannot be cut because it holds an FMU is compiled as one part when it is
    large (here: `segment_blocks` makes 10 blocks large); its FMU is instantiated with the
    diagram's own parameter names (a part of a diagram has no prefix), and it runs as the one
    kernel does, with a parameter given to the run."""
    from blockc.codegen.part import SystemModule

    text = _diagram(lag, "u = STEP(at = 0.1 s, to = 2)\n  g = FMU(\"LAG\", u = u, T = 0.05)\n"
                         "  y = g.y\n" + "".join(f"  z{i} = DINT(y - {i})\n" for i in range(12))
                    + "  log u, y, z11")
    part = blockc.Program((text, "big.blk"), segment_blocks=5)
    one = blockc.Program((text, "big.blk"), parts=False)
    assert isinstance(part.generated, SystemModule) and len(part.generated.parts) == 1
    a, b = part.run(0.3, params={"g.T": 0.2}), one.run(0.3, params={"g.T": 0.2})
    for name in ("u", "y", "z11"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    np.testing.assert_array_equal(a["y"], _held(a["u"], 0.2, 1e-3))
