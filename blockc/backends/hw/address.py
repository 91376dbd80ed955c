"""A link opened by its address: HOST:PORT (UDP) or shm:NAME (shared memory), as the unit's side
(listen: the rig emulator, an I/O unit) or the controller's (connect)."""

from __future__ import annotations

import itertools
import os
import socket
from collections.abc import Callable

from . import shm, udp
from .behaviour import Behaviour
from .link import Link

__all__ = ["open_at", "local_address"]


def open_at(address: str, behaviour: Behaviour, *, listen: bool, what: str,
            hello_wait: float | None = None,
            waiting: Callable[[float], None] | None = None) -> Link:
    """Open a session at `address`: listen for a controller (`listen`, the unit's side) or
    connect to a unit, telling `waiting(seconds left)` while no unit answers. `what` names
    the address in messages (`--listen`)."""
    wait: dict = {} if hello_wait is None else {"hello_wait": hello_wait}
    if waiting is not None and not listen:
        wait["waiting"] = waiting
    name = shm.parse_name(address, what)
    if name is not None:
        return (shm.create if listen else shm.open_link)(name, behaviour, **wait)
    host_port = udp.parse_address(address, what)
    return (udp.listen if listen else udp.connect)(host_port, behaviour, **wait)


_names = itertools.count()


def local_address(transport: str) -> str:
    """An address free on this machine for a rig: a loopback UDP port, or a shared-memory
    name of this process."""
    if transport == "shm":
        return f"shm:local-{os.getpid()}-{next(_names)}"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"127.0.0.1:{s.getsockname()[1]}"
