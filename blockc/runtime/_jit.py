"""The one decorator every runtime helper is compiled with, numba's start-up made cheaper, and
numba's cache of blockc's own functions kept valid.

Every module of blockc that compiles with numba imports this one first.
"""

import os
import sys

from ..version import build_id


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


def _stamp_blockcs_functions_with_its_build() -> None:
    """numba keeps a cached function's machine code while the function's own file is unchanged
    (its stamp is a hash of that file), but the machine code holds what the function calls from
    other files: the parts loops inline runtime/parts.py's frame, the table look-ups call
    core's helpers. After an edit of such a file (a checkout of another commit, a fix) the
    caller would run the old code without a word. So a function of blockc's own package is
    stamped with the hash of all of blockc's code (version.build_id, which the kernels' cache
    keys hold already): any edit recompiles it on its first use. numba's own places for the
    cache are kept (NUMBA_CACHE_DIR, beside the sources, the user's cache directory);
    everything else numba caches is left to numba's rule."""
    from numba.core import caching

    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__))) + os.sep

    class BuildStamped:
        def get_source_stamp(self):
            return build_id()

        @classmethod
        def from_function(cls, py_func, py_file):
            if not os.path.abspath(py_file).startswith(package):
                return None  # (not blockc's: numba's own locators)
            return super().from_function(py_func, py_file)

    caching.CacheImpl._locator_classes[:0] = [
        type(f"Blockc{base.__name__}", (BuildStamped, base), {})
        for base in (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
                     caching.UserWideCacheLocator)]


_skip_blas_probe()
_stamp_blockcs_functions_with_its_build()

from numba import njit  # noqa: E402  (after the probe is disarmed)

# error_model="numpy", as the kernels: a float division by zero gives inf or nan, as IEEE says,
# instead of a check and an exception (plain Python needs its own implementations for those).
jit = njit(cache=True, nogil=True, error_model="numpy")
# A helper of a loop whose every frame calls it: inlined into the loop in numba's IR (a call of
# another jit function is a real call, which a small system's frame pays for: runtime/parts.py)
inlined = njit(cache=True, nogil=True, error_model="numpy", inline="always")
