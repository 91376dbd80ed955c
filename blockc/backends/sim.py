"""The sim backend: the kernel alone, as fast as it runs, deterministic.

A system's plant and controller run in one loop (blockc/passes/merge.py, blockc/build/parts.py):
their I/O channels are copied by the loop itself at the end of each frame, so the sim backend adds
nothing to the run but its stop flag: `stop()` (from another thread, or a signal handler) ends
every run of this backend at its next frame boundary, each with its log up to there and
`run_info` saying where it stopped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..codegen.hooks import COMPLETED, SIM_HOOKS, STOPPED, KernelHooks

if TYPE_CHECKING:
    from ..results import Result

__all__ = ["SIM", "SimBackend", "Stopped"]


@dataclass(frozen=True)
class Stopped:
    """The run info of a sim run that a stop request ended before its last frame."""

    stopped_at: int  # the first frame not run
    frame: float  # s

    def to_json(self) -> dict | None:
        return {"stopped_at_frame": self.stopped_at,
                "stopped_at_time": self.stopped_at * self.frame}

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {"rt:stopped_at": np.array(self.stopped_at)}


class SimBackend:
    """Runs on the machine alone. One instance may serve several runs at once (a scenario's
    threads): its stop ends all of them."""

    hooks: KernelHooks = SIM_HOOKS

    def __init__(self, watched: bool = False) -> None:
        self.flag = np.zeros(1, dtype=np.int64)  # read by the kernel at each frame
        self.watched = watched  # whether `simulated()` follows the runs
        self._log: np.ndarray | None = None  # the log of the run being watched
        self._seen = 0.0  # the latest time seen in it (a run in stretches rewrites the log)

    def simulated(self) -> float:
        """The time of the last row the watched run has logged (0 before the first)."""
        times = self._log[:, 0] if self._log is not None else np.empty(0)
        # rows are written in order: the written ones are a prefix, the first NaN ends it
        done = int(np.searchsorted(np.isnan(times), True)) if len(times) else 0
        if done:
            self._seen = max(self._seen, float(times[done - 1]))
        return self._seen

    def kernel_args(self, n_frames: int, frame: float, log: np.ndarray
                    ) -> tuple[np.ndarray, ...]:
        if self.watched:  # progress read from the log: its time column is NaN until written,
            log[:, 0] = np.nan  # so nothing is added to the frame
            self._log = log
            self._seen = 0.0
        return (self.flag,)

    def stop(self) -> None:
        """Ask the runs to end at their next frame (safe from a signal handler)."""
        self.flag[0] = 1

    @property
    def stopping(self) -> bool:
        return bool(self.flag[0])

    def finish(self, result: Result, status: int) -> None:
        if status == STOPPED:
            result.run_info = Stopped(result.frames, result.frame)
        elif status < COMPLETED:  # no other status is set by this backend's lines
            raise AssertionError(f"the sim kernel returned status {status}")


SIM = SimBackend()  # the default of Program.run: no one stops it
