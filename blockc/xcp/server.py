"""XCP on UDP: the transport of the slave (protocol.py), in a thread of its own.

Each datagram holds one or more XCP packets, each framed by a 2-byte length and a 2-byte
counter, little-endian (XCP on Ethernet). A datagram too short for a header, or whose length
field runs past its end, is dropped and counted (`stats`); the run it serves goes on. The
server answers the master that last sent CONNECT (a second master's CONNECT takes the
connection over; docs/xcp.md). It binds to loopback unless told another address.

With a DAQ (daq.py), a second thread sends the samples of the running lists as DTOs to the
connected master, as many packets in one datagram as fit an Ethernet frame; the counter counts
every packet the server sends, responses and DTOs alike, as the standard says.
"""

from __future__ import annotations

import contextlib
import socket
import struct
import threading
import time
from dataclasses import dataclass

from ..errors import BlockcError
from .daq import Daq
from .protocol import CONNECT, Memory, Slave

__all__ = ["DEFAULT_ADDRESS", "ServerStats", "XcpServer"]

_HEADER = struct.Struct("<HH")
DEFAULT_ADDRESS = ("127.0.0.1", 5555)  # (loopback unless told: the standard's usual port)


@dataclass
class ServerStats:
    packets: int = 0  # packets handled
    bad_frames: int = 0  # datagrams dropped: too short, or a length past their end
    masters: int = 0  # CONNECTs from an address other than the one connected
    dtos: int = 0  # DAQ packets sent
    datagrams: int = 0  # datagrams of DTOs sent


_DATAGRAM = 1472  # bytes of DTOs sent in one datagram (an Ethernet frame's UDP payload)
# s between two looks at the samples: often enough for a tool's display, seldom enough that
# the thread's wake-ups do not cool the kernel's caches (bench/xcp.py: every 0.5 ms cost a
# paced engine a third more per frame streaming at 1 kHz, every 2 ms 15%, every 5 ms nothing
# measurable)
_DAQ_POLL = 0.005


class XcpServer:
    """`XcpServer(memory, ("127.0.0.1", 5555))`, started with `start()`, ended by `close()`
    (or as a context manager). Port 0 takes a free one (`address` says which)."""

    def __init__(self, memory: Memory, address: tuple[str, int] = DEFAULT_ADDRESS,
                 daq: Daq | None = None):
        self.slave = Slave(memory, daq)
        self.daq = daq
        self.stats = ServerStats()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind(address)
        except OSError as exc:
            self._sock.close()
            raise BlockcError(f"XCP server: cannot bind {address[0]}:{address[1]} "
                              f"({exc.strerror})") from None
        self._sock.settimeout(0.1)
        self.address: tuple[str, int] = self._sock.getsockname()
        self._master: tuple[str, int] | None = None
        self._counter = 0
        self._stop = threading.Event()
        self._send_lock = threading.Lock()  # (the counter: both threads send)
        self._threads = [threading.Thread(target=self._serve, name="blockc-xcp", daemon=True)]
        if daq is not None:
            self._threads.append(threading.Thread(target=self._stream, name="blockc-xcp-daq",
                                                  daemon=True))

    def start(self) -> XcpServer:
        for thread in self._threads:
            thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self.daq is not None:
            self.daq.wake()
        for thread in self._threads:
            if thread.is_alive():
                thread.join()
        self._sock.close()

    def __enter__(self) -> XcpServer:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.close()

    def _serve(self) -> None:
        while not self._stop.is_set():
            try:
                datagram, sender = self._sock.recvfrom(65535)
            except TimeoutError:
                continue
            except OSError:  # (closed)
                return
            for packet in self._packets(datagram):
                self._handle(packet, sender)

    def _packets(self, datagram: bytes) -> list[bytes]:
        packets, at = [], 0
        while at < len(datagram):
            if len(datagram) - at < _HEADER.size:
                self.stats.bad_frames += 1
                break
            length, _ = _HEADER.unpack_from(datagram, at)
            at += _HEADER.size
            if length == 0 or at + length > len(datagram):
                self.stats.bad_frames += 1
                break
            packets.append(datagram[at:at + length])
            at += length
        return packets

    def _handle(self, packet: bytes, sender: tuple[str, int]) -> None:
        if packet[0] == CONNECT:
            if self._master is not None and sender != self._master and self.slave.connected:
                self.stats.masters += 1
            self._master = sender
        elif sender != self._master:  # (not the connected master: dropped, as before CONNECT)
            self.slave.dropped += 1
            return
        self.stats.packets += 1
        response = self.slave.handle(packet)
        if response is not None:
            self._send([response], sender)

    def _send(self, packets: list[bytes], to: tuple[str, int]) -> None:
        """Send `packets`, framed, in as few datagrams as fit an Ethernet frame each."""
        with self._send_lock:
            datagram = bytearray()
            for packet in packets:
                if datagram and len(datagram) + _HEADER.size + len(packet) > _DATAGRAM:
                    self._sock.sendto(datagram, to)
                    self.stats.datagrams += 1
                    datagram = bytearray()
                datagram += _HEADER.pack(len(packet), self._counter) + packet
                self._counter = (self._counter + 1) & 0xFFFF
            if datagram:
                self._sock.sendto(datagram, to)
                self.stats.datagrams += 1

    def _stream(self) -> None:
        """The DAQ thread: the running lists' samples to the connected master."""
        daq = self.daq
        assert daq is not None
        while daq.wait_running(self._stop):
            master = self._master
            packets = daq.packets() if self.slave.connected and daq.running else []
            if packets and master is not None:
                with contextlib.suppress(OSError):  # (closed, the master gone: the run goes on)
                    self._send(packets, master)
                self.stats.dtos += len(packets)
            time.sleep(_DAQ_POLL)
