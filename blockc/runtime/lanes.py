"""The instances of a replicated subsystem as the lanes of a vector: what a for loop's
vectorized body (codegen/lanes.py) computes with.

A value of the loop body is one float64 (or boolean) per instance; compiled, it is one LLVM
vector `<n x double>` (`<n x i1>`), and each operation is the vector instruction that does the
scalar one on every lane at once: the same IEEE operation on the same operands, so every lane's
result is the scalar loop's bit for bit (no operation is fused or reordered: no fast-math flag
is set). An operation without a vector instruction (pow, exp, a table) is called lane by lane
(`wget_`, `wset_`).

Under NUMBA_DISABLE_JIT=1 every name is a plain-Python function of a numpy array of the lanes
(runtime/_lanes_python.py), computing the same per lane.
"""

from __future__ import annotations

import numba

from . import MODULES, _lanes_python

NAMES = MODULES["lanes"]

if numba.config.DISABLE_JIT:
    _impl = _lanes_python
else:
    from . import _lanes_jit as _impl

globals().update({name: getattr(_impl, name) for name in NAMES})
# (what runs with NUMBA_DISABLE_JIT=1, by name: runtime.python_impl)
PYTHON_IMPLS = {name: getattr(_lanes_python, name) for name in NAMES}

__all__ = ["NAMES", "PYTHON_IMPLS", *NAMES]
