"""What blockc takes, at most (docs/language.md, "Limits"), and the stack it takes it with.

Every limit is far above any real diagram and well below what would exhaust the machine or make
a check run for minutes; passing one is a located error (`LimitError`), never Python's own
RecursionError, OverflowError or MemoryError. The compiler's front end walks trees recursively:
a deep but legal input (a sum of thousands of terms, a long chain of subsystems) runs it again
on a thread with a deep stack (`deep`).
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable
from typing import TypeVar

from .errors import BlockcError

__all__ = ["MAX_BLOCKS", "MAX_FRAMES", "MAX_INSTANCES", "MAX_NESTING", "MAX_OPERATORS",
           "MAX_SUBSYSTEM_DEPTH", "MAX_TEXT_BYTES", "LimitError", "deep"]

MAX_TEXT_BYTES = 64 * 2**20  # a diagram, table, scenario or channel map file
MAX_NESTING = 500  # brackets inside brackets in one statement: calls, lists, parentheses
MAX_OPERATORS = 10_000  # operators in one statement (a sum of 10,001 terms has 10,000)
MAX_SUBSYSTEM_DEPTH = 2_000  # subsystems inside subsystems
MAX_BLOCKS = 100_000  # blocks of an elaborated diagram (the engine has about 1,100)
MAX_INSTANCES = 4096  # instances of one for loop
# frames of a run, or of a task's period or offset: frame numbers stay exact integers as floats
# (t = k h) and far inside the kernel's 64-bit arithmetic
MAX_FRAMES = 2**53

_STACK_BYTES = 1 << 30  # reserved, not used: only what the recursion touches is allocated
_RECURSION = 1_000_000

T = TypeVar("T")


class LimitError(BlockcError):
    """A limit above was passed: the work stops at once (nothing after it can be trusted to
    finish in reasonable time), with the message at the place that passed it."""


def deep(fn: Callable[[], T]) -> T:
    """fn(); if it recursed deeper than Python's default stack allows, fn() again on a thread
    with a deep stack (inputs within the limits fit it)."""
    try:
        return fn()
    except RecursionError:
        pass
    out: dict[str, object] = {}

    def work() -> None:
        try:
            out["value"] = fn()
        except BaseException as exc:  # brought back to the caller's thread
            out["error"] = exc

    limit = sys.getrecursionlimit()
    size = threading.stack_size(_STACK_BYTES)
    sys.setrecursionlimit(_RECURSION)
    try:
        worker = threading.Thread(target=work, name="blockc-deep", daemon=True)
        worker.start()
        worker.join()
    finally:
        threading.stack_size(size)
        sys.setrecursionlimit(limit)
    if "error" in out:
        error = out["error"]
        if isinstance(error, RecursionError):
            raise LimitError("the input nests too deeply for blockc (docs/language.md, "
                             "\"Limits\")") from None
        raise error  # type: ignore[misc]
    return out["value"]  # type: ignore[return-value]
