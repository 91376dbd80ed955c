"""What the hardware backend adds to a program (blockc/codegen/hooks.py): to a kernel, its link's
arrays as the last argument, the peer's image in before the frame and the outputs out after it
(the calls of exchange.py); to a program of parts, the loop that makes the same calls around
them (parts_loop.py)."""

from __future__ import annotations

from ...codegen.hooks import KernelHooks
from .exchange import idle_link

__all__ = ["HOOKS"]


def _parts_loop():
    from .parts_loop import run_parts_hw_  # (compiled or loaded when a program of parts runs)

    return run_parts_hw_


HOOKS = KernelHooks(
    backend="hardware",
    args=("LINK",),
    imports=("from blockc.backends.hw.exchange import frame_end_, frame_last_, frame_start_, "
             "tripped_",),
    frame_start=("# ---- the I/O unit: wait for the frame's tick, the peer's image in (IN)",
                 "hw = frame_start_(LINK, IN, k)",
                 "if hw < 0:",
                 "    status = hw  # the watchdog, an overrun, a stop, the peer's end",
                 "    break"),
    hold_safe="tripped_(LINK)",
    frame_end=("# ---- the I/O unit: this frame's outputs out", "frame_end_(LINK, OUT, k)"),
    finish=("frame_last_(LINK, OUT, k)",),
    doc=("LINK is the I/O unit's link (blockc/backends/hw/exchange.py); a status below -1 is "
         "why it stopped the run (exchange.Stop)."),
    idle_args=lambda: (idle_link(),),
    parts_loop=_parts_loop,
)
