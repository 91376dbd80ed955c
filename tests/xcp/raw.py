"""A master by hand for the server's tests: datagrams out, response packets back."""

from __future__ import annotations

import socket
import struct

from blockc.xcp.server import XcpServer

__all__ = ["Raw", "address", "frame"]


def frame(packet: bytes, counter: int = 0) -> bytes:
    return struct.pack("<HH", len(packet), counter) + packet


class Raw:
    """A master by hand: datagrams in, the response packets out (None: no answer); the DAQ
    packets (DTOs) that come meanwhile are kept in `dtos`, with their counters in `counters`
    (every packet's, in the order they came)."""

    def __init__(self, server: XcpServer):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.settimeout(0.5)
        self.server = server.address
        self.dtos: list[bytes] = []
        self.counters: list[int] = []

    def send(self, datagram: bytes) -> bytes | None:
        self.sock.sendto(datagram, self.server)
        while True:
            try:
                reply = self.sock.recv(65535)
            except TimeoutError:
                return None
            for packet in self._unframe(reply):
                if packet[0] >= 0xFC:  # (a response, an event, a service request)
                    return packet
                self.dtos.append(packet)

    def receive(self, seconds: float) -> None:
        """Keep the DTOs that come within `seconds`."""
        self.sock.settimeout(seconds)
        try:
            while True:
                self.dtos += self._unframe(self.sock.recv(65535))
        except TimeoutError:
            pass
        finally:
            self.sock.settimeout(0.5)

    def _unframe(self, datagram: bytes) -> list[bytes]:
        packets, at = [], 0
        while at < len(datagram):
            length, counter = struct.unpack_from("<HH", datagram, at)
            packets.append(datagram[at + 4:at + 4 + length])
            self.counters.append(counter)
            at += 4 + length
        return packets

    def ask(self, *command: int, data: bytes = b"") -> bytes | None:
        return self.send(frame(bytes(command) + data))


def address(a: int) -> bytes:
    return struct.pack("<I", a)
