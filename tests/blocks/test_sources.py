"""PULSE, PROFILE, NOISE and FRAME: hand-computed sequences, np.interp, statistics, and the
noise generator's bit-identity between compiled and plain-Python runs."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import blockc
from blockc import runtime as rt
from blockc.blocks.sources import stream_key
from tests.conftest import ROOT

H = 0.1
FT_LBF = 1.3558179483314004  # N*m per ft*lbf

TEXT = """\
diagram sources
  frame 100 ms
  method rk4
  param seed = 7, sigma = 2, amp = 0.5
  f = FRAME()
  p1 = PULSE(period = 0.5 s, width = 0.2 s, amp = 3, delay = 0.1 s)
  p2 = PULSE(0.3, 0.1)
  p3 = PULSE(0.4, 0.4, delay = 0.2)
  p4 = PULSE(0.4, 0, amp = 5)
  p5 = PULSE(1, 0.2, amp = -2, delay = -0.5)
  pr = PROFILE(t = [0.3, 0.5, 1.0, 1.2], y = [1, 3, 3, -2])
  torque = PROFILE(t = [0 s, 2 s, 4 s, 6 s, 8 s],
                   y = [20 ftlbf, 20 ftlbf, 70 ftlbf, 70 ftlbf, 20 ftlbf])
  pc = PROFILE(file = "profile.csv")
  ip = INT(pr)
  ng = NOISE(kind = gaussian, sigma = sigma, seed = seed)
  nu = NOISE(amp = amp, seed = seed)
  nu2 = NOISE(amp = amp, seed = seed)
  log f, p1, p2, p3, p4, p5, pr, torque, pc, ip, ng, nu, nu2
end
"""

CSV = "t, y\n# a profile from a file\n0, 5\n0.25, 5\n0.45, 9\n"


@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("sources")
    (d / "profile.csv").write_text(CSV)
    path = d / "sources.blk"
    path.write_text(TEXT)
    return path


@pytest.fixture(scope="module")
def prog(model) -> blockc.Program:
    return blockc.compile_file(model)


@pytest.fixture(scope="module")
def short(prog) -> blockc.Result:
    return prog.run(1.5)


T = np.arange(16) * H


def test_frame_counts_frames(short) -> None:
    np.testing.assert_array_equal(short["f"], np.arange(16))


def test_pulse_trains(short) -> None:
    on, off = 1.0, 0.0
    # period 0.5, width 0.2 from 0.1: frames 1-2, 6-7, 11-12 (edges at whole frames, although
    # k*h is rounded)
    np.testing.assert_array_equal(short["p1"], 3 * np.isin(np.arange(16), [1, 2, 6, 7, 11, 12]))
    np.testing.assert_array_equal(short["p2"], [on, off, off] * 5 + [on])
    np.testing.assert_array_equal(short["p3"], [off, off] + [on] * 14)  # width = period
    np.testing.assert_array_equal(short["p4"], np.zeros(16))  # width 0
    # delay -0.5 s: the train started before t = 0, pulses at 0.5..0.7 and 1.5..
    np.testing.assert_array_equal(short["p5"], -2 * np.isin(np.arange(16), [5, 6, 15]))


def test_profile_interpolates_like_np_interp_and_holds_the_ends(short) -> None:
    np.testing.assert_allclose(short["pr"], np.interp(T, [0.3, 0.5, 1.0, 1.2], [1, 3, 3, -2]),
                               rtol=0, atol=1e-12)
    assert short["pr"][0] == 1 and short["pr"][-1] == -2
    np.testing.assert_allclose(short["pc"], np.interp(T, [0, 0.25, 0.45], [5, 5, 9]),
                               rtol=0, atol=1e-12)


def test_the_torque_ramp_profile_in_units(prog) -> None:
    r = prog.run(10.0)
    want = np.interp(r.t, [0, 2, 4, 6, 8], [20, 20, 70, 70, 20]) * FT_LBF
    np.testing.assert_allclose(r["torque"], want, rtol=1e-12)
    assert r["torque"][r.t == 5.0] == pytest.approx(70 * FT_LBF)


def test_profile_is_evaluated_at_stage_times(short) -> None:
    """On the continuous path: rk4 integrates each linear piece exactly (breakpoints fall on
    frame boundaries), where a profile held over the frame would be off by O(h)."""
    ts = np.linspace(0, 1.5, 15001)
    y = np.interp(ts, [0.3, 0.5, 1.0, 1.2], [1, 3, 3, -2])
    integral = np.concatenate([[0], np.cumsum((y[1:] + y[:-1]) / 2 * np.diff(ts))])[::1000]
    np.testing.assert_allclose(short["ip"], integral, rtol=0, atol=1e-9)


def test_duty_is_the_covered_fraction_of_each_frame_and_its_integral_is_exact() -> None:
    """Pulses with edges between frame boundaries (1 ms frames): the frames an edge falls in
    carry the covered fraction, so `rate * DUTY` delivers exactly rate * width."""
    prog = blockc.compile_string("""diagram d
    frame 1 ms
    s = IF(TIME() < 4.5 ms, 1.25 ms, 6.6 ms)       # a second pulse, inside one frame
    w = IF(TIME() < 4.5 ms, 2.5 ms, 0.3 ms)
    d = DUTY(start = s, width = w)
    q = INT(3 * d)
    n = DUTY(start = 2 ms, width = -1 ms)           # no pulse
    log d, q, n
end
""", "duty.blk")
    r = prog.run(0.009)
    # frames [k, k+1) ms: the pulse 1.25..3.75 covers 0.75 of frame 1, all of frame 2 and 0.75
    # of frame 3; the pulse 6.6..6.9 covers 0.3 of frame 6
    want = np.zeros(10)
    want[[1, 2, 3, 6]] = [0.75, 1.0, 0.75, 0.3]
    np.testing.assert_allclose(r["d"], want, rtol=0, atol=1e-12)
    assert r["q"][-1] == pytest.approx(3 * (2.5e-3 + 0.3e-3), rel=1e-12)
    assert np.all(r["n"] == 0)


def _bad(text: str, tmp_path: Path | None = None) -> blockc.BlockcError:
    with pytest.raises(blockc.BlockcError) as info:
        src = f"diagram d\n  frame 1 s\n  {text}\n  log y\nend\n"
        if tmp_path is None:
            blockc.compile_string(src, "bad.blk")
        else:
            (tmp_path / "bad.blk").write_text(src)
            blockc.compile_file(tmp_path / "bad.blk")
    return info.value


@pytest.mark.parametrize("text, at, message", [
    ("y = PULSE(0, 0)", "0, 0", "period must be a positive time"),
    ("y = PULSE(1, 2)", "2)", "width must be between 0 and the period (1 s), got 2 s"),
    ("y = PULSE(1, -0.5)", "-0.5", "width must be between 0 and the period"),
    ("y = PULSE(1 m, 0.5)", "1 m", "expects a time"),
    ("y = PROFILE(t = [0, 1], y = [1, 2, 3])", "[1, 2, 3]", "t has 2 times but y has 3 values"),
    ("y = PROFILE(t = [0, 2, 1], y = [1, 2, 3])", "1]", "strictly increasing: 1 follows 2"),
    ("y = PROFILE(t = [0, 1], y = [1, 1 / 0])", "1 / 0", "y values must be finite"),
    ("y = PROFILE(t = [0], y = [1])", "[0]", "at least 2"),
    ("y = PROFILE(t = [0, 1])", "PROFILE", "needs times t = [...] and values y = [...]"),
    ("y = PROFILE(t = [0, 1], y = [1, 2], file = \"p.csv\")", "\"p.csv\"", "not both"),
    ("y = PROFILE(file = \"nosuch.csv\")", "\"nosuch.csv\"", "not found"),
    ("y = NOISE(kind = gaussian, amp = 2)", "2)", "amp is not used by kind = gaussian"),
    ("y = NOISE(sigma = 2)", "2)", "sigma is not used by kind = uniform noise; give amp"),
    ("y = NOISE(kind = gaussian, sigma = -1)", "-1", "sigma must be a finite value >= 0"),
    ("y = NOISE(amp = 1 / 0)", "1 / 0", "amp must be a finite value >= 0"),
    ("y = NOISE(seed = 1.5)", "1.5", "seed must be a whole number from 0 to 2^53"),
    ("y = NOISE(seed = -1)", "-1", "seed must be a whole number"),
    ("y = NOISE(kind = pink)", "pink", "must be one of uniform, gaussian"),
])
def test_errors_point_at_the_argument(text: str, at: str, message: str) -> None:
    err = _bad(text)
    assert message in err.message, err.message
    assert err.span.line == 3 and err.span.col == 3 + text.index(at), str(err)


def test_profile_file_errors_point_into_the_file(tmp_path: Path) -> None:
    (tmp_path / "p.csv").write_text("t,y\n0,1\n2,2\n1,3\n")
    err = _bad('y = PROFILE(file = "p.csv")', tmp_path)
    assert "strictly increasing" in err.message
    assert err.span.file.endswith("p.csv") and err.span.line == 4


def test_run_time_parameters_are_checked(prog) -> None:
    with pytest.raises(blockc.BlockcError, match="seed must be a whole number") as info:
        prog.run(0.1, params={"seed": 0.5})
    assert TEXT.splitlines()[info.value.span.line - 1][info.value.span.col - 1:].startswith(
        "seed)")
    with pytest.raises(blockc.BlockcError, match="sigma must be a finite value >= 0"):
        prog.run(0.1, params={"sigma": -1})


# ---------------------------------------------------------------- NOISE

@pytest.fixture(scope="module")
def long_run(prog) -> blockc.Result:
    return prog.run(4000.0)  # 40001 draws per block


def test_noise_is_replicated_by_its_seed(prog, short) -> None:
    again = prog.run(1.5)
    for name in ("ng", "nu"):
        np.testing.assert_array_equal(again[name], short[name])
    kernel = prog.kernel
    other = prog.run(1.5, params={"seed": 8})  # a parameter: no recompilation
    assert prog.kernel is kernel
    for name in ("ng", "nu"):
        assert not np.any(other[name] == short[name])
    # two blocks with the same seed have their own streams (keyed by their names)
    assert not np.any(short["nu"] == short["nu2"])
    assert len(np.unique(short["nu"])) == len(short["nu"])


def test_noise_statistics(long_run) -> None:
    n = len(long_run)
    g = long_run["ng"]
    # mean and deviation of 40001 normal draws with sigma 2: within 5 standard errors
    assert abs(g.mean()) < 5 * 2 / math.sqrt(n)
    assert abs(g.std() - 2) < 5 * 2 / math.sqrt(2 * n)
    assert abs(np.mean(np.abs(g) < 2) - 0.682689) < 5 * math.sqrt(0.6827 * 0.3173 / n)
    assert abs(np.mean(np.abs(g) < 4) - 0.954500) < 5 * math.sqrt(0.9545 * 0.0455 / n)
    u = long_run["nu"]
    assert u.min() >= -0.5 and u.max() < 0.5
    assert u.min() < -0.499 and u.max() > 0.499
    assert abs(u.mean()) < 5 * 0.5 / math.sqrt(3 * n)
    assert abs(u.std() - 0.5 / math.sqrt(3)) < 0.005
    counts, _ = np.histogram(u, bins=10, range=(-0.5, 0.5))  # chi-square, 9 dof: p ~ 1e-6 at 45
    assert ((counts - n / 10) ** 2 / (n / 10)).sum() < 45
    # successive draws are uncorrelated
    for x in (g, u):
        assert abs(np.corrcoef(x[:-1], x[1:])[0, 1]) < 5 / math.sqrt(n)
    assert abs(np.corrcoef(u, long_run["nu2"])[0, 1]) < 5 / math.sqrt(n)


def test_adding_a_block_does_not_change_another_blocks_numbers(short) -> None:
    """The streams depend on the seed and each block's name only: another diagram with other
    blocks (two more NOISE among them, before these) gives these blocks the same numbers."""
    other = """subsystem sensor
  input x
  output y
  param sigma = 1
  n = NOISE(kind = gaussian, sigma = sigma, seed = 7)
  y = x + n
end

diagram other
  frame 100 ms
  param seed = 7, sigma = 2, amp = 0.5
  extra = NOISE(seed = seed) + NOISE(kind = gaussian)
  x = INT(extra)
  ng = NOISE(kind = gaussian, sigma = sigma, seed = seed)
  nu = NOISE(amp = amp, seed = seed)
  nu2 = NOISE(amp = amp, seed = seed)
  a = sensor(TIME(), sigma = 2)
  b = sensor(TIME(), sigma = 2)
  log ng, nu, nu2, extra, a.n, b.n
end
"""
    r = blockc.compile_string(other, "other.blk").run(1.5)
    for name in ("ng", "nu", "nu2"):
        np.testing.assert_array_equal(r[name], short[name])
    assert not np.any(r["extra"] == short["nu"])
    # one NOISE in two instances of a subsystem: two independent streams
    assert not np.any(r["a.n"] == r["b.n"])


SCRIPT = """
import sys, numpy as np, blockc
r = blockc.compile_file(sys.argv[1]).run(float(sys.argv[2]))
np.save(sys.argv[3], r.data)
"""


def test_plain_python_run_equals_compiled_run(model, prog, tmp_path: Path) -> None:
    """NUMBA_DISABLE_JIT=1: the generator's Python implementation gives the same bits."""
    env = {**os.environ, "BLOCKC_CACHE_DIR": str(tmp_path / "cache"), "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-W", "error::RuntimeWarning", "-c", SCRIPT,
                          str(model), "30", str(tmp_path / "py.npy")], env=env,
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    py = np.load(tmp_path / "py.npy")
    compiled = prog.run(30.0).data
    assert py.shape == compiled.shape == (301, 14)
    np.testing.assert_array_equal(py, compiled)


# ---------------------------------------------------------------- the generator itself

MASK = (1 << 64) - 1


def splitmix64(state: int, n: int) -> list[int]:
    """Vigna's reference splitmix64.c, transcribed."""
    out = []
    for _ in range(n):
        state = (state + 0x9E3779B97F4A7C15) & MASK
        z = state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        out.append(z ^ (z >> 31))
    return out


def test_generator_is_splitmix64() -> None:
    # the first outputs of splitmix64 seeded with 0, as published with the reference code
    assert splitmix64(0, 3) == [0xE220A8397B1DCDAF, 0x6E789E6AA1B965F4, 0x06C45D188009454F]
    s = 0x9E3779B97F4A7C15
    for want in splitmix64(0, 3):
        assert rt.signals.mix64(np.uint64(s)) == want
        assert rt.python_impl("noise_uniform_")(s) == (want >> 11) * 2.0**-53
        s = rt.python_impl("noise_next_")(s, 1)


states = st.integers(0, MASK)


@settings(max_examples=300, deadline=None)
@given(s=states, n=st.integers(1, 2), seed=st.integers(0, 2**53), key=st.integers(0, 2**63 - 1))
def test_generator_helpers_agree_compiled_and_python(s: int, n: int, seed: int, key: int) -> None:
    py = rt.python_impl
    s64 = np.uint64(s)  # what the kernel holds (a Python int above 2^63 does not convert)
    want_next = (s + n * 0x9E3779B97F4A7C15) & MASK
    assert int(rt.noise_next_(s64, n)) == py("noise_next_")(s, n) == want_next
    assert int(rt.noise_seed_(float(seed), key)) == py("noise_seed_")(float(seed), key)
    u = rt.noise_uniform_(s64)
    assert u == py("noise_uniform_")(s) and 0.0 <= u < 1.0
    g = rt.noise_gauss_(s64)
    assert g == py("noise_gauss_")(s) and math.isfinite(g)


def test_gaussian_extremes_are_finite() -> None:
    # states whose draws are the extremes 0 and 1 - 2^-53: u1 = 1 - u is never 0, so the
    # logarithm of Box-Muller is finite
    for s in (0, MASK, (MASK - 0x9E3779B97F4A7C15) & MASK):
        assert math.isfinite(rt.noise_gauss_(np.uint64(s))) and math.isfinite(
            rt.python_impl("noise_gauss_")(s))


def test_stream_keys_depend_on_the_full_name() -> None:
    keys = {stream_key(n) for n in ("n", "a.n", "b.n", "a.b.n", "n2")}
    assert len(keys) == 5 and all(0 <= k < 2**63 for k in keys)
    assert stream_key("a.n") == stream_key("a.n")
