"""What the command line shows while work is long: a compile (what, how big, elapsed, the last
time it took) and a run (simulated time against the run's length). Nothing is shown for work
that ends within a second; on a terminal the line is redrawn in place, elsewhere (a pipe, a CI
log) a line now and then.
"""

from __future__ import annotations

import sys
import threading
import time
from typing import TextIO

from ..terminal import REDRAW, is_terminal

__all__ = ["CompileProgress", "PeerWait", "RunProgress"]

QUIET_FOR = 1.0  # s: work shorter than this shows nothing
PIPE_EVERY = 15.0  # s between lines when the stream is not a terminal


class _Line:
    """One status line: redrawn on a terminal, printed every PIPE_EVERY s elsewhere."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.tty = is_terminal(stream)
        self.drawn = False
        self.last_print = 0.0

    def show(self, text: str, now: float) -> None:
        if self.tty:
            self.stream.write(REDRAW.format(f"  {text}"))
            self.drawn = True
        elif now - self.last_print >= PIPE_EVERY:
            self.stream.write(f"  {text}\n")
            self.last_print = now
        self.stream.flush()

    def end(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()
            self.drawn = False


class CompileProgress:
    """`build.progress.CompileWatcher` for the terminal: says what it compiles at once, then
    the elapsed time from a ticker thread (numba's compile holds this thread)."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream or sys.stderr
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def started(self, what: str, size: str, last: float | None) -> None:
        before = f"; the last compile took {last:.0f} s" if last is not None else ""
        self.stream.write(f"compiling {what} ({size}) to machine code{before}\n")
        self.stream.flush()
        line = _Line(self.stream)
        t0 = time.perf_counter()
        line.last_print = 0.0

        def tick() -> None:
            while not self._stop.wait(0.5):
                elapsed = time.perf_counter() - t0
                if elapsed >= QUIET_FOR:
                    eta = f" of about {last:.0f} s" if last is not None else ""
                    line.show(f"compiling: {elapsed:.0f} s{eta}", elapsed)
            line.end()

        self._stop.clear()
        self._thread = threading.Thread(target=tick, name="blockc-compile-progress",
                                        daemon=True)
        self._thread.start()

    def finished(self, seconds: float) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self.stream.write(f"compiled in {seconds:.1f} s (cached: the next start loads it)\n")
        self.stream.flush()


class RunProgress:
    """The `tick` of backends.stopping.run_stoppable for one run of `duration` s: after a
    second, says how to stop it; on a terminal, a bar of the simulated time."""

    def __init__(self, name: str, duration: float, simulated, stream: TextIO | None = None
                 ) -> None:
        self.name, self.duration, self.simulated = name, duration, simulated
        self.stream = stream or sys.stderr
        self.line = _Line(self.stream)
        self.announced = False
        self.line.last_print = -PIPE_EVERY  # the first line at once, then every PIPE_EVERY

    def __call__(self, elapsed: float) -> None:
        if elapsed < QUIET_FOR:
            return
        if not self.announced:
            self.stream.write(f"{self.name}: running {self.duration:g} s; Ctrl-C stops it at a "
                              "frame boundary and keeps the log\n")
            self.announced = True
            self.line.last_print = elapsed
        done = self.simulated()
        share = min(max(done / self.duration, 0.0), 1.0) if self.duration > 0 else 1.0
        width = 30
        fill = int(width * share)
        eta = elapsed * (1 - share) / share if share > 0 else float("nan")
        self.line.show(f"[{'#' * fill}{'.' * (width - fill)}] {done:.6g} of {self.duration:g} s "
                       f"simulated, {elapsed:.0f} s, about {eta:.0f} s to go", elapsed)

    def end(self) -> None:
        self.line.end()


class PeerWait:
    """`waiting(seconds left)` of a link's open: says at once what it waits for, then counts
    down (redrawn on a terminal, every PIPE_EVERY s elsewhere)."""

    def __init__(self, what: str, stream: TextIO | None = None) -> None:
        self.what = what
        self.stream = stream or sys.stderr
        self.line = _Line(self.stream)
        self.said = False
        self.started = time.perf_counter()

    def __call__(self, left: float) -> None:
        if not self.said:
            self.stream.write(f"waiting for {self.what} (up to {left:.0f} s); start it, or "
                              "Ctrl-C\n")
            self.said = True
            self.line.last_print = 0.0
            self.stream.flush()
            return
        self.line.show(f"waiting for {self.what}: {left:.0f} s left",
                       time.perf_counter() - self.started)

    def end(self) -> None:
        self.line.end()
