"""The scenario runner (blockc/experiment.py): the torque-ramp scenario, shortened, writes a log
per seed, the composite picture and the summary table."""

from __future__ import annotations

import json
import re

import matplotlib.image
import numpy as np
import pytest

from blockc.scenario import load as scenario
from blockc.scenario import run as experiment
from tests.conftest import ROOT, seed_the_controller
from tests.models.test_closed_loop import LOG


def test_the_torque_ramp_scenario_runs_end_to_end(tmp_path) -> None:
    scn = scenario.load(ROOT / "scenarios" / "torque_ramp.yaml")
    # the closed-loop tests' log (the same compiled system), outputs into a temporary directory,
    # the ramp moved into a 6 s run from rest
    scn.log, scn.initial_trim = LOG, None
    scn.out_dir = tmp_path
    scn.params.update({"ctl.up_start": "1 s", "ctl.up_end": "3 s", "ctl.down_start": "4 s",
                       "ctl.down_end": "5 s"})
    scn.summary.update({"rise": [1, 3], "holds": [[3.5, 4.0], [5.5, 6.0]]})
    exp = experiment.run(scn, duration=6.0, runs=2, progress=False)
    assert sorted(exp.results) == [1, 2]
    names = sorted(p.name for p in exp.files)
    assert names == ["torque_ramp.png", "torque_ramp_manifest.json", "torque_ramp_seed1.npz",
                     "torque_ramp_seed2.npz", "torque_ramp_summary.csv", "torque_ramp_summary.md"]
    log = np.load(tmp_path / "torque_ramp_seed1.npz")
    assert log["t"][-1] == 6.0 and len(log["t"]) == 6001  # every 10th frame: 1 ms
    assert not np.array_equal(log["ctl.torque"], np.load(tmp_path / "torque_ramp_seed2.npz")[
        "ctl.torque"])  # two seeds, two runs
    assert matplotlib.image.imread(tmp_path / "torque_ramp.png").shape[:2] == (500, 900)
    assert [row["seed"] for row in exp.rows] == ["1", "2"]
    row = exp.rows[0]
    assert 1.0 < float(row["rise 10-90% (s)"]) < 2.5  # a 2 s ramp
    assert abs(float(row["torque error mean (N m)"])) < 3.0
    for j in range(1, 5):
        assert 0 <= float(row[f"burn error {j} (%)"]) < 10
    lo, hi = map(float, row["ctl.spark (deg)"].split(".."))
    assert 5 <= lo <= hi <= 45
    text = (tmp_path / "torque_ramp_summary.md").read_text()
    assert text.startswith("# torque_ramp: 2 runs") and "| seed |" in text
    assert experiment.table(exp.rows) in text


def test_the_torque_ramp_starts_steady_from_its_trimmed_operating_point(tmp_path) -> None:
    """The paper's scenario as shipped: its runs go on from the point torque_20.yaml trims to
    (trimmed here first), so their first half second holds the 20 ft-lbf demand; from rest the
    same runs swing through it (issue 19: -26 to +52 N m)."""
    for name in ("torque_ramp.yaml", "torque_20.yaml"):  # (their outputs here, not in out/)
        text = (ROOT / "scenarios" / name).read_text()
        (tmp_path / name).write_text(text.replace("../models/", f"{ROOT}/models/").replace(
            "../controllers/", f"{ROOT}/controllers/").replace("../out/", f"{tmp_path}/out/"))
    first_half_second = {}
    for start in ("point", "rest"):
        scn = scenario.load(tmp_path / "torque_ramp.yaml")
        scn.log, scn.out_dir = LOG, tmp_path / start
        if start == "rest":
            scn.initial_trim = None
        exp = experiment.run(scn, duration=0.5, runs=2, progress=False)
        first_half_second[start] = [exp.results[seed]["ctl.torque"] for seed in (1, 2)]
        demand = exp.results[1]["ctl.demand"]
    assert (tmp_path / "out" / "torque_20").is_dir()  # (the trim ran, its point saved there)
    assert np.all(demand == demand[0]) and demand[0] == pytest.approx(27.116, abs=1e-3)
    for torque in first_half_second["point"]:
        assert np.all(np.abs(torque - demand[0]) < 1.5)
    for torque in first_half_second["rest"]:
        assert torque.min() < 0.0 and torque.max() > 40.0


def test_the_scenario_on_the_udp_backend_is_the_sim_backend_bit_for_bit(tmp_path) -> None:
    """`backend: udp`: the controller here on a hardware kernel, the engine in the rig emulator
    in its own process, lock-step over loopback; every logged signal of both parts is the sim
    backend's, bit for bit."""
    runs = {}
    for backend in ("sim", "udp"):
        scn = scenario.load(ROOT / "scenarios" / "torque_ramp.yaml")
        scn.log, scn.out_dir, scn.backend = LOG, tmp_path / backend, backend
        scn.initial_trim = None  # (from rest: the rig's plant has no saved state)
        scn.link["timeout"] = 10.0  # (a loaded CI machine)
        runs[backend] = experiment.run(scn, duration=0.3, runs=1, progress=False)
    sim, hw = runs["sim"].results[1], runs["udp"].results[1]
    assert len(hw) == len(sim) == 301 and hw.names and set(hw.names) <= set(sim.names)
    assert any(n.startswith("plant.") for n in hw.names)
    for name in hw.names:
        np.testing.assert_array_equal(hw[name], sim[name], err_msg=name)
    assert hw.run_info.counts["lost"] == 0 and hw.run_info.counts["timeout"] == 0
    # what the merged log says of itself is the sim run's: each signal's source, every file
    # of both parts with its hash, both parts' parameters (the plant's from its rig's log)
    assert hw.sources == {n: sim.sources[n] for n in hw.names}
    assert any(n.startswith("plant.") for n in hw.sources)
    assert hw.provenance["files"] == sim.provenance["files"]
    assert hw.provenance["params"] == sim.provenance["params"]
    assert hw.provenance["param_units"] == sim.provenance["param_units"]


def test_the_scenario_runs_free_running_in_real_time(tmp_path) -> None:
    """`link: {realtime: true}`: both ends paced at the 100 us frame, each on its own clock; the
    plant's rows are lined up with the controller's by the machine's clock."""
    scn = scenario.load(ROOT / "scenarios" / "torque_ramp.yaml")
    scn.log, scn.out_dir, scn.backend = LOG, tmp_path, "udp"
    scn.link["realtime"], scn.initial_trim = True, None
    exp = experiment.run(scn, duration=0.5, runs=1, progress=False)
    r = exp.results[1]
    assert len(r) == 501 and r.t[-1] == 0.5  # every 10th frame of 5001
    plant = [n for n in r.names if n.startswith("plant.")]
    assert plant and all(np.all(np.isfinite(r[n])) for n in plant)
    assert r.run_info.counts["accepted"] > 1000  # one datagram a frame from the rig, most frames


def test_free_running_plant_rows_are_those_current_at_each_controller_tick() -> None:
    """The alignment, on made-up ticks: the rig skipped two ticks after its third frame, and
    began 30 us after the controller."""
    from blockc.results.result import Result
    from blockc.scenario import hardware as experiment_hw

    h = 100_000
    ctl_ticks = np.arange(8) * h
    rig_ticks = 30_000 + np.array([0, 1, 2, 5, 6, 7, 8, 9]) * h
    from blockc.backends.hw.link import LinkStats

    ctl = Result(np.zeros((8, 1)), [], 1e-4, 8, 0.0, "ctl")
    ctl.run_info = LinkStats({}, np.zeros((8, 4), dtype=np.int64))
    ctl.run_info.frame_stats[:, 3] = ctl_ticks
    plant = {"t": np.arange(8) * 1e-4, "x": np.arange(8.0)}
    rows = experiment_hw.on_controller_ticks(plant, rig_ticks, ctl, 1)
    # controller tick 0 is before the rig's first frame (its first row stands in); ticks 1, 2
    # see rig frames 0, 1; ticks 3, 4, 5 see rig frame 2 (then it skipped); 6 sees 3, 7 sees 4
    np.testing.assert_array_equal(rows["x"], [0, 0, 1, 2, 2, 2, 3, 4])


def test_ctrl_c_stops_a_hardware_scenario_with_its_log_written(parts, tmp_path) -> None:
    """SIGINT during a scenario run on the udp backend: the run stops at a frame boundary, its
    log up to the stop is written (the sim backend's, row for row), and blockc exits 130."""
    import signal
    import subprocess
    import sys
    import time

    (tmp_path / "s.yaml").write_text(
        "name: long\nplant: plant.blk\ncontroller: ctl.blk\nbackend: udp\nduration: 600 s\n"
        "log: [ctl.u, ctl.k, plant.x]\noutputs:\n  dir: out\n"
        "link: {timeout: 10 s}\n")  # (lock-step waits out a loaded CI machine's stalls)
    run = subprocess.Popen([sys.executable, "-m", "blockc", "run", str(tmp_path / "s.yaml")],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while "running on UDP" not in run.stderr.readline():
            assert run.poll() is None
        time.sleep(2.0)
        run.send_signal(signal.SIGINT)
        out, err = run.communicate(timeout=120)
    finally:
        run.kill()
    assert run.returncode == 130, err
    assert "long: stopped by SIGINT: 0 of 1 runs complete, 1 stopped part-way" in err, err
    assert "Traceback" not in err
    log = np.load(tmp_path / "out" / "long_seed0.npz")
    n = len(log["t"])
    assert n > 1000 and "rt:report" in log.files
    counts = json.loads(str(log["rt:report"]))["link"]
    assert counts["lost"] == 0 and counts["timeout"] == 0, counts  # (else no frame is stale)
    from blockc import compile_system

    sim = compile_system(tmp_path / "plant.blk", tmp_path / "ctl.blk").run((n - 1) * 1e-3)
    for name in ("ctl.u", "ctl.k", "plant.x"):
        np.testing.assert_array_equal(log[name], sim[name], err_msg=name)


def _short_scenario(tmp_path, seeds: str = "[1, 2, 3]"):
    (tmp_path / "s.yaml").write_text(
        "name: long\nplant: plant.blk\ncontroller: ctl.blk\nduration: 1 s\n"
        f"seeds: {seeds}\nseed_param: ctl.seed\nlog: [ctl.u, ctl.k, plant.x]\n"
        "decimate: 1000\noutputs:\n  dir: out\n")
    return scenario.load(tmp_path / "s.yaml")


def test_ctrl_c_keeps_the_finished_runs_and_the_stopped_one(parts, tmp_path, monkeypatch) -> None:
    """Three runs one at a time; SIGINT half a second into the second: the first is complete,
    the second kept up to its stop, the third not run, and the manifest says so."""
    import os
    import signal
    import threading

    (tmp_path / "ctl.blk").write_text((tmp_path / "ctl.blk").read_text().replace(
        "diagram ctl\n", "diagram ctl\n    param seed = 0\n"))
    scn = _short_scenario(tmp_path)
    original = experiment.SimRuns.run
    calls: list[float] = []

    def run(self, duration, params):
        calls.append(duration)
        if len(calls) == 2:  # the second run would take hours: SIGINT stops it
            threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT)).start()
            duration = 1e7
        return original(self, duration, params)

    monkeypatch.setattr(experiment.SimRuns, "run", run)
    exp = experiment.run(scn, progress=False, workers=1)
    assert exp.stopped == "SIGINT"
    assert sorted(exp.results) == [1, 2]
    assert [row["seed"] for row in exp.rows] == []  # (this scenario has no summary)
    out = tmp_path / "out"
    first, second = np.load(out / "long_seed1.npz"), np.load(out / "long_seed2.npz")
    assert first["t"][-1] == 1.0 and "rt:stopped_at" not in first.files
    stopped_at = int(second["rt:stopped_at"])
    assert 0 < stopped_at < 1e10 and second["t"][-1] == (len(second["t"]) - 1) * 1.0
    manifest = json.loads((out / "long_manifest.json").read_text())
    assert [(r["seed"], r["status"]) for r in manifest["runs"]] == [
        (1, "complete"), (2, "stopped"), (3, "not run")]
    assert manifest["runs"][1]["stopped_at_time"] == stopped_at * 1e-3
    assert manifest["stopped_by"] == "SIGINT" and manifest["blockc_version"]
    assert sorted(p.name for p in out.iterdir()) == sorted(manifest["files"])


def test_a_second_invocation_leaves_no_file_of_the_first(parts, tmp_path) -> None:
    """Eleven seeds, then two: seeds 3-11 of the first go, and what stays is what the manifest
    lists; a file the scenario did not write is left alone."""
    scn = _short_scenario(tmp_path, "[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11]")
    (tmp_path / "ctl.blk").write_text((tmp_path / "ctl.blk").read_text().replace(
        "diagram ctl\n", "diagram ctl\n    param seed = 0\n"))
    experiment.run(scn, progress=False)
    out = tmp_path / "out"
    (out / "notes.txt").write_text("mine")
    assert len(list(out.glob("long_seed*.npz"))) == 11
    first = json.loads((out / "long_manifest.json").read_text())
    exp = experiment.run(scn, runs=2, progress=False)
    manifest = json.loads((out / "long_manifest.json").read_text())
    assert sorted(p.name for p in out.iterdir()) == sorted([*manifest["files"], "notes.txt"])
    assert sorted(p.name for p in exp.files) == sorted(manifest["files"])
    assert [r["seed"] for r in manifest["runs"]] == [1, 2]
    assert manifest["content_hash"] == first["content_hash"] != ""
    assert manifest["params"] == {} and manifest["seed_param"] == "ctl.seed"


def test_a_parameter_the_system_refuses_is_located_at_the_scenarios_key(parts, tmp_path) -> None:
    from blockc.errors import BlockcError

    (tmp_path / "s.yaml").write_text(
        "name: bad\nplant: plant.blk\ncontroller: ctl.blk\nduration: 1 s\nparams:\n"
        "  ctl.kq: 1\nlog: [ctl.u]\noutputs:\n  dir: out\n")
    with pytest.raises(BlockcError) as info:
        experiment.run(scenario.load(tmp_path / "s.yaml"), progress=False)
    assert str(info.value).startswith(f"{tmp_path / 's.yaml'}:6:11: unknown parameter 'ctl.kq'")
    assert not (tmp_path / "out").exists()  # refused before any run


def test_the_progress_of_runs_in_a_log_is_a_line_per_run() -> None:
    """Not a terminal (a CI log, a pipe): no carriage returns, one line per finished run."""
    import io
    import time

    stream = io.StringIO()
    started = time.perf_counter()
    for done in (1, 2, 3):
        experiment.progress_line(done, 3, started, stream)
    lines = stream.getvalue().split("\n")
    assert "\r" not in stream.getvalue() and lines[-1] == "" and len(lines) == 4
    assert lines[0].startswith("  [##########....................] 1/3 runs, ")
    assert lines[2].startswith("  [##############################] 3/3 runs, ")
    assert lines[2].endswith(", about  0.0 s to go")
    # the time left: the time per run so far, times the runs to come
    stream = io.StringIO()
    experiment.progress_line(1, 4, time.perf_counter() - 10.0, stream)
    took, left = re.fullmatch(r"  \[#######\.{23}\] 1/4 runs, +(\S+) s, about +(\S+) s to go\n",
                              stream.getvalue()).groups()
    assert 10.0 <= float(took) < 11.0 and float(left) == pytest.approx(3 * float(took), abs=0.1)


@pytest.mark.parametrize("option", [["--log", "ctl.u"], ["--unroll"], ["--frame", "1ms"],
                                    ["--input", "AI0=1"], ["--decimate", "5"],
                                    ["--out", "x.npz"], ["--connect", "127.0.0.1:9"],
                                    ["--save-state", "s.npz"]])
def test_an_option_of_a_diagram_run_is_refused_for_a_scenario(parts, tmp_path, option) -> None:
    """Never ignored: each says where a scenario says it, before anything compiles."""
    from tests.cli.test_cli import blockc_cli

    _short_scenario(tmp_path)
    done = blockc_cli("run", str(tmp_path / "s.yaml"), *option, cwd=tmp_path)
    assert done.returncode != 0 and "Traceback" not in done.stderr
    assert f"{option[0]} is for a diagram run alone, not for a scenario" in done.stderr
    assert not (tmp_path / "out").exists()


def test_method_compiles_a_scenarios_system_for_it_and_the_manifest_says_so(parts, tmp_path):
    from blockc.cli.main import main

    (tmp_path / "ctl.blk").write_text((tmp_path / "ctl.blk").read_text().replace(
        "diagram ctl\n", "diagram ctl\n    param seed = 0\n"))
    _short_scenario(tmp_path, "[1]")
    runs = {}
    for method in ("euler", "rk4"):
        assert main(["run", str(tmp_path / "s.yaml"), "--method", method, "--quiet"]) == 0
        manifest = json.loads((tmp_path / "out" / "long_manifest.json").read_text())
        assert manifest["method"] == method
        runs[method] = np.load(tmp_path / "out" / "long_seed1.npz")["plant.x"]
    assert not np.array_equal(runs["euler"], runs["rk4"])  # the plant integrates either way
    hardware = main(["run", str(tmp_path / "s.yaml"), "--method", "rk4", "--backend", "udp"])
    assert hardware != 0


@pytest.mark.parametrize("option", [["--log", "ctl.u"], ["--unroll"], ["--method", "rk4"]])
def test_a_check_of_a_scenario_refuses_what_it_would_ignore(parts, tmp_path, option) -> None:
    from tests.cli.test_cli import blockc_cli

    (tmp_path / "ctl.blk").write_text((tmp_path / "ctl.blk").read_text().replace(
        "diagram ctl\n", "diagram ctl\n    param seed = 0\n"))
    _short_scenario(tmp_path)
    checked = blockc_cli("check", str(tmp_path / "s.yaml"), cwd=tmp_path)
    assert checked.returncode == 0, checked.stderr
    done = blockc_cli("check", str(tmp_path / "s.yaml"), *option, cwd=tmp_path)
    assert done.returncode != 0 and "Traceback" not in done.stderr
    assert option[0] in done.stderr


def test_a_scenario_writes_its_logs_as_mdf4_with_the_seed_and_units(parts, tmp_path) -> None:
    """`outputs.format: mf4`: a log per seed in MDF4, its header holding the run's seed and
    parameters, a `log:` entry's unit (`plant.x in mm`) on its channel."""
    import asammdf

    from blockc.results.mdf import read_mdf

    seed_the_controller(tmp_path)
    (tmp_path / "s.yaml").write_text(
        "name: mdf\nplant: plant.blk\ncontroller: ctl.blk\nduration: 0.2 s\n"
        "seeds: [4, 5]\nseed_param: ctl.seed\nlog: [ctl.u, \"plant.x in mm\"]\n"
        "decimate: 10\noutputs:\n  dir: out\n  format: mf4\n")
    exp = experiment.run(scenario.load(tmp_path / "s.yaml"), progress=False)
    names = sorted(p.name for p in exp.files)
    assert "mdf_seed4.mf4" in names and "mdf_seed5.mf4" in names
    _, units, provenance = read_mdf(tmp_path / "out" / "mdf_seed5.mf4")
    assert provenance["seed"] == 5 and provenance["params"]["ctl.seed"] == 5.0
    assert units["plant.x"] == "mm"
    with asammdf.MDF(tmp_path / "out" / "mdf_seed5.mf4") as mdf:
        raw = mdf.get("plant.x", raw=True).samples
    assert np.array_equal(raw, exp.results[5]["plant.x"])  # SI, bit for bit


def test_a_log_format_the_scenario_cannot_write_is_located(tmp_path) -> None:
    from tests.conftest import assert_error_at

    (tmp_path / "s.yaml").write_text(
        "name: bad\nplant: p.blk\ncontroller: c.blk\nduration: 1 s\nlog: [ctl.u]\n"
        "outputs:\n  dir: out\n  format: mf5\n")
    assert_error_at(scenario.load, tmp_path / "s.yaml", "8:11",
                    "'format' must be one of npz, mf4, csv, got 'mf5' (did you mean 'mf4'?)")


def test_an_output_directory_that_cannot_take_the_files_is_said_before_the_runs(
        parts, tmp_path) -> None:
    from tests.cli.test_cli import blockc_cli

    seed_the_controller(tmp_path)
    (tmp_path / "s.yaml").write_text(_PICTURED)
    (tmp_path / "out" / "long.png").mkdir(parents=True)  # (a directory where the file goes)
    done = blockc_cli("run", str(tmp_path / "s.yaml"), cwd=tmp_path)
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert f"{tmp_path / 'out' / 'long.png'}, written by an earlier run of long: Is a " \
        "directory" in done.stderr
    assert "1/2 runs" not in done.stderr  # (said before the runs: none ran)
    assert not list((tmp_path / "out").glob("*.npz"))


def test_a_composite_that_cannot_be_written_is_one_message_and_the_logs_are_kept(
        parts, tmp_path, monkeypatch) -> None:
    import errno

    import matplotlib.figure

    import blockc

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    seed_the_controller(tmp_path)
    (tmp_path / "s.yaml").write_text(_PICTURED)
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", full)  # (a full disk)
    with pytest.raises(blockc.BlockcError) as info:
        experiment.run(scenario.load(tmp_path / "s.yaml"), progress=False)
    assert str(info.value) == f"cannot write {tmp_path / 'out' / 'long.png'}: No space " \
        "left on device"
    manifest = json.loads((tmp_path / "out" / "long_manifest.json").read_text())
    assert sorted(manifest["files"]) == ["long_manifest.json", "long_seed1.npz",
                                         "long_seed2.npz"]  # (not the picture)
    for seed in (1, 2):
        assert len(np.load(tmp_path / "out" / f"long_seed{seed}.npz")["t"]) == 101


_PICTURED = ("name: long\nplant: plant.blk\ncontroller: ctl.blk\nduration: 0.1 s\n"
             "seeds: [1, 2]\nseed_param: ctl.seed\nlog: [ctl.u, plant.x]\n"
             "outputs:\n  dir: out\n  plot: long.png\n")
