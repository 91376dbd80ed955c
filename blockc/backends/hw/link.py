"""An open link between a hardware kernel and its peer (an I/O unit, the rig emulator or a
controller), whatever carries it: the arrays the kernel is given (exchange.py), how the link
behaves (docs/io.md) and what it hands back about a run (`LinkStats`). udp.py and shm.py open
one; address.py opens one by its address.

A `Link` is the hardware backend of blockc/backends/base.py: `Program.run(..., link=link)`.
"""

from __future__ import annotations

import json
import mmap
import socket
import struct
from dataclasses import dataclass, field

import numpy as np

from ...blocks.io import IMAGE_SIZE
from ...codegen.hooks import KernelHooks
from ...errors import SimulationError
from ...results import Result
from .behaviour import OVERRUN_POLICIES, WATCHDOG_POLICIES, Behaviour
from .exchange import COUNTERS, DURATIONS, IO_SIZE, MAP_ROWS, STATS, Io, Stop
from .hooks import HOOKS
from .packet import SIZE
from .report import percentiles_us

__all__ = ["Link", "LinkStats"]

BUF_BYTES = 2 * SIZE + 512  # send scratch, then room to receive an oversized datagram
_RECENT = 1000  # frames a live view's timing percentiles are of



@dataclass
class LinkStats:
    """What a run on a link hands back beside its log (`Result.run_info`)."""

    counts: dict[str, int]  # what the link received, rejected, missed (exchange.COUNTERS)
    frame_stats: np.ndarray  # each frame's timing, ns (a row per frame: exchange.STATS)
    stopped_at: int | None = None  # stopped on request before this frame
    peer_ended_at: int | None = None  # the peer's last datagram came before this frame
    report: dict | None = field(default=None)  # the run's report (report.build), once made

    def to_json(self) -> dict | None:
        return self.report

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The report (JSON text) and every frame's timing, as `rt:report`, `rt:lateness_ns`,
        ...: names no signal can have."""
        if self.report is None:
            return {}
        out = {"rt:report": np.array(json.dumps(self.report))}
        out.update({f"rt:{name}_ns": self.frame_stats[:, i] for i, name in enumerate(STATS)})
        return out


class Link:
    """The kernel's view of one session with the peer. `peer` says where it is, for messages."""

    hooks: KernelHooks = HOOKS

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

    def kernel_args(self, n_frames: int, frame: float, log: np.ndarray) -> tuple:
        """The kernel's LINK for a run of n_frames frames of `frame` seconds."""
        self.io[Io.PERIOD] = round(frame * 1e9)
        self.io[Io.STOP] = self.io[Io.FINAL] = self.io[Io.PEER_ENDED] = 0
        self.stats = np.zeros((n_frames, len(STATS)), dtype=np.int64)
        return ((self.io, self.buf, self.shm, self.map, self.counts, self.stats),)

    def finish(self, result: Result, status: int) -> None:
        """The run's `LinkStats`; the watchdog and an overrun that stopped it are errors."""
        done = result.frames
        result.run_info = LinkStats(
            self.report(), self.stats[:done],
            stopped_at=done if status == Stop.REQUESTED else None,
            peer_ended_at=done if status == Stop.PEER_ENDED else None)
        where = f"at t = {done * result.frame:.9g} s (frame {done})"
        kept = f"the outputs were set to their safe values, the log up to frame {done - 1} is kept"
        if status == Stop.WATCHDOG:
            raise SimulationError(
                f"the I/O watchdog stopped the run {where}: no input from the peer for "
                f"{self.behaviour.watchdog} frames; {kept}", None, result)
        if status == Stop.OVERRUN:
            raise SimulationError(
                f"an overrun stopped the run {where}: frame {done - 1} was still running at "
                f"this frame's tick (overrun policy: stop); {kept}", None, result)

    def stop(self) -> None:
        """Ask the running kernel to stop at its next frame (safe to call from a signal)."""
        self.io[Io.STOP] = 1

    def live_view(self, frame: int) -> dict:
        """While the kernel runs, for a live run's clients (the console): the link's counters
        and the timing percentiles of the last frames before `frame` (rows the kernel has
        written: it fills a frame's row before it starts the next)."""
        done = min(max(frame, 0), len(self.stats))
        recent = self.stats[max(1, done - _RECENT):done]
        view: dict = {"transport": self.transport, "peer": self.peer, "counts": self.report()}
        for i, name in enumerate(DURATIONS):
            if name != "lateness" or self.behaviour.realtime:  # (no deadline in lock-step)
                view[f"{name}_us"] = percentiles_us(recent[:, i])
        return view

    def report(self) -> dict[str, int]:
        return {name: int(v) for name, v in zip(COUNTERS, self.counts, strict=True)}

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
        self.shm = np.zeros(1, dtype=np.uint8)  # let go of the mapping before it is closed
        if self._on_close is not None:
            self._on_close()
