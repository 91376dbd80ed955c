"""Log files written as the run goes (results/writers.py): each format's file from a run in
stretches is the file of the run in memory, a long run's memory stays that of a stretch, and a
file that cannot be written is one message before the run."""

from __future__ import annotations

import tracemalloc

import asammdf
import numpy as np
import pytest

import blockc
from blockc.results import writers
from blockc.results.writers import open_log


def test_a_csv_written_in_stretches_is_the_saved_csv(spring_pi, tmp_path) -> None:
    whole = spring_pi.run(0.5)
    whole.save(tmp_path / "saved.csv")
    r = spring_pi.run(0.5, out=tmp_path / "streamed.csv", chunk_rows=13)
    assert r.rows == len(whole) > 13 * 3
    assert (tmp_path / "streamed.csv").read_bytes() == (tmp_path / "saved.csv").read_bytes()


def test_an_mdf4_written_in_stretches_has_every_sample_unit_and_source(spring_pi,
                                                                        tmp_path) -> None:
    whole = spring_pi.run(0.5)
    r = spring_pi.run(0.5, out=tmp_path / "log.mf4", chunk_rows=13)
    assert r.rows == len(whole)
    mdf = asammdf.MDF(tmp_path / "log.mf4")
    try:
        assert len(mdf.groups) == 1  # one data group, extended stretch by stretch
        for name in whole.names:
            raw = mdf.get(name, raw=True)
            np.testing.assert_array_equal(raw.samples, whole[name])  # bit for bit, SI
            np.testing.assert_array_equal(raw.timestamps, whole.t)
            assert raw.unit == whole.units[name]
            assert raw.comment == whole.sources[name]
        assert "spring_pi" in mdf.header.comment and "params" in mdf.header.comment
    finally:
        mdf.close()


def test_a_long_run_writing_mdf4_needs_the_memory_of_a_stretch(spring_pi, tmp_path) -> None:
    spring_pi.run(0.01, out=tmp_path / "warm.mf4")  # (asammdf's imports are not the run's)

    def peak(duration: float, **run) -> tuple[blockc.Result, int]:
        tracemalloc.start()
        try:
            return spring_pi.run(duration, **run), tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    columns = len(spring_pi.log_names) + 1
    log_bytes = (round(40.0 / spring_pi.frame) + 1) * columns * 8  # 400,001 rows: 12.8 MB
    in_memory, memory_peak = peak(40.0)
    assert memory_peak >= log_bytes > 12e6  # (the measure sees a log in memory)
    short, short_peak = peak(10.0, out=tmp_path / "short.mf4", chunk_rows=10_000)
    long, long_peak = peak(40.0, out=tmp_path / "long.mf4", chunk_rows=10_000)
    assert long.rows == len(in_memory) == 4 * short.rows - 3 and len(long) <= 10_000
    # four times the log, the same memory: a stretch, and the close's few data blocks
    assert long_peak < 1.25 * short_peak and long_peak < 0.5 * log_bytes, (
        short_peak, long_peak, log_bytes)
    mdf = asammdf.MDF(tmp_path / "long.mf4")
    try:
        name = in_memory.names[0]
        np.testing.assert_array_equal(mdf.get(name, raw=True).samples, in_memory[name])
    finally:
        mdf.close()


def test_a_run_that_fails_midway_keeps_the_rows_it_wrote(spring_pi, tmp_path,
                                                         monkeypatch) -> None:
    """An error after two stretches (here the file's third append): the file is closed with
    the rows of the two, and the error is the one message."""
    whole = spring_pi.run(0.1)
    appended = []

    def append(self, rows):
        if len(appended) == 2:
            with writers._writing(self.path):  # (as a full disk fails the file's write)
                raise OSError(28, "No space left on device")
        appended.append(len(rows))
        original(self, rows)

    original = writers._CsvLog.append
    monkeypatch.setattr(writers._CsvLog, "append", append)
    with pytest.raises(blockc.BlockcError) as info:
        spring_pi.run(0.1, out=tmp_path / "cut.csv", chunk_rows=100)
    assert str(info.value) == f"cannot write {tmp_path / 'cut.csv'}: No space left on device"
    monkeypatch.undo()
    assert appended == [100, 100]
    whole.save(tmp_path / "whole.csv")
    kept = (tmp_path / "cut.csv").read_text().splitlines()
    assert kept == (tmp_path / "whole.csv").read_text().splitlines()[:201]


@pytest.mark.parametrize("suffix", [".csv", ".npz", ".mf4"])
def test_a_log_file_that_cannot_be_written_is_one_message_before_the_run(spring_pi, tmp_path,
                                                                         suffix) -> None:
    where = tmp_path / "no such folder" / f"log{suffix}"
    with pytest.raises(blockc.BlockcError) as info:
        spring_pi.run(0.1, out=where)
    assert str(info.value).startswith(f"cannot write {where}: ")
    assert "\n" not in str(info.value)


def test_a_log_file_of_another_kind_is_refused(spring_pi, tmp_path) -> None:
    with pytest.raises(blockc.BlockcError, match=r"must end in \.csv, \.npz or \.mf4"):
        spring_pi.run(0.1, out=tmp_path / "log.txt")
    with pytest.raises(blockc.BlockcError, match="must end in"):
        open_log(tmp_path / "log.mdf", spring_pi.run(0.01))
