"""The hardware kernel's frame: pace, take the peer's image in, and after the frame's work send
the output image out, in the frame format of docs/io.md (blockc/packet.py is the Python side
of the same format; tests check that they agree byte for byte).

Two transports carry the same datagrams (blockc/link.py opens them):
- UDP: numba calls libc's `sendto` and `recvfrom`; a datagram from any address but the peer's
  is counted (`source`) and dropped. The socket's receive timeout (SO_RCVTIMEO) bounds a
  lock-step wait, MSG_DONTWAIT drains it in free-running mode.
- shared memory: per direction a ring of SLOTS datagrams and a head word (the newest seq) in
  SHM, the shared mapping. A datagram read while it is being written fails its
  CRC and is read again, so no atomics are needed.

Two modes: lock-step (frame k waits for the peer's frame k - 1: deterministic) and free
running (frame k takes the newest datagram that has arrived, or holds its input).

LINK = (IO, BUF, SHM, MAP, COUNTS, ST): IO the settings and state (int64, see Io), BUF the
local datagram scratch (uint8: send, then receive), SHM the shared mapping (or 1 byte), MAP the
channel map and the safe inputs (float64, MAP_ROWS x image), COUNTS (COUNTERS), ST the frames'
statistics (int64 ns, one row per frame: STATS).

The kernel is `nogil`; the caller's thread may set IO[STOP] (a signal) to end the run.
"""

from __future__ import annotations

import ctypes.util
from enum import IntEnum

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types

from ...blocks.io import IMAGE_SIZE, N_ANALOG, N_DIGITAL
from ...codegen.hooks import STOPPED
from ...runtime import _jit  # noqa: F401  (before any cached function: see _jit.py)
from .pacing import now_ns, sleep_until
from .packet import ANALOG_AT, CRC_AT, FINAL, LINES_AT, MAGIC, REJECTIONS, SIZE, VERSION

__all__ = ["COUNTERS", "DURATIONS", "IO_SIZE", "MAP_ROWS", "RING_BYTES", "SLOTS", "STATS",
           "Io", "Stop", "crc32",
           "frame_end_", "frame_last_", "frame_start_", "idle_link", "tripped_"]

llvm.load_library_permanently(ctypes.util.find_library("c"))
_sendto = types.ExternalFunction("sendto", types.intp(
    types.int32, types.voidptr, types.uintp, types.int32, types.voidptr, types.uint32))
_recvfrom = types.ExternalFunction("recvfrom", types.intp(
    types.int32, types.voidptr, types.uintp, types.int32, types.voidptr, types.voidptr))
_DONTWAIT = 0x40


class Stop(IntEnum):
    """Why a hardware kernel stopped before its last frame: the status its run returns (below
    the core's COMPLETED, -1; a status >= 0 is a non-finite state)."""

    WATCHDOG = -2  # no input from the peer for the watchdog's frames (policy: stop)
    OVERRUN = -3  # a frame still ran at the next tick (policy: stop)
    REQUESTED = STOPPED  # a stop request: a signal (Ctrl-C, SIGTERM) set IO[STOP]
    PEER_ENDED = -5  # the peer's last datagram came: it ended the session


# the statuses as plain integers, for compiled code
_WATCHDOG, _OVERRUN, _REQUESTED, _PEER_ENDED = (int(s) for s in Stop)


class Io(IntEnum):
    """Where each setting and state of the link is in the IO array (int64)."""

    FD = 0  # the UDP socket
    KIND_OUT = 1  # the kind of datagram sent, and expected
    KIND_IN = 2
    SESSION = 3
    NEXT_SEQ = 4  # of the next datagram sent
    LAST_SEQ = 5  # of the last one accepted
    STALE = 6  # frames in a row without a new input
    WATCHDOG = 7  # STALE that trips the watchdog (0: never)
    REALTIME = 8  # 1: paced at the frame and free running; 0: lock-step, unpaced
    ON_TRIP = 9  # 0: stop the run; 1: continue, outputs safe while the input is stale
    TRIPPED = 10
    SAFE_INPUTS = 11  # 1 (the rig): a trip also sets the input image to MAP[SAFE_ROW]
    PERIOD = 12  # ns
    T0 = 13  # the deadline of frame 0 (ns, CLOCK_MONOTONIC), set at frame 0
    SHIFT = 14  # deadlines moved on by skipped ticks (ns)
    ON_OVERRUN = 15  # 0: skip the missed ticks and count them; 1: stop the run
    STOP = 16  # set from outside: stop at the next frame
    SPIN = 17  # ns spun before a deadline
    SHM = 18  # 1: the shared-memory transport
    TX_RING = 19  # SHM offsets of the rings (shared memory)
    RX_RING = 20
    MAPPED = 21  # 1: apply the channel map (MAP) on the link
    TIMEOUT = 22  # ns, a lock-step wait on shared memory
    T_IN = 23  # scratch: when this frame's input was in (ns)
    FINAL = 24  # 1: the datagram being sent is this side's last
    PEER_ENDED = 25  # the peer's last datagram has arrived
    PEER_ADDR = 56  # IO[56:58]: the peer's sockaddr_in (UDP), IO[58:60] a datagram's source,
    SOURCE_ADDR = 58  # IO[60] its length


IO_SIZE = 64
# per frame, ns: the columns of ST; "tick" is when the frame began (CLOCK_MONOTONIC), which
# lines up the logs of two free-running ends on one machine
STATS = ("lateness", "compute", "io", "tick")
DURATIONS = STATS[:3]
# lost: sequence numbers the accepted stream skipped (dropped, rejected or out of order);
# old: in order, but a frame older than the one a lock-step frame waits for
# source: a datagram from an address other than the peer's (UDP)
COUNTERS = ("accepted", *REJECTIONS, "source", "lost", "old", "timeout", "stale", "trips",
            "overruns", "skipped", "torn")
(_ACCEPTED, _SIZE, _MAGIC, _VERSION, _CHECKSUM, _KIND, _SESSION, _DUP, _LATE, _SOURCE, _LOST,
 _OLD, _TIMEOUT, _STALE, _TRIPS, _OVERRUNS, _SKIPPED, _TORN) = range(len(COUNTERS))
# MAP (float64): 0 in_src, 1 in_gain, 2 in_offset, 3 in_invert, 4 out_dst, 5 out_gain,
# 6 out_offset, 7 out_invert (blockc/channel_map.py), 8 the safe input image, 9 scratch
MAP_ROWS = 10
_SAFE_ROW, _SCRATCH = 8, 9
SLOTS = 16
_SLOT = 576  # a datagram's room in a ring (SIZE rounded up to cache lines)
RING_BYTES = 64 + SLOTS * _SLOT  # the head word (seq of the newest), then the slots
_RX = SIZE  # the receive scratch in BUF, after the send scratch
_M0, _M1, _M2, _M3 = MAGIC
_END = ANALOG_AT + 8 * N_ANALOG


def _crc_tables() -> np.ndarray:
    """CRC-32 (zlib's polynomial) tables for slicing by 8: a byte's table, then each table
    the previous one advanced by a zero byte."""
    table = np.zeros((8, 256), dtype=np.uint32)
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0xEDB88320 if c & 1 else c >> 1
        table[0, i] = c
    for k in range(1, 8):
        for i in range(256):
            table[k, i] = (table[k - 1, i] >> 8) ^ table[0, table[k - 1, i] & 0xFF]
    return table


_CRC = _crc_tables()
_piece = njit(cache=True, nogil=True, inline="always")
_U8, _U16, _U24 = np.uint32(8), np.uint32(16), np.uint32(24)


@_piece
def crc32(buf, start: int, n: int) -> int:
    """zlib.crc32 of buf[start:start + n], eight bytes a step (0.3 us for a datagram, against
    1.2 us a byte at a time)."""
    c = np.uint32(0xFFFFFFFF)
    i, whole = start, start + n - n % 8
    while i < whole:
        lo = c ^ (np.uint32(buf[i]) | (np.uint32(buf[i + 1]) << _U8)
                  | (np.uint32(buf[i + 2]) << _U16) | (np.uint32(buf[i + 3]) << _U24))
        c = (_CRC[7, lo & 0xFF] ^ _CRC[6, (lo >> _U8) & 0xFF] ^ _CRC[5, (lo >> _U16) & 0xFF]
             ^ _CRC[4, lo >> _U24] ^ _CRC[3, buf[i + 4]] ^ _CRC[2, buf[i + 5]]
             ^ _CRC[1, buf[i + 6]] ^ _CRC[0, buf[i + 7]])
        i += 8
    while i < start + n:
        c = _CRC[0, (c ^ buf[i]) & 0xFF] ^ (c >> _U8)
        i += 1
    return int(c ^ np.uint32(0xFFFFFFFF))


@_piece
def _copy(src, at: int, dst, to: int, n: int) -> None:
    """dst[to:to + n] = src[at:at + n], written out: numba compiles a slice assignment with its
    broadcasting checks and their messages (strings), seconds of every cold start of the
    hardware backend (the first hardware program: 15-18 s instead of 21-23 s here)."""
    for i in range(n):
        dst[to + i] = src[at + i]


@_piece
def _put(buf, at: int, value: int, nbytes: int) -> None:
    for i in range(nbytes):
        buf[at + i] = (value >> (8 * i)) & 0xFF


@_piece
def _get(buf, at: int, nbytes: int) -> int:
    v = 0
    for i in range(nbytes):
        v |= int(buf[at + i]) << (8 * i)
    return v


@njit(cache=True, nogil=True)
def _encode(IO, BUF, OUT, MAP, k) -> None:
    """The datagram of frame k's output image into BUF[:SIZE] (through the channel map)."""
    tx = BUF[:SIZE]
    tx[0], tx[1], tx[2], tx[3] = _M0, _M1, _M2, _M3
    _put(tx, 4, VERSION, 2)
    _put(tx, 6, IO[Io.KIND_OUT], 2)
    _put(tx, 8, IO[Io.SESSION], 4)
    _put(tx, 12, IO[Io.NEXT_SEQ], 4)
    _put(tx, 16, k, 8)
    _put(tx, 24, N_ANALOG, 2)
    _put(tx, 26, N_DIGITAL, 2)
    bits = 0
    if IO[Io.MAPPED] == 0:
        _copy(OUT, 0, tx[ANALOG_AT:_END].view(np.float64), 0, N_ANALOG)  # (little-endian)
        for i in range(N_DIGITAL):
            if OUT[N_ANALOG + i] > 0.5:
                bits |= 1 << i
    else:
        unit = MAP[_SCRATCH]
        for i in range(unit.size):
            unit[i] = 0.0  # a unit channel the map does not drive: 0
        for i in range(IMAGE_SIZE):
            dst = int(MAP[4, i])
            if dst < 0:
                continue
            if i < N_ANALOG:
                unit[dst] = MAP[5, i] * OUT[i] + MAP[6, i]
            elif (OUT[i] > 0.5) != (MAP[7, i] != 0.0):
                bits |= 1 << (dst - N_ANALOG)
        _copy(unit, 0, tx[ANALOG_AT:_END].view(np.float64), 0, N_ANALOG)
    _put(tx, LINES_AT, bits, 8)
    _put(tx, LINES_AT + 8, FINAL if IO[Io.FINAL] != 0 else 0, 4)
    _put(tx, CRC_AT, crc32(tx, 0, CRC_AT), 4)


@njit(cache=True, nogil=True)
def _decode(IO, BUF, IN, MAP) -> None:
    """The accepted datagram in the receive scratch into the input image (through the map)."""
    rx = BUF[_RX:_RX + SIZE]
    bits = _get(rx, LINES_AT, 8)
    if IO[Io.MAPPED] == 0:
        _copy(rx[ANALOG_AT:_END].view(np.float64), 0, IN, 0, N_ANALOG)
        for i in range(N_DIGITAL):
            IN[N_ANALOG + i] = 1.0 if (bits >> i) & 1 else 0.0
        return
    unit = MAP[_SCRATCH]
    _copy(rx[ANALOG_AT:_END].view(np.float64), 0, unit, 0, N_ANALOG)
    for i in range(N_DIGITAL):
        unit[N_ANALOG + i] = 1.0 if (bits >> i) & 1 else 0.0
    for i in range(IMAGE_SIZE):
        v = unit[int(MAP[0, i])]
        if i < N_ANALOG:
            IN[i] = MAP[1, i] * v + MAP[2, i]
        else:
            IN[i] = 1.0 if (v > 0.5) != (MAP[3, i] != 0.0) else 0.0


@njit(cache=True, nogil=True)
def _check(IO, BUF, n, COUNTS, crc_checked: bool) -> int:
    """The seq of the datagram of n bytes in the receive scratch if it is a new one of this
    run, else -1 with the reason counted (`crc_checked`: the caller has checked its CRC)."""
    rx = BUF[_RX:_RX + SIZE]
    if n != SIZE or _get(rx, 24, 2) != N_ANALOG or _get(rx, 26, 2) != N_DIGITAL:
        COUNTS[_SIZE] += 1
        return -1
    if rx[0] != _M0 or rx[1] != _M1 or rx[2] != _M2 or rx[3] != _M3:
        COUNTS[_MAGIC] += 1
        return -1
    if _get(rx, 4, 2) != VERSION:
        COUNTS[_VERSION] += 1
        return -1
    if not crc_checked and _get(rx, CRC_AT, 4) != crc32(rx, 0, CRC_AT):
        COUNTS[_CHECKSUM] += 1
        return -1
    if _get(rx, 6, 2) != IO[Io.KIND_IN]:
        COUNTS[_KIND] += 1
        return -1
    if _get(rx, 8, 4) != IO[Io.SESSION]:
        COUNTS[_SESSION] += 1
        return -1
    seq = _get(rx, 12, 4)
    if seq == IO[Io.LAST_SEQ]:
        COUNTS[_DUP] += 1
        return -1
    if seq < IO[Io.LAST_SEQ]:
        COUNTS[_LATE] += 1
        return -1
    return seq


@_piece
def _take(IO, seq: int, COUNTS) -> None:
    COUNTS[_LOST] += seq - IO[Io.LAST_SEQ] - 1
    IO[Io.LAST_SEQ] = seq


# ---- the two transports: one datagram into the receive scratch
@njit(cache=True, nogil=True)
def _udp_next(IO, BUF, wait: bool, COUNTS) -> int:
    """The next new datagram's seq, or -1: none (wait: the socket's timeout passed)."""
    fd = np.int32(IO[Io.FD])
    rx = BUF[_RX:]
    flags = np.int32(0 if wait else _DONTWAIT)
    while True:
        IO[Io.SOURCE_ADDR + 2] = 16
        n = _recvfrom(fd, rx.ctypes.data, rx.size, flags, IO[Io.SOURCE_ADDR:].ctypes.data,
                      IO[Io.SOURCE_ADDR + 2:].ctypes.data)
        if n < 0:
            return -1
        # family, port and address: the first 8 bytes of a sockaddr_in
        if IO[Io.SOURCE_ADDR] != IO[Io.PEER_ADDR]:
            COUNTS[_SOURCE] += 1
            continue
        seq = _check(IO, BUF, n, COUNTS, False)
        if seq >= 0:
            return seq


@njit(cache=True, nogil=True)
def _shm_next(IO, BUF, SHM, wait: bool, newest: bool, COUNTS) -> int:
    """The next (or the newest) new datagram in the receive ring, or -1: none in time."""
    ring = IO[Io.RX_RING]
    deadline = now_ns(IO) + IO[Io.TIMEOUT] if wait else 0
    while True:
        head = _get(SHM, ring, 8)
        if head > IO[Io.LAST_SEQ]:
            # the writer is at most SLOTS ahead of a slot that is still intact
            seq = head if newest or head - IO[Io.LAST_SEQ] > SLOTS else IO[Io.LAST_SEQ] + 1
            at = ring + 64 + (seq % SLOTS) * _SLOT
            _copy(SHM, at, BUF, _RX, SIZE)
            rx = BUF[_RX:_RX + SIZE]
            if _get(rx, 12, 4) != seq or _get(rx, CRC_AT, 4) != crc32(rx, 0, CRC_AT):
                COUNTS[_TORN] += 1  # being written as we read it: read it again
                continue
            got = _check(IO, BUF, SIZE, COUNTS, True)
            if got >= 0:
                return got
        elif not wait or now_ns(IO) > deadline:
            return -1


@njit(cache=True, nogil=True)
def _send_datagram(IO, BUF, SHM) -> None:
    if IO[Io.SHM] == 0:
        _sendto(np.int32(IO[Io.FD]), BUF.ctypes.data, SIZE, 0, IO[Io.PEER_ADDR:].ctypes.data,
                np.uint32(16))
        return
    ring, seq = IO[Io.TX_RING], IO[Io.NEXT_SEQ]
    at = ring + 64 + (seq % SLOTS) * _SLOT
    _copy(BUF, 0, SHM, at, SIZE)
    _put(SHM, ring, seq, 8)  # publish after the slot is written


# ---- the frame
@njit(cache=True, nogil=True)
def _pace(IO, COUNTS, k) -> int:
    """Wait for frame k's deadline; the lateness of the wake (ns), or -1: overrun, stop."""
    period = IO[Io.PERIOD]
    t = now_ns(IO)
    if k == 0:
        IO[Io.T0] = t + period
        IO[Io.SHIFT] = 0
    deadline = IO[Io.T0] + k * period + IO[Io.SHIFT]
    if t > deadline:  # the previous frame ran past this frame's tick: an overrun
        COUNTS[_OVERRUNS] += 1
        if IO[Io.ON_OVERRUN] == 1:
            return -1
        missed = (t - deadline) // period + 1  # skip the ticks that passed; run at the next
        COUNTS[_SKIPPED] += missed
        IO[Io.SHIFT] += missed * period
        deadline += missed * period
    wake = sleep_until(IO, deadline, IO[Io.SPIN])
    return wake - deadline


@njit(cache=True, nogil=True)
def frame_start_(LINK, IN, k) -> int:
    """Before frame k: pace it (real time), then take the peer's image into IN. 0, or why the
    run stops (a `Stop`)."""
    IO, BUF, SHM, MAP, COUNTS, ST = LINK
    if IO[Io.STOP] != 0:
        return _REQUESTED
    free = IO[Io.REALTIME] != 0  # paced, and free running
    lateness = 0
    if free:
        lateness = _pace(IO, COUNTS, k)
        if lateness < 0:
            return _OVERRUN
    t_start = now_ns(IO)
    if k > 0:
        got = False
        while True:
            if IO[Io.SHM] == 0:
                seq = _udp_next(IO, BUF, not free, COUNTS)
            else:
                seq = _shm_next(IO, BUF, SHM, not free, free, COUNTS)
            if seq < 0:
                break
            _take(IO, seq, COUNTS)
            if not free and _get(BUF, _RX + 16, 8) < k - 1:
                COUNTS[_OLD] += 1  # in order, but older than the frame awaited
                continue
            _decode(IO, BUF, IN, MAP)
            COUNTS[_ACCEPTED] += 1
            got = True
            if _get(BUF, _RX + LINES_AT + 8, 4) & FINAL:
                IO[Io.PEER_ENDED] = 1
            if not free:
                break
        if got:
            IO[Io.STALE] = 0
            IO[Io.TRIPPED] = 0
        else:
            COUNTS[_STALE if free else _TIMEOUT] += 1
            IO[Io.STALE] += 1
            if IO[Io.WATCHDOG] > 0 and IO[Io.STALE] >= IO[Io.WATCHDOG]:
                if IO[Io.ON_TRIP] == 0:
                    return _WATCHDOG
                if IO[Io.TRIPPED] == 0:
                    COUNTS[_TRIPS] += 1
                IO[Io.TRIPPED] = 1
                if IO[Io.SAFE_INPUTS] != 0:
                    _copy(MAP[_SAFE_ROW], 0, IN, 0, IMAGE_SIZE)
    if IO[Io.PEER_ENDED] != 0:
        return _PEER_ENDED
    t_in = now_ns(IO)
    IO[Io.T_IN] = t_in
    if k < ST.shape[0]:
        ST[k, 0] = lateness
        ST[k, 2] = t_in - t_start
        ST[k, 3] = t_start
    return 0


@njit(cache=True, nogil=True)
def frame_end_(LINK, OUT, k) -> None:
    """After frame k's work: send its output image."""
    IO, BUF, SHM, MAP, COUNTS, ST = LINK
    t_out = now_ns(IO)
    _encode(IO, BUF, OUT, MAP, k)
    _send_datagram(IO, BUF, SHM)
    IO[Io.NEXT_SEQ] += 1
    if k < ST.shape[0]:
        ST[k, 1] = t_out - IO[Io.T_IN]
        ST[k, 2] += now_ns(IO) - t_out


@njit(cache=True, nogil=True)
def frame_last_(LINK, OUT, k) -> None:
    """The last datagram of the run: the (safe) outputs, flagged final."""
    LINK[0][Io.FINAL] = 1
    frame_end_(LINK, OUT, k)


@njit(cache=True, nogil=True)
def tripped_(LINK) -> bool:
    """The watchdog has tripped and the run continues: the outputs are held safe."""
    return LINK[0][Io.TRIPPED] != 0


def idle_link() -> tuple:
    """LINK of the right types for a call of no frames (the kernel's warm-up)."""
    return (np.zeros(IO_SIZE, dtype=np.int64), np.zeros(1, dtype=np.uint8),
            np.zeros(1, dtype=np.uint8), np.zeros((1, 1)), np.zeros(len(COUNTERS), np.int64),
            np.zeros((1, len(STATS)), dtype=np.int64))
