"""A pyxcp master run by tests/xcp/test_server.py in a process of its own (pyxcp reads its
configuration from the command line: `python xcp_master.py -c conf.toml`): it connects to the
blockc server, reads and writes, and prints what it saw as JSON."""

import json
import struct

from pyxcp.cmdline import ArgumentParser


def _refused(call) -> str:
    """What a refused command raised (pyxcp raises SystemExit with the XCP error's name)."""
    try:
        call()
    except BaseException as exc:  # noqa: BLE001 (pyxcp's SystemExit)
        return str(exc)
    return "accepted"


said: dict = {}
with ArgumentParser(description="blockc's test master").run() as xcp:
    reply = xcp.connect()
    said["max_cto"], said["max_dto"] = reply.maxCto, reply.maxDto
    said["a2l"] = xcp.identifier(4)
    said["a2l_name"] = xcp.identifier(1)
    said["epk"] = xcp.shortUpload(36, 0).decode("ascii", "replace")  # (the test's: 36 bytes)
    said["kp"] = struct.unpack("<d", xcp.shortUpload(8, 0x10008))[0]
    xcp.setMta(0x10008)
    xcp.download(struct.pack("<d", 4.5))
    said["signal_write"] = _refused(lambda: xcp.shortDownload(0x100000, 0, bytes(8)))
    said["unmapped_read"] = _refused(lambda: xcp.shortUpload(8, 0x0F000000))
    said["bad_value"] = _refused(lambda: xcp.shortDownload(0x10000, 0,  # (tau = -1 s)
                                                           struct.pack("<d", -1.0)))
    said["r"] = struct.unpack("<d", xcp.shortUpload(8, 0x100000))[0]
    xcp.disconnect()
    again = xcp.connect()  # (disconnect and connect again)
    said["again"] = again.maxCto
    xcp.disconnect()
print(json.dumps(said))
