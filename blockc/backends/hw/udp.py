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
from collections.abc import Callable

import numpy as np

from ...errors import BlockcError
from .behaviour import DEFAULT, Behaviour
from .link import Link
from .pacing import Countdown
from .packet import COMMAND, SENSORS, Receiver, Rejected, decode, encode

__all__ = ["HELLO", "connect", "listen", "parse_address"]

HELLO = 3


def parse_address(text: str, what: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    if not sep or not port.isdigit() or not 0 <= int(port) < 65536:
        raise BlockcError(f"{what} expects HOST:PORT, as 127.0.0.1:5555, got '{text}'")
    return host or "127.0.0.1", int(port)


def _resolve(address: tuple[str, int], what: str) -> tuple[str, int]:
    try:
        return socket.gethostbyname(address[0]), address[1]
    except OSError:
        raise BlockcError(f"{what}: cannot resolve the host '{address[0]}'") from None


def _bound(host: str, port: int, what: str) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise BlockcError(f"{what}: cannot bind {host}:{port}: {exc.strerror}") from None
    return sock


def connect(address: tuple[str, int], behaviour: Behaviour = DEFAULT, *,
            hello_wait: float = 60.0, waiting: Callable[[float], None] | None = None) -> Link:
    """The controller's side: open a session with the unit at `address`. `waiting(seconds
    left)` is called at once and about once a second until the unit answers."""
    peer = _resolve(address, "--connect")
    session = secrets.randbits(32) or 1
    # bound to the interface that reaches the peer (loopback for a local rig), not connected:
    # the kernel checks each datagram's source itself, and counts strangers
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.connect(peer)
        local = probe.getsockname()[0]
    sock = _bound(local, 0, "--connect")
    try:
        sock.settimeout(0.2)
        hello = encode(HELLO, session, 0, 0, np.zeros(128))
        rx = Receiver(HELLO, session)
        deadline = time.monotonic() + hello_wait
        told = Countdown(deadline, waiting)
        while True:
            told()
            if time.monotonic() > deadline:
                raise BlockcError(f"no I/O unit answers at {address[0]}:{address[1]} "
                                  f"(waited {hello_wait:g} s)")
            try:
                sock.sendto(hello, peer)
                data, source = sock.recvfrom(2048)
                if source == peer and rx.take(data) is not None:
                    break
            except TimeoutError:
                pass
            except ConnectionRefusedError:  # nobody listens there yet
                time.sleep(0.2)
    except BaseException:
        sock.close()
        raise
    return Link(f"{address[0]}:{address[1]}", COMMAND, SENSORS, session, behaviour, sock=sock,
                peer_address=peer)


def listen(address: tuple[str, int], behaviour: Behaviour = DEFAULT, *,
           hello_wait: float = 600.0) -> Link:
    """The unit's side: wait for a controller's hello on `address`, answer it, and take its
    session; the kernel then counts and drops datagrams from any other address."""
    sock = _bound(*_resolve(address, "--listen"), "--listen")
    try:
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
        sock.sendto(encode(HELLO, p.session, 1, 0, np.zeros(128)), peer)
    except BaseException:
        sock.close()
        raise
    return Link(f"{peer[0]}:{peer[1]}", SENSORS, COMMAND, p.session, behaviour, sock=sock,
                peer_address=peer)


def _session_of(data: bytes) -> int:
    return struct.unpack_from("<I", data, 8)[0] if len(data) >= 12 else -1
