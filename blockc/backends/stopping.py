"""Ending a run at a frame boundary on Ctrl-C or SIGTERM, on every backend.

A kernel runs in a worker thread (it releases the GIL), so the main thread stays free to take
signals: the handler only asks the backend to stop (the sim backend's flag, a link's stop word),
and the kernel ends at its next frame boundary with the log up to there. Nothing is lost and no
frame is cut in half. Off the main thread (where Python delivers no signals) the work simply
runs.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

__all__ = ["Stoppable", "map_stoppable", "run_stoppable"]

T = TypeVar("T")
R = TypeVar("R")
_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@dataclass
class Stoppable(Generic[T]):
    """What the worker brought back: its value or the exception it raised, and the signal that
    asked it to stop (if one did)."""

    value: T | None = None
    error: BaseException | None = None
    signal: str | None = None  # "SIGINT", "SIGTERM"

    def get(self) -> T:
        """The value, or the worker's exception raised here."""
        if self.error is not None:
            raise self.error
        return self.value  # type: ignore[return-value]


def run_stoppable(work: Callable[[], T], stop: Callable[[], None],
                  tick: Callable[[float], None] | None = None) -> Stoppable[T]:
    """`work()` in a worker thread; SIGINT and SIGTERM call `stop()` (once each: the run ends at
    its next frame boundary) and are recorded in the outcome. `tick(seconds since the start)`
    is called from this thread about twenty times a second while the work goes on (a
    progress display)."""
    outcome: Stoppable[T] = Stoppable()

    def worker() -> None:
        try:
            outcome.value = work()
        except BaseException as exc:  # brought back to the caller's thread
            outcome.error = exc

    def on_signal(signum, _frame) -> None:
        outcome.signal = signal.Signals(signum).name
        stop()

    main = threading.current_thread() is threading.main_thread()
    previous = {s: signal.signal(s, on_signal) for s in _SIGNALS} if main else {}
    thread = threading.Thread(target=worker, name="blockc-run")
    try:
        started = time.perf_counter()
        thread.start()
        while thread.is_alive():
            thread.join(0.05)  # wakes for signals
            if tick is not None and thread.is_alive():
                tick(time.perf_counter() - started)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    return outcome


def map_stoppable(fn: Callable[[T], R], items: list[T], workers: int,
                  stop: Callable[[], None], stopping: Callable[[], bool],
                  done: Callable[[int], None] | None = None) -> Stoppable[list[R | None]]:
    """`fn(item)` for every item, `workers` at a time in threads (a kernel releases the GIL),
    stoppable as `run_stoppable`: the results in the items' order (an item not run gives what
    `fn` returns once stopping, as None). `done(i)` after the i-th result, unless stopping."""
    from concurrent.futures import ThreadPoolExecutor

    def work() -> list[R | None]:
        results: list[R | None] = []
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for i, future in enumerate([pool.submit(fn, x) for x in items], start=1):
                results.append(future.result())
                if done is not None and not stopping():
                    done(i)
        return results

    return run_stoppable(work, stop)
