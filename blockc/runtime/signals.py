"""Helpers for signal sources: the noise generator of NOISE.

numpy's and numba's random generators are different algorithms with different streams, so a run
that used np.random would give other numbers compiled than as plain Python (NUMBA_DISABLE_JIT=1).
NOISE uses its own small generator instead, splitmix64 (Steele, Lea and Flood, "Fast splittable
pseudorandom number generators", OOPSLA 2014; the reference C code is Vigna's splitmix64.c): the
state is a 64-bit counter advanced by a fixed odd constant, and each output is a bijective mix of
the counter. It passes BigCrush, needs one integer of state per block, and every operation is an
unsigned 64-bit add, xor, shift or multiply, which both modes compute exactly:

- compiled, on numba's uint64 (wrapping arithmetic). Every constant is a uint64, because numba
  turns a mix of uint64 and int64 operands into float64;
- as plain Python, on Python integers masked to 64 bits (`PYTHON_IMPLS`): numpy's uint64 scalars
  would give the same numbers, but warn on every wrapping multiply and are slow.

A state is a uint64 compiled and a Python int in [0, 2^64) in plain Python. Because it is a
counter, a stream's state after n draws is its seed's start plus n steps: `noise_rebase_` moves
it to another seed's stream at the same count (a run that goes on from a saved state with
another seed draws what that seed draws there).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ._jit import jit as _jit

__all__ = ["PYTHON_IMPLS", "mix64", "noise_seed_", "noise_next_", "noise_rebase_",
           "noise_uniform_", "noise_gauss_"]

_MASK = (1 << 64) - 1
_GAMMA_INT = 0x9E3779B97F4A7C15  # 2^64 / golden ratio, odd: the counter's increment
_M1_INT = 0xBF58476D1CE4E5B9
_M2_INT = 0x94D049BB133111EB
_SEED_SALT_INT = 0xD1B54A32D192ED03  # keeps seed 0 away from the fixed point mix64(0) = 0

_GAMMA = np.uint64(_GAMMA_INT)
_M1 = np.uint64(_M1_INT)
_M2 = np.uint64(_M2_INT)
_SEED_SALT = np.uint64(_SEED_SALT_INT)
_S27 = np.uint64(27)
_S30 = np.uint64(30)
_S31 = np.uint64(31)
_S11 = np.uint64(11)
_UNIT = 1.0 / 9007199254740992.0  # 2^-53: the top 53 bits of a draw -> [0, 1), exactly
_TWO_PI = 6.283185307179586


# ---- compiled (uint64)

@_jit
def _mix64_c(z):
    z = np.uint64(z)  # an int64 argument (a call from Python) is reinterpreted, not converted
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


@_jit
def _noise_seed_c(seed: float, key: int):
    # The seed is a whole number below 2^53 (checked by NOISE), so the float converts exactly.
    s = np.uint64(np.int64(seed))
    return _mix64_c(_mix64_c(s ^ _SEED_SALT) ^ np.uint64(key))


@_jit
def _noise_next_c(s, n: int):
    return np.uint64(s) + np.uint64(n) * _GAMMA


@_jit
def _noise_rebase_c(s, start, new_start):
    # the counter's draws so far (s - start) counted from another seed's start
    return np.uint64(new_start) + (np.uint64(s) - np.uint64(start))


@_jit
def _noise_uniform_c(s) -> float:
    return float(_mix64_c(s) >> _S11) * _UNIT


@_jit
def _noise_gauss_c(s) -> float:
    # Box-Muller from the draws of counters s and s + gamma (the block advances by two): the
    # first uniform is taken as 1 - u in (0, 1], so the logarithm is finite.
    u1 = 1.0 - float(_mix64_c(s) >> _S11) * _UNIT
    u2 = float(_mix64_c(np.uint64(s) + _GAMMA) >> _S11) * _UNIT
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


# ---- plain Python (ints masked to 64 bits): the same numbers

def _mix64_py(z: int) -> int:
    z = int(z) & _MASK
    z = ((z ^ (z >> 30)) * _M1_INT) & _MASK
    z = ((z ^ (z >> 27)) * _M2_INT) & _MASK
    return z ^ (z >> 31)


def _noise_seed_py(seed: float, key: int) -> int:
    s = int(seed) & _MASK
    return _mix64_py(_mix64_py(s ^ _SEED_SALT_INT) ^ (int(key) & _MASK))  # key: np.int64 of TI


def _noise_next_py(s: int, n: int) -> int:
    return (int(s) + n * _GAMMA_INT) & _MASK


def _noise_rebase_py(s: int, start: int, new_start: int) -> int:
    return (int(new_start) + int(s) - int(start)) & _MASK


def _noise_uniform_py(s: int) -> float:
    return (_mix64_py(s) >> 11) * _UNIT


def _noise_gauss_py(s: int) -> float:
    u1 = 1.0 - (_mix64_py(s) >> 11) * _UNIT
    u2 = (_mix64_py(int(s) + _GAMMA_INT) >> 11) * _UNIT
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(_TWO_PI * u2)


# Generated code imports these names: the compiled versions, or the Python ones when numba is
# disabled (the compiled functions' own source would run on numpy uint64 scalars).
_PY = numba.config.DISABLE_JIT
noise_seed_ = _noise_seed_py if _PY else _noise_seed_c
noise_next_ = _noise_next_py if _PY else _noise_next_c
noise_rebase_ = _noise_rebase_py if _PY else _noise_rebase_c
noise_uniform_ = _noise_uniform_py if _PY else _noise_uniform_c
noise_gauss_ = _noise_gauss_py if _PY else _noise_gauss_c
mix64 = _mix64_py if _PY else _mix64_c

PYTHON_IMPLS: dict = {
    "noise_seed_": _noise_seed_py,
    "noise_next_": _noise_next_py,
    "noise_rebase_": _noise_rebase_py,
    "noise_uniform_": _noise_uniform_py,
    "noise_gauss_": _noise_gauss_py,
}
