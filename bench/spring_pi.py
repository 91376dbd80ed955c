"""Microseconds per frame: blockc's compiled spring_pi.blk against a hand-written numba loop.

What is measured: the wall time of one 10 s simulation of models/examples/spring_pi.blk (100 us
frame, rk4, 100001 frames, logging t, x, v, u every frame) timed with time.perf_counter around
`program.run(10.0)`, and around the same loop written by hand in numba (including allocation of
the same log array, which `program.run` also does on every call). First calls (numba compilation,
cache loading) are excluded for both. They run interleaved (A B C A B C ...) in one process, so
machine noise hits all alike; best and median of each and the ratios blockc / hand are printed.

The hand loop follows blockc's semantics (docs/semantics.md): in each frame the outputs are
evaluated at t_k; the discrete integrator i = DINT(ki*e) is updated once with forward Euler from
its frame-start value and held during the frame; the continuous path e -> u -> w -> v (error,
LIMIT, 3-point table with clamping, division by m) is re-evaluated at every RK4 stage. The STEP
source r was re-evaluated at the stage times in blockc's first version and is held over the frame
since (blocks/sources.py): the bench reads which from the compiled program's schedule and
follows it. Before timing, it asserts that both give the same x trajectory to 1e-9.

For context it also times the same loop as plain Python (never compiled) on 1 s simulated,
reports blockc's own kernel-only figure (`result.wall_time`), and times the hand loop compiled
with plain @njit defaults (error_model="python", helpers not inlined), 1.3-2x slower here: the
reference is the fast variant, so the ratio is not flattered by a naive baseline.

Run: python bench/spring_pi.py [--reps N]
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import numba
import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "examples" / "spring_pi.blk"

# Model data, as written in spring_pi.blk.
H = 100e-6  # frame, s
DURATION = 10.0  # simulated time, s
M, C, K = 1.0, 0.5, 4.0
KP, KI = 2.0, 1.0
TAB_X = np.array([-5.0, 0.0, 5.0])
TAB_Y = np.array([-4.0, 0.0, 6.0])
TOLERANCE = 1e-9  # max |x_blockc - x_hand| allowed before anything is timed


def _table(tx: Sequence[float], ty: Sequence[float], u: float) -> float:
    """Linear interpolation in (tx, ty), holding the end values beyond the ends."""
    n = len(tx)
    if u <= tx[0]:
        return ty[0]
    if u >= tx[n - 1]:
        return ty[n - 1]
    i = 0
    while tx[i + 1] < u:
        i += 1
    return ty[i] + (ty[i + 1] - ty[i]) * (u - tx[i]) / (tx[i + 1] - tx[i])


def _step(t: float, h: float) -> float:
    """r = STEP(at = 0.1 s, to = 1.0): blockc's comparison, with a millionth-of-a-frame slack."""
    return 1.0 if t + 1e-6 * h >= 0.1 else 0.0


def _make_accel(table: Callable[..., float]) -> Callable[..., tuple[float, float, float]]:
    def accel(r: float, x: float, v: float, i: float, m: float, c: float, k: float, kp: float,
              tx: Sequence[float], ty: Sequence[float]) -> tuple[float, float, float]:
        """The continuous path for set point r: returns (e, u, dv/dt)."""
        e = r - x
        u = min(max(kp * e + i, -5.0), 5.0)  # u = LIMIT(kp * e + i, -5, 5)
        w = table(tx, ty, u)  # w = TAB1(u, x = [-5, 0, 5], y = [-4, 0, 6])
        return e, u, (w - c * v - k * x) / m  # dv/dt = (w - c*v - k*x) / m

    return accel


def _make_loop(accel: Callable[..., tuple[float, float, float]], step: Callable[..., float],
               step_in_stages: bool) -> Callable[..., int]:
    """The loop; `step_in_stages` says whether the STEP is re-evaluated at the rk4 stage times
    (blockc's first semantics) or held over the frame like a sampled source (its later one)."""

    def loop(m: float, c: float, k: float, kp: float, ki: float, tx: Sequence[float],
             ty: Sequence[float], h: float, n_frames: int, log: np.ndarray) -> int:
        """The spring_pi closed loop, rk4, by hand; writes rows (t, x, v, u) into `log`."""
        x = 0.0
        v = 0.0
        i = 0.0
        for f in range(n_frames):
            t = f * h
            # outputs at t_k, and the first rk4 derivative
            r = step(t, h)
            e, u, a1 = accel(r, x, v, i, m, c, k, kp, tx, ty)
            log[f, 0] = t
            log[f, 1] = x
            log[f, 2] = v
            log[f, 3] = u
            i_next = i + h * (ki * e)  # DINT: forward Euler from the frame-start value
            # rk4 stages over [t, t + h]; i (the DINT output) is held during the frame
            r_half = step(t + 0.5 * h, h) if step_in_stages else r
            r_end = step(t + h, h) if step_in_stages else r
            v2 = v + 0.5 * h * a1
            x2 = x + 0.5 * h * v
            _, _, a2 = accel(r_half, x2, v2, i, m, c, k, kp, tx, ty)
            v3 = v + 0.5 * h * a2
            x3 = x + 0.5 * h * v2
            _, _, a3 = accel(r_half, x3, v3, i, m, c, k, kp, tx, ty)
            v4 = v + h * a3
            x4 = x + h * v3
            _, _, a4 = accel(r_end, x4, v4, i, m, c, k, kp, tx, ty)
            x = x + h / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
            v = v + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            i = i_next
        return n_frames

    return loop


class Loops(NamedTuple):
    hand: Callable[..., int]  # the reference
    default: Callable[..., int]  # the same code under plain @njit defaults
    plain: Callable[..., int]  # the same code, never compiled


def build_loops(step_in_stages: bool) -> Loops:
    """Compile the hand loops (lazily, at first call) for one STEP semantics.

    The reference has its helpers inlined into the loop and numpy's error model (no
    ZeroDivisionError check on `/`), as blockc's generated kernel is decorated. With plain @njit
    defaults the same code runs 1.3-2x slower (the helper calls stay calls that propagate
    exceptions); that variant is timed too, as a second row, to show what a naive loop costs.
    """
    fast = njit(nogil=True, inline="always", error_model="numpy")
    hand = njit(nogil=True, error_model="numpy")(
        _make_loop(fast(_make_accel(fast(_table))), fast(_step), step_in_stages))
    default = njit(_make_loop(njit(_make_accel(njit(_table))), njit(_step), step_in_stages))
    plain = _make_loop(_make_accel(_table), _step, step_in_stages)
    return Loops(hand, default, plain)


def run_hand(loop: Callable[..., int], n_frames: int, table: Sequence[Sequence[float]]
             = (TAB_X, TAB_Y)) -> np.ndarray:
    """One timed unit of a hand loop: allocate the log (as program.run does) and run."""
    log = np.empty((n_frames, 4), dtype=np.float64)
    loop(M, C, K, KP, KI, table[0], table[1], H, n_frames, log)
    return log


def loadavg() -> str:
    """The 1, 5 and 15 minute load averages from /proc/loadavg."""
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "n/a"


def step_in_stages(program: object) -> bool:
    """Whether blockc re-evaluates the STEP at the rk4 stage times (it is on the continuous path)
    or holds it over the frame: blockc changed this while the bench was written, so ask it."""
    path = getattr(getattr(program, "schedule", None), "path", None)
    if path is None:  # an internal API moved: fall back to the first semantics
        return True
    return any(node.name == "r" for node in path)


def us(ts: list[float], frames: int) -> tuple[float, float]:
    """(best, median) microseconds per frame."""
    return 1e6 * min(ts) / frames, 1e6 * statistics.median(ts) / frames


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=100, help="timed repetitions of each (default 100)")
    args = ap.parse_args(argv)
    if os.environ.get("BLOCKC_CACHE_DIR"):
        bench(args.reps)
    else:
        # A private compile cache, removed afterwards: the bench never touches ~/.cache.
        with tempfile.TemporaryDirectory(prefix="blockc_bench_") as cache:
            os.environ["BLOCKC_CACHE_DIR"] = cache
            try:
                bench(args.reps)
            finally:
                del os.environ["BLOCKC_CACHE_DIR"]
    return 0


def bench(reps: int) -> None:
    """Compile, check, time and print (see the module docstring)."""
    import blockc  # after BLOCKC_CACHE_DIR is set

    n_frames = int(round(DURATION / H)) + 1

    # First calls: compile both (excluded from the figures).
    t0 = time.perf_counter()
    program = blockc.compile_file(MODEL)
    t_compile_blockc = time.perf_counter() - t0
    assert program.method == "rk4" and math.isclose(program.frame, H), (program.method,
                                                                        program.frame)
    in_stages = step_in_stages(program)
    loops = build_loops(in_stages)
    t0 = time.perf_counter()
    run_hand(loops.hand, 2)
    t_compile_hand = time.perf_counter() - t0
    run_hand(loops.default, 2)

    # Honesty check: same trajectory before anything is timed.
    res = program.run(DURATION)
    log = run_hand(loops.hand, n_frames)
    assert res.frames == n_frames == len(res), (res.frames, n_frames, len(res))
    dev = {name: float(np.max(np.abs(res[name] - log[:, j])))
           for j, name in enumerate(("t", "x", "v", "u"))}
    assert dev["t"] == 0.0, dev
    assert dev["x"] <= TOLERANCE, (f"x trajectories differ by {dev['x']:.3g} > {TOLERANCE:g} "
                                   f"(STEP in rk4 stages: {in_stages})")
    dev_default = float(np.max(np.abs(res["x"] - run_hand(loops.default, n_frames)[:, 1])))
    assert dev_default <= TOLERANCE, f"default-@njit hand loop x differs by {dev_default:.3g}"

    # Interleaved repetitions: A B C A B C ...
    t_blockc: list[float] = []
    t_kernel: list[float] = []
    t_hand: list[float] = []
    t_default: list[float] = []
    # Each keeps its last log until its next run replaces it, as a caller holding results
    # does: the new log is then fresh memory whose pages fault in as the run writes them, the
    # same for both (a log dropped at once would let the hand loop reuse warm pages).
    kept: dict[str, object] = {}
    for _ in range(reps):
        t0 = time.perf_counter()
        kept["blockc"] = r = program.run(DURATION)
        t_blockc.append(time.perf_counter() - t0)
        t_kernel.append(r.wall_time)
        t0 = time.perf_counter()
        kept["hand"] = run_hand(loops.hand, n_frames)
        t_hand.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        kept["default"] = run_hand(loops.default, n_frames)
        t_default.append(time.perf_counter() - t0)

    # Plain Python, 1 s simulated (10001 frames), Python lists for the table; checked too.
    n_py = int(round(1.0 / H)) + 1
    table_py = (TAB_X.tolist(), TAB_Y.tolist())
    py_dev = float(np.max(np.abs(run_hand(loops.plain, n_py, table_py)[:, 1] - log[:n_py, 1])))
    assert py_dev <= TOLERANCE, f"plain-Python x differs by {py_dev:.3g}"
    t_py = []
    for _ in range(3):
        t0 = time.perf_counter()
        run_hand(loops.plain, n_py, table_py)
        t_py.append(time.perf_counter() - t0)

    b_best, b_med = us(t_blockc, n_frames)
    k_best, k_med = us(t_kernel, n_frames)
    h_best, h_med = us(t_hand, n_frames)
    d_best, d_med = us(t_default, n_frames)
    p_best, p_med = us(t_py, n_py)
    ratio_best, ratio_med = b_best / h_best, b_med / h_med
    # The ratio within each interleaved pair: robust against drift in machine load.
    pair = statistics.median(b / h for b, h in zip(t_blockc, t_hand, strict=True))

    print(f"spring_pi.blk, rk4, h = 100 us, {DURATION:g} s simulated = {n_frames} frames, "
          f"{reps} interleaved repetitions")
    print(f"python {platform.python_version()}, numba {numba.__version__}, numpy {np.__version__}"
          f", nproc {os.cpu_count()}, loadavg {loadavg()}")
    print(f"STEP semantics found in blockc: "
          f"{'re-evaluated at rk4 stage times' if in_stages else 'held over the frame'}")
    print(f"first call (compile/load): blockc.compile_file {t_compile_blockc:.2f} s "
          f"(program.compile_time {program.compile_time:.2f} s), hand loop {t_compile_hand:.2f} s")
    print(f"max |blockc - hand|: x {dev['x']:.3g}, v {dev['v']:.3g}, u {dev['u']:.3g} "
          f"(tolerance on x {TOLERANCE:g}); default-@njit x {dev_default:.3g}, "
          f"plain Python x {py_dev:.3g}")
    print()
    print(f"{'':40s} {'best us/frame':>14s} {'median us/frame':>16s}")
    print(f"{'blockc program.run(10.0)':40s} {b_best:14.4f} {b_med:16.4f}")
    print(f"{'  of which kernel (result.wall_time)':40s} {k_best:14.4f} {k_med:16.4f}")
    print(f"{'hand-written numba loop (reference)':40s} {h_best:14.4f} {h_med:16.4f}")
    print(f"{'hand loop, plain @njit defaults':40s} {d_best:14.4f} {d_med:16.4f}")
    print(f"{'hand loop as plain Python (1 s sim.)':40s} {p_best:14.4f} {p_med:16.4f}")
    print()
    print(f"ratio blockc / hand: best {ratio_best:.3f}, median {ratio_med:.3f}, "
          f"median of pairwise ratios {pair:.3f}   (goal <= 1.3)")
    print(f"plain Python / hand numba (median): {p_med / h_med:.0f}x")
    print(f"goal blockc within 1.3x of hand: {'MET' if ratio_med <= 1.3 else 'NOT MET'} "
          f"(by the median)")


if __name__ == "__main__":
    sys.exit(main())
