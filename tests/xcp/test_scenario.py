"""A scenario's runs served over XCP (the sim backend): the system compiled as one kernel, its
runs one at a time in real time behind one server; a master's DAQ list stays bound from run to
run, and every sample equals its run's log at its frame (each run's frames and timestamps
start again at 0). On a hardware backend a scenario is refused with a message."""

from __future__ import annotations

import struct

import numpy as np

from blockc.scenario import load as scenario
from blockc.xcp.serve import serve
from tests.conftest import seed_the_controller, served_scenario

from .raw import Raw
from .test_daq import _setup


def test_a_scenarios_runs_are_served_one_after_the_other(parts, tmp_path) -> None:
    seed_the_controller(tmp_path)
    (tmp_path / "s.yaml").write_text(
        "name: served\nplant: plant.blk\ncontroller: ctl.blk\nduration: 0.6 s\n"
        "seeds: [1, 2]\nseed_param: ctl.seed\nlog: [ctl.u, ctl.k, plant.x]\n"
        "outputs:\n  dir: out\n")
    scn = scenario.load(tmp_path / "s.yaml")
    runner, done, servers = served_scenario(
        scn, lambda program, live: serve(program, live, ("127.0.0.1", 0)))
    assert servers, "the scenario ended before it was served"
    server = servers[0]
    m = Raw(server)
    m.ask(0xFF, 0)
    signals = {s.name: s.address for s in server.daq.map.signals}
    assert {"ctl.k", "plant.x", "ctl.u"} <= set(signals)  # (one kernel: every part's signals)
    assert "/begin MODULE plant_ctl " in server.slave.memory.a2l
    assert _setup(m, [(signals["ctl.k"], 8), (signals["plant.x"], 8)], prescaler=10) == \
        b"\xff\x00"
    while runner.is_alive():
        m.receive(0.05)
    server.close()
    exp = done["exp"]
    assert sorted(exp.results) == [1, 2]
    rows = np.array([struct.unpack("<BI2d", dto) for dto in m.dtos])
    frames = rows[:, 2].astype(int)
    restart = np.flatnonzero(np.diff(frames) < 0)
    assert len(restart) == 1  # (the second run's frames from 0 again)
    first, second = frames[:restart[0] + 1], frames[restart[0] + 1:]
    assert len(first) >= 30 and second[0] == 0 and (np.diff(second) == 10).all()
    assert (rows[:, 1] == frames * 1000).all()  # (us: each run's own clock)
    for part, seed in ((slice(0, restart[0] + 1), 1), (slice(restart[0] + 1, None), 2)):
        log = exp.results[seed]
        assert np.array_equal(rows[part, 3], log["plant.x"][frames[part]])
    assert (tmp_path / "out" / "served_seed2.npz").exists()


def test_a_hardware_scenario_is_not_served(parts, tmp_path, capsys) -> None:
    from blockc.cli.main import main

    (tmp_path / "s.yaml").write_text("name: s\nplant: plant.blk\ncontroller: ctl.blk\n"
                                     "backend: udp\nduration: 0.1 s\nlog: [ctl.u]\n"
                                     "outputs:\n  dir: out\n")
    assert main(["run", str(tmp_path / "s.yaml"), "--xcp", "0"]) == 1
    said = capsys.readouterr().err
    assert "--xcp and --console serve a scenario's runs on the sim backend" in said
    assert "Traceback" not in said


def test_blockc_run_serves_a_scenario(parts, tmp_path, capsys) -> None:
    from blockc.cli.main import main

    (tmp_path / "s.yaml").write_text("name: s\nplant: plant.blk\ncontroller: ctl.blk\n"
                                     "duration: 0.2 s\nlog: [ctl.u]\noutputs:\n  dir: out\n")
    assert main(["run", str(tmp_path / "s.yaml"), "--xcp", "127.0.0.1:0", "--calibrate"]) == 0
    said = capsys.readouterr().out
    assert "XCP on UDP at 127.0.0.1:" in said and "calibration on (EPK blockc plant+ctl " in said
    assert (tmp_path / "out" / "s_seed0.npz").exists()  # (no seeds: one run, seed 0)
