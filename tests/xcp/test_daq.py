"""XCP's DAQ on a live run (blockc/xcp/daq.py, served by xcp/serve.py): pyxcp, an independent
master, allocates lists on the frame event (decimated to 100 Hz) and on the diagram's
once-per-cycle event, and every sample it decodes equals the run's own log at the frame it
was taken, its timestamp that frame's time; a master by hand checks the commands' answers, the
DTOs' bytes (a part of a value too), the refusals, and that the A2L's events are the server's;
and a whole session by hand with a running program, which goes on to its end unchanged."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc.backends.live import Live
from blockc.xcp.memory import PARAMS_BASE, SIGNALS_BASE
from blockc.xcp.serve import serve
from tests.conftest import compiled

from .raw import Raw, address

DIAGRAM = """\
diagram cycle
  frame 1 ms
  param speed = 1500 rpm                  # 9 deg a frame: a cycle of 720 deg in 80 frames
  t = TIME()
  theta = INT(speed, wrap = 720 deg)
  y = sin(theta)
  on cross(theta, 90.5 deg, wrap = 720 deg)
    n = DELAY(n + 1)
    t_event = t
  end
  log t, theta, y, n, t_event
end
"""


@pytest.fixture(scope="module")
def program(tmp_path_factory) -> blockc.Program:
    return compiled(tmp_path_factory, "cycle.blk", DIAGRAM)


class Running:
    """`program` running live in a thread (real time unless told), served on loopback."""

    def __init__(self, program: blockc.Program, seconds: float, pace: float | None = 1.0,
                 frame: float | None = None, calibrate: bool = False):
        self.live = Live(pace=pace)
        self.server = serve(program, self.live, ("127.0.0.1", 0), calibrate)
        self.ran: dict = {}
        self.thread = threading.Thread(target=lambda: self.ran.update(
            result=program.run(seconds, live=self.live, frame=frame)))

    def __enter__(self) -> Running:
        return self

    def start(self) -> None:
        self.thread.start()

    def __exit__(self, *exc) -> None:
        if self.thread.is_alive() or self.thread.ident is not None:
            self.thread.join()
        self.server.close()

    @property
    def result(self):
        return self.ran["result"]

    def signal(self, name: str) -> int:
        return next(s.address for s in self.server.daq.map.signals if s.name == name)


def _upload_id(m: Raw, kind: int) -> bytes:
    """GET_ID's text of `kind`, uploaded as a master does: UPLOAD after UPLOAD from the MTA."""
    answer = m.ask(0xFA, kind)
    assert answer[:2] == b"\xff\x00"  # (mode 0: to be uploaded)
    size, text = struct.unpack_from("<I", answer, 4)[0], b""
    while len(text) < size:
        part = m.ask(0xF5, min(254, size - len(text)))
        assert part[0] == 0xFF
        text += part[1:]
    return text


def test_a_masters_session_with_a_running_program(program, tmp_path) -> None:
    """One session by hand against a real run: the versions and the communication mode, the
    A2L uploaded (what `blockc a2l` writes), the DAQ clock going with the run, bad packets and
    refused writes answered, a second master taking over, a disconnect and a reconnect; the
    run meanwhile goes on, bit for bit the run without a master."""
    import time

    import blockc.cli.main

    plain = program.run(30.0)
    with Running(program, 30.0, calibrate=True) as running:  # (stopped when the session ends)
        m, server = Raw(running.server), running.server
        m.sock.settimeout(0.2)  # (the packets no answer comes to)
        port = server.address[1]
        running.start()
        assert m.ask(0xFD) is None and server.slave.dropped == 1  # (before CONNECT)
        connected = m.ask(0xFF, 0)
        assert connected[:3] == b"\xff\x05\x80"  # (calibration and DAQ; Intel, bytes)
        assert struct.unpack_from("<BHBB", connected, 3) == (255, 1400, 1, 1)
        assert m.ask(0xC0, 0x00) == b"\xff\x00\x01\x00\x01\x00"  # GET_VERSION: 1.0, 1.0
        assert m.ask(0xFB) == b"\xff\x00\x00\x00\x00\x00\x00\x10"  # GET_COMM_MODE_INFO
        out = tmp_path / "cycle.a2l"
        source = Path(program.ir.nodes[0].span.file)
        assert blockc.cli.main.main(["a2l", str(source), "-o", str(out), "--xcp",
                                     f"127.0.0.1:{port}"]) == 0
        assert _upload_id(m, 4) == out.read_bytes()  # (the A2L file)
        assert _upload_id(m, 1) == b"cycle"  # (its name)
        # the DAQ clock: the latest frame's time in us, going on with the run in real time
        first, start = struct.unpack_from("<I", m.ask(0xDC), 4)[0], time.monotonic()
        time.sleep(0.3)
        second, took = struct.unpack_from("<I", m.ask(0xDC), 4)[0], time.monotonic() - start
        assert first % 1000 == 0 and second % 1000 == 0  # (frames of 1 ms)
        assert 0.15e6 < second - first < (took + 0.15) * 1e6
        # bad packets, and writes the map refuses
        assert m.send(b"\x02") is None and m.send(struct.pack("<HH", 9, 0) + b"\xfd") is None
        assert server.stats.bad_frames == 2
        assert m.ask(0x42) == b"\xfe\x20"  # ERR_CMD_UNKNOWN
        assert m.ask(0xED, 8, 0, 0, data=address(0x0F00_0000) + bytes(8)) == b"\xfe\x24"
        speed = PARAMS_BASE  # (parameter 0: the run's only one)
        assert m.ask(0xED, 8, 0, 0, data=address(running.signal("y")) + bytes(8)) == \
            b"\xfe\x23"  # (a signal)
        assert m.ask(0xED, 8, 0, 0, data=address(speed) + struct.pack("<d", float("nan"))) \
            == b"\xfe\x22"  # (a value the checks refuse)
        assert running.live.applied == []
        # a second master takes over; the first is dropped; a disconnect and a reconnect
        other = Raw(server)
        assert other.ask(0xFF, 0)[0] == 0xFF and m.ask(0xFD) is None
        t_then = struct.unpack("<d", other.ask(0xF4, 8, 0, 0,
                                               data=address(running.signal("t")))[1:])[0]
        assert other.ask(0xFE) == b"\xff" and other.ask(0xFD) is None
        time.sleep(0.1)
        assert m.ask(0xFF, 0)[0] == 0xFF
        t_now = struct.unpack("<d", m.ask(0xF4, 8, 0, 0,
                                          data=address(running.signal("t")))[1:])[0]
        assert t_now > t_then
        assert running.thread.is_alive()
        running.live.stop()
    r = running.result  # (stopped at a frame boundary: the run without a master up to there)
    assert 1000 < len(r) < len(plain) and np.array_equal(r.data, plain.data[:len(r)])


def _log(result, name: str) -> np.ndarray:
    return result[name]


def test_pyxcp_measures_with_daq_lists_equal_to_the_log(program, tmp_path) -> None:
    with Running(program, 4.0) as running:
        spec = {"seconds": 2.0, "lists": [
            {"event": 0, "prescaler": 10,
             "signals": [[n, running.signal(n)] for n in ("t", "theta", "y")]},
            {"event": 1, "prescaler": 1,
             "signals": [[n, running.signal(n)] for n in ("t", "n", "t_event")]}]}
        conf = tmp_path / "conf.toml"
        conf.write_text(f'TRANSPORT = "ETH"\nHOST = "127.0.0.1"\n'
                        f'PORT = {running.server.address[1]}\nPROTOCOL = "UDP"\nIPV6 = false\n'
                        'CREATE_DAQ_TIMESTAMPS = false\n')
        running.start()
        done = subprocess.run([sys.executable, str(Path(__file__).with_name(
            "xcp_daq_master.py")), "-c", str(conf)], capture_output=True, text=True,
            timeout=120, cwd=tmp_path, env={**os.environ, "BLOCKC_DAQ": json.dumps(spec)})
    assert done.returncode == 0, done.stderr[-3000:]
    said = json.loads(done.stdout.strip().splitlines()[-1])
    r, h = running.result, program.frame
    for seen, step in zip(said, (10, 80), strict=True):
        rows = np.array(seen["rows"])
        column = {name: rows[:, 1 + j] for j, name in enumerate(seen["names"])}
        frames = np.round(column["t"] / h).astype(int)  # (the frame each was taken at)
        assert len(frames) >= 1.5 / (step * h)  # (most of 2 s of them)
        assert (np.diff(frames) == step).all()  # (none lost, none twice)
        for name, values in column.items():
            assert np.array_equal(values, _log(r, name)[frames]), name
        # the timestamp: the frame's simulated time (pyxcp counts from the first, in ns)
        assert np.array_equal(rows[:, 0] - rows[0, 0], (frames - frames[0]) * 1_000_000)
    assert sorted(said[1]["names"]) == ["n", "t", "t_event"]
    assert (column["t"] == column["t_event"]).all()  # (taken at the event's own frame)


def _dtos(m: Raw) -> list[bytes]:
    taken, m.dtos = m.dtos, []
    return taken


def _setup(m: Raw, entries: list[tuple[int, int]], event: int = 0, prescaler: int = 1,
           mode: int = 0x10) -> bytes:
    """One list of one ODT of `entries` (address, size), started; the response to the start."""
    assert m.ask(0xD6) == b"\xff"  # FREE_DAQ
    assert m.ask(0xD5, 0, 1, 0) == b"\xff"  # ALLOC_DAQ 1
    assert m.ask(0xD4, 0, 0, 0, 1) == b"\xff"  # ALLOC_ODT list 0: 1
    assert m.ask(0xD3, 0, 0, 0, 0, len(entries)) == b"\xff"  # ALLOC_ODT_ENTRY
    assert m.ask(0xE2, 0, 0, 0, 0, 0) == b"\xff"  # SET_DAQ_PTR 0, 0, 0
    for at, size in entries:
        assert m.ask(0xE1, 0xFF, size, 0, data=address(at)) == b"\xff"  # WRITE_DAQ
    assert m.ask(0xE0, mode, 0, 0, *struct.pack("<H", event), prescaler, 0) == b"\xff"
    return m.ask(0xDE, 1, 0, 0)  # START_STOP_DAQ_LIST start list 0


def test_the_daq_commands_answer_as_the_standard_says(program) -> None:
    with Running(program, 0.5, pace=1.0) as running:
        m = Raw(running.server)
        assert m.ask(0xFF, 0)[1] & 0x04  # CONNECT: DAQ offered
        info = m.ask(0xDA)  # GET_DAQ_PROCESSOR_INFO
        properties, max_daq, events, min_daq, key = struct.unpack("<BHHBB", info[1:])
        assert properties == 0x13 and events == 2 and min_daq == 0 and key == 0
        assert max_daq == 0  # (dynamic: MIN_DAQ + the lists allocated, none yet)
        assert m.ask(0xD9) == struct.pack("<BBBBBBH", 0xFF, 1, 0xF8, 1, 0, 0x34, 1)
        event = m.ask(0xD7, 0, 1, 0)  # GET_DAQ_EVENT_INFO 1: sporadic, its name uploaded
        assert event[1] == 0x44 and event[4:6] == b"\x00\x00"
        name = m.ask(0xF5, event[3])[1:].decode()
        assert name.startswith("on cross at ") and name.endswith("cycle.blk:7:3")
        assert m.ask(0xD7, 0, 0, 0)[4:6] == bytes((1, 6))  # the frame: 1 ms
        assert m.ask(0xD7, 0, 2, 0) == b"\xfe\x22"  # (no event 2)
        # the allocation's order, and what may be measured
        assert m.ask(0xD6) == b"\xff"
        assert m.ask(0xD4, 0, 0, 0, 1) == b"\xfe\x29"  # ALLOC_ODT before ALLOC_DAQ
        assert m.ask(0xD5, 0, 1, 0) == b"\xff"
        assert struct.unpack_from("<H", m.ask(0xDA), 2)[0] == 1  # (one list allocated)
        assert m.ask(0xD3, 0, 0, 0, 0, 1) == b"\xfe\x29"  # ALLOC_ODT_ENTRY before ALLOC_ODT
        assert m.ask(0xD4, 0, 0, 0, 1) == b"\xff" and m.ask(0xD3, 0, 0, 0, 0, 1) == b"\xff"
        assert m.ask(0xD5, 0, 1, 0) == b"\xfe\x29"  # ALLOC_DAQ again without FREE_DAQ
        assert m.ask(0xE2, 0, 0, 0, 0, 1) == b"\xfe\x22"  # SET_DAQ_PTR past the entries
        assert m.ask(0xDE, 0, 0, 0) == b"\xff\x00"  # (a stop is taken, whole list or not)
        assert m.ask(0xDE, 2, 0, 0) == b"\xfe\x2a"  # (a select is not: an entry unwritten)
        assert m.ask(0xE2, 0, 0, 0, 0, 0) == b"\xff"
        assert m.ask(0xE1, 0xFF, 8, 0, data=address(PARAMS_BASE)) == b"\xfe\x24"  # a param
        assert m.ask(0xE1, 0xFF, 8, 0, data=address(0x0F00_0000)) == b"\xfe\x24"  # unmapped
        assert m.ask(0xE1, 3, 1, 0, data=address(SIGNALS_BASE)) == b"\xfe\x22"  # a bit
        assert m.ask(0xE1, 0xFF, 8, 0, data=address(SIGNALS_BASE)) == b"\xff"
        assert m.ask(0xE1, 0xFF, 8, 0, data=address(SIGNALS_BASE)) == b"\xfe\x22"  # (full)
        assert m.ask(0xE0, 0x02, 0, 0, 0, 0, 1, 0) == b"\xfe\x27"  # STIM
        assert m.ask(0xE0, 0x10, 0, 0, 5, 0, 1, 0) == b"\xfe\x22"  # no event 5
        assert m.ask(0xE0, 0x10, 0, 0, 0, 0, 0, 0) == b"\xfe\x22"  # prescaler 0
        assert m.ask(0xE0, 0x10, 0, 0, 1, 0, 3, 7) == b"\xff"
        assert m.ask(0xDF, 0, 0, 0) == struct.pack("<BBHHBB", 0xFF, 0x10, 0, 1, 3, 7)
        assert m.ask(0xDE, 2, 0, 0) == b"\xff\x00"  # select: its first PID
        assert m.ask(0xDF, 0, 0, 0)[1] == 0x11
        assert m.ask(0xDD, 1) == b"\xff"  # START_STOP_SYNCH: start the selected
        assert m.ask(0xDF, 0, 0, 0)[1] == 0x50  # (running)
        assert m.ask(0xFD)[1] & 0x40  # GET_STATUS: DAQ running
        assert m.ask(0xD6) == b"\xff"  # FREE_DAQ: every list stopped and freed
        assert not m.ask(0xFD)[1] & 0x40


@pytest.mark.parametrize("frame", [None, 0.0005])
def test_a_list_sends_its_entries_bytes_with_the_frames_timestamp(program, frame) -> None:
    """(Run at another frame than compiled, the timestamps are the run's frames' times.)"""
    h = frame or program.frame
    with Running(program, 0.6 * h / program.frame, pace=None, frame=frame) as running:
        m = Raw(running.server)
        m.ask(0xFF, 0)
        theta, y = running.signal("theta"), running.signal("y")
        # theta whole, then the upper 4 bytes of y: an entry may hold part of a value
        assert _setup(m, [(theta, 8), (y + 4, 4)], prescaler=50) == b"\xff\x00"
        running.start()
        running.thread.join()
        m.receive(0.5)
        dtos = _dtos(m)
    r = running.result
    assert len(dtos) == 13  # (frames 0, 50, ..., 600)
    for i, dto in enumerate(dtos):
        pid, stamp = struct.unpack_from("<BI", dto)
        k = 50 * i
        assert pid == 0 and stamp == round(k * h * 1e6)  # (us)
        assert dto[5:13] == struct.pack("<d", r["theta"][k])
        assert dto[13:] == struct.pack("<d", r["y"][k])[4:]
    assert m.counters == sorted(m.counters)  # (one counter for responses and DTOs)


def test_free_daq_and_disconnect_stop_the_lists(program) -> None:
    with Running(program, 1.0, pace=1.0) as running:
        m = Raw(running.server)
        m.ask(0xFF, 0)
        assert _setup(m, [(running.signal("t"), 8)], mode=0) == b"\xff\x00"
        running.start()
        m.receive(0.3)
        assert len(_dtos(m)) > 100  # (no timestamp: the PID and 8 bytes)
        assert m.ask(0xD6) == b"\xff"  # FREE_DAQ: the lists stop and are gone
        m.receive(0.1)
        _dtos(m)
        m.receive(0.2)
        assert _dtos(m) == [] and m.ask(0xDF, 0, 0, 0) == b"\xfe\x22"
        assert _setup(m, [(running.signal("t"), 8)], mode=0) == b"\xff\x00"
        assert m.ask(0xFE) == b"\xff"  # DISCONNECT stops them too
        m.receive(0.1)
        _dtos(m)
        m.receive(0.2)
        assert _dtos(m) == []


def test_a_list_too_big_for_a_dto_is_refused(program) -> None:
    with Running(program, 0.1, pace=None) as running:
        m = Raw(running.server)
        m.ask(0xFF, 0)
        t = running.signal("t")
        entries = [(t, 8)] * 175  # (1400 bytes: with the PID and a timestamp, past MAX_DTO)
        assert _setup(m, entries) == b"\xfe\x2a"  # ERR_DAQ_CONFIG
        assert _setup(m, entries, mode=0) == b"\xfe\x2a"  # (1401 with the PID alone)
        assert _setup(m, entries[:174], mode=0) == b"\xff\x00"


def test_the_a2l_events_are_the_servers(program, tmp_path) -> None:
    """The A2L that GET_ID uploads says where the server is and has its events, and it is
    what `blockc a2l --xcp HOST:PORT` writes."""
    import blockc.cli.main

    with Running(program, 0.1, pace=None) as running:
        served = running.server.slave.memory.a2l
        port = running.server.address[1]
    out = tmp_path / "c.a2l"
    source = Path(program.ir.nodes[0].span.file)
    assert blockc.cli.main.main(["a2l", str(source), "-o", str(out), "--xcp",
                                 f"127.0.0.1:{port}"]) == 0
    assert out.read_text() == served
    assert f'XCP_ON_UDP_IP 0x0100 {port} ADDRESS "127.0.0.1"' in served
    assert '/begin EVENT "frame" "E0" 0 DAQ 255 1 6 0' in served
    assert '"E1" 1 DAQ 255 0 0 0' in served
    assert blockc.cli.main.main(["a2l", str(source), "-o", str(out), "--xcp",
                                 "testcell.local:5555"]) == 0
    assert 'XCP_ON_UDP_IP 0x0100 5555 HOST_NAME "testcell.local"' in out.read_text()


def test_a_live_run_cannot_change_its_programs_code(tmp_path) -> None:
    path = tmp_path / "d.blk"
    path.write_text("diagram d\n  frame 1 ms\n  param n = 3\n  y = DELAY(TIME(), n = n)\nend\n")
    program = blockc.compile_file(path)
    with pytest.raises(blockc.BlockcError, match="a live run cannot change its program's code"):
        program.run(0.1, params={"n": 4}, live=Live())
