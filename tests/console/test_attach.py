"""`blockc console --attach`: the page on a run's XCP server, in two processes of their own
(`blockc run --xcp --calibrate` and `blockc console --attach`), a websocket client as the page.
The page gets the run's names and units from the A2L the server uploads, its scope's samples
are the run's log at their frames (a DAQ list), an edit changes the run (its log shows it), a
refused one says XCP's reason, XCP cannot pause, and the page says so when the run's server
has gone. Bad options and no server are one message each."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
from websockets.sync.client import connect

from tests.conftest import ROOT

from .test_server import DIAGRAM, _until


def _blockc(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "blockc", *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _line(process: subprocess.Popen, says: str) -> str:
    while True:
        line = process.stdout.readline()
        assert line, process.stderr.read()
        if says in line:
            return line


def test_a_page_attached_to_a_runs_xcp_server_watches_and_tunes_it(tmp_path) -> None:
    path = tmp_path / "live.blk"
    path.write_text(DIAGRAM)
    run = _blockc("run", str(path), "--duration", "4s", "--xcp", "0", "--calibrate",
                  "--out", str(tmp_path / "run.npz"))
    console = None
    try:
        xcp = _line(run, "XCP on UDP at").split("XCP on UDP at ")[1].split(",")[0]
        console = _blockc("console", "--attach", xcp)
        url = _line(console, "console at").split("console at ")[1].split()[0]
        assert url.startswith("http://127.0.0.1:")
        rows, statuses = [], []
        with connect(url.replace("http", "ws") + "ws") as page:
            hello = json.loads(page.recv(timeout=10))
            assert hello["diagram"] == "live" and hello["frame"] == 0.001
            units = {s["name"]: s["unit"] for s in hello["signals"]}
            assert units["w"] == "rpm"
            params = {p["name"]: p for p in hello["params"]}
            assert params["tau"]["value"] == 20.0 and params["tau"]["unit"] == "ms"
            assert params["n"]["writable"] is False
            page.send(json.dumps({"type": "scope", "signals": ["r", "w"], "rate": 100}))
            assert _until(page, "scope")["rate"] == 100.0
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                status = _until(page, "status")
                if status["state"] == "running" and status["frame"] > 1000:
                    break
            assert status["state"] == "running" and status["frame"] > 1000, status
            for edit, said in (({"name": "tau", "value": -1}, "ERR_OUT_OF_RANGE"),
                               ({"name": "n", "value": 3}, "cannot change while the run goes"),
                               ({"name": "sp", "value": 3.0}, None)):
                page.send(json.dumps({"type": "set", **edit}))
                answer = _until(page, "set")
                assert answer["ok"] is (said is None), answer
                assert said is None or said in answer["error"]
            page.send(json.dumps({"type": "control", "action": "pause"}))
            assert "not paused or stopped" in _until(page, "control")["error"]
            # a second page asks for a scope too big for one ODT: refused, nothing else changes
            with connect(url.replace("http", "ws") + "ws") as other:
                json.loads(other.recv(timeout=10))
                other.send(json.dumps({"type": "scope", "signals": ["r"] * 200, "rate": 10}))
                assert "holds up to 174 signals" in _until(other, "error")["error"]
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline:
                message = json.loads(page.recv(timeout=30))
                if message["type"] == "samples":
                    rows += [(f, *v) for f, v in zip(message["frames"], message["values"],
                                                     strict=True)]
                elif message["type"] == "status":
                    statuses.append(message)
                    if message["state"] == "gone":
                        break
        assert run.wait(timeout=60) == 0, run.stderr.read()
    finally:
        run.kill()
        if console is not None:
            console.send_signal(signal.SIGINT)
            out, err = console.communicate(timeout=30)
            assert console.returncode == 0 and "console closed" in out, err
            assert "Traceback" not in err
    assert "the run has ended, or its server has gone" in statuses[-1]["fault"]
    with np.load(tmp_path / "run.npz") as log:
        r, w = log["r"], log["w"]
    rows = np.array(rows)
    frames = rows[:, 0].astype(int)
    assert len(frames) > 200 and (np.diff(frames) == 10).all()  # (no gap: the refusal
    # changed nothing of this page's list)
    np.testing.assert_array_equal(rows[:, 1], r[frames])
    np.testing.assert_allclose(rows[:, 2] * 2 * np.pi / 60, w[frames], rtol=1e-12)  # (rpm)
    k = int(np.flatnonzero(r == 3.0)[0])  # the write's frame: 1 before, 3 from there on
    assert k > 1000 and (r[:k] == 1.0).all() and (r[k:] == 3.0).all()


def test_bad_attach_options_and_no_server_are_one_message() -> None:
    for args, said in ((["--attach", "nowhere"], "--attach takes [HOST:]PORT"),
                       (["--attach", "127.0.0.1:9", "--listen", "x:y"], "--listen takes"),
                       (["--attach", "127.0.0.1:9"], "no XCP server answers at 127.0.0.1:9")):
        done = subprocess.run([sys.executable, "-m", "blockc", "console", *args], cwd=ROOT,
                              capture_output=True, text=True, timeout=60)
        assert done.returncode == 1 and said in done.stderr and "Traceback" not in done.stderr
