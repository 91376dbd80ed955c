"""The I/O unit frame format (blockc/packet.py, docs/io.md): images survive the trip, and every
kind of bad datagram is rejected with its reason and counted, never a crash."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from blockc.backends.hw import packet
from blockc.backends.hw.packet import COMMAND, SENSORS, SIZE, Receiver, Rejected, decode, encode


def _image(seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.concatenate([rng.uniform(-10, 10, 64), rng.integers(0, 2, 64).astype(float)])


def test_an_image_survives_the_trip_bit_for_bit() -> None:
    img = _image()
    data = encode(SENSORS, 0xBEEF, 7, 123456789, img)
    assert len(data) == SIZE == 556
    p = decode(data, kind=SENSORS, session=0xBEEF)
    assert (p.kind, p.session, p.seq, p.frame) == (SENSORS, 0xBEEF, 7, 123456789)
    np.testing.assert_array_equal(Receiver(SENSORS, 0xBEEF).image(p), img)
    # the layout of docs/io.md: magic, version, kind, session, seq, frame, counts, payload, crc
    assert data[:4] == b"BKIO" and struct.unpack_from("<HH", data, 4) == (1, SENSORS)
    assert struct.unpack_from("<d", data, 28)[0] == img[0]
    assert struct.unpack_from("<I", data, 552)[0] == zlib.crc32(data[:552])


def _rejected(data: bytes, kind: int = SENSORS, session: int = 1) -> str:
    with pytest.raises(Rejected) as info:
        decode(data, kind=kind, session=session)
    return info.value.reason


def _resealed(data: bytearray) -> bytes:
    data[552:556] = struct.pack("<I", zlib.crc32(bytes(data[:552])))
    return bytes(data)


def test_each_bad_datagram_has_its_reason() -> None:
    good = bytearray(encode(SENSORS, 1, 1, 0, _image()))
    assert _rejected(bytes(good[:-1])) == "size"
    assert _rejected(bytes(good) + b"\0") == "size"
    bad = bytearray(good)
    bad[0:4] = b"XXXX"
    assert _rejected(_resealed(bad)) == "magic"
    bad = bytearray(good)
    bad[4:6] = struct.pack("<H", 2)
    assert _rejected(_resealed(bad)) == "version"
    bad = bytearray(good)
    bad[100] ^= 0x01  # one flipped bit in the payload
    assert _rejected(bytes(bad)) == "checksum"
    assert _rejected(bytes(good), kind=COMMAND) == "kind"
    assert _rejected(bytes(good), session=2) == "session"


def test_the_receiver_counts_duplicates_late_and_lost_packets() -> None:
    rx = Receiver(SENSORS, 9)
    send = [encode(SENSORS, 9, s, s, _image(s)) for s in range(1, 8)]
    assert rx.take(send[0]).seq == 1
    assert rx.take(send[0]) is None  # the same again
    assert rx.take(send[2]).seq == 3  # 2 was lost (or is late)
    assert rx.take(send[1]) is None  # ... late: after 3
    assert rx.take(b"nonsense") is None
    assert rx.take(encode(SENSORS, 8, 4, 4, _image())) is None  # another run
    assert rx.take(send[6]).seq == 7
    assert rx.accepted == 3 and rx.lost == 1 + 3
    assert rx.counts == {"size": 1, "magic": 0, "version": 0, "checksum": 0, "kind": 0,
                         "session": 1, "duplicate": 1, "late": 1}


@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=0, max_size=700))
def test_any_bytes_are_a_packet_or_a_reason(data: bytes) -> None:
    try:
        decode(data, kind=SENSORS, session=1)
    except Rejected as exc:
        assert exc.reason in Receiver(SENSORS, 1).counts


@settings(max_examples=200, deadline=None)
@given(st.integers(0, SIZE - 1), st.integers(1, 255))
def test_a_corrupted_byte_is_always_caught(pos: int, xor: int) -> None:
    data = bytearray(encode(COMMAND, 5, 3, 3, _image(1)))
    data[pos] ^= xor
    assert _rejected(bytes(data), kind=COMMAND, session=5) in ("magic", "version", "checksum")


def test_images_must_be_whole() -> None:
    with pytest.raises(ValueError, match="128 elements"):
        encode(SENSORS, 1, 1, 0, np.zeros(10))
    assert packet.VERSION == 1


def test_the_kernels_checksum_is_zlibs() -> None:
    """The hardware kernel's CRC-32 (eight bytes a step) against zlib's, on random bytes of
    every length up to two datagrams' and at odd offsets."""
    from numba import njit

    from blockc.backends.hw.exchange import crc32

    crc = njit(lambda buf, start, n: crc32(buf, start, n))
    rng = np.random.default_rng(3)
    data = rng.integers(0, 256, 1200, dtype=np.uint8)
    for n in [*range(0, 40), 551, 552, 553, 1100]:
        for start in (0, 1, 7):
            assert crc(data, start, n) == zlib.crc32(data[start:start + n].tobytes()), (n, start)
