"""Continuous blocks against analytic responses (LAG, LEADLAG, TF2, DERIV), INT's reset and wrap
against hand-computed sequences, feedthrough declarations, and bad parameters.

Two diagrams hold every run test and are compiled once per module; their parameters (and the
frame) change without recompiling. Error tests stop before numba (parse, elaborate and sort, or
a parameter check before the kernel is first called).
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

NAME = "c.blk"

# ---------------------------------------------------------------------------- responses

# u is a STEP, held over each frame, so the responses to it are the exact step responses from t0.
# x is an oscillator, x = cos(w*t): a continuous state that feeds an INT, so it is re-evaluated
# at every Runge-Kutta stage and DERIV and LEADLAG see it at the stage times.
CONT = """\
diagram cont
  frame 1 ms
  method rk4
  param t0 = 0.1 s, tau = 50 ms, zeta = 0.3, w = 12
  u = STEP(at = t0)
  lag = LAG(u, tau = tau, gain = 2, ic = 0.5)
  ll = LEADLAG(u, t_lead = 30 ms, t_lag = 80 ms, gain = 1.5)
  f2 = TF2(u - 0.25, wn = 40, zeta = zeta, gain = 1.2, ic = -0.3)
  v = INT(-w^2 * x)
  x = INT(v, ic = 1)
  dx = DERIV(x, tau = 20 ms, u0 = 1)
  lx = LEADLAG(x, t_lead = 10 ms, t_lag = 40 ms, gain = 2, u0 = 1)
  log u, lag, ll, f2, x, dx, lx
end
"""


@pytest.fixture(scope="module")
def cont() -> blockc.Program:
    return blockc.compile_string(CONT, "cont.blk")


@pytest.fixture(scope="module")
def cont_run(cont: blockc.Program) -> blockc.Result:
    return cont.run(1.0)


def _after(t: np.ndarray, t0: float) -> np.ndarray:
    """Time since t0, or 0 before it (the STEP switches at the first frame with t >= t0)."""
    return np.where(t >= t0 - 1e-9, t - t0, 0.0)


def _lag_of_cos(t: np.ndarray, w: float, T: float, x0: float) -> np.ndarray:
    """x' = (cos(w*t) - x)/T, x(0) = x0."""
    a = 1.0 / (1.0 + (w * T) ** 2)
    return a * (np.cos(w * t) + w * T * np.sin(w * t)) + (x0 - a) * np.exp(-t / T)


def test_lag_step_response(cont_run: blockc.Result) -> None:
    t = cont_run.t
    s = _after(t, 0.1)
    # from ic = 0.5 towards 0 before the step, then towards gain = 2
    before = 0.5 * np.exp(-t / 0.05)
    at_step = 0.5 * math.exp(-0.1 / 0.05)
    after = 2.0 + (at_step - 2.0) * np.exp(-s / 0.05)
    want = np.where(t >= 0.1 - 1e-9, after, before)
    # rk4 with h/tau = 0.02 is accurate to (h/tau)^4/120 of the step per time constant
    np.testing.assert_allclose(cont_run["lag"], want, rtol=0, atol=3e-9)
    # and it is exactly rk4: on x' = (g*u - x)/tau one step multiplies the distance to g*u
    # by the method's stability polynomial R(-h/tau)
    z = -1e-3 / 0.05
    R = 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24
    x, seq = 0.5, []
    for u in cont_run["u"]:
        seq.append(x)
        x = 2 * u + R * (x - 2 * u)
    np.testing.assert_allclose(cont_run["lag"], seq, rtol=0, atol=1e-14)


def test_leadlag_step_response(cont_run: blockc.Result) -> None:
    t = cont_run.t
    r = 0.03 / 0.08
    want = np.where(t >= 0.1 - 1e-9, 1.5 * (1 + (r - 1) * np.exp(-_after(t, 0.1) / 0.08)), 0.0)
    np.testing.assert_allclose(cont_run["ll"], want, rtol=0, atol=1e-10)
    # the output jumps with the input (feedthrough): gain*t_lead/t_lag at the step
    k = int(round(0.1 / 1e-3))
    assert cont_run["ll"][k - 1] == 0.0
    assert cont_run["ll"][k] == pytest.approx(1.5 * r, abs=1e-14)


def _tf2_step(t: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """Unit-gain step response from rest of wn^2/(s^2 + 2 zeta wn s + wn^2)."""
    if zeta < 1.0:
        wd = wn * math.sqrt(1 - zeta**2)
        return 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta * wn / wd * np.sin(wd * t))
    if zeta == 1.0:
        return 1 - (1 + wn * t) * np.exp(-wn * t)
    r = wn * math.sqrt(zeta**2 - 1)
    p1, p2 = -zeta * wn + r, -zeta * wn - r
    return 1 + (p2 * np.exp(p1 * t) - p1 * np.exp(p2 * t)) / (p1 - p2)


@pytest.mark.parametrize("zeta", [0.0, 0.3, 0.7, 1.0, 2.5])
def test_tf2_step_response(cont: blockc.Program, zeta: float) -> None:
    # wn*h = 0.004: the rk4 phase error of the undamped case stays below 1e-10
    r = cont.run(0.6, frame=1e-4, params={"zeta": zeta})
    t, s = r.t, _after(r.t, 0.1)
    # at rest at ic = gain*(0 - 0.25) until the step, then the step response of height 1.2
    want = np.where(t >= 0.1 - 1e-9, -0.3 + 1.2 * _tf2_step(s, 40.0, zeta), -0.3)
    np.testing.assert_allclose(r["f2"], want, rtol=0, atol=2e-9)


def test_deriv_and_leadlag_of_a_continuous_signal(cont_run: blockc.Result) -> None:
    t = cont_run.t
    w = 12.0
    # rk4 at w*h = 0.012 follows the oscillator to 2e-9; DERIV amplifies that by 1/tau
    np.testing.assert_allclose(cont_run["x"], np.cos(w * t), rtol=0, atol=5e-9)
    # DERIV: y = (u - x_f)/tau, x_f the input lagged by tau, starting at rest at u0 = 1 = u(0)
    want_d = (np.cos(w * t) - _lag_of_cos(t, w, 0.02, 1.0)) / 0.02
    np.testing.assert_allclose(cont_run["dx"], want_d, rtol=0, atol=2e-7)
    assert cont_run["dx"][0] == 0.0  # no kick: u0 = u(0)
    # after many tau the filtered derivative is -w*sin(w t) through 1/(tau s + 1)
    late = t > 0.5
    phase = math.atan(w * 0.02)
    amp = w / math.sqrt(1 + (w * 0.02) ** 2)
    np.testing.assert_allclose(cont_run["dx"][late], -amp * np.sin(w * t[late] - phase),
                               rtol=0, atol=1e-7)
    # LEADLAG: y = gain*(x_l + r*(u - x_l)), x_l lagged by t_lag
    xl = _lag_of_cos(t, w, 0.04, 1.0)
    want_l = 2.0 * (xl + 0.25 * (np.cos(w * t) - xl))
    np.testing.assert_allclose(cont_run["lx"], want_l, rtol=0, atol=1e-8)


def test_lag_converges_with_fourth_order(cont: blockc.Program) -> None:
    # the frame is a run option: one compiled program for every h
    errors = []
    frames = [0.01, 0.005, 0.0025]
    for h in frames:
        r = cont.run(0.2, frame=h)
        want = 2.0 + (0.5 * math.exp(-2.0) - 2.0) * math.exp(-0.1 / 0.05)
        errors.append(abs(r["lag"][-1] - want))
    order = np.polyfit(np.log(frames), np.log(errors), 1)[0]
    assert abs(order - 4) < 0.2, order


def test_deriv_of_a_time_source_alone_keeps_rk4_accuracy() -> None:
    p = blockc.compile_string(textwrap.dedent("""\
        diagram d
          frame 1 ms
          method rk4
          s = SINE(amp = 1, freq = 2)
          y = DERIV(s, tau = 20 ms)
          log y
        end
        """), "sine_deriv.blk")
    r = p.run(0.5)
    w, tau, t = 4 * math.pi, 0.02, r.t
    # x' = (sin(w t) - x)/tau from 0: steady state plus the decaying transient
    a = 1.0 / (1 + (w * tau) ** 2)
    xf = a * (np.sin(w * t) - w * tau * np.cos(w * t)) + a * w * tau * np.exp(-t / tau)
    np.testing.assert_allclose(r["y"], (np.sin(w * t) - xf) / tau, rtol=0, atol=1e-6)


def test_changing_a_filter_parameter_does_not_recompile(cont: blockc.Program) -> None:
    kernel = cont.kernel
    r = cont.run(0.3, frame=2.5e-4, params={"tau": 0.02})
    assert cont.kernel is kernel
    t = r.t
    want = np.where(t >= 0.1 - 1e-9,
                    2.0 + (0.5 * math.exp(-0.1 / 0.02) - 2.0) * np.exp(-_after(t, 0.1) / 0.02),
                    0.5 * np.exp(-t / 0.02))
    np.testing.assert_allclose(r["lag"], want, rtol=0, atol=1e-9)


# ---------------------------------------------------------------------------- INT reset, wrap

# Frame 100 ms, rk4: every input here is piecewise constant or linear in a frame, so rk4 is exact
# and the sequences can be written down by hand.
RESETS = """\
diagram resets
  frame 100 ms
  method rk4
  param W = 1, uw = 3, amp = 0, omega = 2900 rpm
  n = DELAY(n + 1)
  a = INT(2, reset = n == 3 or n == 6, reset_value = 0.5)
  b = INT(2, reset = n >= 2 and n <= 4, reset_value = -1, lower = -1, upper = 1.2)
  c = INT(a)
  w = INT(3, wrap = 1)
  v = INT(-3, wrap = 1)
  wr = INT(3, wrap = 1, reset = n == 5, reset_value = 0.25)
  ph = INT(omega, wrap = 720 deg)
  f = uw + amp * sin(7 * TIME())
  p = INT(f, wrap = W)
  q = INT(f)
  log n, a, b, c, w, v, wr, ph, p, q
end
"""


@pytest.fixture(scope="module")
def resets() -> blockc.Program:
    return blockc.compile_string(RESETS, "resets.blk")


@pytest.fixture(scope="module")
def resets_run(resets: blockc.Program) -> blockc.Result:
    return resets.run(0.9)


def test_int_reset_pulses(resets_run: blockc.Result) -> None:
    # u = 2, h = 0.1: +0.2 per frame; reset to 0.5 at frames 3 and 6: the output of the reset
    # frame is already 0.5 and the integration of that frame starts from it
    np.testing.assert_allclose(resets_run["a"], [0, 0.2, 0.4, 0.5, 0.7, 0.9, 0.5, 0.7, 0.9, 1.1],
                               rtol=0, atol=1e-12)


def test_int_reset_held_true_holds_the_reset_value(resets_run: blockc.Result) -> None:
    # reset true in frames 2, 3, 4; the state then restarts from -1 (its lower limit)
    want = [0, 0.2, -1, -1, -1, -0.8, -0.6, -0.4, -0.2, 0.0]
    np.testing.assert_allclose(resets_run["b"], want, rtol=0, atol=1e-12)


def test_int_reset_acts_at_frame_boundaries_only(resets_run: blockc.Result) -> None:
    # c integrates a (2t, then 0.5 + 2(t - 0.3) from 0.3, 0.5 + 2(t - 0.6) from 0.6); rk4 is
    # exact for the piecewise-linear a only if the stages of a reset frame see a's stage states
    # (the reset is not applied again at the stages)
    want = [0, 0.01, 0.04, 0.09, 0.15, 0.23, 0.33, 0.39, 0.47, 0.57]
    np.testing.assert_allclose(resets_run["c"], want, rtol=0, atol=1e-12)


def test_int_wrap_sequences(resets_run: blockc.Result) -> None:
    r = resets_run
    np.testing.assert_allclose(r["w"], [0, .3, .6, .9, .2, .5, .8, .1, .4, .7], atol=1e-12)
    np.testing.assert_allclose(r["v"], [0, .7, .4, .1, .8, .5, .2, .9, .6, .3], atol=1e-12)
    # wrap and reset together: reset to 0.25 at frame 5
    np.testing.assert_allclose(r["wr"], [0, .3, .6, .9, .2, .25, .55, .85, .15, .45], atol=1e-12)
    for name in ("w", "v", "wr"):
        assert np.all((r[name] >= 0) & (r[name] < 1)), name


def test_int_wraps_a_crank_angle(resets_run: blockc.Result) -> None:
    omega = 2900 * 2 * math.pi / 60
    cycle = 4 * math.pi  # 720 deg in rad
    ph = resets_run["ph"]
    assert np.all((ph >= 0) & (ph < cycle))
    np.testing.assert_allclose(ph, np.mod(omega * resets_run.t, cycle), rtol=0, atol=1e-11)


def _circular_gap(a: np.ndarray, b: np.ndarray, period: float) -> np.ndarray:
    d = np.mod(a - b, period)
    return np.minimum(d, period - d)


@settings(max_examples=40, deadline=None)
@given(W=st.floats(0.05, 50), uw=st.floats(-20, 20), amp=st.floats(0, 20),
       h=st.sampled_from([0.1, 0.01, 0.003]))
def test_wrapped_int_is_the_unwrapped_one_modulo_the_period(resets: blockc.Program, W: float,
                                                             uw: float, amp: float,
                                                             h: float) -> None:
    r = resets.run(2.0, frame=h, params={"W": W, "uw": uw, "amp": amp})
    p, q = r["p"], r["q"]
    assert np.all((p >= 0) & (p < W))
    # the two differ only by the rounding of the integration (q grows, p stays small)
    tol = 1e-12 * (1 + np.max(np.abs(q))) * len(q)
    assert np.max(_circular_gap(p, q, W)) <= tol


def test_wrap_zero_is_no_wrap(resets: blockc.Program) -> None:
    r = resets.run(2.0, frame=0.01, params={"W": 0, "uw": 3, "amp": 5})
    np.testing.assert_array_equal(r["p"], r["q"])


# ---------------------------------------------------------------------------- plain Python

SCRIPT = """
import sys, numpy as np, blockc
p = blockc.compile_file(sys.argv[1])
np.save(sys.argv[3], p.run(float(sys.argv[2])).data)
"""


@pytest.mark.parametrize(("text", "duration"), [(CONT, 0.3), (RESETS, 0.9)],
                         ids=["filters", "resets"])
def test_plain_python_run_equals_compiled_run(text: str, duration: float, tmp_path: Path,
                                              request: pytest.FixtureRequest) -> None:
    """The generated code of these blocks gives the same numbers as plain Python."""
    fixture = "cont" if text is CONT else "resets"
    compiled = request.getfixturevalue(fixture).run(duration).data
    path = tmp_path / "d.blk"
    path.write_text(text, encoding="utf-8")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "BLOCKC_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", SCRIPT, str(path), str(duration),
                          str(tmp_path / "py.npy")], env=env, capture_output=True, text=True,
                         timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    np.testing.assert_array_equal(np.load(tmp_path / "py.npy"), compiled)


# ---------------------------------------------------------------------------- feedthrough


def check_text(text: str, **params) -> tuple:
    """Parse, elaborate and sort (what `blockc check` does; no code generation)."""
    from blockc.units import quantity

    loader = Loader()
    files = loader.load_text(textwrap.dedent(text), NAME)
    ir = elaborate(files, loader, {k: quantity(k, v) for k, v in params.items()})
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


@pytest.mark.parametrize("block", [
    "LAG(r - y, tau = 0.1)",
    "TF2(r - y, wn = 10, zeta = 0.5)",
    "INT(r - y)",
    "INT(r - y, reset = r > 2, wrap = 1)",
    "INT(1, reset = DELAY(y) > 1)",  # a reset from the integrator's own value, a frame late
])
def test_feedback_through_a_state_only_input_is_no_loop(block: str) -> None:
    ir, sched = check_text(f"""\
        diagram d
          r = TIME()
          y = {block}
        end
        """)
    names = [n.name for n in sched.order]
    assert names.index("r") < names.index("y")


@pytest.mark.parametrize("block", [
    "LEADLAG(r - y, t_lead = 0.1, t_lag = 0.2)",
    "DERIV(r - y, tau = 0.1)",
    "INT(1, reset = y > 1)",
])
def test_feedback_through_a_feedthrough_input_is_an_algebraic_loop(block: str) -> None:
    err = one_error(check_text, f"""\
        diagram d
          r = TIME()
          y = {block}
        end
        """)
    assert_at(err, 3, 7)
    assert "algebraic loop" in err.message and "y -> y" in err.message
    port = "reset" if "reset" in block else "u"
    assert any(f"through its input '{port}'" in n.message for n in err.notes), err.notes


def test_feedthrough_blocks_in_a_loop_with_a_lag_compile() -> None:
    ir, sched = check_text("""\
        diagram d
          r = TIME()
          y = LAG(LEADLAG(DERIV(r - y, tau = 0.01) + r - y, t_lead = 0.1, t_lag = 0.2), tau = 1)
        end
        """)
    assert [n.kind for n in sched.order].count("LAG") == 1


# ---------------------------------------------------------------------------- bad parameters


def _diagram(line: str) -> str:
    return f"diagram d\n  r = TIME()\n{line}\n  log y\nend\n"


def _col(line: str, arg: str) -> int:
    """Column of the value of argument `arg` in `line` (where its error must point)."""
    return line.index(f"{arg} = ") + len(f"{arg} = ") + 1


@pytest.mark.parametrize(("line", "arg", "words"), [
    ("  y = LAG(r, tau = 0)", "tau", ["LAG", "tau", "positive"]),
    ("  y = LAG(r, tau = -5 ms)", "tau", ["LAG", "tau", "positive", "-0.005"]),
    ("  y = LEADLAG(r, t_lead = 1, t_lag = 0)", "t_lag", ["LEADLAG", "t_lag", "positive"]),
    ("  y = TF2(r, wn = 0, zeta = 0.5)", "wn", ["TF2", "wn", "positive"]),
    ("  y = TF2(r, wn = 10, zeta = -0.1)", "zeta", ["TF2", "zeta", ">= 0"]),
    ("  y = DERIV(r, tau = 0)", "tau", ["DERIV", "tau", "positive"]),
    ("  y = INT(r, wrap = -1)", "wrap", ["INT", "wrap", ">= 0"]),
    ("  y = INT(r, ic = 1, wrap = 1)", "ic", ["INT", "initial condition 1", "[0, wrap)"]),
    ("  y = INT(r, reset = r > 1, reset_value = 2, upper = 1)", "reset_value",
     ["INT", "reset value 2", "limits"]),
    ("  y = INT(r, reset = r > 1, reset_value = 1, wrap = 1)", "reset_value",
     ["INT", "reset value 1", "[0, wrap)"]),
])
def test_bad_parameter_values(line: str, arg: str, words: list[str]) -> None:
    # checked before the kernel first runs: no numba compilation
    err = one_error(blockc.compile_string, _diagram(line), NAME)
    assert_at(err, 3, _col(line, arg))
    for w in words:
        assert w in err.message, f"{w!r} not in {err.message!r}"


@pytest.mark.parametrize(("line", "arg", "words"), [
    ("  y = INT(r, wrap = 1, upper = 2)", "wrap", ["INT", "wrap", "lower/upper"]),
    ("  y = INT(r, reset = r)", "reset", ["INT", "'reset'", "condition"]),
    ("  y = TF2(r, wn = 50 Hz, zeta = 1)", "wn", ["TF2", "wn", "angular speed", "frequency"]),
    ("  y = LAG(r, tau = 2 m)", "tau", ["LAG", "tau", "time"]),
    ("  y = LAG(r)", None, ["LAG", "missing argument 'tau'"]),
])
def test_bad_arguments_at_compile_time(line: str, arg: str | None, words: list[str]) -> None:
    err = one_error(check_text, _diagram(line))
    assert_at(err, 3, _col(line, arg) if arg else line.index("LAG") + 1)
    for w in words:
        assert w in err.message, f"{w!r} not in {err.message!r}"


def test_a_bad_value_set_at_run_time_is_reported_at_the_argument(cont: blockc.Program) -> None:
    err = one_error(cont.run, 0.1, params={"tau": -1})
    line = CONT.splitlines()[5]
    assert err.span is not None
    assert (err.span.line, err.span.col) == (6, _col(line, "tau")), str(err)
    assert "tau" in err.message and "positive" in err.message
