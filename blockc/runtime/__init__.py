"""Helpers called by generated frame functions, compiled once and shared by every program.

Each helper gives IEEE results (inf, nan) instead of raising, so that a diagram computes the same
numbers compiled by numba and run as plain Python (NUMBA_DISABLE_JIT=1): in Python, 1.0/0.0 raises
ZeroDivisionError and math.sqrt(-1.0) raises ValueError, while compiled code returns inf and nan.
A non-finite state is then caught by the run loop and reported with the block that produced it.

One module per family of helpers; each lists the names generated code may import in `HELPERS`
(and, where the plain-Python implementation differs from the compiled one, `PYTHON_IMPLS`).
"""

from __future__ import annotations

import sys
from types import ModuleType

from . import core, signals, tables
from .core import FUNCTIONS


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

__all__ = ["HELPERS", "FUNCTIONS", "python_impl", "helper_module"]

_MODULES: tuple[ModuleType, ...] = (core, tables, signals)
HELPERS: tuple[str, ...] = tuple(name for m in _MODULES for name in m.HELPERS)
for _m in _MODULES:  # generated modules import every helper from this package
    for _name in _m.HELPERS:
        globals()[_name] = getattr(_m, _name)


def helper_module(name: str) -> ModuleType:
    for m in _MODULES:
        if name in m.HELPERS:
            return m
    raise KeyError(name)


def python_impl(name: str):
    """The plain-Python implementation of a helper (what runs with NUMBA_DISABLE_JIT=1)."""
    m = helper_module(name)
    if name in m.PYTHON_IMPLS:
        return m.PYTHON_IMPLS[name]
    fn = getattr(m, name)
    return getattr(fn, "py_func", fn)
