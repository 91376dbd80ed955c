"""The console in a real browser: Debian's chromium (installed by .ci/run), headless, driven by
Playwright with the system browser as its executable, against a real run served on loopback.

The page loads; a family of signals picked by search is watched in the cycle-resolved view and
its samples equal the run's log at their frames; an edit in a parameter's field changes the
run from the frame that took it, a bad value shows the check's message beside the field and
changes nothing; hold and zoom freeze the picture while the data goes on arriving; the page
keeps its data when the run ends and says so when the server goes; a faulted run shows its
located message. The screenshot the test takes is the one in docs/console.md (set
BLOCKC_SCREENSHOTS=docs/images to write it there; it is always written to the test's tmp)."""

from __future__ import annotations

import os
import shutil
import threading
from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc.backends.live import Live
from blockc.console import ConsoleServer
from blockc.xcp.memory import memory_map
from tests.conftest import EXAMPLES, compiled

CHROMIUM = "/usr/bin/chromium"
# Playwright's launch adds its own; these keep a closed network from being tried at start
FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
# the motored four cylinders of the examples, and a lag with a checked time constant
DIAGRAM = (EXAMPLES / "four_cylinders.blk").read_text().replace(
    "    p_max = max(cyl[*].p)\n",
    "    p_max = max(cyl[*].p)\n    param tau = 5 ms\n    p_mean = LAG(p_max, tau)\n")


@pytest.fixture(scope="module")
def program(tmp_path_factory) -> blockc.Program:
    return compiled(tmp_path_factory, "four_cylinders.blk", DIAGRAM)


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = playwright.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield chromium
        chromium.close()


class Served:
    """A run of `program` for `duration` s behind a console server, started by `go()`."""

    def __init__(self, program, duration: float, pace: float = 1.0) -> None:
        self.live = Live(pace=pace)
        self.server = ConsoleServer(program, self.live).start()
        self.result: dict = {}

        def run() -> None:
            try:
                self.result["r"] = program.run(duration, live=self.live)
            except blockc.SimulationError as exc:
                self.result["error"] = str(exc)

        self.runner = threading.Thread(target=run)

    def go(self) -> None:
        self.runner.start()

    def close(self) -> None:
        if self.runner.is_alive():
            self.live.stop()
        self.runner.join(timeout=60)
        self.server.close()


def _keep(shot: Path) -> None:
    where = os.environ.get("BLOCKC_SCREENSHOTS")
    if where:
        shutil.copy(shot, Path(where) / shot.name)


def test_a_page_in_chromium_watches_and_steers_a_run(program, browser, tmp_path) -> None:
    served = Served(program, 5.0)
    tab = browser.new_page(viewport={"width": 1400, "height": 540})
    try:
        tab.goto(served.server.url)
        tab.wait_for_function("document.title.includes('four_cylinders')")
        # the search finds a family; a click on a name adds it to the scope's field
        tab.fill("#search", "cyl[*].p")
        assert tab.locator("#names li").all_inner_texts() == [
            f"cyl[{j}].p (bar)" for j in range(4)]
        for j in range(4):
            tab.click(f"#names li >> nth={j}")
        assert tab.input_value("#signal") == "cyl[0].p, cyl[1].p, cyl[2].p, cyl[3].p"
        tab.fill("#signal", "cyl[*].p")  # (the family itself, as a user types it)
        tab.select_option("#view", "cycle")
        assert tab.input_value("#angle") == "theta"  # (found by its name)
        tab.fill("#rate", "2000")
        tab.click("#watch")
        tab.wait_for_function("document.getElementById('scope-said').textContent === '2000 Hz'")
        served.go()
        tab.wait_for_function("blockcConsole.status && blockcConsole.status.frame > 5000")
        assert "x real time" in tab.inner_text("#status")
        # a bad value: the check's message beside the field, nothing changes
        tab.fill("#param-tau input", "-1")
        tab.press("#param-tau input", "Enter")
        tab.wait_for_function("blockcConsole.answers.tau !== undefined")
        said = tab.inner_text("#param-tau .said")
        assert "'tau' must be positive" in said
        assert "refused" in tab.get_attribute("#param-tau .said", "class")
        # a good one: taken, applied at a frame boundary
        tab.fill("#param-speed input", "2000")
        tab.press("#param-speed input", "Enter")
        tab.wait_for_function("blockcConsole.answers.speed && blockcConsole.answers.speed.ok")
        assert tab.inner_text("#param-speed .said") == "taken"
        assert tab.is_disabled("#resume") and not tab.is_disabled("#pause")
        # hold: the picture stops while samples go on arriving; a zoom; back to following
        tab.wait_for_function("blockcConsole.scope.frames.length > 4000")
        tab.click("#hold")
        held = tab.evaluate("blockcConsole.scope.held")
        tab.wait_for_function(f"blockcConsole.scope.frames.at(-1) > {held} + 2000")
        assert tab.evaluate("blockcConsole.scope.held") == held
        assert tab.inner_text("#scope-state") == "held"
        tab.click("#hold")
        assert tab.evaluate("blockcConsole.scope.held") is None
        shot = tmp_path / "console.png"
        tab.screenshot(path=str(shot))
        _keep(shot)
        box = tab.locator("#scope").bounding_box()
        tab.mouse.move(box["x"] + 300, box["y"] + 100)
        tab.mouse.down()
        tab.mouse.move(box["x"] + 500, box["y"] + 100)
        tab.mouse.up()
        zoom = tab.evaluate("blockcConsole.scope.zoom")
        assert zoom is not None and 0 < zoom[0] < zoom[1] < 720
        tab.dblclick("#scope")
        assert tab.evaluate("blockcConsole.scope.zoom") is None
        # the end: the page says so and keeps what it had
        served.runner.join(timeout=60)
        tab.wait_for_function("blockcConsole.status.state === 'ended'")
        frames = np.array(tab.evaluate("blockcConsole.scope.frames"))
        values = np.array(tab.evaluate("blockcConsole.scope.values"), dtype=float)
        signals = tab.evaluate("blockcConsole.scope.signals")
        served.server.close()
        tab.wait_for_function("blockcConsole.gone === true")
        assert "the server has gone" in tab.inner_text("#status")
        assert tab.evaluate("blockcConsole.scope.frames.length") == len(frames)
    finally:
        tab.close()
        served.close()
    r = served.result["r"]
    assert signals == [*(f"cyl[{j}].p" for j in range(4)), "theta"]
    factor = {s.name: s.factor for s in memory_map(program.ir, program.generated,
                                                   program.schedule.types).signals}
    assert len(frames) > 10000 and (np.diff(frames) == 5).all()  # (2 kHz of a 10 kHz run)
    for j, name in enumerate(signals):
        np.testing.assert_allclose(values[:, j] * factor[name], r[name][frames], rtol=1e-12,
                                   err_msg=name)
    [(k, applied)] = served.live.applied  # (the refused tau is not among them)
    assert applied == {"speed": pytest.approx(2000 * 2 * np.pi / 60)}
    slope = np.diff(np.unwrap(r["theta"], period=4 * np.pi)) / program.frame
    np.testing.assert_allclose(slope[k - 20:k - 1], 1500 * 2 * np.pi / 60, rtol=1e-9)
    np.testing.assert_allclose(slope[k + 1:k + 20], 2000 * 2 * np.pi / 60, rtol=1e-9)
    assert served.live.values()["tau"] == 0.005  # (the refused value reached nothing)


def test_a_faulted_run_shows_its_located_message_in_chromium(browser, tmp_path) -> None:
    path = tmp_path / "blow.blk"
    path.write_text("diagram blow\n  frame 1 ms\n  x = INT(1000 * x, ic = 1)\n  log x\nend\n")
    served = Served(blockc.compile_file(path, live=True), 2.0)  # (only served)
    tab = browser.new_page()
    try:
        tab.goto(served.server.url)
        tab.wait_for_function("document.title.includes('blow')")
        served.go()
        tab.wait_for_function("blockcConsole.status && blockcConsole.status.state === 'faulted'",
                              timeout=30000)
        fault = tab.inner_text("#fault")
        assert fault == served.result["error"] and f"{path}:3:7" in fault
        assert tab.inner_text("#status").startswith("faulted")
        assert tab.is_disabled("#pause") and tab.is_disabled("#stop")
    finally:
        tab.close()
        served.close()
