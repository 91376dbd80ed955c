"""The sim backend: the kernel alone, as fast as it runs, deterministic.

A system's plant and controller are one kernel (blockc/passes/merge.py): their I/O channels are
copied by the kernel itself at the end of each frame, so the sim backend adds nothing to the
frame and nothing to the run.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..codegen.hooks import COMPLETED, NO_HOOKS, KernelHooks

if TYPE_CHECKING:
    from ..results import Result

__all__ = ["SIM", "SimBackend"]


class SimBackend:
    hooks: KernelHooks = NO_HOOKS

    def kernel_args(self, n_frames: int, frame: float) -> tuple[np.ndarray, ...]:
        return ()

    def finish(self, result: Result, status: int) -> None:
        if status < COMPLETED:  # no hook of this backend sets one
            raise AssertionError(f"the sim kernel returned status {status}")


SIM = SimBackend()
