"""Display units (issue 15, points 3-6): the unit each logged signal is shown in (`log p in bar`,
a request's `p in bar`, else its dimension's default), carried by the result into CSV headers
(values in that unit), an NPZ's metadata (values SI), plots' axes and the run's summary."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

import blockc
from blockc.results.plot import plot_log, read_log, read_units
from blockc.results.writers import META
from blockc.units import display_unit, parse_unit
from tests.cli.test_cli import blockc_cli
from tests.test_errors import assert_at, assert_says, one_error

DIAGRAM = """\
diagram shown
  frame 1 ms
  p = INT(1 bar/s, ic = 1 bar)
  a = INT(100 rpm)
  w = 100 rpm + 0 * a
  k = 2 * TIME()
  log p in mbar, a, w, k
end
"""


@pytest.fixture(scope="module")
def result():
    return blockc.compile_string(DIAGRAM, "shown.blk").run(0.5)


@pytest.mark.parametrize(("unit", "shown"), [
    ("Pa", "bar"), ("rad", "deg"), ("rad/s", "rpm"), ("K", "K"), ("s", "s"), ("m", "mm"),
    ("kg", "g"), ("kg/s", "g/s"), ("m^3", "L"), ("N", "N"), ("J", "N*m"), ("W", "kW"),
    ("m/s", "m/s"), ("V", "V"), ("W/m^2/K", "W/m^2/K"), ("m^2/s^2", "kJ/kg"),
    ("kg*m^2", "m^2*kg"),  # (no name of its own: SI base units)
])
def test_each_dimension_has_a_default_display_unit(unit: str, shown: str) -> None:
    assert display_unit(parse_unit(unit)[1]) == shown
    assert parse_unit(shown)[1] == parse_unit(unit)[1]


def test_a_result_knows_each_signals_unit_and_shows_it(result) -> None:
    assert result.units == {"p": "mbar", "a": "deg", "w": "rpm", "k": ""}
    assert np.array_equal(result.shown("p"), result["p"] / 100.0)
    assert result.shown("w")[-1] == pytest.approx(100.0, rel=1e-12)
    assert result.shown("a")[-1] == pytest.approx(300.0, rel=1e-9)  # 100 rpm for 0.5 s


def test_csv_headers_carry_units_and_values_are_in_them(result, tmp_path) -> None:
    path = tmp_path / "log.csv"
    result.save(path)
    header = path.read_text().splitlines()[0]
    assert header == "t [s],p [mbar],a [deg],w [rpm],k"
    cols = read_log(path)
    assert list(cols) == ["t", "p", "a", "w", "k"]
    assert np.array_equal(cols["p"], result["p"] / 100.0)  # (repr round trips a float)
    assert read_units(path) == {"t": "s", "p": "mbar", "a": "deg", "w": "rpm", "k": ""}


def test_npz_values_stay_si_and_its_metadata_says_the_units(result, tmp_path) -> None:
    path = tmp_path / "log.npz"
    result.save(path)
    with np.load(path) as data:
        meta = json.loads(str(data[META]))
        assert np.array_equal(data["p"], result["p"])  # bit for bit: SI
    assert meta["units"] == {"p": "mbar", "a": "deg", "w": "rpm", "k": ""}
    assert meta["diagram"] == "shown" and meta["frame_s"] == 0.001
    assert meta["time"] == {"name": "t", "unit": "s"}
    assert set(read_log(path)) == {"t", "p", "a", "w", "k"}  # (the metadata is no signal)
    assert read_units(path)["p"] == "mbar"


def test_a_log_request_may_name_the_unit() -> None:
    p = blockc.compile_string(DIAGRAM, "shown.blk", log=["p in kPa", "a in rev"])
    r = p.run(0.01)
    assert r.units == {"p": "kPa", "a": "rev"}


def test_a_request_in_a_unit_of_another_dimension_is_refused() -> None:
    with pytest.raises(blockc.BlockcError, match="'p' is a pressure; it cannot be shown in deg"):
        blockc.compile_string(DIAGRAM, "shown.blk", log=["p in deg"])


@pytest.mark.parametrize(("line", "col", "words"), [
    ("log x in deg", 12, "'x' is a pressure; it cannot be shown in deg (an angle)"),
    ("log x in Hz", 12, "cannot be shown in Hz"),
    ("log x in furlong", 12, "furlong"),
])
def test_a_display_unit_of_another_dimension_is_a_located_error(line, col, words) -> None:
    err = one_error(f"diagram d\n  x = INT(1 bar/s)\n  {line}\nend\n")
    assert_at(err, 3, col)
    assert_says(err, words)


def test_rpm_is_not_shown_in_hz() -> None:
    err = one_error("diagram d\n  w = INT(1 rpm/s)\n  log w in Hz\nend\n")
    assert_says(err, "angular speed; it cannot be shown in Hz")


def _labels(monkeypatch) -> list:
    """The axes' labels of every figure plot_log saves."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    seen, save = [], Figure.savefig

    def spy(fig, *args, **kwargs):
        every = [a for ax in fig.axes for a in (ax, *ax.child_axes)]  # (secondary axes too)
        seen.append([(ax.get_xlabel(), ax.get_ylabel(), [ln.get_color() for ln in ax.lines])
                     for ax in every])
        return save(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", spy)
    return seen


@pytest.mark.parametrize("suffix", [".csv", ".npz"])
def test_plot_axes_say_names_and_units(result, tmp_path, monkeypatch, suffix) -> None:
    path = tmp_path / f"log{suffix}"
    result.save(path)
    seen = _labels(monkeypatch)
    plot_log(path, ["p"], out=tmp_path / "one.png")
    plot_log(path, ["p", "w"], out=tmp_path / "two.png")  # two units: an axis each
    plot_log(path, ["w"], x="a", degrees=True, out=tmp_path / "x.png")
    (one,), (left, right), (x_axis,) = seen
    assert one[:2] == ("time [s]", "p [mbar]")
    assert left[1] == "p [mbar]" and right[1] == "w [rpm]"
    assert x_axis[0] == "a [deg]"  # shown in degrees already: not converted again


def test_plot_values_are_in_the_shown_unit(result, tmp_path, monkeypatch) -> None:
    from matplotlib.figure import Figure

    path = tmp_path / "log.npz"
    result.save(path)
    drawn = []
    save = Figure.savefig
    monkeypatch.setattr(Figure, "savefig", lambda fig, *a, **k: (
        drawn.append(fig.axes[0].lines[0].get_ydata()), save(fig, *a, **k))[1])
    plot_log(path, ["p"], out=tmp_path / "p.png")
    assert np.allclose(drawn[0], result["p"] / 100.0, rtol=0, atol=0)


def test_eleven_runs_have_eleven_colours(tmp_path, monkeypatch) -> None:
    from blockc.scenario.summary import composite

    seen = _labels(monkeypatch)
    base = blockc.compile_string(DIAGRAM, "shown.blk").run(0.01)
    runs = {seed: base for seed in range(1, 12)}
    scn = SimpleNamespace(plot_signal="p", log=["p"], plot_reference=None, name="runs",
                          out_dir=tmp_path, plot="runs.png")
    composite(scn, runs)
    ((xlabel, ylabel, colours), *_), = seen
    assert ylabel == "p [mbar]" and xlabel == "time [s]"
    assert len(set(colours)) == 11


def test_a_torque_is_also_drawn_in_ft_lbf(tmp_path, monkeypatch) -> None:
    from blockc.scenario.summary import composite

    seen = _labels(monkeypatch)
    r = blockc.compile_string("diagram q\n  frame 1 ms\n  tq = 30 N*m + 0 * TIME()\nend\n",
                              "q.blk").run(0.01)
    scn = SimpleNamespace(plot_signal="tq", log=["tq"], plot_reference=None, name="q",
                          out_dir=tmp_path, plot="q.png")
    composite(scn, {1: r})
    assert any(label == "ft-lbf" for axes in seen[0] for label in axes[:2])


def test_the_run_summary_prints_values_in_their_units(tmp_path) -> None:
    path = tmp_path / "shown.blk"
    path.write_text(DIAGRAM)
    out = blockc_cli("run", str(path), "--duration", "0.5s")
    assert out.returncode == 0, out.stderr
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("at t = ")][0]
    assert "p = 1500 mbar" in line and "w = 100 rpm" in line and "a = 300 deg" in line


def test_every_default_display_unit_can_be_read_back() -> None:
    """A dimension without a name of its own (1/s^2, 1/m, a power times an angle) is shown in
    a unit that parses to it (or, for the angle, to the named one)."""
    import itertools

    from blockc.units import Dim

    for exps in itertools.product(range(-2, 3), repeat=3):
        for rad in (-1, 0, 1):
            d = Dim((exps[0], exps[1], exps[2], 0, 0, rad))
            unit = display_unit(d)
            if unit:
                got = parse_unit(unit)[1]
                assert got.exps[:-1] == d.exps[:-1] and "Hz" not in unit or got == d, (d, unit)


def test_a_power_made_of_a_torque_and_a_speed_is_shown_in_kw() -> None:
    text = ("diagram pw\n  frame 1 ms\n  param n = 3000 rpm\n  T = 100 N*m + 0 * TIME()\n"
            "  w = n + 0 * TIME() / 1 s\n  P = T * w\n  log P, w\nend\n")
    p = blockc.compile_string(text, "pw.blk")
    assert p.log_units == ["kW", "rpm"]
    assert blockc.compile_string(text, "pw.blk", log=["P in W", "w in rev/min"]).log_units == \
        ["W", "rev/min"]
    with pytest.raises(blockc.BlockcError, match="cannot be shown in Hz"):
        blockc.compile_string(text, "pw.blk", log=["w in Hz"])


def test_a_systems_parts_keep_their_log_units(parts) -> None:
    from blockc.program import compile_system

    plant, ctl = parts
    text = ctl.read_text()
    assert "log e, u, k, back" in text
    ctl.write_text(text.replace("log e, u, k, back", "log e, u in mV, k, back"))
    p = compile_system(plant, ctl)
    shown = dict(zip(p.log_labels, p.log_units, strict=True))
    assert shown.get("ctl.u") == "mV", shown


def test_the_composite_of_a_log_entry_with_its_unit(tmp_path, monkeypatch) -> None:
    from blockc.scenario.summary import composite

    seen = _labels(monkeypatch)
    base = blockc.compile_string(DIAGRAM, "shown.blk").run(0.01)
    scn = SimpleNamespace(plot_signal=None, log=["p in mbar"], plot_reference=None, name="e",
                          out_dir=tmp_path, plot="e.png")
    composite(scn, {1: base})
    assert seen[0][0][1] == "p [mbar]"


PARAMS = """\
diagram tuned
  frame 1 ms
  param speed = 1500 rpm, p_max = 50e5 Pa in bar, gain = 3, m = 2 kg
  param twice = 2 * p_max, lean = -2 kPa, torque = 12 ft*lbf in N*m
  y = INT(gain * speed * 1 s - y) + 0 * twice / p_max + m / m + lean / torque * 0
end
"""


def test_a_parameter_is_shown_in_its_stated_unit_else_its_written_one_else_its_default(
        tmp_path) -> None:
    program = blockc.compile_string(PARAMS, "tuned.blk")
    assert program.param_units == {"speed": "rpm", "p_max": "bar", "gain": "", "m": "kg",
                                   "twice": "bar", "lean": "kPa", "torque": "N*m"}
    assert program.params["p_max"] == 5e6 and program.params["speed"] == pytest.approx(157.0796)
    # the values a log's provenance keeps stay SI; it says each one's unit beside them
    program.run(0.01).save(tmp_path / "run.npz")
    with np.load(tmp_path / "run.npz") as data:
        meta = json.loads(str(data[META]))
    assert meta["params"]["p_max"] == 5e6 and meta["param_units"]["p_max"] == "bar"
    assert "gain" not in meta["param_units"]


def test_the_dump_shows_each_parameter_in_its_unit(tmp_path) -> None:
    (tmp_path / "tuned.blk").write_text(PARAMS)
    out = blockc_cli("dump", str(tmp_path / "tuned.blk"))
    assert out.returncode == 0, out.stderr
    assert "  p_max = 5000000.0 (50 bar)\n" in out.stdout
    assert "  speed = 157.07963267948966 (1500 rpm)\n" in out.stdout
    assert "  gain = 3.0\n" in out.stdout
    # 12 ft*lbf: 12 * 0.3048 m * 4.4482216152605 N (the international foot and pound-force)
    line = next(x for x in out.stdout.splitlines() if x.startswith("  torque = "))
    si, shown, unit = line.removeprefix("  torque = ").replace("(", "").replace(")", "").split()
    assert float(si) == pytest.approx(12 * 0.3048 * 4.4482216152605, rel=1e-12)
    assert float(shown) == pytest.approx(float(si), rel=1e-9) and unit == "N*m"


@pytest.mark.parametrize(("text", "col", "words"), [
    ("param m = 2 kg in bar", 21, "parameter 'm' is a mass; it cannot be shown in bar"),
    ("param w = 100 rad/s in Hz", 26, "cannot be shown in Hz"),
    ("param p = 1 bar in furlong", 22, "furlong"),
])
def test_a_parameters_unit_of_another_dimension_is_a_located_error(text, col, words) -> None:
    err = one_error(f"diagram d\n  {text}\n  x = INT(1 bar/s)\nend\n")
    assert_at(err, 2, col)
    assert_says(err, words)
