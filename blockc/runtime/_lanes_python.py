"""Lanes in plain Python (NUMBA_DISABLE_JIT=1): a numpy array of the instances' values, each
operation numpy's elementwise one, which is the same IEEE operation per lane as the compiled
vector instruction (runtime/_lanes_jit.py) and the scalar code. numpy's warnings about nan and
division by zero are silenced: IEEE's results are the language's."""

from __future__ import annotations

import numpy as np

from . import MODULES

__all__ = list(MODULES["lanes"])


def _quiet(fn):
    def wrapped(*args):
        with np.errstate(all="ignore"):
            return fn(*args)
    wrapped.__name__ = wrapped.__qualname__ = fn.__name__
    wrapped.__doc__ = fn.__doc__
    return wrapped


def wld_(arr, off, n):
    return np.array(arr[off:off + n])


def wst_(arr, off, v) -> None:
    arr[off:off + len(v)] = np.asarray(v != 0) if arr.dtype == np.bool_ else v


def wget_(v, i):
    if isinstance(v, np.ndarray):
        return bool(v[i]) if v.dtype == np.bool_ else float(v[i])
    return v


def wset_(v, i, x):
    out = v.copy()
    out[i] = x
    return out


def wsplat_(x, n):
    return np.full(n, x, dtype=np.bool_ if isinstance(x, bool | np.bool_) else np.float64)


def _f(x):
    return np.asarray(x, dtype=np.float64)


def _b(x):
    return np.asarray(x, dtype=np.bool_)


wadd_ = _quiet(lambda a, b: _f(a) + _f(b))
wsub_ = _quiet(lambda a, b: _f(a) - _f(b))
wmul_ = _quiet(lambda a, b: _f(a) * _f(b))
wdiv_ = _quiet(lambda a, b: np.divide(_f(a), _f(b)))
wneg_ = _quiet(lambda a: -_f(a))
wlt_ = _quiet(lambda a, b: _f(a) < _f(b))
wle_ = _quiet(lambda a, b: _f(a) <= _f(b))
wgt_ = _quiet(lambda a, b: _f(a) > _f(b))
wge_ = _quiet(lambda a, b: _f(a) >= _f(b))


def weq_(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a == b


def wne_(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a != b


def wand_(a, b):
    return _b(a) & _b(b)


def wor_(a, b):
    return _b(a) | _b(b)


def wnot_(a):
    return ~_b(a)


def wall_(m) -> bool:
    return bool(np.all(m))


def wany_(m) -> bool:
    return bool(np.any(m))


def wsel_(m, a, b):
    a, b = np.asarray(a), np.asarray(b)
    kind = np.float64 if np.float64 in (a.dtype, b.dtype) or a.dtype.kind == "f" else np.bool_
    return np.where(_b(m), a, b).astype(kind)


wabs_ = _quiet(lambda a: np.abs(_f(a)))
wsq_ = _quiet(lambda a: _f(a) * _f(a))
wfloor_ = _quiet(lambda a: np.floor(_f(a)))
wsqrt_ = _quiet(lambda a: np.where(_f(a) >= 0.0, np.sqrt(_f(a)), np.nan))


@_quiet
def wmin_(a, b):
    a, b = np.broadcast_arrays(_f(a), _f(b))
    return np.where((a <= b) | (b != b), a, b)


@_quiet
def wmax_(a, b):
    a, b = np.broadcast_arrays(_f(a), _f(b))
    return np.where((a >= b) | (b != b), a, b)


@_quiet
def wclamp_(x, lo, hi):
    x, lo, hi = np.broadcast_arrays(_f(x), _f(lo), _f(hi))
    return np.where(x < lo, lo, np.where(x > hi, hi, x))
