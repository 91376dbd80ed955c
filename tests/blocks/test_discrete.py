"""Discrete blocks (DPI, DPID, RATELIM, MAVG) against sequences computed by hand and against
independent Python implementations; anti-windup; MAVG without drift over 10^6 frames; feedthrough
declarations; bad parameters.

Three diagrams hold every run test and are compiled once per module; their parameters (and the
frame, which is the step `h` the blocks advance by) change without recompiling.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import blockc
from blockc import BlockcError, CompileErrors
from blockc.elab.elaborate import elaborate
from blockc.passes.schedule import schedule
from blockc.syntax.loader import Loader
from tests.conftest import ROOT

NAME = "d.blk"

# ---------------------------------------------------------------------------- by hand

# Frame 100 ms. cnt counts frames (0, 1, 2, ...); e is +1 for 8 frames, then -1.
HAND = """\
diagram hand
  frame 100 ms
  method rk4
  cnt = DELAY(cnt + 1)
  e = IF(cnt < 8, 1, -1)
  pa = DPI(e, kp = 0.5, ki = 2, lo = -1, hi = 1)
  pil = DPI(e, kp = 0.5, ki = 2)
  pin = DPI(1, kp = -1, ki = 2, lo = -2, hi = 1.5)
  pid = DPID(e, kp = 0.5, ki = 2, kd = 0, tf = 0, lo = -1, hi = 1)
  d0 = DPID(0.1 * cnt, kp = 0, ki = 0, kd = 1, tf = 0)
  d1 = DPID(0.1 * cnt, kp = 0, ki = 0, kd = 1, tf = 100 ms)
  rl = RATELIM(IF(cnt < 3, 10, -10), rise = 2, fall = 5)
  rs = RATELIM(0.1 * cnt, rise = 2, fall = 5)
  m3 = MAVG(cnt, n = 3)
  m3i = MAVG(cnt, n = 3, ic = 3)
  ctl = DPI(1 - plant, kp = 2, ki = 4, lo = -5, hi = 5)
  plant = LAG(ctl, tau = 0.5)
  log e, pa, pil, pin, pid, d0, d1, rl, rs, m3, m3i, ctl, plant
end
"""


@pytest.fixture(scope="module")
def hand() -> blockc.Program:
    return blockc.compile_string(HAND, "hand.blk")


@pytest.fixture(scope="module")
def hand_run(hand: blockc.Program) -> blockc.Result:
    return hand.run(1.5)


def test_dpi_anti_windup_by_hand(hand_run: blockc.Result) -> None:
    # ki*h = 0.2 per frame. Frames 0-2 unsaturated (0.5 + i); from frame 3 kp*e + i = 1.1 > hi:
    # the integrator stands still at 0.6. At frame 8 the error turns: 0.1 at once, then down
    # 0.2 per frame until the lower limit, where the integrator stops again at -0.6.
    want = [0.5, 0.7, 0.9, 1, 1, 1, 1, 1, 0.1, -0.1, -0.3, -0.5, -0.7, -0.9, -1, -1]
    np.testing.assert_allclose(hand_run["pa"], want, rtol=0, atol=1e-12)
    # the same controller with kd = 0 as a DPID
    np.testing.assert_allclose(hand_run["pid"], hand_run["pa"], rtol=0, atol=1e-15)


def test_dpi_without_limits_winds_up(hand_run: blockc.Result) -> None:
    # no limits: i = 0.2*k up to frame 8; limiting only its output would still be saturated
    # at frame 8 (1.1 > 1), where the anti-windup controller is already back at 0.1
    want = [0.5, 0.7, 0.9, 1.1, 1.3, 1.5, 1.7, 1.9, 1.1, 0.9, 0.7, 0.5, 0.3, 0.1, -0.1, -0.3]
    np.testing.assert_allclose(hand_run["pil"], want, rtol=0, atol=1e-12)
    assert min(hand_run["pil"][8], 1.0) == 1.0 and hand_run["pa"][8] < 1.0


def test_dpi_integrator_stays_within_the_limits(hand_run: blockc.Result) -> None:
    # kp*e = -1 keeps the output below hi, but the integrator itself stops at hi = 1.5
    want = [-1, -0.8, -0.6, -0.4, -0.2, 0, 0.2, 0.4, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]
    np.testing.assert_allclose(hand_run["pin"], want, rtol=0, atol=1e-12)


def test_dpid_derivative_by_hand(hand_run: blockc.Result) -> None:
    # e = 0.1*k: backward difference (e[k] - e[k-1])/h = 1, no kick at frame 0
    np.testing.assert_allclose(hand_run["d0"], [0] + [1] * 15, rtol=0, atol=1e-12)
    # tf = h: d[k] = (h*d[k-1] + (e[k] - e[k-1]))/(2h) = d[k-1]/2 + 1/2
    np.testing.assert_allclose(hand_run["d1"], [1 - 0.5**k if k else 0 for k in range(16)],
                               rtol=0, atol=1e-12)


def test_ratelim_by_hand(hand_run: blockc.Result) -> None:
    # rise 2/s, fall 5/s: at most +0.2 and -0.5 per 100 ms frame, starting from ic = 0
    want = [0.2, 0.4, 0.6, 0.1, -0.4, -0.9, -1.4, -1.9, -2.4, -2.9, -3.4, -3.9, -4.4, -4.9,
            -5.4, -5.9]
    np.testing.assert_allclose(hand_run["rl"], want, rtol=0, atol=1e-12)
    # an input slower than the limits passes unchanged
    np.testing.assert_array_equal(hand_run["rs"], 0.1 * np.arange(16))


def test_mavg_by_hand(hand_run: blockc.Result) -> None:
    k = np.arange(16)
    np.testing.assert_allclose(hand_run["m3"], [0, 1 / 3] + list(k[2:] - 1), rtol=0, atol=1e-12)
    # before t = 0 the window holds ic = 3
    np.testing.assert_allclose(hand_run["m3i"], [2, 4 / 3] + list(k[2:] - 1), rtol=0,
                               atol=1e-12)


def test_dpi_closes_a_loop_around_a_lag(hand: blockc.Program) -> None:
    # LAG.u is state only, so DPI -> LAG -> DPI is no algebraic loop; the integral action
    # removes the steady-state error
    r = hand.run(20.0)
    assert abs(r["plant"][-1] - 1.0) < 1e-9
    assert abs(r["ctl"][-1] - 1.0) < 1e-9
    assert np.all(np.abs(r["ctl"]) <= 5)


def test_the_step_is_the_frame(hand: blockc.Program) -> None:
    # the same diagram at a 10 ms frame: the rate limiter moves 0.02 up per frame, the
    # integrator 0.02 per frame
    r = hand.run(0.05, frame=0.01)
    np.testing.assert_allclose(r["rl"], [0.02, 0.04, 0.06, 0.01, -0.04, -0.09], atol=1e-12)
    np.testing.assert_allclose(r["pil"], [0.5, 0.52, 0.54, 0.56, 0.58, 0.6], atol=1e-12)


# ---------------------------------------------------------------------------- references

# The input is a logistic map, a chaotic sequence in (0, 1), scaled: every parameter, the seed
# included, changes without recompiling.
DISC = """\
diagram disc
  frame 100 ms
  method euler
  param z0 = 0.3, amp = 4, off = -2, kp = 2, ki = 5, kd = 0.3, tf = 0.05, lo = -1, hi = 1.5
  param ic = 0, rise = 2, fall = 3
  z = DELAY(3.99 * z * (1 - z), ic = z0)
  u = amp * z + off
  pc = DPI(u, kp = kp, ki = ki, lo = lo, hi = hi, ic = ic)
  pid = DPID(u, kp = kp, ki = ki, kd = kd, tf = tf, lo = lo, hi = hi, ic = ic)
  rl = RATELIM(u, rise = rise, fall = fall, ic = ic)
  m1 = MAVG(u, n = 1)
  m4 = MAVG(u, n = 4, ic = ic)
  m7 = MAVG(u, n = 7, ic = ic)
  log u, pc, pid, rl, m1, m4, m7
end
"""


@pytest.fixture(scope="module")
def disc() -> blockc.Program:
    return blockc.compile_string(DISC, "disc.blk")


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def ref_pid(e: np.ndarray, h: float, kp: float, ki: float, kd: float, tf: float, lo: float,
            hi: float, ic: float) -> list[float]:
    """PID with conditional integration; kd = 0 is the PI. Written from the block's docs."""
    i, d, prev, out = ic, 0.0, None, []  # prev: e[k-1], none before the first frame
    for ek in e:
        prev = ek if prev is None else prev
        d = (tf * d + kd * (ek - prev)) / (tf + h)
        v = kp * ek + i + d
        out.append(_clamp(v, lo, hi))
        di = ki * h * ek
        if not ((v > hi and di > 0) or (v < lo and di < 0)):
            i = _clamp(i + di, lo, hi)
        prev = ek
    return out


def ref_ratelim(u: np.ndarray, h: float, rise: float, fall: float, ic: float) -> list[float]:
    y, out = ic, []
    for uk in u:
        y = _clamp(uk, y - fall * h, y + rise * h)
        out.append(y)
    return out


def ref_mavg(u: np.ndarray, n: int, ic: float) -> np.ndarray:
    """Exactly rounded window sums (math.fsum), divided by n."""
    padded = [ic] * (n - 1) + list(u)
    return np.array([math.fsum(padded[k:k + n]) / n for k in range(len(u))])


limits = st.tuples(st.floats(-10, 10), st.floats(0, 10)).map(lambda p: (p[0], p[0] + p[1]))


@settings(max_examples=60, deadline=None)
@given(z0=st.floats(0.01, 0.99), amp=st.floats(0, 10), off=st.floats(-5, 5),
       kp=st.floats(-5, 5), ki=st.floats(-20, 20), kd=st.floats(-1, 1), tf=st.floats(0, 0.5),
       lims=limits, icf=st.floats(0, 1), rise=st.floats(0, 50), fall=st.floats(0, 50),
       h=st.sampled_from([0.1, 0.01, 0.001]))
def test_discrete_blocks_match_references_and_invariants(
        disc: blockc.Program, z0: float, amp: float, off: float, kp: float, ki: float, kd: float,
        tf: float, lims: tuple[float, float], icf: float, rise: float, fall: float,
        h: float) -> None:
    lo, hi = lims
    ic = lo + icf * (hi - lo)
    params = dict(z0=z0, amp=amp, off=off, kp=kp, ki=ki, kd=kd, tf=tf, lo=lo, hi=hi, ic=ic,
                  rise=rise, fall=fall)
    r = disc.run(150 * h, frame=h, params=params)
    u = r["u"]
    # DPI and DPID: the references, and the output never leaves [lo, hi]
    np.testing.assert_allclose(r["pc"], ref_pid(u, h, kp, ki, 0.0, 0.0, lo, hi, ic),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r["pid"], ref_pid(u, h, kp, ki, kd, tf, lo, hi, ic),
                               rtol=1e-12, atol=1e-12)
    for name in ("pc", "pid"):
        assert np.all((r[name] >= lo) & (r[name] <= hi)), name
    # RATELIM: the reference, and no step larger than rise*h up or fall*h down (from ic first)
    np.testing.assert_allclose(r["rl"], ref_ratelim(u, h, rise, fall, ic), rtol=0, atol=1e-12)
    steps = np.diff(np.concatenate([[ic], r["rl"]]))
    slack = 4 * np.spacing(np.max(np.abs(r["rl"])) + abs(ic) + 1)  # rounding of y +- rate*h
    assert np.all(steps <= rise * h + slack) and np.all(-steps <= fall * h + slack)
    # MAVG: n = 1 is the input itself; the others are the exactly rounded averages to a few
    # rounding errors of the window's largest sample
    np.testing.assert_array_equal(r["m1"], u)
    for name, n in (("m4", 4), ("m7", 7)):
        scale = max(np.max(np.abs(u)), abs(ic), 1e-300)
        err = np.max(np.abs(r[name] - ref_mavg(u, n, ic)))
        assert err <= 4 * n * np.finfo(float).eps * scale, (name, err)


@settings(max_examples=30, deadline=None)
@given(c=st.floats(-1e6, 1e6), h=st.sampled_from([0.1, 0.001]))
def test_mavg_of_a_constant_is_that_constant(disc: blockc.Program, c: float, h: float) -> None:
    r = disc.run(100 * h, frame=h, params=dict(amp=0, off=c, ic=c, lo=-2e6, hi=2e6))
    assert np.all(r["u"] == c)
    for name, n in (("m1", 1), ("m4", 4), ("m7", 7)):
        np.testing.assert_allclose(r[name], c, rtol=2 * n * np.finfo(float).eps, atol=0)


# ---------------------------------------------------------------------------- no drift

# 10^6 frames of a small sine with a transient of 1e8 for four frames at t = 1 s.
DRIFT = """\
diagram drift
  frame 1 ms
  method euler
  t = TIME()
  u = SINE(amp = 1, freq = 0.37) + IF(t >= 1 and t < 1.0035, 1e8, 0)
  m = MAVG(u, n = 8)
  log u, m
end
"""


def test_mavg_does_not_drift_over_a_million_frames() -> None:
    r = blockc.compile_string(DRIFT, "drift.blk").run(1000.0)
    u, m, n = r["u"], r["m"], 8
    assert len(u) == 1_000_001 and np.sum(u > 1e7) == 4
    padded = np.concatenate([np.zeros(n - 1), u])
    windows = np.lib.stride_tricks.sliding_window_view(padded, n)
    ref = windows.sum(axis=1) / n  # 8 numbers of magnitude <= 1: a few rounding errors
    end = int(np.nonzero(u > 1e7)[0][-1])
    clean = np.arange(len(u)) >= end + 2 * n  # 2n frames after the transient left the window
    err = np.abs(m - ref)[clean]
    assert err.max() < 1e-14, err.max()
    assert err[-1000:].max() < 1e-14  # as small at the end of the run as anywhere
    # a running sum (here as a difference of prefix sums, S[k] = C[k] - C[k-n]) keeps the
    # transient's rounding error for ever: this input does exercise the drift
    c = np.concatenate([[0.0], np.cumsum(padded)])
    running = (c[n:] - c[:-n]) / n
    assert np.abs(running - ref)[clean].max() > 1e-10


# ---------------------------------------------------------------------------- plain Python

SCRIPT = """
import sys, numpy as np, blockc
p = blockc.compile_file(sys.argv[1])
np.save(sys.argv[3], p.run(float(sys.argv[2])).data)
"""


@pytest.mark.parametrize("which", ["hand", "disc"])
def test_plain_python_run_equals_compiled_run(which: str, tmp_path: Path,
                                              request: pytest.FixtureRequest) -> None:
    """The generated code of these blocks gives the same numbers as plain Python."""
    text, duration = (HAND, 1.5) if which == "hand" else (DISC, 20.0)
    compiled = request.getfixturevalue(which).run(duration).data
    path = tmp_path / "d.blk"
    path.write_text(text, encoding="utf-8")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "BLOCKC_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(path), str(duration),
                          str(tmp_path / "py.npy")], env=env, capture_output=True, text=True,
                         timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    np.testing.assert_array_equal(np.load(tmp_path / "py.npy"), compiled)


# ---------------------------------------------------------------------------- feedthrough


def check_text(text: str) -> tuple:
    """Parse, elaborate and sort (what `blockc check` does; no code generation)."""
    loader = Loader()
    files = loader.load_text(textwrap.dedent(text), NAME)
    ir = elaborate(files, loader, {})
    return ir, schedule(ir)


def one_error(fn, *args, **kwargs) -> BlockcError:
    with pytest.raises(BlockcError) as info:
        fn(*args, **kwargs)
    err = info.value
    errs = list(err.errors) if isinstance(err, CompileErrors) else [err]
    assert len(errs) == 1, "expected one error, got:\n" + "\n".join(map(str, errs))
    return errs[0]


def assert_at(err: BlockcError, line: int, col: int) -> None:
    assert err.span is not None, f"error has no location: {err.message}"
    assert (err.span.file, err.span.line, err.span.col) == (NAME, line, col), str(err)


FEEDTHROUGH = [
    ("DPI(r - y, kp = 1, ki = 1)", "e"),
    ("DPID(r - y, kp = 1, ki = 1, kd = 0.1, tf = 0.01)", "e"),
    ("RATELIM(r - y, rise = 1, fall = 1)", "u"),
    ("MAVG(r - y, n = 3)", "u"),
]


@pytest.mark.parametrize(("block", "port"), FEEDTHROUGH)
def test_feedback_straight_around_the_block_is_an_algebraic_loop(block: str, port: str) -> None:
    err = one_error(check_text, f"""\
        diagram d
          r = TIME()
          y = {block}
        end
        """)
    assert_at(err, 3, 7)
    assert "algebraic loop" in err.message and "y -> y" in err.message
    assert any(f"through its input '{port}'" in n.message for n in err.notes), err.notes


@pytest.mark.parametrize(("block", "port"), FEEDTHROUGH)
@pytest.mark.parametrize("state", ["DELAY({})", "LAG({}, tau = 0.1)", "INT({})", "DINT({})"])
def test_feedback_through_a_state_is_no_loop(block: str, port: str, state: str) -> None:
    ir, sched = check_text(f"""\
        diagram d
          r = TIME()
          y = {state.format(block)}
        end
        """)
    assert "y" in [n.name for n in sched.order]


# ---------------------------------------------------------------------------- bad parameters


def _col(line: str, arg: str) -> int:
    """Column of the value of argument `arg` in `line` (where its error must point)."""
    return line.index(f"{arg} = ") + len(f"{arg} = ") + 1


def _diagram(line: str) -> str:
    return f"diagram d\n  r = TIME()\n{line}\n  log y\nend\n"


@pytest.mark.parametrize(("line", "arg", "words"), [
    ("  y = DPI(r, kp = 1, ki = 1, lo = 2, hi = 1)", "lo", ["DPI", "limit 2 is above", "1"]),
    ("  y = DPI(r, kp = 1, ki = 1, hi = 1, ic = 5)", "ic", ["DPI", "integrator", "5"]),
    ("  y = DPID(r, kp = 1, ki = 1, kd = 1, tf = -1 ms)", "tf", ["DPID", "'tf'", ">= 0"]),
    ("  y = DPID(r, kp = 1, ki = 1, kd = 1, tf = 0, lo = 0, hi = -3)", "lo",
     ["DPID", "limit 0", "limit -3"]),
    ("  y = RATELIM(r, rise = -1, fall = 1)", "rise", ["RATELIM", "'rise'", ">= 0"]),
    ("  y = RATELIM(r, rise = 1, fall = -2)", "fall", ["RATELIM", "'fall'", ">= 0", "-2"]),
])
def test_bad_parameter_values(line: str, arg: str, words: list[str]) -> None:
    # checked before the kernel first runs: no numba compilation
    err = one_error(blockc.compile_string, _diagram(line), NAME)
    assert_at(err, 3, _col(line, arg))
    for w in words:
        assert w in err.message, f"{w!r} not in {err.message!r}"


@pytest.mark.parametrize(("line", "arg", "words"), [
    ("  y = MAVG(r, n = 0)", "n", ["MAVG", "'n'", "at least 1"]),
    ("  y = MAVG(r, n = 2.5)", "n", ["MAVG", "'n'", "whole number"]),
    ("  y = DPID(r, kp = 1, ki = 1, kd = 1, tf = 2 m)", "tf", ["DPID", "tf", "time"]),
    ("  y = MAVG(r)", None, ["MAVG", "missing argument 'n'"]),
    ("  y = DPID(r, kp = 1, ki = 1, tf = 0)", None, ["DPID", "missing argument 'kd'"]),
])
def test_bad_arguments_at_compile_time(line: str, arg: str | None, words: list[str]) -> None:
    err = one_error(check_text, _diagram(line))
    assert_at(err, 3, _col(line, arg) if arg else 7)
    for w in words:
        assert w in err.message, f"{w!r} not in {err.message!r}"


def test_a_bad_value_set_at_run_time_is_reported_at_the_argument(disc: blockc.Program) -> None:
    err = one_error(disc.run, 1.0, params={"lo": 3})  # above hi = 1.5
    line = DISC.splitlines()[7]
    assert err.span is not None and "DPI" in err.message
    assert (err.span.line, err.span.col) == (8, _col(line, "lo")), str(err)


def test_hold_is_sampled_at_the_frame_start_and_kept_off_the_stages() -> None:
    """x' = HOLD(cos(t)) under rk4 integrates the held samples exactly: x(t_k) = h * sum of
    cos(t_j) for j < k; y' = cos(t) (no hold) follows sin(t) to rk4's accuracy."""
    prog = blockc.compile_string("""diagram hold
  frame 10 ms
  method rk4
  c = HOLD(cos(TIME()))
  x = INT(c)
  y = INT(cos(TIME()))
  log c, x, y
end
""", "hold.blk")
    r = prog.run(2.0)
    h = 0.01
    t = r["t"]
    np.testing.assert_array_equal(r["c"], np.cos(t))
    expected = h * np.concatenate(([0.0], np.cumsum(np.cos(t[:-1]))))
    np.testing.assert_allclose(r["x"], expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["y"], np.sin(t), rtol=0, atol=1e-9)
    assert not np.allclose(r["x"], np.sin(t), atol=1e-4)  # the hold's first-order error is there
    assert "HOLD" not in {n.kind for n in prog.schedule.path}
