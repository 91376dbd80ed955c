"""The language's arithmetic in plain Python: the one definition of what each operator and
function of a diagram computes.

Each function gives IEEE results (inf, nan) where Python would raise (1.0/0.0 raises
ZeroDivisionError, math.sqrt(-1.0) ValueError), so that a diagram computes the same numbers when
the compiler folds its constants (`blockc.ir.ops`), when its generated module runs as plain Python
(NUMBA_DISABLE_JIT=1) and when numba compiles it: `blockc.runtime` compiles these same functions
for the kernels, except division and power, whose compiled forms are written for numba
(`blockc/runtime/core.py`) and compared with these on random inputs (tests).

numpy only, no numba: the front end folds with these and never loads numba.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["div_", "pow_", "sq_", "mod_", "sqrt_", "exp_", "log_", "log10_", "asin_", "acos_",
           "sin_", "cos_", "tan_", "sinh_", "cosh_", "floor_", "ceil_", "sign_", "clamp_",
           "min_", "max_", "wrap_", "deadband_", "quant_"]


def div_(a: float, b: float) -> float:
    """a / b as compiled code computes it (IEEE): Python raises ZeroDivisionError instead."""
    if b == 0.0:
        if a == 0.0 or a != a:
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)
    return a / b


def _odd_whole(b: float) -> bool:
    """b is an odd whole number (np.floor, not math.floor: b may be infinite)."""
    return b == float(np.floor(b)) and 0.5 * b != float(np.floor(0.5 * b))


def pow_(a: float, b: float) -> float:
    """a**b as compiled code computes it: Python raises where IEEE gives inf or nan."""
    try:
        return a**b if not (a < 0.0 and b != float(np.floor(b))) else math.nan
    except ZeroDivisionError:  # (+-0.0) ** negative: IEEE's pole, signed by an odd whole b
        return math.copysign(math.inf, a) if _odd_whole(b) else math.inf
    except OverflowError:  # (a < 0.0 here only with a whole b)
        return -math.inf if a < 0.0 and _odd_whole(b) else math.inf


def sq_(a: float) -> float:
    """a^2, the commonest power: a product, not a call to pow (the same correctly rounded
    result, several times faster; an overflow is inf in both modes)."""
    return a * a


def mod_(a: float, b: float) -> float:
    """Remainder with the sign of the divisor (a - b*floor(a/b)); nan for b = 0."""
    if b == 0.0:
        return math.nan
    return a - b * float(np.floor(a / b))


def sqrt_(x: float) -> float:
    return math.sqrt(x) if x >= 0.0 else math.nan


def exp_(x: float) -> float:
    return math.exp(x) if x < 709.78 else math.inf


def log_(x: float) -> float:
    if x > 0.0:
        return math.log(x)
    return -math.inf if x == 0.0 else math.nan


def log10_(x: float) -> float:
    if x > 0.0:
        return math.log10(x)
    return -math.inf if x == 0.0 else math.nan


def asin_(x: float) -> float:
    return math.asin(x) if -1.0 <= x <= 1.0 else math.nan


def acos_(x: float) -> float:
    return math.acos(x) if -1.0 <= x <= 1.0 else math.nan


def sin_(x: float) -> float:
    return math.sin(x) if math.isfinite(x) else math.nan


def cos_(x: float) -> float:
    return math.cos(x) if math.isfinite(x) else math.nan


def tan_(x: float) -> float:
    return math.tan(x) if math.isfinite(x) else math.nan


def sinh_(x: float) -> float:
    if abs(x) > 710.0:
        return math.copysign(math.inf, x)
    return math.sinh(x)


def cosh_(x: float) -> float:
    return math.cosh(x) if abs(x) <= 710.0 else math.inf


def floor_(x: float) -> float:
    # np.floor keeps a float (math.floor returns an integer, which overflows when compiled);
    # float() makes it a Python float in plain-Python mode, free of numpy's warnings.
    return float(np.floor(x))


def ceil_(x: float) -> float:
    return float(np.ceil(x))


def sign_(x: float) -> float:
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return x  # 0.0, -0.0 or nan


def clamp_(x: float, lo: float, hi: float) -> float:
    """Saturate; nan passes through (so a fault is not hidden by a limit)."""
    if x < lo:
        return lo
    if x > hi:
        return hi
    return x


def min_(a: float, b: float) -> float:
    return a if a <= b or b != b else b


def max_(a: float, b: float) -> float:
    return a if a >= b or b != b else b


def wrap_(x: float, lo: float, hi: float) -> float:
    """x moved by a whole number of periods (hi - lo) into [lo, hi); an x already there is
    returned unchanged. nan when the interval is empty (hi <= lo, or a bound is nan), when x is
    not finite, or when x is outside an interval of infinite width (no period to wrap by)."""
    if lo <= x < hi:
        return x
    w = hi - lo
    if not (w > 0.0 and math.isfinite(w) and math.isfinite(x)):
        return math.nan
    # np.fmod is exact (the IEEE remainder of the rounded operands, no rounding of its own), so
    # the only rounding is in x - lo: floor-based a - w*floor(a/w) can be off by a whole period
    # when a/w rounds to an integer. math.fmod is not available compiled, and its Python
    # version raises where np.fmod gives nan; every argument here is finite and w > 0.
    a = x - lo
    if -w < a < 2.0 * w:  # within a period of the interval, as an angle's sum or difference is
        # fmod's value, without the call: a itself, or a - w, which is exact for a in [w, 2w]
        # (Sterbenz). fmod is a library call (17 ns: bench/mathlib.py); this is a subtraction.
        r = a - w if a >= w else a
    elif math.isfinite(a):
        r = float(np.fmod(a, w))
    else:  # x - lo overflowed: reduce both ends first (each remainder is exact, |r| < 2w)
        r = float(np.fmod(x, w)) - float(np.fmod(lo, w))
        if not math.isfinite(r):
            return math.nan
        r = float(np.fmod(r, w))
    if r < 0.0:
        r += w
    y = lo + r
    # r + w and lo + r can round up to the period's end; hi is the same point as lo modulo
    # the period, and lo keeps the result inside [lo, hi).
    return y if y < hi else lo


def deadband_(u: float, lo: float, hi: float) -> float:
    """0 inside [lo, hi], u - hi above it, u - lo below it (continuous); nan passes through."""
    if u > hi:
        return u - hi
    if u < lo:
        return u - lo
    return 0.0 if u == u else u


# Beyond |u/step| >= 2**50 the floats around u are more than step/8 apart: u is returned as is.
# Below it, q = step*n for a whole n with |n| <= 2**50, and q/step rounds back to within 0.25 of
# n (two roundings of relative size 2**-53 each), so QUANT(QUANT(u)) == QUANT(u) in both cases.
_QUANT_LIMIT = 2.0**50


def quant_(u: float, step: float) -> float:
    """The multiple of step nearest to u, ties to the even multiple (IEEE round half to even,
    decided on the computed u/step). u is returned unchanged when it is not finite or when
    |u/step| >= 2**50; nan for a step that is not positive and finite (the block checks it)."""
    if not (step > 0.0 and step < math.inf):
        return math.nan
    r = u / step
    if not abs(r) < _QUANT_LIMIT:  # also nan and inf
        return u
    # np.rint rounds half to even and keeps a float (round() returns an int, which overflows
    # when compiled); float() makes it a Python float in plain-Python mode.
    return step * float(np.rint(r))
