"""What a small diagram pays for running as one part on the hardware backend: the engine
controller in this process, lock-step against the rig emulator serving the engine model (its
own process, as `blockc rig` runs it), as one part (what `Program(..., hardware=True)` compiles:
the machine code of the controller as the sim system's part) and as its one hardware kernel
(`parts=False`), runs alternated A B A B. From each run's report (docs/io.md, "The report"):
the frame's own work (`compute`, us: p50 / p99) and the wall time per frame.

Run: python bench/hw_part.py [--pairs N] [--duration S] [--transport shm|udp]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import blockc
from blockc.backends.hw.address import local_address, open_at
from blockc.backends.hw.behaviour import Behaviour
from blockc.backends.hw.session import run_session

ROOT = Path(__file__).resolve().parent.parent
PLANT = ROOT / "models" / "engine" / "engine4.blk"
CONTROLLER = ROOT / "controllers" / "engine_ctl.blk"


def one_run(program: blockc.Program, transport: str, duration: float, tmp: Path) -> dict:
    """One lock-step run of `program` against a fresh rig: compute p50, p99 (us), us/frame."""
    address = local_address(transport)
    rig = subprocess.Popen(
        [sys.executable, "-m", "blockc", "rig", str(PLANT), "--listen", address, "--duration",
         f"{duration}s", "--out", str(tmp / "rig.npz"), "--quiet", "--set", "bus=1",
         "--set", "throttle_deg=5"], cwd=ROOT, stderr=subprocess.PIPE, text=True)
    try:
        link = open_at(address, Behaviour(timeout=5.0), listen=False, what="the rig",
                       hello_wait=600.0)
        t0 = time.perf_counter()
        session = run_session(program, link, duration)  # (as `blockc run --backend` runs it)
        wall = time.perf_counter() - t0
        _, err = rig.communicate(timeout=600)
    finally:
        rig.kill()
    if rig.returncode != 0:
        raise SystemExit(f"the rig failed:\n{err}")
    if session.error is not None:
        raise SystemExit(f"the run failed: {session.error}")
    compute = session.report["compute_us"]
    return {"p50": compute["p50"], "p99": compute["p99"],
            "us_frame": 1e6 * wall / len(session.result)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--transport", default="shm", choices=["shm", "udp"])
    args = ap.parse_args(argv)
    shapes = {"one part": blockc.Program(CONTROLLER, hardware=True),
              "one kernel": blockc.Program(CONTROLLER, hardware=True, parts=False)}
    assert shapes["one part"].system is not None and shapes["one kernel"].system is None
    rows: dict[str, list[dict]] = {name: [] for name in shapes}
    with tempfile.TemporaryDirectory() as tmp:
        one_run(shapes["one part"], args.transport, 0.1, Path(tmp))  # (the rig's warm start)
        for _ in range(args.pairs):
            for name, program in shapes.items():
                rows[name].append(one_run(program, args.transport, args.duration, Path(tmp)))
    print(f"engine_ctl lock-step over {args.transport} against the rig, {args.pairs} pairs of "
          f"{args.duration:g} s runs (us: median over the runs, min-max)\n")
    print("| shape | compute p50 | compute p99 | wall per frame |")
    print("|---|---|---|---|")
    for name, runs in rows.items():
        cells = []
        for key in ("p50", "p99", "us_frame"):
            v = np.array([run[key] for run in runs])
            cells.append(f"{np.median(v):.2f} ({v.min():.2f}-{v.max():.2f})")
        print(f"| {name} | " + " | ".join(cells) + " |")
    ratio = [a["p50"] / b["p50"] for a, b in zip(rows["one part"], rows["one kernel"],
                                                  strict=True)]
    print(f"\ncompute p50, one part / one kernel, median of the pairs: {np.median(ratio):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
