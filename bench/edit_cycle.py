"""The edit cycle of the paper's system: how long a user waits after each kind of change.

What is measured: the wall time of a fresh process that compiles the engine model and the
controller as one system (`blockc.compile_system`, the scenario's log list) and runs it for one
millisecond, timed from outside around subprocess.run, in four states of the caches, one after
the other on one private BLOCKC_CACHE_DIR (numba's cache of blockc's own runtime helpers is
warm, as on a user's machine after the first run):

  cold              an empty cache: everything is compiled
  edited controller a statement added to a copy of the controller (a new signal: new code);
                    the engine unchanged
  edited log        one more signal in the log list; neither diagram changed
  warm              the same again: everything loaded from the cache

The diagrams are copied into a temporary directory first, so the repository is not touched.
Goals (issue 14): cold under 30 s, an edited controller under 10 s, an edited log under 3 s,
warm under 1 s above numba's own floor (bench/compile_time.py measures the floor).

Run: python bench/edit_cycle.py [--reps N]
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LOG = ["ctl.demand", "ctl.torque", "ctl.throttle", "ctl.spark", "plant.t_brake"]
EDIT = "\n    edit_cycle_extra = 2 * torque + 1 N*m    # added by bench/edit_cycle.py\n"


def _child(work: Path, log: list[str]) -> str:
    return ("import blockc; blockc.compile_system("
            f"{str(work / 'models' / 'engine' / 'engine4.blk')!r}, "
            f"{str(work / 'controllers' / 'engine_ctl.blk')!r}, log={log!r}).run(0.001)")


def _timed(code: str, env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"the child failed:\n{done.stderr}")
    return wall


def _edit_controller(path: Path) -> None:
    """A new signal inside the controller's diagram: before the `end` that closes it."""
    text = path.read_text()
    start = text.index("\ndiagram ")
    at = text.index("\nend", start)
    path.write_text(text[:at] + EDIT + text[at:])


def one_round(env_base: dict[str, str]) -> dict[str, float]:
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        shutil.copytree(ROOT / "models", work / "models")
        shutil.copytree(ROOT / "controllers", work / "controllers")
        env = {**env_base, "BLOCKC_CACHE_DIR": str(work / "cache")}
        out = {"cold": _timed(_child(work, LOG), env)}
        _edit_controller(work / "controllers" / "engine_ctl.blk")
        out["edited controller"] = _timed(_child(work, LOG), env)
        out["edited log"] = _timed(_child(work, [*LOG, "ctl.map"]), env)
        out["warm"] = _timed(_child(work, [*LOG, "ctl.map"]), env)
        return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=1, help="rounds of the four (default 1)")
    args = ap.parse_args()
    env = dict(os.environ)
    env.pop("BLOCKC_NO_FRONT_CACHE", None)
    rounds = [one_round(env) for _ in range(args.reps)]
    goals = {"cold": 30.0, "edited controller": 10.0, "edited log": 3.0, "warm": None}
    print(f"engine4 + engine_ctl, whole processes, {args.reps} round(s); load average "
          f"{' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    for name, goal in goals.items():
        walls = [r[name] for r in rounds]
        aim = f"goal {goal:g} s" if goal else "goal: under 1 s above numba's floor"
        print(f"  {name:18} best {min(walls):7.2f} s, median {statistics.median(walls):7.2f} s"
              f"   ({aim})")


if __name__ == "__main__":
    main()
