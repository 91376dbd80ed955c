"""The scenario runner (blockc/experiment.py): the torque-ramp scenario, shortened, writes a log
per seed, the composite picture and the summary table."""

from __future__ import annotations

import matplotlib.image
import numpy as np

from blockc import experiment, scenario

from .conftest import ROOT
from .test_closed_loop import LOG


def test_the_torque_ramp_scenario_runs_end_to_end(tmp_path) -> None:
    scn = scenario.load(ROOT / "scenarios" / "torque_ramp.yaml")
    # the closed-loop tests' log (the same compiled system), outputs into a temporary directory,
    # the ramp moved into a 6 s run
    scn.log = LOG
    scn.out_dir = tmp_path
    scn.params.update({"ctl.up_start": "1 s", "ctl.up_end": "3 s", "ctl.down_start": "4 s",
                       "ctl.down_end": "5 s"})
    scn.summary.update({"rise": [1, 3], "holds": [[3.5, 4.0], [5.5, 6.0]]})
    exp = experiment.run(scn, duration=6.0, runs=2, progress=False)
    assert sorted(exp.results) == [1, 2]
    names = sorted(p.name for p in exp.files)
    assert names == ["torque_ramp.png", "torque_ramp_seed1.npz", "torque_ramp_seed2.npz",
                     "torque_ramp_summary.csv", "torque_ramp_summary.md"]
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
