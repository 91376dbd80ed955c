"""The console's server (blockc/console) without a browser: real sockets on loopback, a
websocket client of the `websockets` library as the page. The hello lists the signals and
parameters in their display units; a scope's samples equal the run's log at their frames; an
edit is taken at a frame boundary (the log shows it from there), a refused one says why and
changes nothing; bad messages get an error and the connection goes on; two pages at once, one
leaving mid-stream; the page and its script are served."""

from __future__ import annotations

import json
import threading
import time
import urllib.request

import numpy as np
import pytest
from websockets.sync.client import connect

import blockc
from blockc.backends.live import Live
from blockc.console import ConsoleServer
from tests.backends.test_live import DIAGRAM as LIVE
from tests.conftest import compiled

# the live tests' diagram, and a signal shown in another unit than its own
DIAGRAM = LIVE.replace("  log r, y\n", "  w = y * 1 rad/s\n  log r, y, w in rpm\n")


@pytest.fixture(scope="module")
def program(tmp_path_factory) -> blockc.Program:
    return compiled(tmp_path_factory, "live.blk", DIAGRAM)


def _until(page, kind: str, limit: float = 20.0) -> dict:
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        message = json.loads(page.recv(timeout=limit))
        if message["type"] == kind:
            return message
    raise AssertionError(f"no {kind!r} message")


def test_a_page_watches_and_steers_a_run(program) -> None:
    live = Live(pace=1.0)
    server = ConsoleServer(program, live).start()
    ran: dict = {}
    runner = threading.Thread(target=lambda: ran.update(r=program.run(3.0, live=live)))
    try:
        url = f"ws://{server.address[0]}:{server.address[1]}/ws"
        with connect(url) as page, connect(url) as other:
            hello = json.loads(page.recv(timeout=10))
            assert hello["type"] == "hello" and hello["diagram"] == "live"
            units = {s["name"]: s["unit"] for s in hello["signals"]}
            assert units["w"] == "rpm" and {"r", "y", "d"} <= set(units)
            params = {p["name"]: p for p in hello["params"]}
            assert params["tau"]["unit"] == "ms" and params["tau"]["value"] == 20.0
            assert params["n"]["writable"] is False and params["sp"]["writable"] is True
            json.loads(other.recv(timeout=10))
            runner.start()
            page.send(json.dumps({"type": "scope", "signals": ["r", "w"], "rate": 100}))
            assert _until(page, "scope")["rate"] == 100.0
            other.send(json.dumps({"type": "scope", "signals": ["y"], "rate": 10}))
            _until(other, "samples")
            other.close()  # (one page leaves mid-stream: the other goes on)
            for bad, said in (("not json", "must be JSON"), ("[1]", "a JSON object"),
                              ('{"type": "jump"}', "unknown message type"),
                              ('{"type": "set", "name": "sp"}', "needs 'value'"),
                              ('{"type": "scope", "signals": ["nope"], "rate": 5}',
                               "no signal 'nope'")):
                page.send(bad)
                assert said in _until(page, "error")["error"]
            page.send(json.dumps({"type": "set", "name": "tau", "value": -1}))
            refused = _until(page, "set")
            assert refused["ok"] is False and "'tau' must be positive" in refused["error"]
            while json.loads(page.recv(timeout=10)).get("frame", 0) < 1000:
                pass
            page.send(json.dumps({"type": "set", "name": "sp", "value": 3.0}))
            assert _until(page, "set")["ok"] is True
            rows = []
            while runner.is_alive():
                message = json.loads(page.recv(timeout=10))
                if message["type"] == "samples":
                    rows += [(f, *v) for f, v in zip(message["frames"], message["values"],
                                                     strict=True)]
                if message["type"] == "status" and not message["running"]:
                    break
            runner.join()
    finally:
        server.close()
    r = ran["r"]
    [(k, values)] = live.applied
    assert values == {"sp": 3.0} and (r["r"][:k] == 1.0).all() and (r["r"][k:] == 3.0).all()
    rows = np.array(rows)
    frames = rows[:, 0].astype(int)
    assert len(frames) > 50 and (np.diff(frames) == 10).all()
    assert np.array_equal(rows[:, 1], r["r"][frames])
    np.testing.assert_allclose(rows[:, 2], r.shown("w")[frames], rtol=1e-12)  # (in rpm)
    assert server.pages == 0


def test_the_page_and_its_script_are_served(program) -> None:
    live = Live()
    server = ConsoleServer(program, live).start()
    try:
        assert server.address[0] == "127.0.0.1"  # (loopback unless told)
        page = urllib.request.urlopen(server.url, timeout=10).read().decode()
        script = urllib.request.urlopen(server.url + "console.js", timeout=10).read().decode()
    finally:
        server.close()
    assert "<canvas id=\"scope\"" in page and "/console.js" in page
    assert "new WebSocket" in script


def test_blockc_run_serves_its_console(tmp_path) -> None:
    """`blockc run --console`: the page's address printed (a port chosen), the run paced and
    served; a bad --console is one message."""
    import subprocess
    import sys

    from tests.conftest import ROOT

    path = tmp_path / "live.blk"
    path.write_text(DIAGRAM)
    run = subprocess.Popen([sys.executable, "-m", "blockc", "run", str(path), "--duration",
                            "2s", "--console"], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        line = ""
        while "console at" not in line:
            line = run.stdout.readline()
            assert line, run.stderr.read()
        url = line.split("console at ")[1].strip()
        assert url.startswith("http://127.0.0.1:")
        assert "<canvas" in urllib.request.urlopen(url, timeout=10).read().decode()
        out, err = run.communicate(timeout=120)
    finally:
        run.kill()
    assert run.returncode == 0, err
    bad = subprocess.run([sys.executable, "-m", "blockc", "run", str(path), "--console",
                          "nowhere:x"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert bad.returncode == 1 and "--console takes [HOST:]PORT" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_a_faulted_run_is_shown_with_its_located_message(tmp_path) -> None:
    """x grows as e^(1000 t) and overflows at 0.71 s: the page is told the run faulted, with
    the message `blockc run` prints, and keeps getting the status after the end."""
    path = tmp_path / "blow.blk"
    path.write_text("diagram blow\n  frame 1 ms\n  x = INT(1000 * x, ic = 1)\n  log x\nend\n")
    program = blockc.compile_file(path)
    live = Live(pace=1.0)
    server = ConsoleServer(program, live).start()
    failed: dict = {}

    def run() -> None:
        try:
            program.run(2.0, live=live)
        except blockc.SimulationError as exc:
            failed["error"] = str(exc)

    runner = threading.Thread(target=run)
    try:
        with connect(f"ws://{server.address[0]}:{server.address[1]}/ws") as page:
            json.loads(page.recv(timeout=10))
            assert _until(page, "status")["state"] == "waiting"
            runner.start()
            while True:
                status = _until(page, "status")
                if status["state"] == "faulted":
                    break
            runner.join()
            assert status["fault"] == failed["error"] and f"{path}:3:7" in status["fault"]
            assert "became non-finite" in status["fault"] and not status["running"]
            assert _until(page, "status")["state"] == "faulted"  # (the page still served)
    finally:
        server.close()


def test_a_page_pauses_resumes_and_stops_a_sim_run(program) -> None:
    live = Live(pace=1.0)
    server = ConsoleServer(program, live).start()
    ran: dict = {}
    runner = threading.Thread(target=lambda: ran.update(r=program.run(30.0, live=live)))
    try:
        with connect(f"ws://{server.address[0]}:{server.address[1]}/ws") as page:
            json.loads(page.recv(timeout=10))
            runner.start()
            while _until(page, "status")["frame"] < 200:
                pass
            page.send(json.dumps({"type": "control", "action": "pause"}))
            assert _until(page, "control")["ok"] is True
            held = [_until(page, "status") for _ in range(6)][-3:]  # (after the boundary)
            assert {s["state"] for s in held} == {"paused"}
            assert len({s["frame"] for s in held}) == 1  # (it stands still)
            page.send(json.dumps({"type": "control", "action": "resume"}))
            assert _until(page, "control")["ok"] is True
            while _until(page, "status")["frame"] <= held[-1]["frame"] + 50:
                pass
            page.send(json.dumps({"type": "control", "action": "stop"}))
            assert _until(page, "control")["ok"] is True
            runner.join(timeout=30)
            assert _until(page, "status")["state"] == "ended"
            page.send(json.dumps({"type": "control", "action": "pause"}))
            assert "has ended" in _until(page, "control")["error"]
            page.send(json.dumps({"type": "control", "action": "jump"}))
            assert "pause, resume or stop" in _until(page, "error")["error"]
    finally:
        server.close()
    r = ran["r"]
    assert 250 < r.frames < 25000 and r.run_info.stopped_at == r.frames  # (a stop, not the end)
    assert not program.run(0.01).run_info  # (the default backend: not stopped by that stop)


def test_a_real_time_run_cannot_pause() -> None:
    from blockc.backends.samples import SampleRing

    live = Live()
    live.begin({}, lambda v, m: None, lambda v: None, SampleRing({"x": (0, 0)}, 1), ["x"],
               1e-3, stop=lambda: None, pausable=False)
    with pytest.raises(blockc.BlockcError, match="a real-time run cannot pause"):
        live.pause()


@pytest.mark.parametrize(("extra", "said"), [
    (["--console", "--pace", "0x"], "--pace takes a multiple of real time, as 1x or 10x"),
    (["--console", "--pace", "fast"], "--pace takes a multiple of real time"),
    (["--pace", "10x"], "--pace is for a run served with --console or --xcp"),
])
def test_bad_pace_options_are_one_message(tmp_path, capsys, extra, said) -> None:
    import blockc.cli.main

    path = tmp_path / "live.blk"
    path.write_text(DIAGRAM)
    assert blockc.cli.main.main(["run", str(path), "--duration", "0.01s", *extra]) == 1
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err
