"""A run that can be watched and tuned while it goes: the kernel's live interface (issue 17).

A live run (`Program.run(..., live=Live())`) calls its kernel in stretches of about
`seconds_per_call` of simulated time; between two calls, at a frame boundary:

- the parameter writes staged since the last boundary are applied, all values of one request
  together (`stage` checks a request first, with the program's own checks, those of `--set`,
  and a refused one changes nothing); `applied` records from which frame each holds;
- the signals' sample is published (`sample`): every named signal at the last logged frame, a
  frame-consistent copy (the kernel writes its signal image and its log row at the same frame);
- with `pace`, the run waits until the wall clock has caught up with the simulated time (1.0:
  real time), so a master sees it as a test cell would.

A run without a `Live` is called as before: nothing of this costs it anything. The sim backend
of a single diagram only, for now; the hardware backend's kernel runs in one call, paced by its
link, and needs the kernel's own mechanism (docs/xcp.md).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping

from ..errors import BlockcError

__all__ = ["Live"]


class Live:
    def __init__(self, seconds_per_call: float = 0.01, pace: float | None = None):
        self.seconds_per_call = seconds_per_call
        self.pace = pace
        self.applied: list[tuple[int, dict[str, float]]] = []  # (frame from which, values)
        self.frame = -1  # the frame of the latest sample (-1: none yet)
        self.running = False
        self._lock = threading.Lock()
        self._pending: dict[str, float] = {}
        self._values: dict[str, float] = {}
        self._sample: dict[str, float] | None = {}  # (None: made from `_read` when asked)
        self._read: Callable[[], dict[str, float]] = dict
        self._check: Callable[[Mapping[str, float], Mapping[str, float]], object] | None = None
        self._started = 0.0

    # ---- what a master (the XCP server) calls, from its own thread
    def stage(self, values: Mapping[str, float]) -> None:
        """Stage a write of parameters, applied together at the next frame boundary; a
        BlockcError (the value refused, the parameter unknown) stages nothing."""
        with self._lock:
            if not self.running or self._check is None:
                raise BlockcError("the run has not started, or has ended: nothing to write to")
            self._check(values, {**self._values, **self._pending, **values})
            self._pending.update(values)

    def values(self) -> dict[str, float]:
        """The parameters' values now (the written ones from the frame they were applied)."""
        with self._lock:
            return dict(self._values)

    def sample(self) -> dict[str, float]:
        """The signals at the latest sampled frame (`frame`), by name (made once per
        boundary, when first asked: a boundary only copies the arrays)."""
        with self._lock:
            if self._sample is None:
                self._sample = self._read()
            return dict(self._sample)

    # ---- what the run calls
    def begin(self, params: Mapping[str, float],
              check: Callable[[Mapping[str, float], Mapping[str, float]], object]) -> None:
        """The run's parameter values at its start, and its check of a write (the request,
        the values with it): raises BlockcError for a refused one."""
        with self._lock:
            self._values, self._check = dict(params), check
            self._pending, self.applied, self.frame = {}, [], -1
            self.running, self._started = True, time.perf_counter()

    def boundary(self, k: int, h: float, frame: int, read: Callable[[], dict[str, float]]
                 ) -> dict[str, float] | None:
        """At the boundary before frame k: the sample of `frame` published (`read()` makes its
        values, from copies of the run's arrays, when a master first asks), the staged writes
        taken (returned for the run to apply; None: none), the wall clock waited for."""
        with self._lock:
            self._sample, self._read, self.frame = None, read, frame
            pending, self._pending = self._pending, {}
            if pending:
                self._values.update(pending)
                self.applied.append((k, dict(pending)))
        if self.pace:
            ahead = k * h / self.pace - (time.perf_counter() - self._started)
            if ahead > 0:
                time.sleep(ahead)
        return pending or None

    def end(self) -> None:
        with self._lock:
            self.running = False
