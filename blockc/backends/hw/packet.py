"""The I/O unit frame format (docs/io.md, version 1): one UDP datagram per image per frame.

Little-endian, fixed size (556 bytes):

    offset size  field
    0      4     magic b"BKIO"
    4      2     version (1)
    6      2     kind: 1 command (controller outputs to the unit), 2 sensors (unit to controller)
    8      4     session: a random number per run; a packet of another run is not ours
    12     4     seq: 1, 2, 3, ... per sender and session
    16     8     frame: the index of the frame whose image this is
    24     2     analog channels in the payload (64)
    26     2     digital lines in the payload (64)
    28     512   analog values, float64 volts, channel 0 first
    540    8     digital lines, bit i = line i
    548    4     flags: bit 0 "final", the sender's last datagram (its outputs are safe and it
                 stops); the other bits 0
    552    4     CRC-32 (zlib) of bytes 0..551

`decode` checks a datagram and says why it is rejected; `Receiver` keeps the counts a run
reports (wrong size, magic, version, kind, session, checksum; duplicates, late and lost ones).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

import numpy as np

from ...blocks.io import N_ANALOG, N_DIGITAL

__all__ = ["COMMAND", "SENSORS", "SIZE", "VERSION", "Packet", "Receiver", "decode", "encode"]

MAGIC = b"BKIO"
VERSION = 1
COMMAND, SENSORS = 1, 2
_HEAD = struct.Struct("<4sHHIIQHH")
ANALOG_AT = _HEAD.size  # 28: where the payload's analog values start
LINES_AT = ANALOG_AT + 8 * N_ANALOG  # 540
CRC_AT = LINES_AT + 8 + 4  # 552
SIZE = CRC_AT + 4  # 556
# why a datagram is not the next packet of this run (the counters a run reports)
REJECTIONS = ("size", "magic", "version", "checksum", "kind", "session", "duplicate", "late")


@dataclass(frozen=True)
class Packet:
    kind: int
    session: int
    seq: int
    frame: int
    analog: np.ndarray  # N_ANALOG volts
    digital: np.ndarray  # N_DIGITAL booleans
    flags: int = 0


FINAL = 1  # the flag of a sender's last datagram


def encode(kind: int, session: int, seq: int, frame: int, image: np.ndarray,
           flags: int = 0) -> bytes:
    """A datagram for one image (analog channels then digital lines, as the kernel's images)."""
    image = np.asarray(image, dtype=np.float64)
    if image.shape != (N_ANALOG + N_DIGITAL,):
        raise ValueError(f"an image has {N_ANALOG + N_DIGITAL} elements, got {image.shape}")
    bits = 0
    for i, v in enumerate(image[N_ANALOG:]):
        if v > 0.5:
            bits |= 1 << i
    body = (_HEAD.pack(MAGIC, VERSION, kind, session & 0xFFFFFFFF, seq & 0xFFFFFFFF, frame,
                       N_ANALOG, N_DIGITAL)
            + image[:N_ANALOG].astype("<f8").tobytes() + struct.pack("<QI", bits, flags))
    return body + struct.pack("<I", zlib.crc32(body))


class Rejected(Exception):
    """Why a datagram is not a packet of this run: `reason` is one of Receiver's counters."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(detail)
        self.reason = reason


def decode(data: bytes, *, kind: int, session: int) -> Packet:
    """The packet in `data`, or Rejected with the reason."""
    if len(data) != SIZE:
        raise Rejected("size", f"a packet has {SIZE} bytes, got {len(data)}")
    magic, version, k, sess, seq, frame, na, nd = _HEAD.unpack_from(data)
    if magic != MAGIC:
        raise Rejected("magic", f"not a blockc I/O packet (magic {magic!r})")
    if version != VERSION:
        raise Rejected("version", f"version {version}, this side speaks {VERSION}")
    (crc,) = struct.unpack_from("<I", data, CRC_AT)
    if crc != zlib.crc32(data[:CRC_AT]):
        raise Rejected("checksum", "the checksum does not match: the packet is damaged")
    if na != N_ANALOG or nd != N_DIGITAL:
        raise Rejected("size", f"{na} analog channels and {nd} lines, expected "
                               f"{N_ANALOG} and {N_DIGITAL}")
    if k != kind:
        raise Rejected("kind", f"kind {k}, expected {kind}")
    if sess != session & 0xFFFFFFFF:
        raise Rejected("session", f"session {sess:#x} is not this run's {session:#x}")
    analog = np.frombuffer(data, dtype="<f8", count=N_ANALOG, offset=ANALOG_AT).copy()
    bits, flags = struct.unpack_from("<QI", data, LINES_AT)
    digital = np.array([(bits >> i) & 1 == 1 for i in range(N_DIGITAL)])
    return Packet(k, sess, seq, frame, analog, digital, flags)


@dataclass
class Receiver:
    """Accepts the packets of one sender in one session, in order, and counts the rest."""

    kind: int
    session: int
    last_seq: int = 0
    accepted: int = 0
    lost: int = 0  # sequence numbers skipped over
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REJECTIONS, 0))

    def take(self, data: bytes) -> Packet | None:
        """The packet if it is the next one of this run (a later one counts the gap as lost),
        else None, counted by its reason."""
        try:
            p = decode(data, kind=self.kind, session=self.session)
        except Rejected as exc:
            self.counts[exc.reason] += 1
            return None
        if p.seq == self.last_seq:
            self.counts["duplicate"] += 1
            return None
        if p.seq < self.last_seq:
            self.counts["late"] += 1
            return None
        self.lost += p.seq - self.last_seq - 1
        self.last_seq = p.seq
        self.accepted += 1
        return p

    def image(self, p: Packet) -> np.ndarray:
        """The packet as a kernel image (analog volts, then lines as 0.0/1.0)."""
        return np.concatenate([p.analog, p.digital.astype(np.float64)])
