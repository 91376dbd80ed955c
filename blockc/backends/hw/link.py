"""An open link between a hardware kernel and its peer (an I/O unit, the rig emulator or a
controller), whatever carries it: the arrays the kernel is given (blockc/runtime/hw.py) and
how the link behaves (docs/io.md). blockc/udp.py and blockc/shm.py open one.
"""

from __future__ import annotations

import itertools
import mmap
import os
import socket
import struct
from dataclasses import dataclass

import numpy as np

from ...blocks.io import IMAGE_SIZE
from ...errors import BlockcError
from .channel_map import ChannelMap
from .exchange import COUNTERS, IO_SIZE, MAP_ROWS, STATS, Io
from .packet import SIZE

__all__ = ["DEFAULT", "Behaviour", "Link", "OVERRUN_POLICIES", "WATCHDOG_POLICIES",
           "local_address", "open_at"]

WATCHDOG_POLICIES = ("stop", "continue")
OVERRUN_POLICIES = ("skip", "stop")
BUF_BYTES = 2 * SIZE + 512  # send scratch, then room to receive an oversized datagram


@dataclass(frozen=True)
class Behaviour:
    """What a link does, beyond carrying datagrams."""

    timeout: float = 0.1  # s: the longest wait for one frame's input in lock-step
    watchdog: int = 0  # frames in a row without new input that trip the watchdog (0: never)
    on_watchdog: str = "stop"  # or "continue": outputs held safe until the input returns
    safe_inputs: bool = False  # a trip also sets the inputs to their safe values (the rig)
    realtime: bool = False  # paced at the frame and free running; else lock-step, unpaced
    on_overrun: str = "skip"  # or "stop"
    spin: float = 20e-6  # s spun before each deadline
    channel_map: ChannelMap | None = None

    def __post_init__(self) -> None:
        if self.on_watchdog not in WATCHDOG_POLICIES:
            raise BlockcError(f"the watchdog policy is one of {', '.join(WATCHDOG_POLICIES)}, "
                              f"got '{self.on_watchdog}'")
        if self.on_overrun not in OVERRUN_POLICIES:
            raise BlockcError(f"the overrun policy is one of {', '.join(OVERRUN_POLICIES)}, "
                              f"got '{self.on_overrun}'")
        if isinstance(self.watchdog, bool) or not isinstance(self.watchdog, int) \
                or self.watchdog < 0:
            raise BlockcError(f"the watchdog counts frames: a whole number >= 0, got "
                              f"{self.watchdog!r}")
        if not self.timeout > 0:
            raise BlockcError(f"the link's timeout must be more than 0 s, got {self.timeout}")


DEFAULT = Behaviour()


class Link:
    """The kernel's view of one session with the peer. `peer` says where it is, for messages."""

    def __init__(self, peer: str, kind_out: int, kind_in: int, session: int,
                 behaviour: Behaviour, *, sock: socket.socket | None = None,
                 shared: mmap.mmap | None = None, tx_ring: int = 0, rx_ring: int = 0,
                 on_close=None, peer_address: tuple[str, int] | None = None) -> None:
        self.peer = peer
        self.behaviour = behaviour
        self.sock = sock
        self._shared = shared
        self._on_close = on_close
        self.io = np.zeros(IO_SIZE, dtype=np.int64)
        self.buf = np.zeros(BUF_BYTES, dtype=np.uint8)
        self.shm = (np.frombuffer(shared, dtype=np.uint8) if shared is not None
                    else np.zeros(1, dtype=np.uint8))
        self.map = np.zeros((MAP_ROWS, IMAGE_SIZE))
        self.counts = np.zeros(len(COUNTERS), dtype=np.int64)
        self.stats = np.zeros((1, len(STATS)), dtype=np.int64)
        io, b = self.io, behaviour
        io[Io.FD] = sock.fileno() if sock is not None else -1
        io[Io.KIND_OUT], io[Io.KIND_IN], io[Io.SESSION] = kind_out, kind_in, session
        io[Io.NEXT_SEQ], io[Io.LAST_SEQ] = 1, 0
        io[Io.WATCHDOG] = b.watchdog
        io[Io.ON_TRIP] = WATCHDOG_POLICIES.index(b.on_watchdog)
        io[Io.SAFE_INPUTS] = int(b.safe_inputs)
        io[Io.REALTIME] = int(b.realtime)
        io[Io.ON_OVERRUN] = OVERRUN_POLICIES.index(b.on_overrun)
        io[Io.SPIN] = round(b.spin * 1e9)
        io[Io.SHM] = int(shared is not None)
        io[Io.TX_RING], io[Io.RX_RING] = tx_ring, rx_ring
        io[Io.TIMEOUT] = round(b.timeout * 1e9)
        cmap = b.channel_map
        if cmap is not None:
            self.map[:8] = (cmap.in_src, cmap.in_gain, cmap.in_offset, cmap.in_invert,
                            cmap.out_dst, cmap.out_gain, cmap.out_offset, cmap.out_invert)
            io[Io.MAPPED] = 1
        # the safe inputs (MAP row 8) are 0 V and low lines
        if peer_address is not None:  # the sockaddr_in the kernel sends to and checks against
            raw = (struct.pack("<H", socket.AF_INET) + struct.pack(">H", peer_address[1])
                   + socket.inet_aton(peer_address[0]) + bytes(8))
            io[Io.PEER_ADDR:Io.PEER_ADDR + 2] = np.frombuffer(raw, dtype=np.int64)
        if sock is not None:
            sock.settimeout(None)  # blocking: the kernel's recv waits, up to SO_RCVTIMEO
            sec = int(b.timeout)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVTIMEO,
                            np.array([sec, int((b.timeout - sec) * 1e6)], np.int64).tobytes())

    @property
    def transport(self) -> str:
        return "shared memory" if self._shared is not None else "UDP"

    def arrays(self, n_frames: int, frame: float) -> tuple:
        """The kernel's LINK for a run of n_frames frames of `frame` seconds."""
        self.io[Io.PERIOD] = round(frame * 1e9)
        self.io[Io.STOP] = self.io[Io.FINAL] = self.io[Io.PEER_ENDED] = 0
        self.stats = np.zeros((n_frames, len(STATS)), dtype=np.int64)
        return self.io, self.buf, self.shm, self.map, self.counts, self.stats

    def stop(self) -> None:
        """Ask the running kernel to stop at its next frame (safe to call from a signal)."""
        self.io[Io.STOP] = 1

    def report(self) -> dict[str, int]:
        return {name: int(v) for name, v in zip(COUNTERS, self.counts, strict=True)}

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
        self.shm = np.zeros(1, dtype=np.uint8)  # let go of the mapping before it is closed
        if self._on_close is not None:
            self._on_close()


def open_at(address: str, behaviour: Behaviour, *, unit: bool, what: str,
            hello_wait: float | None = None) -> Link:
    """Open a session at `address`, HOST:PORT (UDP) or shm:NAME (shared memory): as the unit
    (listen, the rig) or as the controller (connect). `what` names the address in messages."""
    from . import shm, udp

    wait = {} if hello_wait is None else {"hello_wait": hello_wait}
    name = shm.parse_name(address, what)
    if name is not None:
        return (shm.create if unit else shm.open_link)(name, behaviour, **wait)
    host_port = udp.parse_address(address, what)
    return (udp.listen if unit else udp.connect)(host_port, behaviour, **wait)


_names = itertools.count()


def local_address(transport: str) -> str:
    """An address free on this machine for a rig: a loopback UDP port, or a shared-memory
    name of this process."""
    if transport == "shm":
        return f"shm:local-{os.getpid()}-{next(_names)}"
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return f"127.0.0.1:{s.getsockname()[1]}"
