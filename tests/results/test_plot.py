"""`blockc plot`: logs read back from CSV and NPZ, drawn into PNGs; bad logs and options are
clear errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc import BlockcError
from blockc.results.plot import broken_at_wraps, plot_log, read_log
from tests.cli.test_cli import blockc_cli

TEXT = """diagram wave
  frame 1 ms
  theta = INT(3000 rpm, wrap = 360 deg)
  y = sin(theta)
  log theta, y
end
"""


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> tuple[blockc.Result, Path, Path]:
    r = blockc.compile_string(TEXT, "wave.blk").run(0.1)
    d = tmp_path_factory.mktemp("logs")
    r.save(d / "run.npz")
    r.save(d / "run.csv")
    return r, d / "run.npz", d / "run.csv"


def test_logs_read_back_as_they_were_written(logs) -> None:
    r, npz, csv_path = logs
    for path in (npz, csv_path):
        cols = read_log(path)
        assert list(cols) == ["t", "theta", "y"]
        np.testing.assert_array_equal(cols["t"], r.t)
        np.testing.assert_array_equal(cols["y"], r["y"])  # CSV keeps every digit (repr)


def test_plot_writes_a_png_against_an_angle(logs, tmp_path: Path) -> None:
    import matplotlib.image

    _, npz, _ = logs
    out = plot_log(npz, ["y"], x="theta", degrees=True, out=tmp_path / "y.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert matplotlib.image.imread(out).shape[:2] == (450, 800)
    assert plot_log(npz, ["y", "theta"]) == npz.with_suffix(".png")  # default name, vs time


def test_a_wrapped_angle_is_drawn_cycle_over_cycle() -> None:
    x = np.array([300.0, 340.0, 20.0, 60.0, 350.0, 10.0])
    y = np.arange(6.0)
    xs, ys = broken_at_wraps(x, y)
    assert np.flatnonzero(np.isnan(xs)).tolist() == [2, 6]  # a gap before each new cycle
    np.testing.assert_array_equal(ys[~np.isnan(ys)], y)


def test_an_x_that_goes_back_smoothly_is_one_line() -> None:
    """A p-V loop: the volume falls and rises again; nothing is broken."""
    a = np.linspace(0, 4 * np.pi, 200)
    v, p = 1.5 - np.cos(a), 1 / (1.5 - np.cos(a))
    xs, ps = broken_at_wraps(v, p)
    assert not np.isnan(xs).any()
    np.testing.assert_array_equal(ps, p)


@pytest.mark.parametrize(("args", "words"), [
    (dict(ys=["z"]), ["no signal 'z'", "the log has t, theta, y"]),
    (dict(ys=["yy"]), ["did you mean 'y'"]),
    (dict(ys=["y"], x="phi"), ["no signal 'phi'"]),
    (dict(ys=[]), ["name at least one signal"]),
    (dict(ys=["y"], start=5.0), ["no samples in the chosen time range (--from 5 s)",
                                 "covers 0 to 0.1 s"]),
    (dict(ys=["y"], out="y.svg"), ["--out must end in .png"]),
])
def test_bad_plot_options(logs, args, words) -> None:
    _, npz, _ = logs
    with pytest.raises(BlockcError) as info:
        plot_log(npz, **args)
    for w in words:
        assert w in info.value.message


@pytest.mark.parametrize(("name", "text", "words"), [
    ("missing.csv", None, ["log file not found"]),
    ("run.txt", "t,y\n0,1\n", ["a log is a .csv, .npz or .mf4 file"]),
    ("short.csv", "t,y\n0,1\n0.1\n", ["short.csv:3: 1 values, the header has 2"]),
    ("word.csv", "t,y\n0,one\n", ["word.csv:2: a value is not a number"]),
    ("empty.csv", "", ["empty file"]),
    ("bad.npz", "not a zip", ["not a readable .npz log"]),
])
def test_bad_log_files(tmp_path: Path, name: str, text: str | None, words: list[str]) -> None:
    path = tmp_path / name
    if text is not None:
        path.write_text(text)
    with pytest.raises(BlockcError) as info:
        read_log(path)
    for w in words:
        assert w in info.value.message


def test_plot_from_the_command_line(logs, tmp_path: Path) -> None:
    _, _, csv_path = logs
    out = tmp_path / "cli.png"
    done = blockc_cli("plot", str(csv_path), "--y", "y", "--x", "theta", "--deg", "--from",
                      "0.05", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert out.is_file() and f"wrote {out}" in done.stdout
    bad = blockc_cli("plot", str(csv_path), "--y", "nosuch")
    assert bad.returncode == 1 and "no signal 'nosuch'" in bad.stderr
    assert "Traceback" not in bad.stderr
