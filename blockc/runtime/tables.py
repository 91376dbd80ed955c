"""Table look-up helpers (function generation): scalar code, no allocation per call."""

from __future__ import annotations

from ._jit import jit as _jit

__all__ = ["HELPERS", "PYTHON_IMPLS"]


@_jit
def tab1_(td, off: int, n: int, u: float, extrap: int) -> float:
    """Interpolate in breakpoints td[off:off+n] with values td[off+n:off+2n].

    extrap: 0 holds the end values, 1 extends the end segments linearly. Binary search: no
    allocation, unlike np.interp inside compiled code.
    """
    x0 = td[off]
    xn = td[off + n - 1]
    if u != u:
        return u
    if u <= x0:
        if extrap == 0 or u == x0:
            return td[off + n]
        i = 0
    elif u >= xn:
        if extrap == 0 or u == xn:
            return td[off + 2 * n - 1]
        i = n - 2
    else:
        lo = 0
        hi = n - 1
        while hi - lo > 1:
            mid = (lo + hi) >> 1
            if td[off + mid] <= u:
                lo = mid
            else:
                hi = mid
        i = lo
    xa = td[off + i]
    xb = td[off + i + 1]
    ya = td[off + n + i]
    yb = td[off + n + i + 1]
    return ya + (yb - ya) * (u - xa) / (xb - xa)


HELPERS = ("tab1_",)
PYTHON_IMPLS: dict = {}
