"""The UDP link to an I/O unit or the rig emulator (docs/io.md), loopback unless told otherwise.

The controller side connects (`connect`), the unit side listens (`listen`); a hello datagram
(kind 3, the session chosen by the controller) and its echo open a session, and each side's
hardware kernel then exchanges one datagram per frame with the other (blockc/runtime/hw.py).
The socket stays blocking with a receive timeout (SO_RCVTIMEO), so a lost packet costs one
timeout and holds the last input.
"""

from __future__ import annotations

import secrets
import socket
import struct
import time
from dataclasses import dataclass

import numpy as np

from .errors import BlockcError
from .packet import COMMAND, SENSORS, SIZE, Receiver, Rejected, decode, encode
from .runtime.hw import COUNTERS, IO_SIZE

__all__ = ["HELLO", "Link", "connect", "listen", "parse_address"]

HELLO = 3


@dataclass
class Link:
    sock: socket.socket
    io: np.ndarray
    buf: np.ndarray
    counts: np.ndarray
    watchdog: int  # frames without input before the run stops (0: never)
    peer: tuple[str, int]

    def report(self) -> dict[str, int]:
        return {name: int(v) for name, v in zip(COUNTERS, self.counts, strict=True)}

    def close(self) -> None:
        self.sock.close()


def parse_address(text: str, what: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 <= int(port) < 65536:
        raise BlockcError(f"{what} expects HOST:PORT, as 127.0.0.1:5555, got '{text}'")
    return host or "127.0.0.1", int(port)


def _timeval(seconds: float) -> bytes:
    sec = int(seconds)
    return struct.pack("ll", sec, int((seconds - sec) * 1e6))


def _link(sock: socket.socket, kind_out: int, kind_in: int, session: int, timeout: float,
          watchdog: int, peer: tuple[str, int]) -> Link:
    sock.settimeout(None)  # blocking: the kernel's recv waits, up to SO_RCVTIMEO
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO, _timeval(timeout))
    io = np.zeros(IO_SIZE, dtype=np.int64)
    io[:8] = (sock.fileno(), kind_out, kind_in, session, 1, 0, 0, watchdog)
    return Link(sock, io, np.zeros(SIZE + 1024, dtype=np.uint8),
                np.zeros(len(COUNTERS), dtype=np.int64), watchdog, peer)


def connect(address: tuple[str, int], *, timeout: float = 0.1, watchdog: int = 0,
            hello_wait: float = 60.0) -> Link:
    """The controller's side: open a session with the unit at `address`."""
    session = secrets.randbits(32) or 1
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.connect(address)
        sock.settimeout(0.2)
        hello = encode(HELLO, session, 0, 0, np.zeros(128))
        rx = Receiver(HELLO, session)
        deadline = time.monotonic() + hello_wait
        while True:
            if time.monotonic() > deadline:
                raise BlockcError(f"no I/O unit answers at {address[0]}:{address[1]} "
                                  f"(waited {hello_wait:g} s)")
            try:
                sock.send(hello)
                if rx.take(sock.recv(2048)) is not None:
                    break
            except TimeoutError:
                pass
            except ConnectionRefusedError:  # nobody listens there yet
                time.sleep(0.2)
    except BaseException:
        sock.close()
        raise
    return _link(sock, COMMAND, SENSORS, session, timeout, watchdog, address)


def listen(address: tuple[str, int], *, timeout: float = 0.1, watchdog: int = 0,
           hello_wait: float = 600.0) -> Link:
    """The unit's side: wait for a controller's hello on `address`, answer it, and take its
    session; datagrams from any other address are refused from then on (a connected socket)."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind(address)
        sock.settimeout(hello_wait)
        while True:
            try:
                data, peer = sock.recvfrom(2048)
            except TimeoutError:
                raise BlockcError(f"no controller said hello on {address[0]}:{address[1]} "
                                  f"within {hello_wait:g} s") from None
            try:
                p = decode(data, kind=HELLO, session=_session_of(data))
            except Rejected:
                continue
            break
        sock.connect(peer)
        sock.send(encode(HELLO, p.session, 1, 0, np.zeros(128)))
    except BaseException:
        sock.close()
        raise
    return _link(sock, SENSORS, COMMAND, p.session, timeout, watchdog, peer)


def _session_of(data: bytes) -> int:
    return struct.unpack_from("<I", data, 8)[0] if len(data) >= 12 else -1
