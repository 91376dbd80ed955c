"""The suite's own FMUs (tests/fmus, compiled here from C) and what blockc reads of an FMU
(blockc/fmi/description.py): the FMUs pass `fmpy validate` and compute what the model's exact
solution says; each mistake about an FMU is one located message."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np
import pytest

from blockc.errors import BlockcError, Span
from blockc.fmi import CO_SIMULATION, MODEL_EXCHANGE, read_fmu
from tests.fmus.build import build

WHERE = Span("d.blk", 3, 15, 3, 27)


@pytest.fixture(scope="module")
def lag(tmp_path_factory) -> Path:
    return build("lag2", tmp_path_factory.mktemp("fmus"))


@pytest.mark.parametrize("name", ["lag2", "lag3", "osc2", "ball2", "ball3"])
def test_the_suites_fmus_are_valid(name, tmp_path) -> None:
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(build(name, tmp_path))) == []


@pytest.mark.parametrize("name", ["lag2", "lag3"])
def test_the_suites_lag_fmus_are_the_exact_solution_of_their_model(name, tmp_path) -> None:
    """Run by fmpy alone, FMI 2.0 and 3.0: y(t) = u + (y0 - u) exp(-t / T) for a held input."""
    import fmpy

    r = fmpy.simulate_fmu(str(build(name, tmp_path)), stop_time=1.0, output_interval=0.01,
                          start_values={"T": 0.2, "u": 2.0, "y0": 0.5})
    exact = 2.0 + (0.5 - 2.0) * np.exp(-r["time"] / 0.2)
    assert len(r) == 101
    np.testing.assert_allclose(r["y"], exact, rtol=0, atol=1e-14)


def test_an_fmus_description_is_read_by_name(lag) -> None:
    model = read_fmu(lag, WHERE)
    assert (model.name, model.fmi_version, model.interfaces, model.interface) == (
        "lag", "2.0", {CO_SIMULATION: "lag", MODEL_EXCHANGE: "lag"}, CO_SIMULATION)
    assert model.step_size == 0.001 and model.variable_step
    u = model.variable("u", ("input",), "an input", WHERE)
    t = model.variable("T", ("parameter",), "a parameter", WHERE)
    assert (u.value_reference, u.start) == (0, "1")
    assert (t.value_reference, t.start, t.unit, t.variability) == (2, "0.1", "s", "fixed")
    assert model.variable("y", ("output",), "an output", WHERE).value_reference == 1


@pytest.mark.parametrize(("name", "causality", "what", "message"), [
    ("yy", ("output",), "an output", "FMU 'lag' has no variable 'yy' (did you mean 'y'?)"),
    ("T", ("input",), "an input", "'T' is a parameter of FMU 'lag', not an input"),
    ("y", ("input",), "an input", "'y' is an output of FMU 'lag', not an input"),
])
def test_a_wrong_variable_is_a_located_error(lag, name, causality, what, message) -> None:
    model = read_fmu(lag, WHERE)
    with pytest.raises(BlockcError) as info:
        model.variable(name, causality, what, WHERE)
    assert info.value.message == message and info.value.span == WHERE


def _copy_with(lag: Path, folder: Path, drop: str = "", replace: tuple[str, str] = ("", "")
               ) -> Path:
    """The lag FMU with its members named `drop` left out, or its description edited."""
    out = folder / f"edited{len(list(folder.glob('edited*.fmu')))}.fmu"
    with zipfile.ZipFile(lag) as src, zipfile.ZipFile(out, "w") as dst:
        for item in src.namelist():
            if drop and item.startswith(drop):
                continue
            data = src.read(item)
            if item == "modelDescription.xml" and replace[0]:
                data = data.replace(replace[0].encode(), replace[1].encode())
            dst.writestr(item, data)
    return out


def test_each_bad_fmu_is_one_located_message(lag, tmp_path) -> None:
    (tmp_path / "text.fmu").write_text("not a zip")
    cases = [
        (tmp_path / "missing.fmu", f"FMU file not found: {tmp_path / 'missing.fmu'}"),
        (tmp_path / "text.fmu", "is not an FMU (an FMU is a zip archive)"),
        (_copy_with(lag, tmp_path, drop="modelDescription.xml"),
         "is not an FMU: it has no modelDescription.xml"),
        (_copy_with(lag, tmp_path, drop="binaries/"),
         "FMU 'lag' has no binary for this machine (binaries/linux64); it has none"),
        (_copy_with(lag, tmp_path, replace=('fmiVersion="2.0"', 'fmiVersion="1.0"')),
         "the model description is not valid"),
        (_copy_with(lag, tmp_path, replace=('valueReference="2"', 'valueReference="x"')),
         "the model description is not valid"),
    ]
    for path, message in cases:
        with pytest.raises(BlockcError) as info:
            read_fmu(path, WHERE)
        assert message in str(info.value), (path, str(info.value))
        assert info.value.span == WHERE and "\n" not in str(info.value)


def test_an_fmi3_description_is_read_too(tmp_path) -> None:
    model = read_fmu(build("lag3", tmp_path), WHERE)
    assert (model.fmi_version, model.guid, model.interfaces) == (
        "3.0", "{6f3b1c2e-blockc-lag3}", {CO_SIMULATION: "lag3", MODEL_EXCHANGE: "lag3"})
    assert model.variable("T", ("parameter",), "a parameter", WHERE).type == "Float64"
    assert model.variable("y", ("output",), "an output", WHERE).value_reference == 1


@pytest.mark.parametrize("ball", ["ball2", "ball3"])
def test_an_interface_the_fmu_does_not_offer_is_refused(ball, tmp_path) -> None:
    path = build(ball, tmp_path)
    with pytest.raises(BlockcError) as info:
        read_fmu(path, WHERE, interface=CO_SIMULATION)
    assert info.value.message == "FMU 'ball' offers model exchange, not co-simulation"
    assert info.value.span == WHERE
    assert read_fmu(path, WHERE).interface == MODEL_EXCHANGE  # (the one it offers)


def test_a_model_exchange_description_says_its_states_and_dependencies(lag) -> None:
    model = read_fmu(lag, WHERE, interface=MODEL_EXCHANGE)
    assert (model.interface, model.states, model.n_indicators) == (MODEL_EXCHANGE, ["y"], 0)
    assert model.dependencies == {"y": ("y",), "e": ("u", "y")}
