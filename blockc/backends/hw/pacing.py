"""The frame clock of a real-time run, inside compiled code (docs/io.md, "Real time").

Each frame waits for its absolute deadline on CLOCK_MONOTONIC: `clock_nanosleep(TIMER_ABSTIME)`
until SPIN ns before it (the sleep's own wake-up jitter is tens of microseconds), then a spin on
`clock_gettime` to the deadline. Spinning the whole period instead would, at SCHED_FIFO, run
into the kernel's real-time throttling (docs/io.md, "Real time").

numba calls libc directly (ExternalFunction); the timespec lives in two words of the link's IO
array, so nothing is allocated per frame.
"""

from __future__ import annotations

import ctypes.util
import time
from collections.abc import Callable

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types

from ...runtime import _jit  # noqa: F401  (before any cached function: see _jit.py)

__all__ = ["CLOCK_AT", "Countdown", "now_ns", "sleep_until"]

llvm.load_library_permanently(ctypes.util.find_library("c"))
_clock_gettime = types.ExternalFunction("clock_gettime", types.int32(types.int32, types.voidptr))
_clock_nanosleep = types.ExternalFunction(
    "clock_nanosleep", types.int32(types.int32, types.int32, types.voidptr, types.voidptr))
_MONOTONIC = 1
_ABSTIME = 1
CLOCK_AT = 62  # IO[62:64]: the timespec {tv_sec, tv_nsec}
_BILLION = 1_000_000_000

_piece = njit(cache=True, nogil=True, inline="always")


@_piece
def now_ns(IO) -> int:
    """CLOCK_MONOTONIC in nanoseconds."""
    _clock_gettime(np.int32(_MONOTONIC), IO[CLOCK_AT:].ctypes.data)
    return IO[CLOCK_AT] * _BILLION + IO[CLOCK_AT + 1]


@_piece
def sleep_until(IO, deadline: int, spin: int) -> int:
    """Sleep until `spin` ns before `deadline`, spin up to it; the time of waking (ns)."""
    t = now_ns(IO)
    if deadline - t > spin:
        wake = deadline - spin
        IO[CLOCK_AT] = wake // _BILLION
        IO[CLOCK_AT + 1] = wake % _BILLION
        # a signal (EINTR) ends the sleep early: the spin below still waits for the deadline
        _clock_nanosleep(np.int32(_MONOTONIC), np.int32(_ABSTIME), IO[CLOCK_AT:].ctypes.data, 0)
        t = now_ns(IO)
    while t < deadline:
        t = now_ns(IO)
    return t


class Countdown:
    """Calls `waiting(seconds left)` at once, then when a whole second more has passed."""

    def __init__(self, deadline: float, waiting: Callable[[float], None] | None) -> None:
        self.deadline, self.waiting, self.last = deadline, waiting, None

    def __call__(self) -> None:
        if self.waiting is None:
            return
        left = max(0.0, self.deadline - time.monotonic())
        if self.last is None or self.last - left >= 1.0:
            self.waiting(left)
            self.last = left
