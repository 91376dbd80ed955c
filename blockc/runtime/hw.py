"""The hardware kernel's exchange: the frame's output image out, the peer's image in, over a
connected UDP socket, in the frame format of docs/io.md (blockc/packet.py is the Python side of
the same format; tests check that they agree byte for byte).

numba calls libc's `send` and `recv` directly (ExternalFunction); the kernel is `nogil`, so a
peer in the same process (a test) is not blocked. The socket's receive timeout (SO_RCVTIMEO) is
set by the caller: a `recv` that times out returns -1, and the input image is held.

IO (int64): 0 fd, 1 kind sent, 2 kind expected, 3 session, 4 next seq to send, 5 last seq
accepted, 6 consecutive frames without input, 7 the watchdog's limit of such frames (0: none).
COUNTS (int64): see COUNTERS.
"""

from __future__ import annotations

import ctypes.util

import llvmlite.binding as llvm
import numpy as np
from numba import njit, types

from ..blocks.io import N_ANALOG, N_DIGITAL
from ..packet import ANALOG_AT, CRC_AT, LINES_AT, MAGIC, REJECTIONS, SIZE, VERSION

__all__ = ["COUNTERS", "IO_SIZE", "receive_", "send_"]

llvm.load_library_permanently(ctypes.util.find_library("c"))
_send = types.ExternalFunction("send", types.intp(types.int32, types.voidptr, types.uintp,
                                                  types.int32))
_recv = types.ExternalFunction("recv", types.intp(types.int32, types.voidptr, types.uintp,
                                                  types.int32))

IO_SIZE = 8
COUNTERS = ("accepted", *REJECTIONS, "lost", "timeout")
_M0, _M1, _M2, _M3 = MAGIC
_END = ANALOG_AT + 8 * N_ANALOG
_ACCEPTED, _SIZE, _MAGIC, _VERSION, _CHECKSUM, _KIND, _SESSION, _DUP, _LATE, _LOST, \
    _TIMEOUT = range(len(COUNTERS))


def _crc_table() -> np.ndarray:
    table = np.zeros(256, dtype=np.uint32)
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0xEDB88320 if c & 1 else c >> 1
        table[i] = c
    return table


_CRC = _crc_table()
_piece = njit(cache=True, nogil=True, inline="always")


@_piece
def _crc32(buf, start: int, n: int) -> int:
    c = np.uint32(0xFFFFFFFF)
    for i in range(start, start + n):
        c = _CRC[(c ^ buf[i]) & 0xFF] ^ (c >> np.uint32(8))
    return int(c ^ np.uint32(0xFFFFFFFF))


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
def send_(IO, BUF, OUT, k) -> None:
    """Send OUT as the image of frame k (the first half of BUF is the datagram)."""
    tx = BUF[:SIZE]
    tx[0], tx[1], tx[2], tx[3] = _M0, _M1, _M2, _M3
    _put(tx, 4, VERSION, 2)
    _put(tx, 6, IO[1], 2)
    _put(tx, 8, IO[3], 4)
    _put(tx, 12, IO[4], 4)
    IO[4] += 1
    _put(tx, 16, k, 8)
    _put(tx, 24, N_ANALOG, 2)
    _put(tx, 26, N_DIGITAL, 2)
    tx[ANALOG_AT:_END] = OUT[:N_ANALOG].view(np.uint8)  # (a little-endian machine)
    bits = 0
    for i in range(N_DIGITAL):
        if OUT[N_ANALOG + i] > 0.5:
            bits |= 1 << i
    _put(tx, LINES_AT, bits, 8)
    _put(tx, LINES_AT + 8, 0, 4)
    _put(tx, CRC_AT, _crc32(tx, 0, CRC_AT), 4)
    _send(np.int32(IO[0]), tx.ctypes.data, SIZE, 0)


@njit(cache=True, nogil=True)
def receive_(IO, BUF, IN, k, COUNTS) -> int:
    """Wait for the peer's frame k into IN; count what is rejected. 0, or -1: watchdog."""
    fd = np.int32(IO[0])
    rx = BUF[SIZE:]
    while True:
        n = _recv(fd, rx.ctypes.data, rx.size, 0)
        if n < 0:  # the timeout: hold the input
            COUNTS[_TIMEOUT] += 1
            IO[6] += 1
            if IO[7] > 0 and IO[6] >= IO[7]:
                return -1
            return 0
        if n != SIZE or _get(rx, 24, 2) != N_ANALOG or _get(rx, 26, 2) != N_DIGITAL:
            COUNTS[_SIZE] += 1
            continue
        if rx[0] != _M0 or rx[1] != _M1 or rx[2] != _M2 or rx[3] != _M3:
            COUNTS[_MAGIC] += 1
            continue
        if _get(rx, 4, 2) != VERSION:
            COUNTS[_VERSION] += 1
            continue
        if _get(rx, CRC_AT, 4) != _crc32(rx, 0, CRC_AT):
            COUNTS[_CHECKSUM] += 1
            continue
        if _get(rx, 6, 2) != IO[2]:
            COUNTS[_KIND] += 1
            continue
        if _get(rx, 8, 4) != IO[3]:
            COUNTS[_SESSION] += 1
            continue
        seq = _get(rx, 12, 4)
        if seq == IO[5]:
            COUNTS[_DUP] += 1
            continue
        if seq < IO[5]:
            COUNTS[_LATE] += 1
            continue
        frame = _get(rx, 16, 8)
        COUNTS[_LOST] += seq - IO[5] - 1
        IO[5] = seq
        if frame < k:  # an old frame that arrived late: in order, but not what we wait for
            COUNTS[_LATE] += 1
            continue
        COUNTS[_ACCEPTED] += 1
        IO[6] = 0
        IN[:N_ANALOG] = rx[ANALOG_AT:_END].view(np.float64)
        bits = _get(rx, LINES_AT, 8)
        for i in range(N_DIGITAL):
            IN[N_ANALOG + i] = 1.0 if (bits >> i) & 1 else 0.0
        return 0


