"""The XCP-on-UDP server (blockc/xcp/server.py, protocol.py) serving a compiled program's
memory map (memory.MapMemory) on loopback: pyxcp, an independent master, connects, uploads the
A2L and the EPK, reads a parameter and a signal and writes a parameter (staged through the
program's own parameter checks); a raw socket sends what a master should not (short and
overlong frames, commands before CONNECT, unknown commands, writes the map refuses) and gets
the standard's negative responses or nothing, while the server goes on.

(The run's live interface, which applies the staged writes at a frame boundary and gives the
signals' samples, is the next step of issue 17: here the memory's values come from the
program and the test.)"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc.errors import BlockcError
from blockc.xcp import memory_map, write_a2l
from blockc.xcp.memory import PARAMS_BASE, SIGNALS_BASE, MapMemory
from blockc.xcp.server import DEFAULT_ADDRESS, XcpServer
from tests.conftest import compiled

from .raw import Raw, address

DIAGRAM = """\
diagram live
  frame 1 ms
  param tau = 20 ms
  param kp = 2.0
  r = STEP(at = 0.1 s, to = 1.0)
  y = LAG(kp * r, tau)
end
"""


@pytest.fixture(scope="module")
def program(tmp_path_factory) -> blockc.Program:
    return compiled(tmp_path_factory, "live.blk", DIAGRAM)


class Served:
    """A memory of `program` whose writes are checked as --set checks them and kept."""

    def __init__(self, program: blockc.Program, calibrate: bool = True):
        self.program = program
        self.map = memory_map(program.ir, program.generated, program.schedule.types)
        self.staged: list[dict[str, float]] = []
        self.memory = MapMemory(self.map, write_a2l(self.map, program.events, program.frame),
                                lambda: program.params,
                                lambda: {"r": 1.25, "y": -0.5},
                                self.stage if calibrate else None)

    def stage(self, values: dict[str, float]) -> None:
        self.program.check_params({**self.program.params, **values})
        self.staged.append(values)


def test_the_server_binds_to_loopback_unless_told() -> None:
    assert DEFAULT_ADDRESS[0] == "127.0.0.1"


def test_pyxcp_connects_uploads_the_a2l_reads_and_writes(program, tmp_path) -> None:
    served = Served(program)
    with XcpServer(served.memory, ("127.0.0.1", 0)) as server:
        conf = tmp_path / "conf.toml"
        conf.write_text(f'TRANSPORT = "ETH"\nHOST = "127.0.0.1"\nPORT = {server.address[1]}\n'
                        'PROTOCOL = "UDP"\nIPV6 = false\nCREATE_DAQ_TIMESTAMPS = false\n')
        done = subprocess.run([sys.executable, str(Path(__file__).with_name("xcp_master.py")),
                               "-c", str(conf)], capture_output=True, text=True, timeout=120,
                              cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-3000:]
    said = json.loads(done.stdout.strip().splitlines()[-1])
    assert said["a2l"] == served.memory.a2l and said["a2l_name"] == "live"
    assert len(served.map.epk) == 36 and said["epk"] == served.map.epk
    assert said["kp"] == program.params["kp"] and served.map.params[1].name == "kp"
    assert said["r"] == 1.25
    assert "ERR_WRITE_PROTECTED" in said["signal_write"]
    assert "ERR_ACCESS_DENIED" in said["unmapped_read"]
    assert "ERR_OUT_OF_RANGE" in said["bad_value"]  # (LAG refuses a negative tau, as --set)
    assert served.staged == [{"kp": 4.5}]  # (the refused write changed nothing)
    assert said["again"] == said["max_cto"] == 255


def test_bad_packets_get_the_standards_answers_and_the_server_goes_on(program) -> None:
    served = Served(program)
    with XcpServer(served.memory, ("127.0.0.1", 0)) as server:
        m = Raw(server)
        assert m.ask(0xF4, 8, 0, 0, data=address(PARAMS_BASE)) is None  # before CONNECT
        assert server.slave.dropped == 1
        assert m.send(b"\x01\x00") is None  # (too short for a header)
        assert m.send(struct.pack("<HH", 40, 0) + b"\xff\x00") is None  # (length past the end)
        assert server.stats.bad_frames == 2
        assert m.ask(0xFF, 0)[:2] == b"\xff\x01"  # CONNECT: calibration offered
        assert m.ask(0x42) == b"\xfe\x20"  # ERR_CMD_UNKNOWN
        assert m.ask(0xFC) == b"\xfe\x00"  # SYNCH
        assert m.ask(0xF4) == b"\xfe\x21"  # SHORT_UPLOAD without its fields: ERR_CMD_SYNTAX
        assert m.ask(0xF4, 0, 0, 0, data=address(PARAMS_BASE)) == b"\xfe\x22"  # 0 bytes
        assert m.ask(0xF4, 8, 0, 0, data=address(SIGNALS_BASE + 8 * 99)) == b"\xfe\x24"
        assert m.ask(0xFD)[0] == 0xFF  # GET_STATUS
        # every parameter in one upload, and its checksum (CRC-32, as zlib computes it)
        n = len(served.map.params)
        values = struct.pack(f"<{n}d", *program.params.values())
        assert m.ask(0xF4, 8 * n, 0, 0, data=address(PARAMS_BASE)) == b"\xff" + values
        assert m.ask(0xF6, 0, 0, 0, data=address(PARAMS_BASE)) == b"\xff"
        checksum = m.ask(0xF3, 0, 0, 0, data=struct.pack("<I", 8 * n))
        assert checksum[:2] == b"\xff\x09"
        assert struct.unpack_from("<I", checksum, 4)[0] == zlib.crc32(values)
        # writes: half a value, the EPK, a signal refused; a good one staged
        kp = PARAMS_BASE + 8 * 1
        assert m.ask(0xED, 4, 0, 0, data=address(kp) + bytes(4)) == b"\xfe\x23"
        assert m.ask(0xED, 8, 0, 0, data=address(0) + bytes(8)) == b"\xfe\x23"
        assert m.ask(0xED, 8, 0, 0, data=address(SIGNALS_BASE) + bytes(8)) == b"\xfe\x23"
        assert m.ask(0xED, 8, 0, 0, data=address(kp) + struct.pack("<d", 3.0)) == b"\xff"
        assert served.staged == [{"kp": 3.0}]
        # a second master's CONNECT takes the connection over; the first is then dropped
        other = Raw(server)
        assert other.ask(0xFF, 0)[0] == 0xFF and server.stats.masters == 1
        assert m.ask(0xFD) is None
        assert other.ask(0xFE) == b"\xff"  # DISCONNECT
        assert other.ask(0xFD) is None  # (disconnected: dropped)


def test_without_calibration_every_write_is_refused(program) -> None:
    served = Served(program, calibrate=False)
    with XcpServer(served.memory, ("127.0.0.1", 0)) as server:
        m = Raw(server)
        m.ask(0xFF, 0)
        assert m.ask(0xED, 8, 0, 0, data=address(PARAMS_BASE) + struct.pack("<d", 2.0)) == \
            b"\xfe\x23"
        assert m.ask(0xF4, 8, 0, 0, data=address(PARAMS_BASE))[0] == 0xFF  # (reads go on)


def test_a_structural_parameter_is_read_only(tmp_path) -> None:
    path = tmp_path / "d.blk"
    path.write_text("diagram d\n  frame 1 ms\n  param n = 3\n  y = DELAY(TIME(), n = n)\nend\n")
    served = Served(blockc.compile_file(path, live=True))  # (only served)
    assert not served.map.params[0].writable
    with XcpServer(served.memory, ("127.0.0.1", 0)) as server:
        m = Raw(server)
        m.ask(0xFF, 0)
        assert m.ask(0xED, 8, 0, 0, data=address(PARAMS_BASE) + struct.pack("<d", 4.0)) == \
            b"\xfe\x23"
        assert served.staged == []


def test_a_port_in_use_is_one_message(program) -> None:
    served = Served(program)
    with XcpServer(served.memory, ("127.0.0.1", 0)) as server, \
            pytest.raises(BlockcError, match="XCP server: cannot bind 127.0.0.1:"):
        XcpServer(served.memory, server.address)


LIVE = """\
diagram live
  frame 1 ms
  param sp = 1.0
  param tau = 20 ms
  r = sp * STEP(at = 0 s, to = 1)
  y = LAG(r, tau)
  log r, y
end
"""


def test_pyxcp_tunes_a_running_program_at_a_frame_boundary(tmp_path) -> None:
    """A real run in real time (backends/live.py) behind the server, pyxcp attached: the
    written set point holds from the frame the run applied it at, the frames before are the
    run without the write, and the refused write changed nothing."""
    import threading

    from blockc.backends.live import Live

    path = tmp_path / "live.blk"
    path.write_text(LIVE)
    program = blockc.compile_file(path)
    plain = program.run(4.0)
    live = Live(pace=1.0)
    served = program.for_live()  # (the kernel the live run runs, which the map describes)
    mm = memory_map(served.ir, served.generated, served.schedule.types)
    memory = MapMemory(mm, write_a2l(mm, served.events, served.frame), live.values,
                       live.sample, live.stage)
    ran: dict = {}
    with XcpServer(memory, ("127.0.0.1", 0)) as server:
        conf = tmp_path / "conf.toml"
        conf.write_text(f'TRANSPORT = "ETH"\nHOST = "127.0.0.1"\nPORT = {server.address[1]}\n'
                        'PROTOCOL = "UDP"\nIPV6 = false\nCREATE_DAQ_TIMESTAMPS = false\n')
        runner = threading.Thread(target=lambda: ran.update(r=program.run(4.0, live=live)))
        runner.start()
        done = subprocess.run([sys.executable, str(Path(__file__).with_name(
            "xcp_live_master.py")), "-c", str(conf)], capture_output=True, text=True,
            timeout=120, cwd=tmp_path)
        runner.join()
    assert done.returncode == 0, done.stderr[-3000:]
    said = json.loads(done.stdout.strip().splitlines()[-1])
    assert said["sp"] == 1.0 and said["sp_after"] == 3.0
    assert "ERR_OUT_OF_RANGE" in said["bad"]
    r = ran["r"]
    assert len(live.applied) == 1
    k, values = live.applied[0]
    assert values == {"sp": 3.0} and 0 < k < len(r) - 1
    assert (r["r"][:k] == 1.0).all() and (r["r"][k:] == 3.0).all()
    assert np.array_equal(r.data[:k], plain.data[:k])  # (before the write: the plain run)
    assert r["y"][-1] > 2.9


@pytest.mark.parametrize(("extra", "words"), [
    (["--calibrate"], "--calibrate needs --xcp"),
    (["--xcp", "localhost:port"], "--xcp takes [HOST:]PORT (a port 0 to 65535), got "
                                  "'localhost:port'"),
    (["--xcp", "70000"], "--xcp takes [HOST:]PORT"),
])
def test_bad_xcp_options_are_one_message(tmp_path, capsys, extra, words) -> None:
    import blockc.cli.main

    path = tmp_path / "live.blk"
    path.write_text(LIVE)
    assert blockc.cli.main.main(["run", str(path), "--duration", "0.01s", *extra]) == 1
    said = capsys.readouterr().err
    assert words in said and "Traceback" not in said


def test_blockc_run_serves_its_run_with_xcp(tmp_path, capsys) -> None:
    import blockc.cli.main

    path = tmp_path / "live.blk"
    path.write_text(LIVE)
    assert blockc.cli.main.main(["run", str(path), "--duration", "0.2s", "--xcp",
                                 "127.0.0.1:0", "--calibrate"]) == 0
    said = capsys.readouterr().out
    assert "XCP on UDP at 127.0.0.1:" in said and "calibration on" in said
    assert "201 frames" in said
