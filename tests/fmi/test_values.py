"""Integer and boolean variables of an FMU (FMI 2.0's Integer, Enumeration and Boolean, FMI
3.0's Int32 and Boolean), beside reals: inputs, outputs and parameters, co-simulation and model
exchange (the suite's gearbox, tests/fmus/gear2.c and gear3.c, whose FMI 2.0 value references
overlap between types as the standard allows); an integer input rounded, one that is not a
number a located stop; a bad parameter value, a boolean input given a number, a type the block
does not read: each one message."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

import blockc
from tests.fmus.build import build
from tests.test_errors import assert_at


@pytest.fixture(scope="module", params=["gear2", "gear3"])
def gear(request, tmp_path_factory):
    return build(request.param, tmp_path_factory.mktemp("fmus"))


def _diagram(fmu, interface: str, extra: str = "") -> str:
    return ("diagram g\n  frame 1 ms\n"
            "  w = 100 + 100 * TIME()\n  sel = 1 + floor(5 * TIME())\n  closed = TIME() > 0.25\n"
            f'  gb = FMU("{fmu}", "{interface}", w_in = w, gear = sel, clutch = closed{extra})\n'
            "  wo = gb.w_out\n  eng = gb.engaged\n  seen = gb.gear_seen\n"
            "  drive = IF(gb.engaged, 1, 2)\n  log w, sel, closed, wo, eng, seen, drive\nend\n")


def _gearbox(w, gear, clutch, n_gears=5, r1=3.5, q=0.7, direct=False):
    """The gearbox's outputs, written here: (w_out, engaged, gear_seen)."""
    drives = (clutch | direct) & (gear >= 1) & (gear <= n_gears)
    ratio = r1 * q ** (np.clip(gear, 1, n_gears) - 1)
    return np.where(drives, w / ratio, 0.0), drives, np.clip(gear, 0, n_gears)


@pytest.mark.parametrize("interface", ["co-simulation", "model exchange"])
def test_integer_and_boolean_inputs_outputs_and_parameters(gear, interface) -> None:
    program = blockc.compile_string(_diagram(gear, interface, ", n_gears = 4"), "g.blk")
    assert program.params == {"gb.r1": 3.5, "gb.q": 0.7, "gb.n_gears": 4.0, "gb.direct": 0.0}
    for params in ({}, {"gb.n_gears": 3, "gb.direct": 1}):
        r = program.run(1.0, params=params)
        n, direct = params.get("gb.n_gears", 4), bool(params.get("gb.direct", 0))
        # the integer and boolean inputs (gear, clutch) one frame behind, from their start
        # values (0, false) at frame 0: a co-simulation step's outputs are seen in the next
        # frame, and a model-exchange FMU's discrete inputs are set in event mode at the next
        # frame time; its real input w_in is this frame's
        gear_then = np.concatenate([[0], r["sel"][:-1]]).astype(int)
        clutch_then = np.concatenate([[False], r["closed"][:-1] != 0])
        w = r["w"] if interface == "model exchange" else np.concatenate([[0.0], r["w"][:-1]])
        w_out, engaged, seen = _gearbox(w, gear_then, clutch_then, n, direct=direct)
        np.testing.assert_allclose(r["wo"], w_out, rtol=1e-15, atol=0)
        np.testing.assert_array_equal(r["eng"], engaged.astype(float))
        np.testing.assert_array_equal(r["seen"], seen.astype(float))
        np.testing.assert_array_equal(r["drive"], np.where(engaged, 1.0, 2.0))
        assert r["eng"].max() == 1.0 and r["eng"].min() == 0.0  # (it engaged and let go)


@pytest.mark.parametrize(("value", "seen"), [(2.5, 3), (2.49, 2), (-0.5, 0), (3.0, 3),
                                             (-2147483648.0, 0), (2147483647.0, 5)])
def test_an_integer_input_is_the_nearest_whole_number(gear, value, seen) -> None:
    program = blockc.compile_string(
        f'diagram g\n  frame 1 ms\n  gb = FMU("{gear}", "model exchange", gear = {value})\n'
        '  seen = gb.gear_seen\n  log seen\nend\n', "g.blk")
    assert program.run(0.002)["seen"][1] == seen  # (set in event mode at the next frame time)


@pytest.mark.parametrize("interface", ["co-simulation", "model exchange"])
def test_an_integer_input_that_is_not_a_number_stops_the_run(gear, interface) -> None:
    program = blockc.compile_string(
        f'diagram g\n  frame 1 ms\n  sel = sqrt(0.0105 - TIME())\n'
        f'  gb = FMU("{gear}", "{interface}", gear = sel)\n  seen = gb.gear_seen\n'
        '  log sel, seen\nend\n', "g.blk")
    with pytest.raises(blockc.SimulationError) as info:
        program.run(0.1)
    assert "an input of an integer variable was not a finite number within a C int's range" \
        in info.value.message
    assert info.value.message.startswith("FMU 'gb' failed")
    assert_at(info.value, 4, 3, "g.blk")
    assert len(info.value.result) == 12 and np.isnan(info.value.result["sel"][-1])


@pytest.mark.parametrize(("params", "words"), [
    ({"gb.n_gears": 2.5}, "'n_gears' is an integer parameter; 2.5 is not a whole number a C "
                          "int holds"),
    ({"gb.n_gears": 3e10}, "'n_gears' is an integer parameter; 3e+10 is not a whole number"),
    ({"gb.direct": 2}, "'direct' is a boolean parameter, 0 or 1; got 2"),
])
def test_a_bad_integer_or_boolean_parameter_is_one_message(gear, params, words) -> None:
    program = blockc.compile_string(_diagram(gear, "co-simulation"), "g.blk")
    with pytest.raises(blockc.BlockcError) as info:
        program.run(0.01, params=params)
    assert words in info.value.message and info.value.message.startswith("FMU 'gearbox' (gb)")
    assert_at(info.value, 6, 3, "g.blk")  # (the FMU statement)


def test_a_boolean_input_takes_a_condition(gear) -> None:
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(
            f'diagram g\n  frame 1 ms\n  gb = FMU("{gear}", clutch = 1.5)\n'
            '  seen = gb.gear_seen\nend\n', "g.blk")
    error = getattr(info.value, "errors", [info.value])[0]
    assert "clutch" in error.message and "bool" in error.message, error.message
    assert error.span.line == 3


def test_a_variable_of_a_type_the_block_does_not_read_is_a_located_error(tmp_path) -> None:
    built = build("gear2", tmp_path / "built")
    fmu = tmp_path / "label.fmu"
    with zipfile.ZipFile(built) as src, zipfile.ZipFile(fmu, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "modelDescription.xml":  # (a String parameter, never set by the model)
                data = data.replace(b"  </ModelVariables>", b'    <ScalarVariable name="label" '
                                    b'valueReference="0" causality="parameter" '
                                    b'variability="fixed"><String start="x"/></ScalarVariable>\n'
                                    b"  </ModelVariables>")
            dst.writestr(name, data)
    text = f'diagram g\n  frame 1 ms\n  gb = FMU("{fmu}", label = 1)\n  seen = gb.gear_seen\nend\n'
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(text, "g.blk")
    error = getattr(info.value, "errors", [info.value])[0]
    assert error.message == ("'label' of FMU 'gearbox' is of type String: an FMU block reads "
                             "and writes FMI 2.0's Real, Integer, Enumeration, Boolean variables "
                             "only")
    assert_at(error, 3, text.splitlines()[2].index("label = 1") + 1, "g.blk")
    # (not named, it is no parameter of the diagram)
    program = blockc.compile_string(text.replace(", label = 1", ""), "g.blk")
    assert "gb.label" not in program.params


_PLAIN = """
import sys, numpy as np, blockc
np.save(sys.argv[3], blockc.compile_file(sys.argv[1]).run(float(sys.argv[2])).data)
"""


@pytest.mark.parametrize("interface", ["co-simulation", "model exchange"])
def test_plain_python_runs_an_fmu_as_the_kernel_does(gear, interface, tmp_path) -> None:
    """NUMBA_DISABLE_JIT=1: the same generated module as plain Python calls the FMU's
    functions through ctypes (runtime/fmi_calls.py, fmi_exchange.py) and gives the compiled
    numbers bit for bit: the gearbox's integers and booleans, and a bouncing ball's events."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    ball = build("ball2" if gear.stem == "gear2" else "ball3", tmp_path / "ball")
    text = _diagram(gear, interface).replace(
        "  log w,", f'  b = FMU("{ball}")\n  h = b.h\n  log h, w,')
    path = tmp_path / "g.blk"
    path.write_text(text)
    compiled = blockc.compile_file(path).run(1.0).data
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "BLOCKC_CACHE_DIR": str(tmp_path / "cache")}
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run([sys.executable, "-c", _PLAIN, str(path), "1.0",
                          str(tmp_path / "py.npy")], env=env, capture_output=True, text=True,
                         timeout=300, cwd=root)
    assert out.returncode == 0, out.stderr
    np.testing.assert_array_equal(np.load(tmp_path / "py.npy"), compiled)
    assert np.ptp(compiled[:, 1]) > 0.5  # (the ball bounced and was kicked)


def test_a_program_with_an_fmu_saves_no_state(gear, tmp_path) -> None:
    """An FMU keeps state of its own that a state file cannot hold (build/state.py): saving
    or loading one is refused with a message, before the run."""
    program = blockc.compile_string(_diagram(gear, "co-simulation"), "g.blk")
    with pytest.raises(blockc.BlockcError, match="a program with FMUs keeps state inside"):
        program.run(0.01, save_state=tmp_path / "s.npz")
    assert not (tmp_path / "s.npz").exists()
