"""Arithmetic: LIMIT, DEADBAND, QUANT and wrap(): semantics, properties, located errors.

Property tests call the runtime helpers directly, or rerun one compiled program with new
parameters (no recompilation per example).
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import blockc
from blockc import BlockcError, CompileErrors
from blockc import runtime as rt
from blockc.elab.elaborate import elaborate
from blockc.passes.schedule import schedule
from blockc.syntax.loader import Loader

EPS = np.finfo(np.float64).eps

DIAGRAM = """\
diagram arith
  frame 1 ms
  param a = 0.3
  param b = 4
  param w = 13
  param lo = -0.5
  param hi = 1.25
  param step = 0.25
  param wlo = -3.14159
  param whi = 3.14159
  u = a + b * sin(w * TIME())
  y = LIMIT(u, lo, hi)
  d = DEADBAND(u, lo, hi)
  q = QUANT(u, step)
  qq = QUANT(q, step)
  r = wrap(u, wlo, whi)
  rr = wrap(r, wlo, whi)
  log u, y, d, q, qq, r, rr
end
"""


@pytest.fixture(scope="module")
def program() -> blockc.Program:
    return blockc.compile_string(DIAGRAM, "arith.blk")


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


# ---------------------------------------------------------------------------- by hand


def test_deadband_by_hand() -> None:
    db = rt.deadband_
    assert [db(u, -1.0, 2.0) for u in (-3.0, -1.0, 0.0, 2.0, 2.5)] == [-2.0, 0.0, 0.0, 0.0, 0.5]
    assert db(0.5, 1.0, 2.0) == -0.5  # a band that does not hold 0: still shifted by its end
    assert db(3.0, 1.0, 1.0) == 2.0 and db(1.0, 1.0, 1.0) == 0.0
    assert db(1e300, 0.0, math.inf) == 0.0 and db(-1.0, 0.0, math.inf) == -1.0
    assert math.isnan(db(math.nan, -1.0, 1.0))


def test_quant_by_hand() -> None:
    q = rt.quant_
    assert q(0.26, 0.1) == 0.30000000000000004  # 3 * 0.1
    assert q(0.25, 0.1) == 0.2  # 0.25/0.1 is 2.5 exactly: the tie goes to the even multiple
    assert q(0.35, 0.1) == 0.30000000000000004  # 0.35/0.1 is just below 3.5
    assert [q(u, 1.0) for u in (0.5, 1.5, 2.5, -0.5, -1.5)] == [0.0, 2.0, 2.0, -0.0, -2.0]
    assert q(-7.4, 2.0) == -8.0 and q(1e-300, 1.0) == 0.0
    assert q(3.0e20, 1.0) == 3.0e20  # |u/step| >= 2^50: already on the float grid
    assert math.isnan(q(math.nan, 1.0)) and q(math.inf, 1.0) == math.inf
    assert math.isnan(q(1.0, 0.0)) and math.isnan(q(1.0, -1.0)) and math.isnan(q(1.0, math.inf))


def test_wrap_by_hand() -> None:
    w = rt.wrap_
    assert w(370.0, 0.0, 360.0) == 10.0 and w(-10.0, 0.0, 360.0) == 350.0
    assert w(360.0, 0.0, 360.0) == 0.0 and w(0.0, 0.0, 360.0) == 0.0  # hi itself is lo
    assert w(-1e-20, 0.0, 1.0) == 0.0  # 1 - 1e-20 rounds to 1 = hi: lo instead
    assert w(7.0, -1.0, 1.0) == -1.0 and w(2.5, -1.0, 1.0) == 0.5
    assert w(0.7, -1.0, 1.0) == 0.7  # inside: unchanged, to the bit
    assert w(1e308, -1e308, -9e307) < -9e307  # x - lo overflows: still wrapped
    for bad in ((math.nan, 0.0, 1.0), (math.inf, 0.0, 1.0), (1.0, 2.0, 2.0), (1.0, 3.0, 2.0),
                (1.0, math.nan, 2.0), (5.0, -math.inf, 2.0)):
        assert math.isnan(w(*bad)), bad
    assert w(-1e300, -math.inf, math.inf) == -1e300  # inside an infinite interval


def test_program_outputs_by_hand(program) -> None:
    r = program.run(1.0)
    u = r["u"]
    np.testing.assert_allclose(u, 0.3 + 4 * np.sin(13 * r.t), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r["y"], np.clip(u, -0.5, 1.25))
    np.testing.assert_array_equal(r["d"], np.where(u > 1.25, u - 1.25,
                                                   np.where(u < -0.5, u + 0.5, 0.0)))
    np.testing.assert_array_equal(r["q"], 0.25 * np.rint(u / 0.25))
    want = -3.14159 + np.fmod(u + 3.14159, 2 * 3.14159)
    want = np.where(want < -3.14159, want + 2 * 3.14159, want)
    np.testing.assert_allclose(r["r"], want, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(r["qq"], r["q"])
    np.testing.assert_array_equal(r["rr"], r["r"])


def test_wrap_folds_in_constant_expressions() -> None:
    p_text = "diagram d\n  param p = wrap(7, -1, 1)\n  y = CONST(p)\nend\n"
    loader = Loader()
    ir = elaborate(loader.load_text(p_text, "w.blk"), loader, {})
    assert ir.param_values["p"] == -1.0


# ---------------------------------------------------------------------------- properties (program)

_small = st.floats(-100, 100)


@settings(max_examples=40, deadline=None)
@given(a=_small, b=_small, lo=_small, width=st.floats(0, 50), step=st.floats(1e-3, 10),
       wlo=_small, wwidth=st.floats(1e-2, 50))
def test_program_properties_for_any_parameters(program, a, b, lo, width, step, wlo,
                                               wwidth) -> None:
    """One compiled program, new parameters per example: LIMIT within its bounds, DEADBAND zero
    inside its band, QUANT idempotent and within step/2, wrap within [lo, hi) and idempotent."""
    hi, whi = lo + width, wlo + wwidth
    r = program.run(0.5, params={"a": a, "b": b, "lo": lo, "hi": hi, "step": step,
                                 "wlo": wlo, "whi": whi})
    u = r["u"]
    assert np.all((r["y"] >= lo) & (r["y"] <= hi))
    inside = (u >= lo) & (u <= hi)
    assert np.all(r["d"][inside] == 0) and np.all(r["d"][~inside] != 0)
    np.testing.assert_array_equal(r["qq"], r["q"])
    assert np.all(np.abs(r["q"] - u) <= step / 2 + 2 * EPS * np.maximum(np.abs(u), 1.0))
    assert np.all((r["r"] >= wlo) & (r["r"] < whi))
    np.testing.assert_array_equal(r["rr"], r["r"])


# ---------------------------------------------------------------------------- properties (helpers)

_any = st.floats(allow_nan=True, allow_infinity=True, width=64)
_real = st.floats(allow_nan=False, allow_infinity=False, width=64)


@settings(max_examples=500, deadline=None)
@given(u=st.floats(-1e300, 1e300), step=st.floats(1e-300, 1e300))
def test_quant_is_idempotent_and_within_half_a_step(u: float, step: float) -> None:
    q = rt.quant_(u, step)
    assert rt.quant_(q, step) == q
    # step/2, up to the rounding of u/step and of the product (one ulp of u or q each)
    assert abs(q - u) <= step / 2 + 2 * EPS * max(abs(u), abs(q))


@settings(max_examples=300, deadline=None)
@given(n=st.integers(-(2**40), 2**40), step=st.floats(1e-6, 1e6))
def test_quant_keeps_multiples_of_the_step(n: int, step: float) -> None:
    q = step * float(n)
    assert rt.quant_(q, step) == q


@settings(max_examples=500, deadline=None)
@given(u=_any, lo=_real, width=st.floats(0, 1e300))
def test_deadband_is_zero_inside_and_shifted_outside(u: float, lo: float, width: float) -> None:
    hi = lo + width
    assume(math.isfinite(hi))
    d = rt.deadband_(u, lo, hi)
    if math.isnan(u):
        assert math.isnan(d)
    elif lo <= u <= hi:
        assert d == 0.0
    else:
        assert d == (u - hi if u > hi else u - lo)
        assert (d > 0) == (u > hi) or math.isinf(u)


@settings(max_examples=500, deadline=None)
@given(x=st.floats(-1e12, 1e12), lo=st.floats(-1e6, 1e6), width=st.floats(1e-3, 1e6))
def test_wrap_lands_in_the_interval_and_moves_by_whole_periods(x: float, lo: float,
                                                               width: float) -> None:
    hi = lo + width
    w = hi - lo
    y = rt.wrap_(x, lo, hi)
    assert lo <= y < hi
    assert rt.wrap_(y, lo, hi) == y
    # A whole number of periods, up to the rounding of x - lo and of y (whose magnitude is that
    # of lo when the interval is far from 0: x = 6894.875, lo = -517394.125, width = 1e-3 is off
    # by 6e-8 periods, half an ulp of y over the width).
    k = (x - y) / w
    assert abs(k - round(k)) <= 1e-9 + 4 * EPS * (abs(x) + abs(lo) + abs(y)) / w


def _wrap_by_fmod(x: float, lo: float, hi: float) -> float:
    """wrap_'s reduction by fmod alone, for finite x, lo, hi with hi > lo and x - lo finite
    (wrap_ skips the call when x is within a period of the interval)."""
    if lo <= x < hi:
        return x
    w = hi - lo
    r = float(np.fmod(x - lo, w))
    if r < 0.0:
        r += w
    y = lo + r
    return y if y < hi else lo


@settings(max_examples=2000, deadline=None)
@given(t=st.floats(-1.25, 2.25), lo=st.floats(-1e6, 1e6), width=st.floats(1e-6, 1e6),
       ulps=st.integers(-3, 3))
def test_wrap_within_a_period_is_the_fmod_reduction_bit_for_bit(t: float, lo: float,
                                                                width: float, ulps: int) -> None:
    """x from a period below the interval to two above, and a few ulps either side of its edges
    (-w, 0, w, 2w away from lo), compiled and in Python, against fmod's reduction."""
    hi = lo + width
    assume(hi > lo)
    w = hi - lo
    edge = lo + w * round(t)
    x = float(np.nextafter(edge, math.copysign(math.inf, ulps)) if ulps else lo + t * w)
    for _ in range(abs(ulps) - 1):
        x = float(np.nextafter(x, math.copysign(math.inf, ulps)))
    want = _wrap_by_fmod(x, lo, hi)
    for wrap in (rt.wrap_, rt.python_impl("wrap_")):
        assert same(wrap(x, lo, hi), want), (x, lo, hi)


@settings(max_examples=500, deadline=None)
@given(x=_any, lo=_any, hi=_any, step=_any)
def test_arith_helpers_agree_compiled_and_python_and_never_raise(x, lo, hi, step) -> None:
    py = rt.python_impl
    assert same(rt.wrap_(x, lo, hi), py("wrap_")(x, lo, hi))
    assert same(rt.deadband_(x, lo, hi), py("deadband_")(x, lo, hi))
    assert same(rt.quant_(x, step), py("quant_")(x, step))
    assert same(rt.quant_(x, abs(lo)), py("quant_")(x, abs(lo)))


def test_arith_helpers_agree_on_hard_cases() -> None:
    py = rt.python_impl
    vals = [0.0, -0.0, 1e-320, -1e-320, 0.5, -0.5, 2.5, 1e308, -1e308, 2.0**50, 2.0**53,
            math.inf, -math.inf, math.nan, 0.1, 0.35, 3.0]
    for x in vals:
        for lo in vals:
            assert same(rt.quant_(x, lo), py("quant_")(x, lo)), (x, lo)
            for hi in vals:
                assert same(rt.wrap_(x, lo, hi), py("wrap_")(x, lo, hi)), (x, lo, hi)
                assert same(rt.deadband_(x, lo, hi), py("deadband_")(x, lo, hi)), (x, lo, hi)


# ---------------------------------------------------------------------------- located errors


def errors(text: str) -> list[BlockcError]:
    loader = Loader()
    with pytest.raises(BlockcError) as info:
        schedule(elaborate(loader.load_text(textwrap.dedent(text), "t.blk"), loader, {}))
    err = info.value
    return list(err.errors) if isinstance(err, CompileErrors) else [err]


@pytest.mark.parametrize("call, col, words", [
    ("DEADBAND(u, 2, 1)", 19, ["lower end 2 of the band is above its upper end 1"]),
    ("DEADBAND(u, 0, 0/0)", 22, ["band ends must be numbers", "nan"]),
    ("QUANT(u, 0)", 16, ["step must be positive and finite, got 0"]),
    ("QUANT(u, -0.5)", 16, ["step must be positive", "-0.5"]),
    ("QUANT(u, 1/0)", 16, ["step must be positive and finite, got inf"]),
    ("QUANT(u)", 7, ["step"]),
])
def test_bad_literal_parameters_are_located(call: str, col: int, words: list[str]) -> None:
    errs = errors(f"diagram d\n  u = TIME()\n  y = {call}\nend\n")
    assert len(errs) == 1, errs
    err = errs[0]
    assert (err.span.file, err.span.line, err.span.col) == ("t.blk", 3, col), str(err)
    for w in words:
        assert w in err.message, err.message


def test_wrap_takes_three_arguments() -> None:
    (err,) = errors("diagram d\n  y = wrap(TIME(), 1)\nend\n")
    assert (err.span.line, err.span.col) == (2, 7)
    assert "wrap() takes 3 arguments, got 2" in err.message


@pytest.mark.parametrize("params, line_col, words", [
    ({"lo": 2.0, "hi": 1.0}, (13, 19), ["lower end 2 of the band is above its upper end 1"]),
    ({"step": 0.0}, (14, 16), ["step must be positive and finite, got 0"]),
])
def test_bad_run_time_parameters_are_located(program, params, line_col, words) -> None:
    with pytest.raises(BlockcError) as info:
        program.run(0.01, params=params)
    err = info.value
    assert (err.span.file, err.span.line, err.span.col) == ("arith.blk", *line_col), str(err)
    for w in words:
        assert w in err.message, err.message
