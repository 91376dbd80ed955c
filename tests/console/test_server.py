"""The console's server (blockc/console) without a browser: real sockets on loopback, a
websocket client of the `websockets` library as the page. The hello lists the signals and
parameters in their display units; a scope's samples equal the run's log at their frames; an
edit is taken at a frame boundary (the log shows it from there), a refused one says why and
changes nothing; bad messages get an error and the connection goes on; two pages at once, one
leaving mid-stream; the page and its script are served."""

from __future__ import annotations

import json
import statistics
import threading
import time
import urllib.error
import urllib.request

import numpy as np
import pytest
from websockets.sync.client import connect

import blockc
from blockc.backends.live import Live
from blockc.console import ConsoleServer
from tests.backends.test_live import DIAGRAM as LIVE
from tests.conftest import compiled, seed_the_controller, served_scenario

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
        scope = urllib.request.urlopen(server.url + "scope.js", timeout=10).read().decode()
        with pytest.raises(urllib.error.HTTPError) as missing:
            urllib.request.urlopen(server.url + "secrets.js", timeout=10)
    finally:
        server.close()
    assert "<canvas id=\"scope\"" in page and "/console.js" in page and "/scope.js" in page
    assert "new WebSocket" in script and "class Scope" in scope
    assert missing.value.code == 404  # (only the page's own scripts are served)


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
    program = blockc.compile_file(path, live=True)  # (only served: the served kernel itself)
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
            assert _until(page, "status")["state"] == "stopped"  # (by a client, not its end)
            page.send(json.dumps({"type": "control", "action": "pause"}))
            assert "has ended" in _until(page, "control")["error"]
            page.send(json.dumps({"type": "control", "action": "jump"}))
            assert "pause, resume or stop" in _until(page, "error")["error"]
    finally:
        server.close()
    r = ran["r"]
    assert 250 < r.frames < 25000 and r.run_info.stopped_at == r.frames  # (a stop, not the end)
    assert not program.run(0.01).run_info  # (the default backend: not stopped by that stop)


def test_a_run_served_paused_waits_at_frame_0_for_its_start(program) -> None:
    live = Live(pace=2.0, start_paused=True)
    server = ConsoleServer(program, live).start()
    ran: dict = {}
    runner = threading.Thread(target=lambda: ran.update(r=program.run(1.0, live=live)))
    try:
        with connect(f"ws://{server.address[0]}:{server.address[1]}/ws") as page:
            json.loads(page.recv(timeout=10))
            runner.start()
            waiting = [_until(page, "status") for _ in range(10)][-5:]  # (half a second on)
            assert {(s["state"], s["frame"], s["t"]) for s in waiting} == {("paused", -1, 0)}
            page.send(json.dumps({"type": "control", "action": "resume"}))
            assert _until(page, "control")["ok"] is True
            runner.join(timeout=30)
    finally:
        server.close()
    r = ran["r"]
    assert r.frames == 1001 and np.array_equal(r.data, program.run(1.0).data)
    assert live.start_paused is False  # (only the first run of a series waits)


def test_a_closing_server_sends_each_page_the_last_status_then_goes_away(program) -> None:
    """The last summary row of a served scenario is added just before its server closes: the
    page still gets a status with it, and then a close as going away (1001), not a cut."""
    from websockets.exceptions import ConnectionClosed

    from blockc.backends.live import RunSeries

    live = Live(pace=None)
    live.series = RunSeries("last", 1, current=1)
    server = ConsoleServer(program, live).start()
    try:
        with connect(f"ws://{server.address[0]}:{server.address[1]}/ws") as page:
            json.loads(page.recv(timeout=10))
            program.run(0.05, live=live)
            _until(page, "status")
            live.series.rows.append({"seed": "1"})
            server.close()
            statuses = []
            with pytest.raises(ConnectionClosed) as closed:
                while True:
                    statuses.append(json.loads(page.recv(timeout=10)))
    finally:
        server.close()
    assert statuses and statuses[-1]["series"]["rows"] == [{"seed": "1"}]
    assert closed.value.rcvd is not None and closed.value.rcvd.code == 1001


def test_a_real_time_run_cannot_pause() -> None:
    from blockc.backends.samples import SampleRing

    live = Live()
    live.begin({}, lambda given: {}, lambda v, m: np.zeros(1), lambda v: None,
               SampleRing({"x": (0, 0)}, 1), ["x"], 1e-3, stop=lambda: None, pausable=False)
    with pytest.raises(blockc.BlockcError, match="a real-time run cannot pause"):
        live.pause()


@pytest.mark.parametrize(("extra", "said"), [
    (["--console", "--pace", "0x"], "--pace takes a multiple of real time, as 1x or 10x"),
    (["--console", "--pace", "fast"], "--pace takes a multiple of real time"),
    (["--pace", "10x"], "--pace is for a run served with --console or --xcp"),
    (["--xcp", "0", "--paused"], "--paused is for a run served with --console"),
])
def test_bad_pace_options_are_one_message(tmp_path, capsys, extra, said) -> None:
    import blockc.cli.main

    path = tmp_path / "live.blk"
    path.write_text(DIAGRAM)
    assert blockc.cli.main.main(["run", str(path), "--duration", "0.01s", *extra]) == 1
    err = capsys.readouterr().err
    assert said in err and "Traceback" not in err


def _statuses(url: str, until, limit: float = 120.0) -> list[dict]:
    """The statuses a page gets until `until(status)` (or the server goes), in order."""
    seen: list[dict] = []
    deadline = time.monotonic() + limit
    with connect(url) as page:
        while time.monotonic() < deadline:
            try:
                message = json.loads(page.recv(timeout=limit))
            except Exception:  # (the server went)
                break
            if message["type"] == "status":
                seen.append(message)
                if until(message, page):
                    break
    return seen


def _scenario(tmp_path):
    """Two runs of the system tests' plant and controller (in tmp_path: the `parts`
    fixture), seeded, with a summary: a scenario's file."""
    seed_the_controller(tmp_path)
    path = tmp_path / "s.yaml"
    path.write_text(
        "name: served\nplant: plant.blk\ncontroller: ctl.blk\nduration: 0.6 s\n"
        "seeds: [1, 2]\nseed_param: ctl.seed\nlog: [ctl.u, ctl.e, plant.x, plant.u]\n"
        "summary:\n  demand: plant.u\n  response: plant.x\n  holds: [[0.3 s, 0.6 s]]\n"
        "outputs:\n  dir: out\n")
    return path


def test_a_served_scenario_shows_which_run_goes_and_each_runs_summary(parts, tmp_path) -> None:
    """A scenario served with a console: the page sees run 1 of 2, then 2 of 2, each run's
    summary row as it finishes, and at the end the rows of the scenario's own summary."""
    from blockc.scenario import load as scenario

    scn = scenario.load(_scenario(tmp_path))
    runner, done, servers = served_scenario(
        scn, lambda program, live: ConsoleServer(program, live).start())
    server = servers[0]
    url = f"ws://{server.address[0]}:{server.address[1]}/ws"
    try:
        seen = [s for s in _statuses(url, lambda s, _: not runner.is_alive() and len(
            s.get("series", {}).get("rows", [])) == 2) if "series" in s]  # (set after serve)
        runner.join()
    finally:
        server.close()
    series = [s["series"] for s in seen]
    assert {s["title"] for s in series} == {"served"} and {s["runs"] for s in series} == {2}
    going = [(s["series"]["run"], len(s["series"]["rows"])) for s in seen if s["running"]]
    assert (1, 0) in going and (2, 1) in going  # (run 2 goes with run 1's row shown)
    assert series[-1]["rows"] == done["exp"].rows  # (the scenario's own summary, row for row)
    assert [row["seed"] for row in series[-1]["rows"]] == ["1", "2"]


def test_a_hardware_run_shows_its_link_live_and_can_only_stop(parts, tmp_path) -> None:
    """A real-time controller against the rig (its own process, UDP on loopback), served
    with a console: the page sees the link's counters grow and its timing percentiles while
    it runs; pause is refused; stop ends the run (its outputs safe) and the last counters
    the page sees are the run's own."""
    from blockc.backends.hw import udp
    from blockc.backends.hw.behaviour import Behaviour
    from tests.backends.hw.test_udp import _free_port, _rig

    plant, ctl = parts
    controller = blockc.Program(ctl, hardware=True)
    port = _free_port()
    rig = _rig(plant, port, tmp_path / "rig.npz", "--duration", "60s", "--realtime",
               "--priority", "0")
    live = Live()  # (the link paces the kernel)
    server = ConsoleServer(controller, live).start()
    ran: dict = {}
    answers: list[dict] = []

    def steer(status: dict, page) -> bool:
        if status["link"].get("counts", {}).get("accepted", 0) > 1500 and not answers:
            for action in ("pause", "stop"):
                page.send(json.dumps({"type": "control", "action": action}))
                answers.append(_until(page, "control"))
        return status["state"] == "stopped"

    try:
        link = udp.connect(("127.0.0.1", port), Behaviour(realtime=True), hello_wait=120.0)
        runner = threading.Thread(target=lambda: ran.update(r=controller.run(
            30.0, link=link, live=live)))
        runner.start()
        seen = _statuses(f"ws://{server.address[0]}:{server.address[1]}/ws", steer)
        runner.join(timeout=60)
        link.close()
        rig.communicate(timeout=60)
    finally:
        server.close()
        rig.kill()
    r = ran["r"]
    assert answers[0]["ok"] is False and "a real-time run cannot pause" in answers[0]["error"]
    assert answers[1]["ok"] is True and r.run_info.stopped_at == r.frames < 20000
    going = [s for s in seen if s["state"] == "running" and s["link"]]
    accepted = [s["link"]["counts"]["accepted"] for s in going]
    assert len(accepted) > 10 and accepted == sorted(accepted) and accepted[-1] > accepted[0]
    assert {s["pausable"] for s in going} == {False}
    assert going[-1]["link"]["transport"] == "UDP"
    timing = going[-1]["link"]
    assert 0 <= timing["lateness_us"]["p50"] <= timing["lateness_us"]["p99"]
    assert timing["compute_us"]["max"] > 0
    # paced by its link: never ahead of real time (free running, this controller makes tens of
    # times real time); behind it by the ticks a loaded machine made it skip (a skipped tick is
    # a frame's wall time without its simulated time: 0.80 was seen with two test workers busy)
    factors = [s["realtime_factor"] for s in going if s["realtime_factor"] is not None]
    assert factors and all(f < 1.2 for f in factors) and statistics.median(factors) > 0.5
    assert statistics.median(factors) > 0.95 or r.run_info.counts["skipped"] > 0
    assert seen[-1]["link"]["counts"] == r.run_info.counts


def test_blockc_run_serves_a_scenarios_runs_to_a_page(parts, tmp_path) -> None:
    """`blockc run SCENARIO --console --pace 4x --paused`: the address printed, the first run
    waiting for the page's start, then both runs through one page, each run's summary row on
    it, and the command ends as a scenario does (its summary written)."""
    import subprocess
    import sys

    from tests.conftest import ROOT

    run = subprocess.Popen([sys.executable, "-m", "blockc", "run", str(_scenario(tmp_path)),
                            "--console", "--pace", "4x", "--paused"], cwd=ROOT,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = ""
        while "console at" not in line:
            line = run.stdout.readline()
            assert line, run.stderr.read()
        assert "the run waits there for its start" in line
        url = line.split("console at ")[1].split()[0].replace("http", "ws") + "ws"
        with connect(url) as page:
            json.loads(page.recv(timeout=10))
            first = _until(page, "status")
            assert first["state"] == "paused" and first["series"]["run"] == 1
            page.send(json.dumps({"type": "control", "action": "resume"}))
            seen = []
            while True:
                try:
                    status = _until(page, "status")
                except Exception:  # (the command ended: its server went)
                    break
                seen.append(status["series"])
        run.wait(timeout=120)
    finally:
        run.kill()
    assert run.returncode == 0, run.stderr.read()
    assert seen[-1]["run"] == 2 and [row["seed"] for row in seen[-1]["rows"]] == ["1", "2"]
    summary = (tmp_path / "out" / "served_summary.csv").read_text().splitlines()
    assert len(summary) == 3 and summary[1].startswith("1,")


def test_a_page_of_another_site_is_refused_and_bad_values_are_one_message(program) -> None:
    """A websocket whose Origin is another site's (a page the operator has open elsewhere) is
    closed before it is told anything; a value too large for a float, a rate of once in more
    frames than a scope counts, are error messages, and the connection goes on."""
    from websockets.exceptions import InvalidStatus

    live = Live()
    server = ConsoleServer(program, live).start()
    url = f"ws://{server.address[0]}:{server.address[1]}/ws"
    try:
        with pytest.raises(InvalidStatus) as refused:
            connect(url, origin="http://evil.example", open_timeout=10).close()
        assert refused.value.response.status_code == 403
        own = f"http://{server.address[0]}:{server.address[1]}"
        with connect(url, origin=own) as page:
            assert json.loads(page.recv(timeout=10))["type"] == "hello"
            page.send('{"type": "set", "name": "sp", "value": 1' + "0" * 400 + "}")
            assert "too large for a float" in _until(page, "error")["error"]
            page.send(json.dumps({"type": "scope", "signals": ["y"], "rate": 1e-300}))
            assert "ask for more" in _until(page, "error")["error"]
            page.send(json.dumps({"type": "scope", "signals": ["y"], "rate": 10}))
            assert _until(page, "scope")["rate"] == 10.0
    finally:
        server.close()
