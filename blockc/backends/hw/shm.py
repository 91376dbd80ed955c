"""The shared-memory link to a rig on the same machine (docs/io.md): the datagrams of the UDP
link, carried in a file under /dev/shm instead of sockets, at a fraction of the latency.

The unit's side (`blockc rig --listen shm:NAME`) creates /dev/shm/blockc-NAME and removes it when
it closes; the controller's side (`--connect shm:NAME`) opens it. The file holds a header, one
hello datagram each way (the session, as over UDP), and a ring per direction
(blockc/runtime/hw.py reads and writes the rings from the kernel).
"""

from __future__ import annotations

import mmap
import os
import re
import secrets
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ...errors import BlockcError
from .behaviour import DEFAULT, Behaviour
from .exchange import RING_BYTES
from .link import Link
from .pacing import Countdown
from .packet import COMMAND, SENSORS, SIZE, Rejected, decode, encode

__all__ = ["DIRECTORY", "create", "open_link", "parse_name", "segment_path"]

DIRECTORY = Path("/dev/shm")
_MAGIC = b"BKSHM\x00v1"
_HELLO_CONTROLLER, _HELLO_UNIT = 64, 64 + 640
_RING_TO_UNIT = 2048
_RING_TO_CONTROLLER = _RING_TO_UNIT + RING_BYTES
_BYTES = _RING_TO_CONTROLLER + RING_BYTES
_HELLO = 3


def parse_name(text: str, what: str) -> str | None:
    """NAME of "shm:NAME", None if `text` is not a shared-memory address."""
    if not text.startswith("shm:"):
        return None
    name = text[4:]
    if not re.fullmatch(r"[A-Za-z0-9_.-]{1,64}", name) or name.startswith("."):
        raise BlockcError(f"{what} shm:NAME takes a name of letters, digits, '_', '-' and '.' "
                          f"(at most 64), got '{text}'")
    return name


def segment_path(name: str) -> Path:
    return DIRECTORY / f"blockc-{name}"


def _hello_in(view: memoryview, at: int, session: int | None):
    data = bytes(view[at:at + SIZE])
    sess = int.from_bytes(data[8:12], "little") if session is None else session
    try:
        return decode(data, kind=_HELLO, session=sess)
    except Rejected:  # not written yet, or being written
        return None


def create(name: str, behaviour: Behaviour = DEFAULT, *, hello_wait: float = 600.0) -> Link:
    """The unit's side: create the segment, wait for a controller's hello and answer it."""
    path = segment_path(name)
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_TRUNC, 0o600)
    except OSError as exc:
        raise BlockcError(f"cannot create the shared memory {path}: {exc.strerror}") from None
    try:
        os.ftruncate(fd, _BYTES)
        shared = mmap.mmap(fd, _BYTES)
    finally:
        os.close(fd)
    view = memoryview(shared)

    def remove() -> None:
        view.release()
        shared.close()
        path.unlink(missing_ok=True)

    try:
        view[:len(_MAGIC)] = _MAGIC
        deadline = time.monotonic() + hello_wait
        while (hello := _hello_in(view, _HELLO_CONTROLLER, None)) is None:
            if time.monotonic() > deadline:
                raise BlockcError(f"no controller said hello on shm:{name} within "
                                  f"{hello_wait:g} s")
            time.sleep(0.001)
        view[_HELLO_UNIT:_HELLO_UNIT + SIZE] = encode(_HELLO, hello.session, 1, 0, np.zeros(128))
    except BaseException:
        remove()
        raise
    return Link(f"shm:{name}", SENSORS, COMMAND, hello.session, behaviour, shared=shared,
                tx_ring=_RING_TO_CONTROLLER, rx_ring=_RING_TO_UNIT, on_close=remove)


def open_link(name: str, behaviour: Behaviour = DEFAULT, *,
              hello_wait: float = 60.0, waiting: Callable[[float], None] | None = None) -> Link:
    """The controller's side: open the unit's segment and a session in it."""
    path = segment_path(name)
    deadline = time.monotonic() + hello_wait
    session = secrets.randbits(32) or 1
    shared = None
    told = Countdown(deadline, waiting)
    while True:
        told()
        if shared is None and path.exists():
            fd = os.open(path, os.O_RDWR)
            try:
                if os.fstat(fd).st_size == _BYTES:
                    shared = mmap.mmap(fd, _BYTES)
            finally:
                os.close(fd)
            if shared is not None:
                view = memoryview(shared)
                if bytes(view[:len(_MAGIC)]) != _MAGIC:
                    view.release()
                    shared.close()
                    shared = None
                else:
                    view[_HELLO_CONTROLLER:_HELLO_CONTROLLER + SIZE] = encode(
                        _HELLO, session, 0, 0, np.zeros(128))
        if shared is not None and _hello_in(view, _HELLO_UNIT, session) is not None:
            break
        if time.monotonic() > deadline:
            if shared is not None:
                view.release()
                shared.close()
            raise BlockcError(f"no I/O unit answers on shm:{name} (waited {hello_wait:g} s)")
        time.sleep(0.001)

    def release() -> None:
        view.release()
        shared.close()

    return Link(f"shm:{name}", COMMAND, SENSORS, session, behaviour, shared=shared,
                tx_ring=_RING_TO_UNIT, rx_ring=_RING_TO_CONTROLLER, on_close=release)
