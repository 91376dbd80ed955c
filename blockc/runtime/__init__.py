"""Helpers called by generated frame functions, compiled once and shared by every program.

Each helper gives IEEE results (inf, nan) instead of raising, so that a diagram computes the same
numbers compiled by numba and run as plain Python (NUMBA_DISABLE_JIT=1): in Python, 1.0/0.0 raises
ZeroDivisionError and math.sqrt(-1.0) raises ValueError, while compiled code returns inf and nan.
A non-finite state is then caught by the run loop and reported with the block that produced it.

One module per family of helpers; each lists the names generated code may import in `HELPERS`
(and, where the plain-Python implementation differs from the compiled one, `PYTHON_IMPLS`).
"""

from __future__ import annotations

from types import ModuleType

from . import core, signals, tables
from .core import FUNCTIONS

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
