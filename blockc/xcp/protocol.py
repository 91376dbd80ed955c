"""The XCP slave's protocol layer: one command packet (CTO) in, its response out.

`Slave.handle(packet)` answers the standard's commands this server implements (docs/xcp.md,
"Commands") against a `Memory`, the map of a program (memory.py) as a run serves it. A command
before CONNECT is dropped (no response, counted: the standard's rule for a slave not
connected); a command the slave does not know gets ERR_CMD_UNKNOWN, a malformed one
ERR_CMD_SYNTAX, a read or write outside the map ERR_ACCESS_DENIED, a write to what may not be
written (a signal, the EPK, a structural parameter, any write without `calibrate`)
ERR_WRITE_PROTECTED, a value the program's checks refuse ERR_OUT_OF_RANGE. Byte order is
Intel's (little-endian), the address granularity a byte, as CONNECT says.

The Ethernet framing (a 2-byte length and a 2-byte counter before each packet) is the
transport's (server.py).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field
from typing import Protocol

__all__ = ["CONNECT", "ERR", "DaqCommands", "Memory", "RES", "Slave", "XcpRefusal"]

RES, ERR = 0xFF, 0xFE
# commands (the standard's codes)
CONNECT, DISCONNECT, GET_STATUS, SYNCH = 0xFF, 0xFE, 0xFD, 0xFC
GET_COMM_MODE_INFO, GET_ID, SET_MTA, UPLOAD, SHORT_UPLOAD = 0xFB, 0xFA, 0xF6, 0xF5, 0xF4
BUILD_CHECKSUM, DOWNLOAD, SHORT_DOWNLOAD, LEVEL_1 = 0xF3, 0xF0, 0xED, 0xC0
GET_VERSION = 0x00  # (LEVEL_1's sub-command)
# error codes
ERR_CMD_SYNCH, ERR_CMD_UNKNOWN, ERR_CMD_SYNTAX, ERR_OUT_OF_RANGE = 0x00, 0x20, 0x21, 0x22
ERR_WRITE_PROTECTED, ERR_ACCESS_DENIED = 0x23, 0x24
ERR_DAQ_ACTIVE, ERR_MODE_NOT_VALID, ERR_SEQUENCE, ERR_DAQ_CONFIG = 0x11, 0x27, 0x29, 0x2A
ERR_MEMORY_OVERFLOW = 0x30

MAX_CTO = 255  # (bytes of a command or response packet)
MAX_DTO = 1400  # (of a data packet: within an Ethernet frame)
PROTOCOL_VERSION, TRANSPORT_VERSION = 1, 1
RESOURCE_CAL_PAG, RESOURCE_DAQ = 0x01, 0x04
GET_DAQ_EVENT_INFO = 0xD7  # (a DAQ command whose answer leaves the event's name to upload)
SESSION_DAQ_RUNNING = 0x40
CRC_32 = 0x09  # BUILD_CHECKSUM's type: the CRC-32 of zlib (ISO-HDLC)
ID_A2L_NAME, ID_A2L_FILE = 1, 4  # GET_ID's types: the A2L's name, the A2L to upload
ID_ADDRESS = 0xFF00_0000  # where GET_ID's text is uploaded from (outside the map)


class XcpRefusal(Exception):
    """A command refused: its XCP error code."""

    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


class Memory(Protocol):
    """What the slave reads and writes: the memory map of a run (memory.py)."""

    def read(self, address: int, size: int) -> bytes:
        """`size` bytes from `address`, or XcpRefusal."""

    def write(self, address: int, data: bytes) -> None:
        """Write `data` at `address` (applied at a frame boundary), or XcpRefusal."""

    def identification(self, kind: int) -> bytes:
        """What GET_ID of `kind` answers (b"": none)."""


class DaqCommands(Protocol):
    """The DAQ commands of a slave that offers them (daq.py)."""

    commands: frozenset[int]
    running: bool  # a list is running
    name_for_upload: bytes  # GET_DAQ_EVENT_INFO's event name

    def answer(self, code: int, packet: bytes) -> bytes:
        """The response to a DAQ command, or XcpRefusal."""

    def reset(self) -> None:
        """Stop and free every list (a session ends or begins)."""


@dataclass
class Slave:
    memory: Memory
    daq: DaqCommands | None = None
    connected: bool = False
    mta: int = 0
    dropped: int = 0  # packets dropped (before CONNECT, or empty)
    counts: dict[int, int] = field(default_factory=dict)  # commands answered, by code
    _id: bytes = b""

    def handle(self, packet: bytes) -> bytes | None:
        """The response to one command packet (None: none is sent)."""
        if not packet:
            self.dropped += 1
            return None
        code = packet[0]
        if not self.connected and code != CONNECT:
            self.dropped += 1
            return None
        self.counts[code] = self.counts.get(code, 0) + 1
        try:
            return self._answer(code, packet)
        except XcpRefusal as refusal:
            return bytes((ERR, refusal.code))
        except (struct.error, IndexError):
            return bytes((ERR, ERR_CMD_SYNTAX))

    def _answer(self, code: int, p: bytes) -> bytes:
        if code == CONNECT:
            if self.daq is not None:  # (a new session: no lists of the one before)
                self.daq.reset()
            self.connected = True
            basic = 0x80  # (Intel byte order, byte granularity, GET_COMM_MODE_INFO offered)
            resources = RESOURCE_CAL_PAG | (RESOURCE_DAQ if self.daq is not None else 0)
            return struct.pack("<BBBBHBB", RES, resources, basic, MAX_CTO, MAX_DTO,
                               PROTOCOL_VERSION, TRANSPORT_VERSION)
        if code == DISCONNECT:
            if self.daq is not None:
                self.daq.reset()
            self.connected = False
            return bytes((RES,))
        if code == GET_STATUS:
            session = SESSION_DAQ_RUNNING if self.daq is not None and self.daq.running else 0
            return struct.pack("<BBBBH", RES, session, 0, 0, 0)
        if code == SYNCH:
            return bytes((ERR, ERR_CMD_SYNCH))
        if code == GET_COMM_MODE_INFO:
            return struct.pack("<BBBBBBBB", RES, 0, 0, 0, 0, 0, 0, 0x10)
        if code == GET_ID:
            self._id = self.memory.identification(p[1])
            self.mta = ID_ADDRESS
            return struct.pack("<BBHI", RES, 0, 0, len(self._id))  # (mode 0: upload it)
        if code == SET_MTA:
            self.mta = struct.unpack_from("<I", p, 4)[0]
            return bytes((RES,))
        if code == UPLOAD:
            data = self._read(self.mta, self._size(p[1], MAX_CTO - 1))
            self.mta += len(data)
            return bytes((RES,)) + data
        if code == SHORT_UPLOAD:
            size = self._size(p[1], MAX_CTO - 1)
            return bytes((RES,)) + self._read(struct.unpack_from("<I", p, 4)[0], size)
        if code == BUILD_CHECKSUM:
            size = struct.unpack_from("<I", p, 4)[0]
            crc = zlib.crc32(self._read(self.mta, size))
            self.mta += size
            return struct.pack("<BBHI", RES, CRC_32, 0, crc)
        if code == DOWNLOAD:
            size = self._size(p[1], MAX_CTO - 2)
            data = p[2:2 + size]
            if len(data) != size:
                raise XcpRefusal(ERR_CMD_SYNTAX)
            self.memory.write(self.mta, data)
            self.mta += size
            return bytes((RES,))
        if code == SHORT_DOWNLOAD:
            size = self._size(p[1], MAX_CTO - 8)
            data = p[8:8 + size]
            if len(data) != size:
                raise XcpRefusal(ERR_CMD_SYNTAX)
            self.memory.write(struct.unpack_from("<I", p, 4)[0], data)
            return bytes((RES,))
        if self.daq is not None and code in self.daq.commands:
            answer = self.daq.answer(code, p)
            if code == GET_DAQ_EVENT_INFO:  # (its name is uploaded from the MTA)
                self._id, self.mta = self.daq.name_for_upload, ID_ADDRESS
            return answer
        if code == LEVEL_1 and p[1] == GET_VERSION:
            return struct.pack("<BBBBBB", RES, 0, PROTOCOL_VERSION, 0, TRANSPORT_VERSION, 0)
        raise XcpRefusal(ERR_CMD_UNKNOWN)

    @staticmethod
    def _size(size: int, most: int) -> int:
        if not 1 <= size <= most:
            raise XcpRefusal(ERR_OUT_OF_RANGE)
        return size

    def _read(self, address: int, size: int) -> bytes:
        if address >= ID_ADDRESS:  # (GET_ID's text)
            start = address - ID_ADDRESS
            if start + size > len(self._id):
                raise XcpRefusal(ERR_ACCESS_DENIED)
            return self._id[start:start + size]
        return self.memory.read(address, size)
