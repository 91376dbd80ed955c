"""The shared helpers give the same numbers compiled and as plain Python, for any input."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st

from blockc import runtime as rt

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
UNARY = ["sqrt_", "exp_", "log_", "log10_", "asin_", "acos_", "sin_", "cos_", "tan_", "sinh_",
         "cosh_", "floor_", "ceil_", "sign_"]
BINARY = ["div_", "pow_", "mod_", "min_", "max_"]


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@settings(max_examples=300, deadline=None)
@given(x=floats)
def test_unary_helpers_agree_compiled_and_python(x: float) -> None:
    for name in UNARY:
        fn = getattr(rt, name)
        assert same(fn(x), rt.python_impl(name)(x)), (name, x)


@settings(max_examples=300, deadline=None)
@given(a=floats, b=floats)
@example(a=-0.0, b=-1.0)  # (a pole: -inf, the sign of the zero, for an odd whole exponent)
@example(a=-0.0, b=-2.0)
@example(a=-0.0, b=-0.5)
def test_binary_helpers_agree_compiled_and_python(a: float, b: float) -> None:
    for name in BINARY:
        fn = getattr(rt, name)
        assert same(fn(a, b), rt.python_impl(name)(a, b)), (name, a, b)


def test_helpers_never_raise_where_python_would() -> None:
    py = rt.python_impl
    assert py("div_")(1.0, 0.0) == math.inf and py("div_")(-1.0, 0.0) == -math.inf
    assert math.isnan(py("div_")(0.0, 0.0))
    assert math.isnan(py("sqrt_")(-1.0)) and py("log_")(0.0) == -math.inf
    assert py("exp_")(1000.0) == math.inf and math.isnan(py("sin_")(math.inf))
    assert py("pow_")(10.0, 400.0) == math.inf and py("pow_")(-10.0, 401.0) == -math.inf
    assert py("pow_")(0.0, -1.0) == math.inf and py("mod_")(-1.0, 3.0) == 2.0
    assert py("pow_")(-0.0, -3.0) == -math.inf and py("pow_")(-0.0, -2.0) == math.inf
    assert py("pow_")(-0.0, -0.5) == math.inf


@settings(max_examples=200, deadline=None)
@given(lo=st.floats(-1e6, 1e6), width=st.floats(0, 1e6), x=floats)
def test_clamp_stays_within_bounds_and_passes_nan(lo: float, width: float, x: float) -> None:
    hi = lo + width
    y = rt.clamp_(x, lo, hi)
    if math.isnan(x):
        assert math.isnan(y)
    else:
        assert lo <= y <= hi
        assert y == x or x < lo or x > hi


@settings(max_examples=200, deadline=None)
@given(xs=st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=12, unique=True),
       data=st.data())
def test_tab1_goes_through_breakpoints_and_matches_np_interp(xs: list[float], data) -> None:
    x = np.sort(np.array(xs))
    if np.any(np.diff(x) < 1e-6):
        return
    y = np.array(data.draw(st.lists(st.floats(-1e3, 1e3), min_size=len(x), max_size=len(x))))
    td = np.concatenate([x, y])
    for i in range(len(x)):
        assert rt.tab1_(td, 0, len(x), x[i], 0) == y[i]
    u = data.draw(st.floats(-2e3, 2e3))
    assert math.isclose(rt.tab1_(td, 0, len(x), u, 0), np.interp(u, x, y), rel_tol=1e-9,
                        abs_tol=1e-9)
    assert rt.tab1_(td, 0, len(x), u, 0) == rt.python_impl("tab1_")(td, 0, len(x), u, 0)
