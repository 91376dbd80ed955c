"""A pyxcp master against a live run (tests/xcp/test_server.py): it waits until the signal r
reads 1.0, writes the parameter sp = 3.0, waits until r reads 3.0 (the write applied at a
frame boundary and sampled), tries tau = -1 (refused), reads sp back, and prints JSON.
Addresses: sp and tau are parameters 0 and 1, r is signal 0 (blockc/xcp/memory.py)."""

import json
import struct
import time

from pyxcp.cmdline import ArgumentParser

SP, TAU, R = 0x10000, 0x10008, 0x100000


def _read(xcp, address: int) -> float:
    return struct.unpack("<d", xcp.shortUpload(8, address))[0]


def _until(xcp, address: int, value: float, limit: float = 20.0) -> float:
    start = time.monotonic()
    while time.monotonic() - start < limit:
        if _read(xcp, address) == value:
            return time.monotonic() - start
        time.sleep(0.005)
    raise SystemExit(f"0x{address:X} never read {value}")


said: dict = {}
with ArgumentParser(description="blockc's live test master").run() as xcp:
    xcp.connect()
    said["waited"] = _until(xcp, R, 1.0)
    said["sp"] = _read(xcp, SP)
    xcp.shortDownload(SP, 0, struct.pack("<d", 3.0))
    said["seen_after"] = _until(xcp, R, 3.0)
    said["sp_after"] = _read(xcp, SP)
    try:
        xcp.shortDownload(TAU, 0, struct.pack("<d", -1.0))
        said["bad"] = "accepted"
    except BaseException as exc:  # noqa: BLE001 (pyxcp's SystemExit)
        said["bad"] = str(exc)
    xcp.disconnect()
print(json.dumps(said))
