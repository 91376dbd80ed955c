"""The XCP server's cost to a run, its round trips, and its DAQ rates (issue 17).

1. The kernel's frame time (the kernel's calls alone, `result.wall_time`), interleaved over
   `--reps` rounds in this one process, for `--diagram` (default the engine, models/engine,
   alone at its 100 us frame; `spring_pi` for the small one), `--seconds` of simulated time:

   (a) the plain run (no live interface, no server);
   (b) a live run with the server idle, not paced (calls of 10 ms of simulated time, the
       polled sample every 10 ms);
   (c) the same with a master polling SHORT_UPLOAD of a signal flat out from a raw socket in
       another thread, each round trip timed;
   (d) a live run paced to real time, no server (the baseline of the paced rows);
   (e) the same with the server idle;
   (f) the same streaming `--signals` signals on the frame event at 1 kHz (a DAQ list set up by
       a raw master, the DTOs received and counted in another thread);
   (g) (f) not paced: the kernel flat out, the server streaming beside it (the run waits at a
       boundary while its ring is half full, which the kernel's time does not count).

   (b), (c) and (g) are against (a); (e) and (f) against (d), the same pacing (a paced kernel
   runs 10 ms of simulated time, then sleeps: its caches go cold, (d) against (a) says how
   much).

2. DAQ rates: the same list on the frame event with prescalers 100, 10 and 1 (100 Hz, 1 kHz,
   10 kHz at 100 us frames) for `--rate-seconds` each, paced to real time: the DTOs a raw
   receiver got, against the samples the kernel took, with its SO_RCVBUF as set (`--rcvbuf`).

3. SHORT_UPLOAD round trips from pyxcp (a master in its own process, `--trips` requests) to a
   paced live run.

    python bench/xcp.py [--diagram engine|spring_pi] [--seconds 5] [--reps 5]
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import struct
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DIAGRAMS = {"engine": ROOT / "models" / "engine" / "engine4.blk",
            "spring_pi": ROOT / "models" / "examples" / "spring_pi.blk"}
PYXCP_TRIPS = """
import json, struct, sys, time
from pyxcp.cmdline import ArgumentParser
n, address = int(sys.argv[-2]), int(sys.argv[-1])
sys.argv[1:] = sys.argv[1:-2]
trips = []
with ArgumentParser(description="trips").run() as xcp:
    xcp.connect()
    for _ in range(n):
        t0 = time.perf_counter()
        xcp.shortUpload(8, address)
        trips.append(time.perf_counter() - t0)
    xcp.disconnect()
print(json.dumps(trips))
"""


class Master:
    """A master by hand on a raw socket: commands answered, DTOs counted in a thread."""

    def __init__(self, address: tuple[str, int], rcvbuf: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, rcvbuf)
        self.rcvbuf = self.sock.getsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF)
        self.sock.settimeout(1.0)
        self.address = address
        self.dtos = 0
        self._stop = threading.Event()
        self._answers: list[bytes] = []
        self._got = threading.Condition()
        self._thread = threading.Thread(target=self._receive, daemon=True)
        self._thread.start()

    def ask(self, *command: int, data: bytes = b"") -> bytes:
        packet = bytes(command) + data
        with self._got:
            self._answers.clear()
            self.sock.sendto(struct.pack("<HH", len(packet), 0) + packet, self.address)
            if not self._got.wait_for(lambda: self._answers, timeout=2.0):
                raise TimeoutError(f"no answer to {packet.hex()}")
            return self._answers[0]

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                datagram = self.sock.recv(65535)
            except (TimeoutError, OSError):
                continue
            at = 0
            while at < len(datagram):
                length = struct.unpack_from("<H", datagram, at)[0]
                packet = datagram[at + 4:at + 4 + length]
                at += 4 + length
                if packet[0] >= 0xFC:
                    with self._got:
                        self._answers.append(packet)
                        self._got.notify()
                else:
                    self.dtos += 1

    def daq(self, addresses: list[int], prescaler: int) -> None:
        """One list on the frame event, timestamped, started: an entry per value, up to 170 to
        an ODT (a DTO of 1365 bytes)."""
        odts = [addresses[i:i + 170] for i in range(0, len(addresses), 170)]
        assert self.ask(0xD6)[0] == 0xFF and self.ask(0xD5, 0, 1, 0)[0] == 0xFF
        assert self.ask(0xD4, 0, 0, 0, len(odts))[0] == 0xFF
        for j, odt in enumerate(odts):
            assert self.ask(0xD3, 0, 0, 0, j, len(odt))[0] == 0xFF
        for j, odt in enumerate(odts):
            assert self.ask(0xE2, 0, 0, 0, j, 0)[0] == 0xFF
            for a in odt:
                assert self.ask(0xE1, 0xFF, 8, 0, data=struct.pack("<I", a))[0] == 0xFF
        assert self.ask(0xE0, 0x10, 0, 0, 0, 0, prescaler, 0)[0] == 0xFF
        assert self.ask(0xDE, 1, 0, 0)[0] == 0xFF
        self.odts = len(odts)

    def close(self) -> None:
        self._stop.set()
        self._thread.join()
        self.sock.close()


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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--diagram", choices=list(DIAGRAMS), default="engine")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--signals", type=int, default=32)
    ap.add_argument("--rate-seconds", type=float, default=5.0)
    ap.add_argument("--rcvbuf", type=int, default=4 << 20)
    ap.add_argument("--trips", type=int, default=2000)
    args = ap.parse_args(argv)

    import numpy as np

    import blockc
    from blockc.backends.live import Live
    from blockc.xcp.serve import serve

    program = blockc.compile_file(DIAGRAMS[args.diagram])
    program.run(0.001)  # (loaded)
    h = program.frame
    frames = int(round(args.seconds / h)) + 1

    def frame_us(result) -> float:
        return result.wall_time / frames * 1e6

    def served(pace: float | None, server: bool = True):
        live = Live(pace=pace)
        return live, serve(program, live, ("127.0.0.1", 0)) if server else None

    signals = [s.address for s in served(None)[1].daq.map.signals][:args.signals]
    names = ("(a) plain run", "(b) live, server idle", "(c) live, master polling",
             "(d) live, real time, no server", "(e) live, real time, idle",
             f"(f) live, real time, {len(signals)} at 1 kHz",
             f"(g) live, flat out, {len(signals)} at 1 kHz")
    per: dict[str, list[float]] = {name: [] for name in names}
    trips: list[float] = []
    streamed = {names[5]: [0, 0], names[6]: [0, 0]}  # DTOs received, DTOs of samples taken
    for _ in range(args.reps):
        per[names[0]].append(frame_us(program.run(args.seconds)))
        for name, pace, polling, streaming in ((names[1], None, False, False),
                                               (names[2], None, True, False),
                                               (names[3], 1.0, False, False),
                                               (names[4], 1.0, False, False),
                                               (names[5], 1.0, False, True),
                                               (names[6], None, False, True)):
            live, server = served(pace, server=name != names[3])
            stop = threading.Event()
            master = Master(server.address, args.rcvbuf) if streaming else None
            if polling:
                poller = threading.Thread(target=_poll, args=(server.address, signals[0], stop,
                                                              trips))
                poller.start()
                time.sleep(0.05)  # (connected before the run)
            if master is not None:
                master.ask(0xFF, 0)
                master.daq(signals, round(1e-3 / h))
            result = program.run(args.seconds, live=live)
            stop.set()
            if polling:
                poller.join()
            if master is not None:
                time.sleep(0.2)
                streamed[name][0] += master.dtos
                streamed[name][1] += (frames + round(1e-3 / h) - 1) // round(1e-3 / h) * \
                    master.odts
                master.close()
            if server is not None:
                server.close()
            per[name].append(frame_us(result))
    us = {name: statistics.median(v) for name, v in per.items()}
    print(f"{args.diagram}, {frames} frames of {h * 1e6:g} us, {args.reps} rounds "
          "interleaved, median us per frame (the kernel's calls):")
    for name in names:
        against = names[3] if name[:3] in ("(e)", "(f)") else names[0]
        print(f"  {name:34} {us[name]:8.4f}   x{us[name] / us[against]:.3f} of {against[:3]}")
    for name, (got, sent) in streamed.items():
        print(f"  {name[:3]} received {got} of {sent} DTOs")
    if trips:
        t = np.array(trips) * 1e6
        print(f"  SHORT_UPLOAD round trip, raw socket, while (c) ran: p50 "
              f"{np.percentile(t, 50):.0f} us, p99 {np.percentile(t, 99):.0f} us, "
              f"{len(t)} requests")

    print(f"DAQ rates, {len(signals)} signals on the frame event, {args.rate_seconds:g} s "
          "each, real time:")
    for prescaler, rate in ((100, "100 Hz"), (10, "1 kHz"), (1, "10 kHz")):
        live, server = served(1.0)
        master = Master(server.address, args.rcvbuf)
        master.ask(0xFF, 0)
        master.daq(signals, prescaler)
        t0 = time.perf_counter()
        program.run(args.rate_seconds, live=live)
        wall = time.perf_counter() - t0
        time.sleep(0.3)
        taken = (int(round(args.rate_seconds / h)) + prescaler) // prescaler * master.odts
        print(f"  {rate:7} {master.dtos:7d} of {taken:7d} DTOs received "
              f"({100 * master.dtos / taken:.2f}%), {live.lost} samples lost in the ring, "
              f"the run {wall:.2f} s of wall time, SO_RCVBUF {master.rcvbuf} bytes")
        master.close()
        server.close()

    live, server = served(1.0)
    runner = threading.Thread(target=lambda: program.run(60.0, live=live))
    with tempfile.TemporaryDirectory() as tmp:
        conf = Path(tmp) / "conf.toml"
        conf.write_text(f'TRANSPORT = "ETH"\nHOST = "127.0.0.1"\nPORT = {server.address[1]}\n'
                        'PROTOCOL = "UDP"\nIPV6 = false\nCREATE_DAQ_TIMESTAMPS = false\n')
        script = Path(tmp) / "trips.py"
        script.write_text(PYXCP_TRIPS)
        runner.start()
        done = subprocess.run([sys.executable, str(script), "-c", str(conf), str(args.trips),
                               str(signals[0])], capture_output=True, text=True, timeout=300,
                              cwd=tmp)
    # (the run goes on to its end in its thread: the process exits without waiting for it)
    if done.returncode != 0:
        print(done.stderr[-2000:])
        return 1
    t = np.array(json.loads(done.stdout.strip().splitlines()[-1])) * 1e6
    print(f"SHORT_UPLOAD round trip from pyxcp, paced live run: p50 {np.percentile(t, 50):.0f} "
          f"us, p99 {np.percentile(t, 99):.0f} us, {len(t)} requests")
    return 0


if __name__ == "__main__":
    import os

    code = main()
    sys.stdout.flush()
    os._exit(code)  # (not waiting for the last paced run's thread)
