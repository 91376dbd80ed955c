"""Arithmetic helpers of the kernels: the language's arithmetic (`blockc.ir.ieee`) compiled,
and the reductions over the instances of a replicated signal.

The scalar functions are ieee's own, compiled by numba; division and power have compiled forms
of their own here (IEEE under numba's numpy error model needs no branch for a division by zero,
and compiled code cannot catch Python's exceptions where ieee's power does), with the same
results (tests compare them on random inputs). Under NUMBA_DISABLE_JIT=1 every name is ieee's
plain function.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..ir import ieee
from ._jit import jit as _jit

__all__ = ["PYTHON_IMPLS", "div_", "pow_", "sq_", "mod_", "sqrt_", "exp_", "log_", "log10_",
           "asin_", "acos_", "sin_", "cos_", "tan_", "sinh_", "cosh_", "floor_", "ceil_", "sign_",
           "clamp_", "min_", "max_", "wrap_", "deadband_", "quant_", "vsum_", "vmean_", "vmin_",
           "vmax_"]


@_jit
def _div_compiled(a: float, b: float) -> float:
    return a / b  # IEEE under the numpy error model: no branch, no exception


@_jit
def _pow_compiled(a: float, b: float) -> float:
    if a < 0.0 and b != np.floor(b):
        return math.nan  # Python would give a complex number
    return a**b


div_ = ieee.div_ if numba.config.DISABLE_JIT else _div_compiled
pow_ = ieee.pow_ if numba.config.DISABLE_JIT else _pow_compiled

sq_ = _jit(ieee.sq_)
mod_ = _jit(ieee.mod_)
sqrt_ = _jit(ieee.sqrt_)
exp_ = _jit(ieee.exp_)
log_ = _jit(ieee.log_)
log10_ = _jit(ieee.log10_)
asin_ = _jit(ieee.asin_)
acos_ = _jit(ieee.acos_)
sin_ = _jit(ieee.sin_)
cos_ = _jit(ieee.cos_)
tan_ = _jit(ieee.tan_)
sinh_ = _jit(ieee.sinh_)
cosh_ = _jit(ieee.cosh_)
floor_ = _jit(ieee.floor_)
ceil_ = _jit(ieee.ceil_)
sign_ = _jit(ieee.sign_)
clamp_ = _jit(ieee.clamp_)
min_ = _jit(ieee.min_)
max_ = _jit(ieee.max_)
wrap_ = _jit(ieee.wrap_)
deadband_ = _jit(ieee.deadband_)
quant_ = _jit(ieee.quant_)


# ---- reductions over the instances of a replicated signal, in index order: the same
# operations, in the same order, as the unrolled expression ((a + b) + c) + d.

@_jit
def vsum_(a) -> float:
    acc = a[0] * 1.0
    for j in range(1, a.shape[0]):
        acc = acc + a[j]
    return acc


@_jit
def vmean_(a) -> float:
    return vsum_(a) / float(a.shape[0])


@_jit
def vmin_(a) -> float:
    acc = a[0] * 1.0
    for j in range(1, a.shape[0]):
        acc = min_(acc, a[j])
    return acc


@_jit
def vmax_(a) -> float:
    acc = a[0] * 1.0
    for j in range(1, a.shape[0]):
        acc = max_(acc, a[j])
    return acc


# Helpers whose plain-Python implementation is not the compiled function's own source.
PYTHON_IMPLS = {"pow_": ieee.pow_, "div_": ieee.div_}
