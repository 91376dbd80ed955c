"""An XCP-on-UDP master: what `blockc console --attach` speaks to a run's server (server.py), or
to any slave that answers the same commands.

`XcpMaster(("127.0.0.1", 5555)).connect()` then commands, each waiting for its response (a
negative one raises `XcpError` with the standard's name of its code), from any thread: reads
(SHORT_UPLOAD, the A2L by GET_ID and UPLOAD), writes (SHORT_DOWNLOAD), the DAQ clock, and
dynamic DAQ lists set up from scratch (`daq`: FREE_DAQ, ALLOC_DAQ, ALLOC_ODT, ALLOC_ODT_ENTRY,
SET_DAQ_PTR, WRITE_DAQ, SET_DAQ_LIST_MODE with timestamps, START_STOP_DAQ_LIST select,
START_STOP_SYNCH). A thread of its own receives: responses go to the waiting command, DTOs to
`on_dto(pid, payload)`. Packets are framed as XCP on Ethernet frames them (a 2-byte length
and a 2-byte counter, little-endian); byte order is Intel's, as the server says at CONNECT.
"""

from __future__ import annotations

import contextlib
import queue
import socket
import struct
import threading
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import BlockcError
from .daq import (
    ALLOC_DAQ,
    ALLOC_ODT,
    ALLOC_ODT_ENTRY,
    FREE_DAQ,
    GET_DAQ_CLOCK,
    SET_DAQ_LIST_MODE,
    SET_DAQ_PTR,
    START_STOP_DAQ_LIST,
    START_STOP_SYNCH,
    WRITE_DAQ,
)
from .protocol import (
    CONNECT,
    DISCONNECT,
    ERR,
    GET_ID,
    ID_A2L_FILE,
    RES,
    SHORT_DOWNLOAD,
    SHORT_UPLOAD,
    UPLOAD,
)

__all__ = ["MOST_PRESCALER", "DaqListSetup", "XcpError", "XcpMaster"]

MOST_PRESCALER = 255  # (SET_DAQ_LIST_MODE's prescaler is a byte)

_HEADER = struct.Struct("<HH")
_MODE_TIMESTAMP = 0x10
_TIMESTAMP_BYTES = 4  # (the DTO's timestamp: what this master asks for and reads)
# the standard's names of the error codes a master may be told
ERROR_NAMES = {0x00: "ERR_CMD_SYNCH", 0x10: "ERR_CMD_BUSY", 0x11: "ERR_DAQ_ACTIVE",
               0x12: "ERR_PGM_ACTIVE", 0x20: "ERR_CMD_UNKNOWN", 0x21: "ERR_CMD_SYNTAX",
               0x22: "ERR_OUT_OF_RANGE", 0x23: "ERR_WRITE_PROTECTED",
               0x24: "ERR_ACCESS_DENIED", 0x25: "ERR_ACCESS_LOCKED",
               0x26: "ERR_PAGE_NOT_VALID", 0x27: "ERR_MODE_NOT_VALID",
               0x28: "ERR_SEGMENT_NOT_VALID", 0x29: "ERR_SEQUENCE", 0x2A: "ERR_DAQ_CONFIG",
               0x30: "ERR_MEMORY_OVERFLOW", 0x31: "ERR_GENERIC", 0x32: "ERR_VERIFY"}


class XcpError(BlockcError):
    """A command the slave refused (its code), or one it did not answer."""

    def __init__(self, message: str, code: int | None = None):
        super().__init__(message)
        self.code = code


@dataclass(frozen=True)
class DaqListSetup:
    """One DAQ list: an event, a prescaler, and the 8-byte values it samples (addresses)."""

    event: int
    prescaler: int
    addresses: tuple[int, ...]


class XcpMaster:
    def __init__(self, address: tuple[str, int], timeout: float = 1.0,
                 on_dto: Callable[[int, bytes], None] | None = None):
        self.address, self.timeout, self.on_dto = address, timeout, on_dto
        self.max_cto = self.max_dto = 0
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._sock.settimeout(0.1)
        self._answers: queue.Queue[bytes] = queue.Queue()
        self._lock = threading.Lock()  # (one command at a time)
        self._counter = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._receive, name="blockc-xcp-master",
                                        daemon=True)
        self._thread.start()

    # ---- the session
    def connect(self) -> XcpMaster:
        try:
            answer = self.command(CONNECT, 0)
        except XcpError as exc:
            if exc.code is not None:
                raise
            raise XcpError(f"no XCP server answers at {self._where()} (is the run served "
                           "with --xcp?)") from None
        if len(answer) < 8:
            raise XcpError(f"the XCP slave at {self._where()} answered CONNECT oddly")
        _, _resources, basic, self.max_cto, self.max_dto = struct.unpack_from("<BBBBH", answer)
        if basic & 0x01:
            raise XcpError(f"the XCP slave at {self._where()} is big-endian (Motorola byte "
                           "order): not one this master reads")
        return self

    def close(self) -> None:
        with contextlib.suppress(XcpError):  # (gone already)
            self.command(DISCONNECT)
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()

    def command(self, code: int, *args: int, data: bytes = b"") -> bytes:
        """Send a command; its positive response (a negative one raises XcpError)."""
        packet = bytes((code, *args)) + data
        with self._lock:
            while not self._answers.empty():  # (a late answer to a command that timed out)
                self._answers.get_nowait()
            self._sock.sendto(_HEADER.pack(len(packet), self._counter & 0xFFFF) + packet,
                              self.address)
            self._counter += 1
            try:
                answer = self._answers.get(timeout=self.timeout)
            except queue.Empty:
                raise XcpError(f"the XCP slave at {self._where()} does not answer "
                               f"(command 0x{code:02X})") from None
        if answer[0] == ERR:
            err = answer[1] if len(answer) > 1 else -1
            raise XcpError(f"the XCP slave refused command 0x{code:02X}: "
                           f"{ERROR_NAMES.get(err, f'error 0x{err:02X}')}", err)
        if answer[0] != RES:
            raise XcpError(f"the XCP slave answered command 0x{code:02X} with 0x{answer[0]:02X}")
        return answer

    # ---- memory
    def a2l(self) -> str:
        """The A2L the slave serves (GET_ID's upload)."""
        answer = self.command(GET_ID, ID_A2L_FILE)
        mode, size = answer[1], struct.unpack_from("<I", answer, 4)[0]
        if mode & 0x01:  # (the text in the answer itself: not what this server does)
            return answer[8:8 + size].decode("utf-8", "replace")
        return self.upload(size).decode("utf-8", "replace")

    def upload(self, size: int) -> bytes:
        """`size` bytes from the MTA on (UPLOAD, a packet's worth at a time)."""
        out = bytearray()
        while len(out) < size:
            n = min(size - len(out), self.max_cto - 1)
            out += self.command(UPLOAD, n)[1:1 + n]
        return bytes(out)

    def read_double(self, address: int) -> float:
        data = self.command(SHORT_UPLOAD, 8, 0, 0, data=struct.pack("<I", address))
        return struct.unpack_from("<d", data, 1)[0]

    def write_double(self, address: int, value: float) -> None:
        self.command(SHORT_DOWNLOAD, 8, 0, 0, data=struct.pack("<Id", address, value))

    def daq_clock(self) -> int:
        """The slave's DAQ clock now (its timestamp unit: a run's simulated microseconds)."""
        return struct.unpack_from("<I", self.command(GET_DAQ_CLOCK), 4)[0]

    # ---- DAQ
    def values_per_odt(self) -> int:
        """8-byte values one ODT carries: the first of a list, with its PID and timestamp."""
        return (self.max_dto - 1 - _TIMESTAMP_BYTES) // 8

    def daq(self, lists: list[DaqListSetup]) -> list[int]:
        """Stop every list, set these up from scratch, one ODT each, with timestamps, and
        start them together; the first (absolute) PID of each. None: all stopped."""
        most = self.values_per_odt()  # (refused before the running lists are stopped)
        if any(len(s.addresses) > most for s in lists):
            raise XcpError(f"a DAQ list of this master holds up to {most} values (one ODT "
                           f"of {self.max_dto} bytes)")
        self.command(START_STOP_SYNCH, 0)
        self.command(FREE_DAQ)
        if not lists:
            return []
        self.command(ALLOC_DAQ, 0, *struct.pack("<H", len(lists)))
        for number, _ in enumerate(lists):
            self.command(ALLOC_ODT, 0, *struct.pack("<HB", number, 1))
        for number, s in enumerate(lists):
            self.command(ALLOC_ODT_ENTRY, 0, *struct.pack("<HBB", number, 0, len(s.addresses)))
        pids = []
        for number, s in enumerate(lists):
            for entry, address in enumerate(s.addresses):
                self.command(SET_DAQ_PTR, 0, *struct.pack("<HBB", number, 0, entry))
                self.command(WRITE_DAQ, *struct.pack("<BBBI", 0xFF, 8, 0, address))
            prescaler = min(s.prescaler, MOST_PRESCALER)
            self.command(SET_DAQ_LIST_MODE, *struct.pack("<BHHBB", _MODE_TIMESTAMP, number,
                                                         s.event, prescaler, 0))
            answer = self.command(START_STOP_DAQ_LIST, *struct.pack("<BH", 2, number))
            pids.append(answer[1])
        self.command(START_STOP_SYNCH, 1)
        return pids

    # ---- inside
    def _where(self) -> str:
        return f"{self.address[0]}:{self.address[1]}"

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                datagram = self._sock.recv(65535)
            except (TimeoutError, OSError):
                continue
            at = 0
            while at + _HEADER.size <= len(datagram):
                length, _ = _HEADER.unpack_from(datagram, at)
                packet = datagram[at + _HEADER.size:at + _HEADER.size + length]
                at += _HEADER.size + length
                if not packet:
                    continue
                if packet[0] >= 0xFC:  # (a response, an event, a service request)
                    if packet[0] in (RES, ERR):
                        self._answers.put(packet)
                elif self.on_dto is not None:
                    self.on_dto(packet[0], packet[1:])
