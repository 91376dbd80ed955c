"""Decision blocks against sequences computed by hand and against Python references.

One compiled program serves every test of this file: its input is a sequence of 32 parameters
a0..a31 played back one per frame through SELECT blocks, so a new input sequence (a hand-made one
or one drawn by hypothesis) is a new parameter vector, never a new compilation.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import blockc

N = 32  # frames of input: frame 1 s, so t_k = k
LEVELS = {"on": 2.0, "off": 1.0}


def _feeder() -> str:
    """u[k] = a<k> for k < 32 (then a31): an outer SELECT on k // 8 of four 8-way SELECTs."""
    inner = [f"SELECT(k - {8 * j}, {', '.join(f'a{8 * j + i}' for i in range(8))})"
             for j in range(4)]
    return f"  u = SELECT(floor(k / 8), {', '.join(inner)})\n"


TEXT = (
    "diagram decisions\n  frame 1 s\n  method euler\n"
    + "".join(f"  param {', '.join(f'a{8 * j + i} = 0' for i in range(8))}\n" for j in range(4))
    + "  param on = 2, off = 1, hic = false, lic = 0, eic = 0, delay = 2 s, shic = -1\n"
    "  k = FRAME()\n"
    + _feeder()
    + "  s = mod(floor(u), 2) >= 1      # bit 0 of floor(u): the set / up / trigger input\n"
    "  r = floor(u) >= 2               # bit 1: the reset input\n"
    "  hy = HYST(u, on, off, ic = hic)\n"
    "  la = LATCH(s, r, ic = lic)\n"
    "  er = EDGE(s, ic = eic)\n"
    "  ef = EDGE(s, kind = falling, ic = eic)\n"
    "  ee = EDGE(s, kind = either, ic = eic)\n"
    "  cn = COUNT(s, r)\n"
    "  cf = COUNT(s, reset = r, mode = frames)\n"
    "  c0 = COUNT(s)\n"
    "  tm = TIMER(s, delay)\n"
    "  sh = SH(u, s, ic = shic)\n"
    "  an = AND(s, r)\n"
    "  n3 = AND(s, r, hy)\n"
    "  o4 = OR(s, r, hy, la)\n"
    "  x2 = XOR(s, r)\n"
    "  x3 = XOR(s, r, hy)\n"
    "  nt = NOT(s)\n"
    "  sl = SELECT(u - 1, 10, 20, 30)\n"
    "  sn = SELECT(IF(u >= 3.25, 0 / 0, 0), 1, 2)\n"
    "  sb = SELECT(IF(u >= 3.25, 0 / 0, u), s, r, true)\n"
    "  log u, s, r, hy, la, er, ef, ee, cn, cf, c0, tm, sh, an, n3, o4, x2, x3, nt, sl, sn, sb\n"
    "end\n"
)

# The hand-made input: floor(u) gives the bits s (odd) and r (>= 2); HYST levels on 2, off 1.
U = [0, 3, 1.5, 2.5, 2, 1, 1.5, 0.5, 3.5, 1.25, 1.5, 1.75, 0, 0, 1, 1]
F, T = 0.0, 1.0


@pytest.fixture(scope="module")
def prog() -> blockc.Program:
    return blockc.compile_string(TEXT, "decisions.blk")


def run(prog: blockc.Program, u, **params) -> blockc.Result:
    values = {f"a{i}": float(u[i]) if i < len(u) else 0.0 for i in range(N)}
    return prog.run(N - 1, params={**values, **params})


def padded(seq, value=None) -> np.ndarray:
    """A sequence of the first frames, continued to N frames with its last (or a given) value."""
    seq = list(seq)
    return np.array(seq + [seq[-1] if value is None else value] * (N - len(seq)), dtype=float)


@pytest.fixture(scope="module")
def hand(prog) -> blockc.Result:
    return run(prog, U)


def test_feeder_plays_the_parameters_back_one_per_frame(hand) -> None:
    np.testing.assert_array_equal(hand["u"], padded(U, 0.0))
    np.testing.assert_array_equal(hand["s"][:16], [F, T, T, F, F, T, T, F, T, T, T, T, F, F, T, T])
    np.testing.assert_array_equal(hand["r"][:16], [F, T, F, T, T, F, F, F, T, F, F, F, F, F, F, F])


def test_hyst_switches_at_the_levels_and_holds_between(hand, prog) -> None:
    # on when u >= 2 (frames 1, 4, 8), off when u <= 1 (frames 0, 5, 12, 14)
    np.testing.assert_array_equal(hand["hy"], padded([F, T, T, T, T, F, F, F, T, T, T, T, F], F))
    # with ic = true and u in the band from frame 0, the output starts true
    r = run(prog, [1.5, 1.5, 1.0, 1.5], hic=True)
    np.testing.assert_array_equal(r["hy"][:4], [T, T, F, F])
    assert run(prog, [1.5], hic=False)["hy"][0] == F


def test_latch_reset_wins(hand, prog) -> None:
    # frame 1: set and reset together -> false; frame 7 holds; frame 8 set and reset -> false
    np.testing.assert_array_equal(hand["la"], padded([F, F, T, F, F, T, T, T, F, T]))
    assert run(prog, [0, 0], lic=1)["la"][0] == T


def test_edges(hand, prog) -> None:
    np.testing.assert_array_equal(np.flatnonzero(hand["er"]), [1, 5, 8, 14])
    np.testing.assert_array_equal(np.flatnonzero(hand["ef"]), [3, 7, 12, 16])
    np.testing.assert_array_equal(np.flatnonzero(hand["ee"]), [1, 3, 5, 7, 8, 12, 14, 16])
    # the input before frame 0 is ic: true from t = 0 is a rising edge on frame 0 unless ic
    assert run(prog, [1, 1])["er"][0] == T
    with_ic = run(prog, [1, 1], eic=1)
    assert with_ic["er"][0] == F and with_ic["ef"][0] == F
    assert run(prog, [0, 0], eic=1)["ef"][0] == T


def test_count_edges_and_frames_with_reset(hand) -> None:
    # edges: frame 1's edge falls in a reset; frame 9's set is still the one of frame 8
    np.testing.assert_array_equal(hand["cn"], padded([0, 0, 0, 0, 0, 1, 1, 1, 0, 0, 0, 0, 0, 0, 1]))
    np.testing.assert_array_equal(hand["cf"],
                                  padded([0, 0, 1, 0, 0, 1, 2, 2, 0, 1, 2, 3, 3, 3, 4, 5]))
    np.testing.assert_array_equal(hand["c0"], padded([0, 1, 1, 1, 1, 2, 2, 2, 3, 3, 3, 3, 3, 3, 4]))


def test_timer_is_an_on_delay(hand, prog) -> None:
    # delay 2 s = 2 frames: s is true for 3 frames running only at 8..11 -> true at 10, 11
    np.testing.assert_array_equal(np.flatnonzero(hand["tm"]), [10, 11])
    np.testing.assert_array_equal(run(prog, U, delay=0)["tm"], hand["s"])  # 0: pass-through
    # a delay between frames rounds up to the next frame: 1.5 s -> true after 2 frames
    np.testing.assert_array_equal(np.flatnonzero(run(prog, U, delay=1.5)["tm"]), [10, 11])
    np.testing.assert_array_equal(np.flatnonzero(run(prog, U, delay="1 s")["tm"]),
                                  [2, 6, 9, 10, 11, 15])
    assert not run(prog, U, delay=4)["tm"].any()
    # true from t = 0: the time counts from frame 0
    np.testing.assert_array_equal(run(prog, [1] * N, delay=3)["tm"][:6], [F, F, F, T, T, T])


def test_sample_and_hold(hand) -> None:
    np.testing.assert_array_equal(
        hand["sh"], padded([-1, 3, 1.5, 1.5, 1.5, 1, 1.5, 1.5, 3.5, 1.25, 1.5, 1.75, 1.75,
                            1.75, 1, 1]))


def test_logic_blocks(hand) -> None:
    s, r, hy, la = (hand[n].astype(bool) for n in ("s", "r", "hy", "la"))
    np.testing.assert_array_equal(hand["an"], s & r)
    np.testing.assert_array_equal(hand["n3"], s & r & hy)
    np.testing.assert_array_equal(hand["o4"], s | r | hy | la)
    np.testing.assert_array_equal(hand["x2"], s ^ r)
    np.testing.assert_array_equal(hand["x3"], s ^ r ^ hy)  # parity, not a chained comparison
    np.testing.assert_array_equal(hand["nt"], ~s)
    assert (s & r & hy).any() and (s ^ r ^ hy).any()  # the inputs exercise every case


def test_select_rounds_clamps_and_passes_nan(hand, prog) -> None:
    # index u - 1: -1 -> u0, 2 -> u2, 0.5 -> u1 (halves up), 0.25 -> u0, 2.5 -> u2 (clamped)
    idx = np.array(U, dtype=float) - 1
    want = np.array([10, 20, 30])[np.clip(np.floor(idx + 0.5), 0, 2).astype(int)]
    np.testing.assert_array_equal(hand["sl"][:16], want)
    assert np.isnan(hand["sn"][8]) and np.isnan(hand["sn"]).sum() == 1  # u = 3.5: nan index
    assert prog.schedule.types["sb"] == "bool" and prog.schedule.types["sl"] == "real"
    assert hand["sb"][8] == F  # a nan index with bool inputs gives false
    s, r = hand["s"], hand["r"]
    u = hand["u"]
    want_b = np.where(u < 0.5, s, np.where(u < 1.5, r, T))
    want_b[8] = F
    np.testing.assert_array_equal(hand["sb"], want_b)


def test_stateful_blocks_are_sampled_and_stateless_ones_are_not(prog) -> None:
    from blockc.blocks import REGISTRY

    for name in ("HYST", "LATCH", "EDGE", "COUNT", "TIMER", "SH"):
        assert REGISTRY[name].sampled, name
        assert all(p.feedthrough for p in REGISTRY[name].ports()), name
    for name in ("AND", "OR", "XOR", "NOT", "SELECT"):
        assert not REGISTRY[name].sampled, name
    types = prog.schedule.types
    assert [types[n] for n in ("hy", "la", "er", "tm", "an", "nt")] == ["bool"] * 6
    assert [types[n] for n in ("cn", "sh")] == ["real"] * 2


# ---------------------------------------------------------------- Python references

def hyst_ref(u, on: float, off: float, ic: bool) -> list[bool]:
    """The relay by its meaning: the output is whether the last sample outside the band (off,
    on) was at or above on (ic when there is none yet)."""
    out = []
    for k in range(len(u)):
        outside = [x for x in u[:k + 1] if x >= on or x <= off]
        out.append(outside[-1] >= on if outside else ic)
    return out


def latch_ref(s, r, ic: bool) -> list[bool]:
    q, out = ic, []
    for a, b in zip(s, r, strict=True):
        q = False if b else (True if a else q)
        out.append(q)
    return out


def edge_ref(s, kind: str, ic: bool) -> list[bool]:
    prev = [ic, *s[:-1]]
    return [{"rising": a and not p, "falling": p and not a, "either": a != p}[kind]
            for a, p in zip(s, prev, strict=True)]


def count_ref(s, r, edges: bool) -> list[float]:
    n, prev, out = 0, False, []
    for a, b in zip(s, r, strict=True):
        if b:
            n = 0
        elif a and (not prev or not edges):
            n += 1
        prev = a
        out.append(float(n))
    return out


def timer_ref(s, delay: float, h: float) -> list[bool]:
    """True when s has been true in the last m + 1 frames, m = delay in frames rounded up."""
    m = math.ceil(delay / h - 1e-9)
    return [k >= m and all(s[k - m:k + 1]) for k in range(len(s))]


def sh_ref(u, s, ic: float) -> list[float]:
    z, out = ic, []
    for x, trig in zip(u, s, strict=True):
        z = x if trig else z
        out.append(z)
    return out


@st.composite
def scenario(draw):
    off = draw(st.sampled_from([0.0, 0.5, 1.0, 1.25, 2.0]))
    on = off + draw(st.sampled_from([0.25, 0.5, 1.0, 1.5, 2.0]))
    value = st.one_of(st.sampled_from([on, off, 0.0, 1.0, 2.0, 3.0]),
                      st.floats(0.0, 3.99, allow_nan=False))
    u = draw(st.lists(value, min_size=N, max_size=N))
    return u, on, off, draw(st.booleans()), draw(st.booleans()), draw(st.booleans()), \
        draw(st.sampled_from([0.0, 0.5, 1.0, 2.0, 3.0, 7.5]))


@settings(max_examples=150, deadline=None)
@given(scenario())
def test_stateful_blocks_match_python_references(prog, case) -> None:
    u, on, off, hic, lic, eic, delay = case
    r = run(prog, u, on=on, off=off, hic=hic, lic=lic, eic=eic, delay=delay)
    np.testing.assert_array_equal(r["u"], u)
    s = [bool(x) for x in r["s"]]
    rs = [bool(x) for x in r["r"]]
    assert s == [math.floor(x) % 2 == 1 for x in u]
    hy = r["hy"].astype(bool)
    assert list(hy) == hyst_ref(u, on, off, hic)
    # consistency of the relay's state with its input in every frame
    ua = np.asarray(u)
    assert not np.any(hy & (ua <= off)) and not np.any(~hy & (ua >= on))
    assert list(r["la"].astype(bool)) == latch_ref(s, rs, lic)
    for name, kind in (("er", "rising"), ("ef", "falling"), ("ee", "either")):
        assert list(r[name].astype(bool)) == edge_ref(s, kind, eic), kind
    assert list(r["cn"]) == count_ref(s, rs, edges=True)
    assert list(r["cf"]) == count_ref(s, rs, edges=False)
    assert list(r["c0"]) == count_ref(s, [False] * N, edges=True)
    assert list(r["tm"].astype(bool)) == timer_ref(s, delay, 1.0)
    assert list(r["sh"]) == sh_ref(u, s, -1.0)


# ---------------------------------------------------------------- errors

def _error(text: str, **params) -> blockc.BlockcError:
    with pytest.raises(blockc.BlockcError) as info:
        blockc.compile_string(f"diagram d\n  frame 1 s\n  b = TIME() > 1\n  {text}\n  log y\n"
                              "end\n", "bad.blk", **params)
    return info.value


@pytest.mark.parametrize("text, at, message", [
    ("y = HYST(TIME(), on = 1, off = 2)", "1, off", "on level (1) must be above the off level"),
    ("y = HYST(TIME(), 1, 1)", "1, 1", "must be above"),
    ("y = HYST(TIME(), 2, 1, ic = 0.5)", "0.5", "ic is the initial output: true or false"),
    ("y = LATCH(b, b, ic = 3)", "3", "true or false"),
    ("y = LATCH(TIME(), b)", "TIME()", "input 'set' must be a condition"),
    ("y = EDGE(b, kind = up)", "up", "must be one of rising, falling, either"),
    ("y = EDGE(b, ic = -1)", "-1", "input before frame 0: true or false"),
    ("y = TIMER(b, -1 s)", "-1 s", "delay must not be negative"),
    ("y = TIMER(b, 1 m)", "1 m", "expects a time"),
    ("y = COUNT(b, mode = rising)", "rising", "must be one of edges, frames"),
    ("y = SELECT(TIME(), 1, 2, u3 = 4)", "4", "u3 is given but u2 is not"),
    ("y = SH(TIME(), TIME())", "TIME())", "input 'trigger' must be a condition"),
    ("y = NOT(TIME())", "TIME()", "must be a condition"),
])
def test_errors_point_at_the_argument(text: str, at: str, message: str) -> None:
    err = _error(text)
    assert message in err.message, err.message
    assert err.span.line == 4 and err.span.col == 3 + text.index(at), str(err)


def test_run_time_parameters_are_checked_where_they_are_used(prog) -> None:
    with pytest.raises(blockc.BlockcError, match="on level .0.5. must be above the off level") \
            as info:
        prog.run(1, params={"on": 0.5})
    line = TEXT.splitlines()[info.value.span.line - 1]
    assert line[info.value.span.col - 1:].startswith("on, off")
    with pytest.raises(blockc.BlockcError, match="delay must not be negative"):
        prog.run(1, params={"delay": -1})
