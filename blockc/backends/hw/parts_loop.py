"""The hardware backend's loop over parts: a large diagram (its segments, or itself as one part:
codegen/segments.py) run on an I/O link.

It is the sim backend's loop (runtime/parts.py, `run_parts_`) with the link's calls where a
hardware kernel has them (hooks.HOOKS; codegen/module.py places them): before each frame its
tick and the peer's image into IN, after the frame's work the outputs held safe if the watchdog
tripped and the output image out, and after the run the safe outputs in the last datagram. So
a hardware run of the parts computes and sends what the one hardware kernel does, frame for
frame (tests/backends/hw/test_parts.py), and the engine on the rig is the machine code of the
sim system's plant part.
"""

from __future__ import annotations

from ...codegen.hooks import COMPLETED
from ...runtime._jit import jit
from ...runtime.parts import begin_parts_, frame_parts_, safe_parts_
from .exchange import frame_end_, frame_last_, frame_start_, tripped_

__all__ = ["run_parts_hw_"]


@jit
def run_parts_hw_(FN, CTXS, h, k0, n_frames, decim, LOG, LINKS, IN, OUT, LINK, COUNTDOWN):
    """Frames k0 to n_frames - 1 of the parts at the addresses FN on the link LINK; (frames
    done, rows logged, status) as a hardware kernel returns them: a status below COMPLETED is
    the link's reason to stop (exchange.Stop), one >= 0 a part's failed check."""
    countdown = begin_parts_(FN, CTXS, k0, COUNTDOWN)
    n_log = 0
    status = COMPLETED
    k = k0
    while k < n_frames:
        hw = frame_start_(LINK, IN, k)  # the frame's tick, the peer's image in
        if hw < 0:
            status = hw  # the watchdog, an overrun, a stop, the peer's end
            break
        failed, n_log, countdown = frame_parts_(FN, CTXS, h, k, LOG, n_log, countdown, decim,
                                                LINKS, IN, OUT)
        if tripped_(LINK):  # the outputs held safe
            safe_parts_(FN, CTXS, k)
        frame_end_(LINK, OUT, k)  # this frame's outputs out
        k += 1
        if failed != COMPLETED:
            status = failed
            break
    if k > 0 or status != COMPLETED:  # (not the warm-up call of no frames)
        safe_parts_(FN, CTXS, k)
        frame_last_(LINK, OUT, k)
    COUNTDOWN[0] = countdown
    return k, n_log, status
