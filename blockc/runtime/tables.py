"""Table look-up helpers (function generation): scalar code, no allocation per call.

A table lives in the kernel's one float64 array TD from offset `off`: a 1-D table as its n
breakpoints then its n values; a 2-D table as its nx breakpoints x, its ny breakpoints y, then z
row by row (z[i, j], the value at (x[i], y[j]), at off + nx + ny + i*ny + j).

The interval of an input on an axis is a pure function of the input (`interval`): 0 below the
first breakpoint, n-2 at or above the last, otherwise the last i with x[i] <= u. The blocks keep
the interval of the previous frame as an integer state and search from it (`interval_from`),
which gives the same interval, so the same value, in O(1) for the slowly varying inputs of a
10 kHz frame.

extrap: 0 holds the end values beyond the ends; 1 extends the end segments linearly, from the end
point (so that the extension is monotone where the table is).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._jit import jit as _jit

__all__ = ["PYTHON_IMPLS", "interval", "interval_from", "tab1_", "tab1c_", "tab2_", "tab2c_"]

# The pieces the look-ups are made of are inlined into them by numba: calls between compiled
# functions are not inlined by LLVM here, and a TAB1 look-up made of five calls took about 30 ns
# against 6 ns inlined (a slow sweep over 200 breakpoints). Plain Python (NUMBA_DISABLE_JIT=1)
# runs the same functions as they are written.
_piece = njit(cache=True, nogil=True, inline="always")


@_piece
def _bisect(td: np.ndarray, off: int, lo: int, hi: int, u: float) -> int:
    """The interval of u between breakpoints lo and hi (x[lo] <= u < x[hi]) by bisection."""
    while hi - lo > 1:
        mid = (lo + hi) >> 1
        if td[off + mid] <= u:
            lo = mid
        else:
            hi = mid
    return lo


@_piece
def interval(td: np.ndarray, off: int, n: int, u: float) -> int:
    """Interval of u in breakpoints td[off:off+n] by binary search (0 for a nan)."""
    return _bisect(td, off, 0, n - 1, u)


@_piece
def interval_from(td: np.ndarray, off: int, n: int, u: float, i: int) -> int:
    """The interval `interval` gives, searched from the previous interval i.

    The same interval and its neighbours cost one or two comparisons; a bigger jump falls back to
    a binary search of the side the input moved to. A nan input keeps i (its value is nan).
    """
    last = n - 2
    if u != u:
        return i
    if i < 0 or i > last:  # never written by anything else; guards the reads below all the same
        i = 0
    if u >= td[off + i]:
        if i == last or u < td[off + i + 1]:
            return i
        i += 1  # u >= x[i+1]: one up?
        if i == last or u < td[off + i + 1]:
            return i
        lo = i + 1  # x[lo] <= u; the answer is below hi
        hi = n - 1
    else:
        if i == 0:
            return 0  # below the first breakpoint
        i -= 1  # one down?
        if i == 0 or u >= td[off + i]:
            return i
        lo = 0
        hi = i  # x[hi] > u
    return _bisect(td, off, lo, hi, u)


@_piece
def _axis(td: np.ndarray, off: int, n: int, u: float, i: int,
          extrap: int) -> tuple[int, int, float]:
    """(a, b, t): the value at u is v[a] + (v[b] - v[a])*t for the values v on this axis.

    t is 0 at a breakpoint and at a clamped end (then only v[a] is read), in [0, 1) inside the
    table, and negative when extrapolating: below the table from the first point towards the
    second, above it from the last point towards the one before.
    """
    # float(): in plain Python an element of TD is a numpy scalar, whose overflow to inf (a
    # huge u) warns; a Python float does not. Compiled, it is a no-op.
    # i is u's interval (any interval for a nan u): above the first, x[0] < x[i] <= u; below
    # the last, u < x[i+1] < x[n-1]. So only the end intervals compare u with the ends: the
    # comparisons (and the end breakpoints held in registers across every look-up of a frame)
    # cost the kernel a register spill on its critical path (spring_pi 7% slower).
    if i == 0:
        x0 = float(td[off])
        if u <= x0:
            if extrap == 0 or u == x0:
                return 0, 0, 0.0
            return 0, 1, (u - x0) / (float(td[off + 1]) - x0)
    if i == n - 2:
        xn = float(td[off + n - 1])
        if u >= xn:
            if extrap == 0 or u == xn:
                return n - 1, n - 1, 0.0
            return n - 1, n - 2, (u - xn) / (float(td[off + n - 2]) - xn)
    xa = float(td[off + i])
    # Breakpoints strictly increase, so the divisor is never 0 (no ZeroDivisionError in Python).
    return i, i + 1, (u - xa) / (float(td[off + i + 1]) - xa)


@_piece
def _lerp(va: float, vb: float, t: float) -> float:
    """va + (vb - va)*t, exactly va at t = 0, and within [va, vb] for 0 < t < 1.

    The formula can overshoot vb by an ulp near the end of a segment, which would make a table of
    increasing values decrease at the next breakpoint (exactly vb): the clamp keeps interpolation
    monotone on monotone data. A nan t (a nan input) gives nan.
    """
    if t == 0.0:
        return va
    v = va + (vb - va) * t
    if t > 0.0:
        if va <= vb:
            if v > vb:
                return vb
            if v < va:
                return va
        else:
            if v < vb:
                return vb
            if v > va:
                return va
    return v


@_piece
def _at1(td: np.ndarray, off: int, n: int, u: float, i: int, extrap: int) -> float:
    a, b, t = _axis(td, off, n, u, i, extrap)
    return _lerp(float(td[off + n + a]), float(td[off + n + b]), t)


@_piece
def _at2(td: np.ndarray, off: int, nx: int, ny: int, u1: float, u2: float, i: int, j: int,
         extrap: int) -> float:
    """Bilinear: along y on the two rows of the x interval, then along x between them."""
    a, b, tx = _axis(td, off, nx, u1, i, extrap)
    c, d, ty = _axis(td, off + nx, ny, u2, j, extrap)
    zo = off + nx + ny
    za = _lerp(float(td[zo + a * ny + c]), float(td[zo + a * ny + d]), ty)
    if tx == 0.0:
        return za  # on a breakpoint of x (or clamped): row b is not needed
    zb = _lerp(float(td[zo + b * ny + c]), float(td[zo + b * ny + d]), ty)
    return _lerp(za, zb, tx)


@_jit
def tab1_(td: np.ndarray, off: int, n: int, u: float, extrap: int) -> float:
    """1-D look-up with a binary search (no state): breakpoints td[off:off+n], values after."""
    return _at1(td, off, n, u, interval(td, off, n, u), extrap)


@_jit
def tab1c_(td: np.ndarray, off: int, n: int, u: float, i: int,
           extrap: int) -> tuple[float, int]:
    """1-D look-up searched from the previous interval i: (value, interval)."""
    i = interval_from(td, off, n, u, i)
    return _at1(td, off, n, u, i, extrap), i


@_jit
def tab2_(td: np.ndarray, off: int, nx: int, ny: int, u1: float, u2: float,
          extrap: int) -> float:
    """2-D bilinear look-up with binary searches (no state)."""
    i = interval(td, off, nx, u1)
    j = interval(td, off + nx, ny, u2)
    return _at2(td, off, nx, ny, u1, u2, i, j, extrap)


@_jit
def tab2c_(td: np.ndarray, off: int, nx: int, ny: int, u1: float, u2: float, i: int, j: int,
           extrap: int) -> tuple[float, int, int]:
    """2-D bilinear look-up searched from the previous intervals (i on x, j on y):
    (value, i, j)."""
    i = interval_from(td, off, nx, u1, i)
    j = interval_from(td, off + nx, ny, u2, j)
    return _at2(td, off, nx, ny, u1, u2, i, j, extrap), i, j


PYTHON_IMPLS: dict = {}
