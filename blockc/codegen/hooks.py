"""What a backend adds to the generated frame (docs/design.md, "Backends").

A kernel is compiled for one backend. The sim backend adds one test per frame: a stop flag
(`STOP`, set by Ctrl-C from the caller's thread) that ends the run at a frame boundary with the
log up to there; it makes no call. It costs under a percent of spring_pi's frame
(bench/RESULTS.md, "Issue 13"). The hardware backend adds an
argument (its link's arrays) and calls at the start and the end of each frame. `KernelHooks` is
that contract as data: the code generator emits the lines where they belong and knows nothing
of what they do. A program compiled as parts (a system's, a large diagram's segments) has no
kernel loop of its own: `parts_loop` is the backend's loop that calls them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

__all__ = ["COMPLETED", "STOPPED", "KernelHooks", "SIM_HOOKS"]

# The status of a run that did all its frames. A status >= 0 is the index of the first
# non-finite state check (a fault); a status below COMPLETED is a backend's own reason to stop,
# set by its `frame_start` lines.
COMPLETED = -1
# The status of a run that a stop request (Ctrl-C, SIGTERM) ended at a frame boundary, on every
# backend: the frames before it are done and logged.
STOPPED = -4


@dataclass(frozen=True)
class KernelHooks:
    """Lines a backend adds to the kernel. They may use the kernel's own names: `k` (the frame),
    `IN` and `OUT` (the images), `status`, and the arguments in `args`."""

    backend: str  # the backend's name, for messages ("sim", "hardware")
    args: tuple[str, ...] = ()  # the kernel's parameters after CHK
    imports: tuple[str, ...] = ()  # import lines of the generated module
    # before the frame's inputs are read: may end the run (`status = <code>` then `break`)
    frame_start: tuple[str, ...] = ()
    # a condition under which the outputs are written safe before they go out (a watchdog)
    hold_safe: str = ""
    # after the frame's outputs are written and the system's bus is copied
    frame_end: tuple[str, ...] = ()
    # after the loop, however the run ended (not the warm-up call of no frames): the outputs
    # are written safe first
    finish: tuple[str, ...] = ()
    doc: str = ""  # what the arguments are and the statuses mean, for the kernel's docstring
    # the arguments of `args` for a call of no frames (the kernel's warm-up), of their types
    idle_args: Callable[[], tuple] = field(default=tuple, compare=False, repr=False)
    # the loop that runs a program's parts on this backend (build/parts.py) instead of a
    # kernel's, with `args` as its last argument but one; imported when first asked for
    parts_loop: Callable[[], Callable] = field(default=lambda: _sim_parts_loop(), compare=False,
                                               repr=False)


def _sim_parts_loop() -> Callable:
    from ..runtime.parts import run_parts_

    return run_parts_


def _no_stop() -> tuple:
    import numpy as np

    return (np.zeros(1, dtype=np.int64),)


SIM_HOOKS = KernelHooks(
    backend="sim",
    args=("STOP",),
    frame_start=("if STOP[0] != 0:  # a stop request (Ctrl-C): end at this frame boundary",
                 f"    status = {STOPPED}",
                 "    break"),
    doc=f"STOP[0] != 0 ends the run before the next frame, with status {STOPPED}.",
    idle_args=_no_stop,
)
