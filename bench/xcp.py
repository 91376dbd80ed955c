"""The XCP server's cost to a run, and its round trip (issue 17).

spring_pi (models/examples) for `--seconds` of simulated time, not paced, interleaved over
`--reps` rounds in this one process:

  (a) the plain run (no live interface, no server);
  (b) a live run (backends/live.py: calls of 10 ms of simulated time, a sample at each
      boundary) with the XCP server idle;
  (c) the same with a master polling: a raw UDP socket in another thread sending SHORT_UPLOAD
      of a signal as fast as the answers come back, each round trip timed.

Printed: us per frame of each and the ratios to (a); the round trip's p50 and p99 (us), and
how many the master made. DAQ (streamed samples) is not built yet: its rates are not measured.

    python bench/xcp.py [--seconds 20] [--reps 5]
"""

from __future__ import annotations

import argparse
import socket
import statistics
import struct
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args(argv)

    import numpy as np

    import blockc
    from blockc.backends.live import Live
    from blockc.xcp import memory_map, write_a2l
    from blockc.xcp.memory import SIGNALS_BASE, MapMemory
    from blockc.xcp.server import XcpServer

    program = blockc.compile_file(ROOT / "models" / "examples" / "spring_pi.blk")
    program.run(0.01)  # (loaded)
    mm = memory_map(program.ir, program.generated, program.schedule.types)
    frames = int(round(args.seconds / program.frame)) + 1
    names = ("plain run", "live, server idle", "live, master polling")
    per: dict[str, list[float]] = {name: [] for name in names}
    trips: list[float] = []

    def frame_us(result) -> float:
        return result.wall_time / frames * 1e6

    for _ in range(args.reps):
        per[names[0]].append(frame_us(program.run(args.seconds)))
        for polling, name in ((False, names[1]), (True, names[2])):
            live = Live()
            memory = MapMemory(mm, write_a2l(mm), live.values, live.sample)
            with XcpServer(memory, ("127.0.0.1", 0)) as server:
                stop = threading.Event()
                poller = threading.Thread(target=_poll, args=(server.address, SIGNALS_BASE,
                                                              stop, trips))
                if polling:
                    poller.start()
                    time.sleep(0.05)  # (connected before the run)
                result = program.run(args.seconds, live=live)
                stop.set()
                if polling:
                    poller.join()
            per[name].append(frame_us(result))
    us = {name: statistics.median(v) for name, v in per.items()}
    print(f"spring_pi, {frames} frames, {args.reps} rounds interleaved, median us per frame "
          f"({program.frame * 1e6:g} us frames):")
    for name in names:
        print(f"  {name:24} {us[name]:8.4f}   x{us[name] / us[names[0]]:.3f}")
    if trips:
        t = np.array(trips) * 1e6
        print(f"  SHORT_UPLOAD round trip (raw socket, while running): p50 "
              f"{np.percentile(t, 50):.0f} us, p99 {np.percentile(t, 99):.0f} us, "
              f"{len(t)} requests")
    return 0


def _poll(address: tuple[str, int], signal: int, stop: threading.Event,
          trips: list[float]) -> None:
    """A master by hand: CONNECT, then SHORT_UPLOAD of one signal until `stop`."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(1.0)

    def ask(packet: bytes) -> None:
        sock.sendto(struct.pack("<HH", len(packet), 0) + packet, address)
        sock.recv(1024)

    ask(bytes((0xFF, 0)))
    request = bytes((0xF4, 8, 0, 0)) + struct.pack("<I", signal)
    while not stop.is_set():
        t0 = time.perf_counter()
        ask(request)
        trips.append(time.perf_counter() - t0)
    sock.close()


if __name__ == "__main__":
    sys.exit(main())
