"""The interface between a compiled program and the backend it runs on.

A program is compiled for one backend: the backend's `hooks` are compiled into its kernel (the
sim backend's add nothing). For each run the backend gives the kernel its own arguments
(`kernel_args`), and after it takes the kernel's status: a status of its own (below
`COMPLETED`) it turns into a message or into facts about the run, which it hands back as the
result's `run_info` (`finish`). Faults of the diagram (a non-finite state) and the log are the
program's, the same on every backend.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from ..codegen.hooks import COMPLETED, KernelHooks

if TYPE_CHECKING:
    from ..results import Result

__all__ = ["Backend", "COMPLETED"]


class Backend(Protocol):
    """Where a kernel runs, and what it adds to a run."""

    @property
    def hooks(self) -> KernelHooks:
        """What the backend adds to the kernel (the program must be compiled with them)."""
        ...

    def kernel_args(self, n_frames: int, frame: float, log: np.ndarray
                    ) -> tuple[np.ndarray, ...]:
        """The kernel's arguments after CHK, for a run of `n_frames` frames of `frame` s that
        logs into `log` (a backend that shows a run's progress follows it there)."""
        ...

    def finish(self, result: Result, status: int) -> None:
        """After the kernel returned `status`: set `result.run_info` (what the backend knows of
        the run) and raise SimulationError, with `result`, for a stop that is an error. A
        status >= 0 (a fault of the diagram) is the program's to report."""
        ...
