"""The one decorator every runtime helper is compiled with, and numba's start-up made cheaper.

Every runtime module that uses numba imports this one first.
"""

import sys


def _skip_blas_probe() -> None:
    """Import numba's array math without its BLAS probe.

    At its first compilation or cache load numba imports `numba.np.arraymath`, which probes for
    BLAS by importing `scipy.linalg` when scipy is installed: 0.2 to 0.5 s of every warm start,
    for nothing blockc's kernels use. The probe's only effect is which inner loop numba's
    `np.correlate` and `np.convolve` use; `np.dot` and `np.linalg` check for BLAS themselves
    when they are compiled and are unaffected. So the probe is made to fail, once, unless scipy's
    linear algebra is already loaded (then it costs nothing).
    """
    if "numba.np.arraymath" in sys.modules or "scipy.linalg" in sys.modules:
        return
    sys.modules["scipy.linalg"] = None  # type: ignore[assignment]  # import fails: no probe
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        if "scipy.linalg" in sys.modules and sys.modules["scipy.linalg"] is None:
            del sys.modules["scipy.linalg"]


_skip_blas_probe()

from numba import njit  # noqa: E402  (after the probe is disarmed)

# error_model="numpy", as the kernels: a float division by zero gives inf or nan, as IEEE says,
# instead of a check and an exception (plain Python needs its own implementations for those).
jit = njit(cache=True, nogil=True, error_model="numpy")
# A helper of a loop whose every frame calls it: inlined into the loop in numba's IR (a call of
# another jit function is a real call, which a small system's frame pays for: runtime/parts.py)
inlined = njit(cache=True, nogil=True, error_model="numpy", inline="always")
