"""XCP on the hardware backend: a controller running in real time against the rig (its own
process, over UDP on loopback) is served live. Its kernel runs in one call paced by the link,
so the kernel itself takes a calibration write at a frame boundary and samples the DAQ lists;
a master (by hand, real sockets) writes the set point mid-run and measures on the frame
event, and the log shows the write from one frame on and every sample equal to the log."""

from __future__ import annotations

import struct
import subprocess
import sys
import threading
import time

import numpy as np

import blockc
from blockc.backends.hw import udp
from blockc.backends.hw.behaviour import Behaviour
from blockc.backends.live import Live
from blockc.xcp.serve import serve
from tests.backends.hw.test_udp import _free_port, _rig
from tests.conftest import ROOT
from tests.passes.test_merge import CONTROLLER as MERGED

from .raw import Raw, address
from .test_daq import _setup

# the system tests' controller, logging the input it gets (e = r - x: the set point seen)
CONTROLLER = MERGED.replace("log e, u, k, back", "log e, u, k, x")


def test_a_real_time_controller_is_calibrated_and_measured_live(parts, tmp_path) -> None:
    plant, _ = parts
    ctl = tmp_path / "live_ctl.blk"
    ctl.write_text(CONTROLLER)
    controller = blockc.Program(ctl, hardware=True)
    port = _free_port()
    rig = _rig(plant, port, tmp_path / "rig.npz", "--duration", "60s", "--realtime",
               "--priority", "0")
    live = Live()  # (no pace: the link paces the kernel)
    server = serve(controller, live, ("127.0.0.1", 0), calibrate=True)
    ran: dict = {}
    try:
        link = udp.connect(("127.0.0.1", port), Behaviour(realtime=True), hello_wait=120.0)
        runner = threading.Thread(target=lambda: ran.update(r=controller.run(3.0, link=link,
                                                                             live=live)))
        runner.start()
        m = Raw(server)
        m.ask(0xFF, 0)
        signals = {s.name: s.address for s in server.daq.map.signals}
        params = {p.name: p.address for p in server.daq.map.params}
        entries = [(signals["k"], 8), (signals["e"], 8), (signals["x"], 8)]
        assert _setup(m, entries, prescaler=10) == b"\xff\x00"
        while live.frame < 1000:  # (a second into the run)
            time.sleep(0.01)
        assert m.ask(0xED, 8, 0, 0, data=address(params["r"]) + struct.pack("<d", 2.0)) == \
            b"\xff"  # SHORT_DOWNLOAD r = 2
        assert m.ask(0xED, 8, 0, 0, data=address(params["r"]) + struct.pack("<d", np.inf)) \
            == b"\xfe\x22"  # (refused: not finite)
        while runner.is_alive():
            m.receive(0.05)
        runner.join()
        link.close()
        m.receive(0.2)
        _, err = rig.communicate(timeout=120)
    finally:
        server.close()
        rig.kill()
    assert rig.returncode == 0, err
    r = ran["r"]
    assert r.run_info.counts["accepted"] > 2500  # (real time: a few frames may go stale)
    [(at, values)] = live.applied
    assert values == {"r": 2.0} and 1000 < at < 3000
    k = r["k"].astype(int)
    assert (k == np.arange(len(k))).all()
    # e = r - x: the set point 1 before the frame the write was taken at, 2 from it on
    np.testing.assert_allclose((r["e"] + r["x"])[:at], 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose((r["e"] + r["x"])[at:], 2.0, rtol=0, atol=1e-12)
    rows = [struct.unpack("<BI3d", dto) for dto in m.dtos]
    frames = np.array([int(row[2]) for row in rows])
    assert len(frames) > 250 and (np.diff(frames) == 10).all() and live.lost == 0
    for pid, stamp, kk, e, x in rows:
        assert pid == 0 and stamp == kk * 1000 and e == r["e"][int(kk)] and x == r["x"][int(kk)]


def test_blockc_rig_and_a_hardware_controller_serve_xcp(parts, tmp_path) -> None:
    """`blockc rig --xcp --console` and `blockc run --backend udp --xcp --console`: each
    serves its run (lock-step here) to XCP and to a page, says where, and ends as it would
    without a server; --pace and --paused are refused on the hardware backend."""
    plant, ctl = parts
    port = _free_port()
    rig = subprocess.Popen([sys.executable, "-m", "blockc", "rig", str(plant), "--listen",
                            f"127.0.0.1:{port}", "--duration", "0.5s", "--timeout", "2s",
                            "--xcp", "127.0.0.1:0", "--calibrate", "--console"], cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        done = subprocess.run([sys.executable, "-m", "blockc", "run", str(ctl), "--backend",
                               "udp", "--connect", f"127.0.0.1:{port}", "--duration", "0.5s",
                               "--xcp", "127.0.0.1:0", "--console", "0"], cwd=ROOT,
                              capture_output=True,
                              text=True, timeout=300)
        out, err = rig.communicate(timeout=300)
    finally:
        rig.kill()
    assert done.returncode == 0, done.stderr
    assert rig.returncode == 0, err
    assert "XCP on UDP at 127.0.0.1:" in done.stdout and "measurement only" in done.stdout
    assert "XCP on UDP at 127.0.0.1:" in out and "calibration on" in out
    assert "501 frames" in done.stdout or "frames: 501" in done.stdout, done.stdout
    assert "console at http://127.0.0.1:" in done.stdout and "console at http://" in out
    for extra, said in ((["--pace", "2x"], "--pace is for a sim run"),
                        (["--paused"], "--paused is for a sim run")):
        bad = subprocess.run([sys.executable, "-m", "blockc", "rig", str(plant), "--listen",
                              "127.0.0.1:0", "--console", *extra], cwd=ROOT,
                             capture_output=True, text=True, timeout=120)
        assert bad.returncode == 1 and said in bad.stderr and "Traceback" not in bad.stderr
