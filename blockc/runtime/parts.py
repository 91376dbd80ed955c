"""The system's loop over parts compiled on their own, and what a part needs to be called.

A part is a C function (codegen/part.py, its signature in part_abi.py); the loop calls it
through its address, an LLVM `inttoptr` and an indirect call (`call_part_`), so numba links none
of a part's code into the loop: editing one part compiles only that part, and this loop is
compiled once for every system. A part reads its arrays through typed pointers made from the
addresses in its context (`f8ptr_` and the others, with numba's `carray`).

The loop does per frame what the one kernel of a merged system does around the parts' code, in
the same order (codegen/module.py): the stop flag, the log's time column and row, each part's
frame, the bus links (what a part wrote, the other reads next frame), and on a fault every
part's outputs to their safe values. The parts do not read each other's values within a frame,
so calling them one after the other computes what the merged kernel computes.
"""

from __future__ import annotations

from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ._jit import inlined, jit
from .part_abi import CTX, FRAME, INIT, RESUME, SAFE

__all__ = ["b1ptr_", "begin_parts_", "call_part_", "f8ptr_", "frame_parts_", "i8ptr_",
           "run_parts_", "safe_parts_", "u4ptr_", "u8ptr_"]

# (the values of codegen/hooks.py, which this layer cannot import: a test keeps them equal)
COMPLETED = -1
STOPPED = -4


def _pointer(dtype: types.Type):
    @intrinsic
    def pointer(typingctx, address):
        """A typed pointer from an integer address (numba's carray takes it)."""
        def codegen(context, builder, signature, args):
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))
        return types.CPointer(dtype)(types.int64), codegen
    return pointer


f8ptr_ = _pointer(types.float64)
i8ptr_ = _pointer(types.int64)
u8ptr_ = _pointer(types.uint64)
u4ptr_ = _pointer(types.uint32)  # (an FMU's value references)
b1ptr_ = _pointer(types.boolean)


@intrinsic
def call_part_(typingctx, function, k, ctx, mode):
    """`function(k, ctx, mode)`: the part at address `function`, called as C calls it."""
    def codegen(context, builder, signature, args):
        i64 = ir.IntType(64)
        fnty = ir.FunctionType(i64, [i64, i64, i64])
        return builder.call(builder.inttoptr(args[0], fnty.as_pointer()), list(args[1:]))
    return types.int64(types.int64, types.int64, types.int64, types.int64), codegen


_N_LOG, _LOG_NOW = CTX["n_log"], CTX["log_now"]


@inlined
def begin_parts_(FN, CTXS, k0, COUNTDOWN) -> int:
    """A run's first call (k0 = 0) sets every part's initial states and the decimation's
    countdown; a call from k0 > 0 resumes a run: the parts' values are in their memory as the
    last call left them (or a saved state put them), the countdown in COUNTDOWN. The
    countdown."""
    base = CTXS.ctypes.data
    row = CTXS.shape[1] * 8
    if k0 == 0:
        for p in range(FN.shape[0]):
            call_part_(FN[p], 0, base + p * row, INIT)
        COUNTDOWN[0] = 0
    else:  # (a run from a saved state, or its next stretch: Block.emit_retune)
        for p in range(FN.shape[0]):
            call_part_(FN[p], k0, base + p * row, RESUME)
    return COUNTDOWN[0]


@inlined
def frame_parts_(FN, CTXS, h, k, LOG, n_log, countdown, decim, LINKS, IN, OUT):
    """Frame k of every part, in order, logged in row n_log when the decimation's countdown is
    0, then the system's links (what a part wrote, the other reads next frame): (the status of
    the first part whose check failed, else COMPLETED; the rows logged; the countdown)."""
    base = CTXS.ctypes.data
    row = CTXS.shape[1] * 8
    n = FN.shape[0]
    log_now = countdown == 0
    if log_now:
        LOG[n_log, 0] = k * h
    for p in range(n):
        CTXS[p, _N_LOG] = n_log
        CTXS[p, _LOG_NOW] = 1 if log_now else 0
    failed = COMPLETED
    for p in range(n):
        s = call_part_(FN[p], k, base + p * row, FRAME)
        if s != COMPLETED and failed == COMPLETED:
            failed = s
    if log_now:
        n_log += 1
        countdown = decim
    for j in range(LINKS.shape[0]):
        IN[LINKS[j, 0]] = OUT[LINKS[j, 1]]
    return failed, n_log, countdown - 1


@inlined
def safe_parts_(FN, CTXS, k) -> None:
    """Every part's outputs to their safe values."""
    base = CTXS.ctypes.data
    row = CTXS.shape[1] * 8
    for p in range(FN.shape[0]):
        call_part_(FN[p], k, base + p * row, SAFE)


@jit
def run_parts_(FN, CTXS, h, k0, n_frames, decim, LOG, LINKS, IN, OUT, STOP, COUNTDOWN):
    """Run frames k0 to n_frames - 1 of the parts at the addresses FN, part p with the context
    in row p of CTXS; return (frames done, rows logged, status), as a merged kernel does. A call
    from k0 > 0 resumes a run: the parts' values are in their memory as the last call left
    them, the decimation's countdown in COUNTDOWN. The sim backend's loop: STOP ends the run at
    a frame boundary. (The hardware backend's loop, backends/hw/parts_loop.py, is made of the
    steps above; this one spells out those of each frame: calling them, inlined or not, made a
    small system's frame 45-58 ns against 20-25 ns, in alternated runs of 5 million frames.)"""
    n = FN.shape[0]
    base = CTXS.ctypes.data
    row = CTXS.shape[1] * 8
    countdown = begin_parts_(FN, CTXS, k0, COUNTDOWN)
    n_log = 0
    status = COMPLETED
    k = k0
    while k < n_frames:
        if STOP[0] != 0:  # a stop request (Ctrl-C): end at this frame boundary
            status = STOPPED
            break
        log_now = countdown == 0
        if log_now:
            LOG[n_log, 0] = k * h
        for p in range(n):
            CTXS[p, _N_LOG] = n_log
            CTXS[p, _LOG_NOW] = 1 if log_now else 0
        failed = COMPLETED
        for p in range(n):
            s = call_part_(FN[p], k, base + p * row, FRAME)
            if s != COMPLETED and failed == COMPLETED:
                failed = s
        if log_now:
            n_log += 1
            countdown = decim
        countdown -= 1
        for j in range(LINKS.shape[0]):
            IN[LINKS[j, 0]] = OUT[LINKS[j, 1]]
        k += 1
        if failed != COMPLETED:
            status = failed
            safe_parts_(FN, CTXS, k)
            break
    COUNTDOWN[0] = countdown
    return k, n_log, status
