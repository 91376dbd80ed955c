"""Logs in ASAM MDF4 (blockc/results/mdf.py), read back by asammdf itself: raw values bit for bit
the NPZ's, physical values in the shown unit, each channel's unit and source, the provenance in
the header, compressed blocks; `blockc plot` and `blockc run --out` with .mf4."""

from __future__ import annotations

import json

import asammdf
import numpy as np
import pytest

import blockc
from blockc.results.mdf import read_mdf, write_mdf
from blockc.results.plot import plot_log, read_log, read_units
from tests.cli.test_cli import blockc_cli

DIAGRAM = """\
diagram mdf_log
  frame 1 ms
  param k = 2 bar/s
  p = INT(k, ic = 1 bar)
  a = INT(100 rpm)
  n = 3 + TIME()
  log p in mbar, a, n
end
"""


@pytest.fixture(scope="module")
def run():
    program = blockc.compile_string(DIAGRAM, "mdf_log.blk")
    return program, program.run(0.5, params={"k": "3 bar/s"})


@pytest.fixture
def files(run, tmp_path):
    _, result = run
    result.save(tmp_path / "log.mf4")
    result.save(tmp_path / "log.npz")
    return tmp_path / "log.mf4", tmp_path / "log.npz"


def test_asammdf_reads_raw_values_bit_for_bit_as_the_npz(files, run) -> None:
    mf4, npz = files
    with np.load(npz) as z, asammdf.MDF(mf4) as mdf:
        for name in ("p", "a", "n"):
            raw = mdf.get(name, raw=True)
            assert raw.samples.dtype == np.float64
            assert np.array_equal(raw.samples, z[name]), name
            assert np.array_equal(raw.timestamps, z["t"]), name


def test_physical_values_are_in_the_shown_unit(files, run) -> None:
    _, result = run
    with asammdf.MDF(files[0]) as mdf:
        p = mdf.get("p")
        assert p.unit == "mbar"
        assert np.allclose(p.samples, result["p"] / 100.0, rtol=1e-15, atol=0)
        assert mdf.get("a").unit == "deg" and mdf.get("n").unit == ""
        assert p.samples[-1] == pytest.approx(1000.0 + 3 * 0.5 * 1000.0)  # 1 bar + 3 bar/s


def test_each_channel_says_where_its_signal_is_defined(files) -> None:
    with asammdf.MDF(files[0]) as mdf:
        assert mdf.get("p").comment.endswith("mdf_log.blk:4:7")
        assert mdf.get("a").comment.endswith("mdf_log.blk:5:7")


def test_the_header_holds_the_provenance(files) -> None:
    columns, units, provenance = read_mdf(files[0])
    assert provenance["diagram"] == "mdf_log" and provenance["frame_s"] == 0.001
    assert provenance["blockc"] == blockc.__version__
    assert provenance["params"]["k"] == pytest.approx(3e5)  # the run's value, SI
    assert all(len(digest) == 64 for digest in provenance["files"].values())
    assert units == {"t": "s", "p": "mbar", "a": "deg", "n": ""}
    assert list(columns) == ["t", "p", "a", "n"]


def test_the_blocks_are_compressed(tmp_path) -> None:
    t = np.arange(20000) * 1e-3
    cols = {"x": np.sin(t), "y": np.zeros_like(t)}
    write_mdf(tmp_path / "z.mf4", t, cols, {}, {}, {}, compress=True)
    write_mdf(tmp_path / "raw.mf4", t, cols, {}, {}, {}, compress=False)
    assert (tmp_path / "z.mf4").stat().st_size < 0.7 * (tmp_path / "raw.mf4").stat().st_size
    with asammdf.MDF(tmp_path / "z.mf4") as mdf:
        assert np.array_equal(mdf.get("x").samples, cols["x"])


def test_plot_and_read_log_take_mf4(files, run, tmp_path, monkeypatch) -> None:
    _, result = run
    cols = read_log(files[0])
    assert np.allclose(cols["p"], result.shown("p"), rtol=1e-15, atol=0)
    assert read_units(files[0])["p"] == "mbar"
    out = plot_log(files[0], ["p", "a"], out=tmp_path / "p.png")
    assert out.stat().st_size > 0


def test_run_out_writes_mf4(tmp_path) -> None:
    path = tmp_path / "mdf_log.blk"
    path.write_text(DIAGRAM)
    out = blockc_cli("run", str(path), "--duration", "0.1s", "--out", str(tmp_path / "r.mf4"))
    assert out.returncode == 0, out.stderr
    with asammdf.MDF(tmp_path / "r.mf4") as mdf:
        assert mdf.get("p").unit == "mbar"
    bad = blockc_cli("run", str(path), "--duration", "0.1s", "--out", str(tmp_path / "r.mdf"))
    assert bad.returncode != 0 and "--out must name a .csv, .npz or .mf4 file" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_a_file_that_is_not_mdf_is_a_clear_error(tmp_path) -> None:
    path = tmp_path / "fake.mf4"
    path.write_bytes(b"not an MDF file at all")
    with pytest.raises(blockc.BlockcError, match="not a readable MDF4 log"):
        read_log(path)


def test_npz_metadata_holds_sources_and_provenance(files) -> None:
    with np.load(files[1]) as z:
        meta = json.loads(str(z["meta:log"]))
    assert meta["sources"]["p"].endswith("mdf_log.blk:4:7")
    assert meta["params"]["k"] == pytest.approx(3e5)


def test_a_signal_named_t_keeps_its_name_and_the_time_is_time(tmp_path) -> None:
    r = blockc.compile_string("diagram tt\n  frame 1 ms\n  t = 5 + 0 * TIME()\n  log t\nend\n",
                              "tt.blk").run(0.01)
    r.save(tmp_path / "tt.mf4")
    cols = read_log(tmp_path / "tt.mf4")
    assert list(cols) == ["time", "t"]
    assert np.array_equal(cols["time"], r.t) and np.all(cols["t"] == 5.0)
    assert read_units(tmp_path / "tt.mf4") == {"time": "s", "t": ""}
