"""Trim runs (scenario/trim.py): a system run window by window to a steady operating point,
saved; a scenario with `initial_state: trim.yaml` starts its runs from it (the trim runs
first, or its saved point is used again); each seed from it is its own realization; a trim
that does not settle, and each mistake in a trim's keys, is one located message."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import blockc
from blockc.scenario import load as scenario
from blockc.scenario import run as experiment
from blockc.scenario.trim_run import run_trim
from tests.conftest import ROOT

TRIM = """name: settle
plant: plant.blk
controller: ctl.blk
duration: 10 s
params:
  ctl.r: 2
trim:
  window: 0.2 s
  steady: {plant.x: 1e-3, ctl.e: 1e-3}
log: [ctl.u]
outputs:
  dir: trim_out
"""

RAMP = """name: onward
plant: plant.blk
controller: ctl.blk
duration: 0.5 s
params:
  ctl.r: 2
initial_state: trim.yaml
seeds: [1, 2]
seed_param: plant.seed
log: [ctl.e, ctl.u, plant.x, plant.n]
outputs:
  dir: out
"""


@pytest.fixture
def system(parts, tmp_path):
    """The `parts` system, its plant's noise on a seed parameter, with the two scenarios."""
    plant, _ = parts
    plant.write_text(plant.read_text().replace("diagram plant\n", "diagram plant\n"
                                               "    param seed = 0\n")
                     .replace("NOISE(seed = 1)", "NOISE(seed = seed)"))
    (tmp_path / "trim.yaml").write_text(TRIM)
    (tmp_path / "onward.yaml").write_text(RAMP)
    return tmp_path


def test_a_trim_settles_and_a_scenario_goes_on_from_its_point(system) -> None:
    trim = run_trim(scenario.load(system / "trim.yaml"), progress=False)
    assert trim.state == system / "trim_out" / "settle_op.npz" and trim.state.is_file()
    assert 0.4 <= trim.steady_at < 10.0  # (a whole number of windows)
    assert round(trim.steady_at / 0.2, 9).is_integer()
    assert all(c <= tol for c, tol in trim.changes.values()) and set(trim.changes) == {
        "plant.x", "ctl.e"}
    assert trim.result.t[-1] == pytest.approx(trim.steady_at)
    assert {p.name for p in trim.files} == {"settle_op.npz", "settle_trim.npz",
                                            "settle_manifest.json"}
    exp = experiment.run(scenario.load(system / "onward.yaml"), progress=False)
    onward = scenario.load(system / "onward.yaml")
    onward.initial_trim = None
    program = experiment.SimRuns(onward).program  # (its log)
    frames = round(trim.steady_at / 1e-3)
    for seed, r in exp.results.items():  # the trim's run going on, with the seed's noise
        whole = program.run(trim.steady_at + 0.5, params={"ctl.r": 2, "plant.seed": seed})
        assert r.start_frame == frames + 1 and len(r) == 500
        for name in ("ctl.e", "ctl.u", "plant.x", "plant.n"):
            np.testing.assert_array_equal(r[name], whole[name][frames + 1:], err_msg=name)
    assert not np.array_equal(exp.results[1]["plant.n"], exp.results[2]["plant.n"])
    assert abs(exp.results[1]["ctl.e"][0]) < 0.01  # (from rest it starts at r = 2)


def test_a_saved_point_is_used_again_until_its_trim_changes(system) -> None:
    first = experiment.run(scenario.load(system / "onward.yaml"), progress=False)
    state = system / "trim_out" / "settle_op.npz"
    made = state.stat().st_mtime_ns
    again = experiment.run(scenario.load(system / "onward.yaml"), progress=False)
    assert state.stat().st_mtime_ns == made  # (not trimmed again)
    for seed in (1, 2):
        np.testing.assert_array_equal(again.results[seed].data, first.results[seed].data)
    (system / "trim.yaml").write_text(TRIM.replace("ctl.r: 2", "ctl.r: 3"))
    moved = experiment.run(scenario.load(system / "onward.yaml"), progress=False)
    assert state.stat().st_mtime_ns != made
    assert moved.results[1]["plant.x"][0] == pytest.approx(3.0, abs=0.02)


def test_a_served_scenario_starts_from_its_kernels_own_point(system) -> None:
    """Served (--console, --xcp), the system is one merged kernel, whose state has another
    layout: its operating point is trimmed for it, and its runs are the parts' bit for bit."""
    from blockc.backends.live import Live

    parts = experiment.run(scenario.load(system / "onward.yaml"), progress=False)
    served = experiment.run(scenario.load(system / "onward.yaml"), progress=False,
                            serve=lambda program: Live())
    assert (system / "trim_out" / "settle_op_merged.npz").is_file()
    for seed in (1, 2):
        np.testing.assert_array_equal(served.results[seed].data, parts.results[seed].data)


def test_a_study_starts_every_case_from_the_trims_point(system) -> None:
    from blockc.scenario.study import run_study

    exp = experiment.run(scenario.load(system / "onward.yaml"), progress=False)
    (system / "study.yaml").write_text(RAMP.replace("name: onward", "name: cases") +
                                       "sweep:\n  cases:\n    - {ctl.r: 2}\n    - {ctl.r: 1}\n"
                                       "metrics:\n  x_end: {final: plant.x}\n"
                                       "  x_first: {at: plant.x, t: 0 s}\n")
    study = run_study(scenario.load(system / "study.yaml"), progress=False)
    rows = {(r["case"], r["seed"]): r for r in study.rows}
    for seed in (1, 2):  # (the first case is the scenario's own: the same runs)
        assert rows[(0, seed)]["x_end"] == exp.results[seed]["plant.x"][-1]
    assert rows[(1, 1)]["x_first"] == pytest.approx(2.0, abs=0.02)  # (from the point at r = 2)
    assert rows[(1, 1)]["x_end"] < 1.9


def test_a_point_follows_what_made_it(system) -> None:
    """The point is trimmed again when the command line changed the trim's parameters, when
    the trim it starts from changed, and kept for each compile of the system (a served run's
    kernel beside the parts'); the manifest names the trim's log; a trim of another system is
    refused at the key."""
    import json

    from blockc.scenario.system import SystemOptions
    from blockc.scenario.trim_run import operating_point, point_path

    assert _cli(system, "run", "trim.yaml", "--set", "ctl.r=5", "--quiet").returncode == 0
    onward = experiment.run(scenario.load(system / "onward.yaml"), progress=False)
    assert onward.results[1]["plant.x"][0] == pytest.approx(2.0, abs=0.02)  # (not 5)
    manifest = json.loads((system / "trim_out" / "settle_manifest.json").read_text())
    assert manifest["runs"][0]["file"] == "settle_trim.npz"
    # a chain: trim2 starts from trim's point; trim's edit moves trim2's too
    (system / "trim2.yaml").write_text(TRIM.replace("name: settle", "name: again").replace(
        "trim:\n", "initial_state: trim.yaml\ntrim:\n"))
    (system / "onward.yaml").write_text(RAMP.replace("trim.yaml", "trim2.yaml"))
    first = experiment.run(scenario.load(system / "onward.yaml"), progress=False)
    (system / "trim.yaml").write_text(TRIM.replace("ctl.r: 2", "ctl.r: 4"))
    moved = experiment.run(scenario.load(system / "onward.yaml"), progress=False)
    assert first.results[1]["plant.x"][0] < 2.1 and moved.results[1]["plant.x"][0] > 1.9
    assert moved.scenario.trimmed_by == (system / "trim2.yaml").resolve()
    program = experiment.SimRuns(scenario.load(system / "onward.yaml")).program
    trim = scenario.load(system / "trim2.yaml")
    merged = SystemOptions(merged=True)
    experiment.run(scenario.load(system / "onward.yaml"), progress=False,
                   serve=lambda p: __import__("blockc.backends.live").backends.live.Live())
    assert point_path(trim, merged).is_file() and point_path(trim, SystemOptions()).is_file()
    (system / "other.blk").write_text((system / "plant.blk").read_text())
    (system / "trim2.yaml").write_text((system / "trim2.yaml").read_text().replace(
        "plant: plant.blk", "plant: other.blk"))
    user = scenario.load(system / "onward.yaml")
    with pytest.raises(blockc.BlockcError) as info:
        operating_point(scenario.load(system / "trim2.yaml"), program, SystemOptions(), user)
    assert str(info.value).startswith(f"{system / 'onward.yaml'}:7:16: trim2.yaml trims "
                                      "another system")


def test_trims_that_start_from_each_other_are_refused_by_check(system) -> None:
    (system / "a.yaml").write_text(TRIM.replace("trim:\n", "initial_state: b.yaml\ntrim:\n"))
    (system / "b.yaml").write_text(TRIM.replace("trim:\n", "initial_state: a.yaml\ntrim:\n"))
    out = _cli(system, "check", "a.yaml")
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert "b.yaml:7:16: error: 'initial_state': a.yaml starts from this scenario's own " \
           "operating point" in out.stderr


def _cli(cwd, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "blockc", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


def test_the_command_line_trims_and_starts_from_rest_when_asked(system) -> None:
    out = _cli(system, "run", "trim.yaml")
    assert out.returncode == 0, out.stderr
    assert "steady at t = " in out.stdout and "the operating point is " in out.stdout
    assert "plant.x: 1.99" in out.stdout and "at the end; its window's mean moved" in out.stdout
    rest = _cli(system, "run", "onward.yaml", "--initial-state", "rest", "--quiet")
    assert rest.returncode == 0, rest.stderr
    with np.load(system / "out" / "onward_seed1.npz") as log:
        assert log["t"][0] == 0.0 and log["ctl.e"][0] == 2.0
    missing = _cli(system, "run", "onward.yaml", "--initial-state", "none.npz")
    assert missing.returncode == 1 and "--initial-state: no such file none.npz" in missing.stderr
    udp = _cli(system, "run", "onward.yaml", "--backend", "udp")
    assert udp.returncode == 1 and "cannot load: the plant's state is the rig's" in udp.stderr
    assert "--initial-state rest" in udp.stderr and "Traceback" not in udp.stderr


def test_a_trim_that_does_not_settle_is_one_message_with_its_log_kept(system) -> None:
    (system / "trim.yaml").write_text(TRIM.replace("plant.x: 1e-3", "plant.n: 1e-4"))
    out = _cli(system, "run", "trim.yaml")
    assert out.returncode == 1 and "Traceback" not in out.stderr
    assert "trim.yaml:4:11: error: settle is not steady within 10 s: over its last window " \
           "plant.n by" in out.stderr
    with np.load(system / "trim_out" / "settle_trim.npz") as log:
        assert log["t"][-1] == pytest.approx(10.0)  # every window, written
    assert not (system / "trim_out" / "settle_op.npz").exists()
    later = _cli(system, "run", "onward.yaml")
    assert later.returncode == 1 and "settle is not steady" in later.stderr


@pytest.mark.parametrize("run, sig, code", [("trim.yaml", "SIGINT", 130),
                                             ("onward.yaml", "SIGTERM", 143)])
def test_a_signal_stops_a_trim_with_its_log_kept_and_no_point(system, run, sig, code) -> None:
    """Its own run, or the trim a scenario's runs wait for (then none runs)."""
    import signal
    import time

    (system / "trim.yaml").write_text(TRIM.replace("plant.x: 1e-3", "plant.n: 1e-9").replace(
        "duration: 10 s", "duration: 100000 s"))
    proc = subprocess.Popen([sys.executable, "-m", "blockc", "run", run], cwd=system,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()  # (a window compared: the trim is under way)
    while "the largest change" not in first:
        assert first, proc.stderr.read()
        first = proc.stderr.readline()
    time.sleep(0.2)
    proc.send_signal(getattr(signal, sig))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code and "Traceback" not in err
    assert f"stopped by {sig}" in err
    assert not (system / "out").exists()  # (the scenario's runs never started)
    with np.load(system / "trim_out" / "settle_trim.npz") as log:
        assert log["t"][-1] >= 0.4  # (the windows run so far)
    assert not (system / "trim_out" / "settle_op.npz").exists()
    assert not list((system / "trim_out").glob(".settle_trim*"))  # (no scratch left)


@pytest.mark.parametrize("old, new, where, message", [
    ("  window: 0.2 s\n", "", "8:3", "missing key 'window' in trim"),
    ("window: 0.2 s", "window: 2 kg", "8:11", "'window' must be a time"),
    ("plant.x: 1e-3", "plant.x: -1", "9:21", "steady 'plant.x': the tolerance must be a "
                                             "positive number"),
    ("plant.x: 1e-3", "plant.x: " + "9" * 400, "9:21", "steady 'plant.x': the tolerance must "
                                                       "be a positive number, got 9999"),
    ("plant.x: 1e-3", "plant.x: 1 furlong", "9:21", "steady 'plant.x': unknown unit"),
    ("plant.x: 1e-3", "plant.x: 1 s", "9:12", "steady 'plant.x': 1 s is not a tolerance of "
                                             "'plant.x', which is a number"),
    ("plant.x: 1e-3", "plant.z: 1e-3", "9:12", "unknown signal 'plant.z'"),
    ("trim:\n", "seeds: [1, 2]\nseed_param: plant.seed\ntrim:\n", "7:8",
     "a trim is one run: give it one seed"),
    ("trim:\n", "metrics: {m: {final: ctl.u}}\ntrim:\n", "7:10",
     "'metrics' is not for a trim scenario"),
    ("trim:\n", "backend: udp\ntrim:\n", "9:3", "a trim runs on the sim backend"),
    ("outputs:", "decimate: 300\noutputs:", "8:11", "'window' (0.2 s) must be a whole number "
                                                   "of logged rows"),
    ("duration: 10 s", "duration: 0.3 s", "8:11", "its duration (0.3 s) must hold two windows"),
    ("duration: 10 s", "duration: 1e15 s", "4:11", "the log of this run would need"),
])
def test_each_mistake_in_a_trim_is_located(system, old, new, where, message) -> None:
    assert old in TRIM
    (system / "trim.yaml").write_text(TRIM.replace(old, new))
    with pytest.raises(blockc.BlockcError) as info:
        run_trim(scenario.load(system / "trim.yaml"), progress=False)
    assert str(info.value).startswith(f"{system / 'trim.yaml'}:{where}: ")
    assert message in str(info.value)


def test_a_scenario_cannot_start_from_what_is_not_a_trim(system) -> None:
    (system / "onward.yaml").write_text(RAMP.replace("initial_state: trim.yaml",
                                                     "initial_state: onward.yaml"))
    with pytest.raises(blockc.BlockcError, match="cannot start from its own operating point"):
        scenario.load(system / "onward.yaml")
    (system / "other.yaml").write_text(RAMP.replace("initial_state: trim.yaml\n", ""))
    (system / "onward.yaml").write_text(RAMP.replace("trim.yaml", "other.yaml"))
    with pytest.raises(blockc.BlockcError, match="other.yaml is not a trim scenario"):
        experiment.run(scenario.load(system / "onward.yaml"), progress=False)


def test_the_torque_ramp_starts_from_the_trimmed_20_ftlbf() -> None:
    """The paper's experiment starts from scenarios/torque_20.yaml's operating point: a
    scenario of the same system (its state loads), trimmed without cycle-to-cycle noise."""
    ramp = scenario.load(ROOT / "scenarios" / "torque_ramp.yaml")
    trim = scenario.load(ROOT / "scenarios" / "torque_20.yaml")
    assert ramp.initial_trim == trim.path.resolve() and trim.trim is not None
    assert trim.params["plant.ccv"] == 0 and trim.duration < 10.0  # (before the ramp)
    for key in ("plant.bus", "plant.throttle_deg"):
        assert trim.params[key] == ramp.params[key]


@pytest.mark.parametrize("option", [["--xcp", "0"], ["--console", "0"]])
def test_a_trim_scenario_is_not_served(option, capsys) -> None:
    """A trim is one run, window by window: serving it is refused before anything compiles."""
    import blockc.cli.main

    assert blockc.cli.main.main(["run", str(ROOT / "scenarios" / "torque_20.yaml"),
                                 *option]) == 1
    said = capsys.readouterr().err
    assert "--xcp and --console are not for a trim scenario" in said and "Traceback" not in said
