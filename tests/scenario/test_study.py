"""Parameter studies (issue 19): a scenario's sweep (grid, cases, a seeded Latin hypercube),
its metrics, the table of its runs. A study's rows equal the same cases run one by one and
measured by hand; a structural parameter compiles a program per value; a failing case is a
row and the others complete; Ctrl-C keeps the rows finished; every mistake is located."""

from __future__ import annotations

import csv
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import blockc
from blockc.scenario import load as scenario
from blockc.scenario.study import run_study, runs_of
from tests.conftest import ROOT, assert_error_at
from tests.passes.test_merge import CONTROLLER, PLANT

# the system tests' parts, the controller with a seed, a lag and a delay of n frames
CTL = CONTROLLER.replace("diagram ctl\n", "diagram ctl\n    method euler\n    param seed = 0\n"
                         "    param tau = 20 ms\n    param n = 1\n    f = LAG(e, tau)\n"
                         "    g = DELAY(e, n = n)\n").replace("log e, u, k, back",
                                                            "log e, u, k, back, f, g")
STUDY = """\
name: st
plant: plant.blk
controller: ctl.blk
duration: 0.5 s
seeds: [1, 2]
seed_param: ctl.seed
log: [ctl.e, ctl.u, ctl.f, ctl.g, plant.x, plant.u]
sweep:
  grid:
    ctl.r: [1, 2, 3]
    ctl.tau: {from: 10 ms, to: 30 ms, steps: 3}
metrics:
  x_end: {final: plant.x}
  e_mean: {mean: ctl.e, from: 0.25 s}
  f_max: {max: ctl.f, to: ctl.tau + 0.1 s}
  f_rms: {rms: ctl.f}
  u_at: {at: ctl.u, t: 0.1 s}
outputs:
  dir: out
"""


GRID = STUDY[STUDY.index("  grid:\n"):STUDY.index("metrics:")]
RANDOM = """\
  random:
    samples: 5
    seed: 4
    bounds:
      ctl.r: [1, 3]
      ctl.tau: [10 ms, 30 ms]
"""


def _write(tmp_path: Path, study: str = STUDY) -> Path:
    (tmp_path / "plant.blk").write_text(PLANT)
    (tmp_path / "ctl.blk").write_text(CTL)
    (tmp_path / "st.yaml").write_text(study)
    return tmp_path / "st.yaml"


def test_a_grids_rows_are_its_cases_run_one_by_one(tmp_path) -> None:
    scn = scenario.load(_write(tmp_path))
    study = run_study(scn, progress=False)
    assert len(study.rows) == 18 and {r["status"] for r in study.rows} == {"ok"}
    # the grid in order: r slowest, tau fastest, each case once per seed
    assert [(r["case"], r["seed"]) for r in study.rows[:4]] == [(0, 1), (0, 2), (1, 1), (1, 2)]
    assert [(r["ctl.r"], r["ctl.tau (ms)"]) for r in study.rows[::2]] == [
        (r, tau) for r in (1.0, 2.0, 3.0) for tau in (10.0, 20.0, 30.0)]
    system = blockc.compile_system(tmp_path / "plant.blk", tmp_path / "ctl.blk")
    for row in study.rows:
        tau = row["ctl.tau (ms)"] * 1e-3
        r = system.run(0.5, params={"ctl.r": row["ctl.r"], "ctl.tau": tau,
                                    "ctl.seed": float(row["seed"])})
        t = r.t
        assert row["x_end"] == r["plant.x"][-1]
        assert row["e_mean"] == np.mean(r["ctl.e"][t >= 0.25])
        assert row["f_max"] == np.max(r["ctl.f"][t <= tau + 0.1])
        assert row["f_rms"] == np.sqrt(np.mean(r["ctl.f"] ** 2))
        assert row["u_at"] == r["ctl.u"][np.argmin(np.abs(t - 0.1))]
    # the table's two files say the same, a row per run; the NPZ in one line
    with (tmp_path / "out" / "st_study.csv").open() as f:
        table = list(csv.DictReader(f))
    assert len(table) == 18 and float(table[5]["x_end"]) == study.rows[5]["x_end"]
    npz = np.load(tmp_path / "out" / "st_study.npz")
    assert npz["seed"].dtype == np.int64 and list(npz["status"]) == ["ok"] * 18
    np.testing.assert_array_equal(npz["e_mean"], [r["e_mean"] for r in study.rows])
    assert len(list((tmp_path / "out").glob("st_case*_seed*.npz"))) == 18  # (logs by default)


def test_cases_and_a_seeded_latin_hypercube(tmp_path) -> None:
    cases = STUDY.split("sweep:")[0] + (
        "sweep:\n  cases:\n    - {ctl.r: 2, ctl.tau: 15 ms}\n    - {ctl.r: 0.5}\n"
        "outputs:\n  dir: out\n  logs: false\n")
    scn = scenario.load(_write(tmp_path, cases))
    assert [s.values for s in runs_of(scn)] == [{"ctl.r": 2, "ctl.tau": "15 ms"}] * 2 + \
        [{"ctl.r": 0.5}] * 2
    study = run_study(scn, progress=False)
    taus = [r["ctl.tau (ms)"] for r in study.rows]
    assert taus[:2] == [15.0, 15.0] and np.isnan(taus[2:]).all()  # (not swept in that case)
    assert not list((tmp_path / "out").glob("*_case*"))  # (logs: false)

    def lhs(seed: int) -> list[dict]:
        text = STUDY.split("sweep:")[0] + (
            f"sweep:\n  random:\n    samples: 8\n    seed: {seed}\n"
            "    bounds: {ctl.r: [1, 3], ctl.tau: [10 ms, 30 ms]}\noutputs:\n  dir: out\n")
        return scenario.load(_write(tmp_path, text)).sweep.cases

    first, again, other = lhs(7), lhs(7), lhs(8)
    assert first == again and first != other  # (seeded: reproducible)
    r = np.array([c["ctl.r"] for c in first])
    tau = np.array([float(c["ctl.tau"].split()[0]) for c in first])
    assert {c["ctl.tau"].split()[1] for c in first} == {"ms"}  # (in the bounds' unit)
    # a Latin hypercube: one sample in each eighth of each range
    assert sorted(np.floor((r - 1) / 2 * 8).astype(int)) == list(range(8))
    assert sorted(np.floor((tau - 10) / 20 * 8).astype(int)) == list(range(8))


def test_a_structural_parameter_compiles_a_program_per_value(tmp_path, monkeypatch) -> None:
    text = STUDY.replace("    ctl.tau: {from: 10 ms, to: 30 ms, steps: 3}\n",
                         "    ctl.n: [1, 3, 5]\n").replace(
        "  u_at: {at: ctl.u, t: 0.1 s}\n", "  g_at: {at: ctl.g, t: 0.003 s}\n")
    scn = scenario.load(_write(tmp_path, text))
    made: list[dict] = []
    original = blockc.Program.with_params

    def counted(self, **params):
        made.append(params)
        return original(self, **params)

    monkeypatch.setattr(blockc.Program, "with_params", counted)
    study = run_study(scn, progress=False)
    assert sorted(p["ctl.n"] for p in made) == [3, 5]  # (n = 1 is the compiled program's)
    # e is r - x; g is e delayed by n frames: at 3 ms, e of frame 3 - n (0 before the start)
    system = blockc.compile_system(tmp_path / "plant.blk", tmp_path / "ctl.blk")
    for row in study.rows:
        e = system.run(0.01, params={"ctl.r": row["ctl.r"]})["ctl.e"]
        n = int(row["ctl.n"])
        assert row["g_at"] == (e[3 - n] if n <= 3 else 0.0)


def test_a_failing_case_is_a_row_and_the_others_complete(tmp_path) -> None:
    text = STUDY.replace("    ctl.r: [1, 2, 3]\n", "    ctl.r: [1, 1e308, 3]\n")
    study = run_study(scenario.load(_write(tmp_path, text)), progress=False)
    failed = [r for r in study.rows if r["status"] == "failed"]
    assert len(study.rows) == 18 and {r["ctl.r"] for r in failed} == {1e308}
    assert len(failed) == 6 and all("non-finite" in r["message"] for r in failed)
    assert all(np.isnan(r.get("x_end", np.nan)) for r in failed)
    assert {r["status"] for r in study.rows if r["ctl.r"] != 1e308} == {"ok"}


@pytest.mark.parametrize("executor", ["threads", "processes"])
def test_ctrl_c_keeps_the_rows_finished(tmp_path, executor) -> None:
    text = STUDY.replace("duration: 0.5 s", "duration: 600 s").replace(
        "    ctl.tau: {from: 10 ms, to: 30 ms, steps: 3}\n",
        "    ctl.tau: {from: 10 ms, to: 30 ms, steps: 40}\n").replace(
        "  dir: out\n", "  dir: out\n  logs: false\n")
    path = _write(tmp_path, text)
    run = subprocess.Popen([sys.executable, "-m", "blockc", "run", str(path), "--executor",
                            executor], cwd=ROOT, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    try:
        while "runs," not in (line := run.stderr.readline()) or " 4/" not in line:
            assert line, run.stdout.read()
        run.send_signal(signal.SIGINT)
        out, err = run.communicate(timeout=120)
    finally:
        run.kill()
    assert run.returncode == 130 and "stopped by SIGINT" in err, err
    with (tmp_path / "out" / "st_study.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert 4 <= len(rows) < 240 and {r["status"] for r in rows} <= {"ok", "stopped"}
    assert [int(r["run"]) for r in rows if r["status"] == "ok"][:4] == [0, 1, 2, 3]
    if executor == "processes":  # (the runs in progress finish: none is cut short)
        assert {r["status"] for r in rows} == {"ok"}


@pytest.mark.parametrize(("change", "where", "message"), [
    (("    ctl.r: [1, 2, 3]\n", "    ctl.r: []\n"), "10:12", "a list of at least one value"),
    (("{from: 10 ms, to: 30 ms, steps: 3}", "{from: 10 ms, to: 30 s, steps: 3}"), "11:32",
     "both ends in one unit, got 'ms' and 's'"),
    (("{from: 10 ms, to: 30 ms, steps: 3}", "{from: 10 ms, to: 30 ms}"), "11:14",
     "a range needs 'steps'"),
    (("  grid:\n", "  grids:\n"), "9:3", "unknown key 'grids'"),
    (("    ctl.r: [1, 2, 3]\n", "    ctl.rr: [1, 2, 3]\n"), "10:5", "unknown parameter 'ctl.rr'"),
    (("  x_end: {final: plant.x}\n", "  x_end: {final: plant.y}\n"), "13:18",
     "metric 'x_end': 'plant.y' is not logged"),
    (("  x_end: {final: plant.x}\n", "  x_end: {final: \"plant.c[0].x\"}\n"), "13:18",
     "metric 'x_end': 'plant.c[0].x' is not logged"),
    (("  x_end: {final: plant.x}\n", "  x_end: {final: 3}\n"), "13:18",
     "'final' names a logged signal, as ctl.torque or ctl.an[0].d90"),
    (("  x_end: {final: plant.x}\n", "  x_end: {last: plant.x}\n"), "13:11",
     "unknown key 'last' in metric 'x_end'"),
    (("  u_at: {at: ctl.u, t: 0.1 s}\n", "  u_at: {at: ctl.u}\n"), "17:9",
     "'at' takes a time 't'"),
    (("  f_max: {max: ctl.f, to: ctl.tau + 0.1 s}", "  f_max: {max: ctl.f, to: ctl.tua}"),
     "15:27", "metric 'f_max': unknown parameter 'ctl.tua'"),
    (("steps: 3}", "steps: 1}"), "11:46", "'steps' must be a whole number from 2 to"),
    (("{from: 10 ms, to: 30 ms, steps: 3}", "{from: 30 ms, to: 10 ms, steps: 3}"), "11:32",
     "'ctl.tau': the last end must be above the first"),
    (("    ctl.r: [1, 2, 3]\n", "    ctl.r: [1, .nan]\n"), "10:16",
     "'ctl.r': nan is not a finite number"),
    (("    ctl.r: [1, 2, 3]\n", "    ctl.r: [1, " + "9" * 400 + "]\n"), "10:16",
     "'ctl.r': 9999"),
    (("  e_mean: {mean: ctl.e, from: 0.25 s}", "  e_mean: {mean: ctl.e, from: " + "9" * 400 + "}"),
     "14:31", "a window's end must be finite"),
    ((GRID, "  grid: {}\n"), "9:9", "'grid' needs at least one parameter"),
    ((GRID, "  grid:\n    ctl.r: [1]\n  cases:\n    - {ctl.r: 1}\n"), "9:3",
     "'sweep' has one of grid, cases or random"),
    ((GRID, "  cases: {ctl.r: 1}\n"), "9:10", "'cases' is a list of cases"),
    ((GRID, "  cases:\n    - {ctl.r: 1}\n    - {}\n"), "11:7",
     "a case gives at least one parameter"),
    ((GRID, "  cases:\n    - {ctl.r: 1, ctl.tua: 2 ms}\n"), "10:18",
     "unknown parameter 'ctl.tua'"),
    ((GRID, "  cases:\n    - {ctl.r: [1, 2]}\n"), "10:15",
     "'ctl.r': a value is a number or a quantity as '20 deg'"),
    ((GRID, RANDOM.replace("    seed: 4\n", "")), "10:5", "'random' needs 'seed'"),
    ((GRID, RANDOM.replace("samples: 5", "samples: 0")), "10:14",
     "'samples' must be a whole number from 1 to"),
    ((GRID, RANDOM.replace("samples: 5", "samples: 2.5")), "10:14",
     "'samples' must be a whole number from 1 to"),
    ((GRID, RANDOM.replace("seed: 4", "seed: -1")), "11:11",
     "'seed' must be a whole number >= 0, got -1"),
    ((GRID, RANDOM.replace("[10 ms, 30 ms]", "[10 ms]")), "14:16",
     "'ctl.tau': bounds are [low, high]"),
    ((GRID, RANDOM.replace("[10 ms, 30 ms]", "[30 ms, 10 ms]")), "14:24",
     "'ctl.tau': the last end must be above the first"),
    ((GRID, RANDOM.replace("ctl.r: [1, 3]", "ctl.rr: [1, 3]")), "13:7",
     "unknown parameter 'ctl.rr'"),
])
def test_a_studys_mistakes_are_located(tmp_path, change, where, message) -> None:
    path = _write(tmp_path, STUDY.replace(*change))
    assert_error_at(lambda p: run_study(scenario.load(p), progress=False), path, where,
                    message)


def test_a_value_a_block_refuses_is_shown_in_the_diagram_and_the_sweep(tmp_path) -> None:
    path = _write(tmp_path, STUDY.replace("{from: 10 ms, to: 30 ms, steps: 3}",
                                          "[10 ms, -5 ms]"))
    with pytest.raises(blockc.BlockcError) as info:
        run_study(scenario.load(path), progress=False)
    text = info.value.render()
    assert f"{tmp_path / 'ctl.blk'}:6:16: " in text and "'tau' must be positive" in text
    assert f"{path}:11:5: note: the scenario gives ctl.tau = -5 ms here" in text


def test_a_value_of_another_dimension_is_shown_in_the_diagram_and_the_sweep(tmp_path) -> None:
    path = _write(tmp_path, STUDY.replace("{from: 10 ms, to: 30 ms, steps: 3}",
                                          "[10 kg, 20 kg]"))
    with pytest.raises(blockc.BlockcError) as info:
        run_study(scenario.load(path), progress=False)
    text = info.value.render()
    assert f"{tmp_path / 'ctl.blk'}:4:11: " in text
    assert "parameter ctl.tau is a time, the value given for it a mass" in text
    assert f"{path}:11:5: note: the scenario gives ctl.tau = 10 kg here" in text


def test_blockc_run_prints_a_studys_table(tmp_path) -> None:
    done = subprocess.run([sys.executable, "-m", "blockc", "run", str(_write(tmp_path))],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "a study of 9 cases x 2 seeds = 18 runs" in done.stdout
    assert "run | case | seed | ctl.r | ctl.tau (ms) | x_end" in done.stdout
    assert "st_study.csv" in done.stdout


@pytest.mark.parametrize("executor", ["processes", "dask:local:2"])
def test_processes_and_a_dask_cluster_give_the_threads_table(tmp_path, executor) -> None:
    """The same study in worker processes (spawned, the program from the cache) and on a Dask
    LocalCluster of two workers on loopback: the same rows as in threads, but the wall time."""
    text = STUDY.replace("  dir: out\n", "  dir: out\n  logs: false\n")
    scn = scenario.load(_write(tmp_path, text))
    threads = run_study(scn, progress=False)
    other = run_study(scn, progress=False, executor=executor)
    assert [_same(r) for r in other.rows] == [_same(r) for r in threads.rows]
    assert len(other.rows) == 18
    manifest = (tmp_path / "out" / "st_manifest.json").read_text()
    assert f'"executor": "{executor}"' in manifest


def test_a_study_joins_a_running_dask_scheduler(tmp_path) -> None:
    """`--cluster tcp://HOST:PORT`: a scheduler of its own with two workers, started apart from
    the study, gets the runs; each worker loaded the study's program once for its runs."""
    from distributed import Client, LocalCluster

    scn = scenario.load(_write(tmp_path, STUDY.replace("  dir: out\n",
                                                       "  dir: out\n  logs: false\n")))
    threads = run_study(scn, progress=False)

    def runners() -> int:  # (on each worker: the studies it loaded a program for)
        from blockc.scenario import study_run

        return len(study_run._RUNNERS)

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        address = cluster.scheduler_address
        assert address.startswith("tcp://127.0.0.1:")
        other = run_study(scn, progress=False, executor=f"dask:{address}")
        loaded = client.run(runners)
    assert [_same(r) for r in other.rows] == [_same(r) for r in threads.rows]
    assert len(other.rows) == 18 and sorted(loaded.values()) == [1, 1]


def _same(row: dict) -> dict:
    return {k: v for k, v in row.items() if k != "wall_s"}


@pytest.mark.parametrize(("args", "said"), [
    (["--executor", "gpus"], "no executor 'gpus': threads, processes, dask:local:N"),
    (["--cluster", "local:0"], "no executor 'dask:local:0'"),
    (["--executor", "threads", "--cluster", "local:2"], "give --executor or --cluster"),
])
def test_bad_executor_options_are_one_message(tmp_path, args, said) -> None:
    done = subprocess.run([sys.executable, "-m", "blockc", "run", str(_write(tmp_path)), *args],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 1 and said in done.stderr and "Traceback" not in done.stderr


def test_an_executor_is_for_a_study(tmp_path) -> None:
    plain = STUDY.split("sweep:")[0] + "outputs:\n  dir: out\n"
    done = subprocess.run([sys.executable, "-m", "blockc", "run", str(_write(tmp_path, plain)),
                           "--executor", "processes"], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 1 and "--executor and --cluster are for a study" in done.stderr


def test_a_studys_pictures_and_blockc_plot_of_its_table(tmp_path) -> None:
    """`outputs: plot:` draws the metric against the first swept parameter, a line per value
    of the second; `plot_signal` the signal over the cases from their logs; `blockc plot`
    draws any metric of the table again, and a column it does not have is one message."""
    text = STUDY.replace("  dir: out\n", "  dir: out\n  plot: st.png\n  plot_metric: e_mean\n"
                                         "  plot_signal: plant.x\n")
    study = run_study(scenario.load(_write(tmp_path, text)), progress=False)
    out = tmp_path / "out"
    names = {p.name for p in study.files}
    assert {"st.png", "st_cases.png", "st_study.npz"} <= names
    import matplotlib.image

    for picture in ("st.png", "st_cases.png"):
        assert matplotlib.image.imread(out / picture).shape[:2] in ((500, 800), (500, 900))
    redrawn = tmp_path / "again.png"
    done = subprocess.run([sys.executable, "-m", "blockc", "plot", str(out / "st_study.npz"),
                           "--x", "ctl.tau", "--y", "x_end", "--by", "ctl.r", "--out",
                           str(redrawn)], cwd=ROOT, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and redrawn.stat().st_size > 10_000, done.stderr
    bad = subprocess.run([sys.executable, "-m", "blockc", "plot", str(out / "st_study.csv"),
                          "--x", "ctl.tau", "--y", "x_nope"], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 1 and "no column 'x_nope'" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_the_example_study_checks() -> None:
    """scenarios/spark_study.yaml, the study in docs/studies.md, is a study that loads and
    checks (its run is the picture in the docs: the engine's spark curve)."""
    scn = scenario.load(ROOT / "scenarios" / "spark_study.yaml")
    assert scn.study and len(runs_of(scn)) == 28
    done = subprocess.run([sys.executable, "-m", "blockc", "check",
                           str(ROOT / "scenarios" / "spark_study.yaml")], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and "28 runs of 8 s" in done.stdout, done.stderr


@pytest.mark.parametrize(("change", "where", "message"), [
    (("    ctl.r: [1, 2, 3]\n", "    ctl.rr: [1, 2, 3]\n"), "10:5", "unknown parameter 'ctl.rr'"),
    (("  x_end: {final: plant.x}\n", "  x_end: {final: plant.y}\n"), "13:18",
     "'plant.y' is not logged"),
])
def test_blockc_check_finds_a_studys_mistakes(tmp_path, change, where, message) -> None:
    from blockc.scenario.check import check_scenario

    path = _write(tmp_path, STUDY.replace(*change))
    assert_error_at(check_scenario, path, where, message)
