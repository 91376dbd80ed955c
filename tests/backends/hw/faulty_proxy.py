"""A UDP proxy that damages the traffic between a controller and the rig at stated rates, and
keeps the books of what it did, so that a test can check the link's counts against them.

The controller connects to the proxy's port; the proxy forwards to the rig. Each data
datagram (not the hello) of a frame inside `window` may get one fault, drawn with the seeded
generator: drop, duplicate, corrupt (one payload byte flipped), reorder (sent after the next
one of its direction) or delay (held while `delay` later ones of its direction pass: overtaken
whatever the machine's speed). Faults are at least `spacing` frames apart, so that each one's
effect on a lock-step run can be told apart.
"""

from __future__ import annotations

import random
import select
import socket
import threading
from collections import Counter

FAULTS = ("drop", "duplicate", "corrupt", "reorder", "delay")


class FaultyProxy(threading.Thread):
    def __init__(self, rig: tuple[str, int], rates: dict[str, float], *, seed: int = 1,
                 window: tuple[int, int] = (10, 10**9), spacing: int = 10,
                 delay: int = 20) -> None:
        super().__init__(daemon=True)
        self.rates, self.window, self.spacing, self.delay = rates, window, spacing, delay
        self.rng = random.Random(seed)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.connect(rig)
        self.controller: tuple[str, int] | None = None
        # what was done to the traffic towards the rig ("to_rig") and towards the controller
        self.done = {"to_rig": Counter(), "to_controller": Counter()}
        self._held: dict[str, bytes | None] = {"to_rig": None, "to_controller": None}
        self._later: list[list] = []  # [datagrams still to pass, direction, datagram]
        self._last_fault = -(10**9)
        self._halt = threading.Event()

    def _out(self, direction: str, data: bytes) -> None:
        if direction == "to_rig":
            self.back.send(data)
        elif self.controller is not None:
            self.front.sendto(data, self.controller)

    def _fault(self, frame: int) -> str | None:
        lo, hi = self.window
        if not lo <= frame < hi or frame - self._last_fault < self.spacing:
            return None
        x = self.rng.random()
        for name in FAULTS:
            x -= self.rates.get(name, 0.0)
            if x < 0:
                self._last_fault = frame
                return name
        return None

    def _forward(self, direction: str, data: bytes) -> None:
        held = self._held[direction]
        kind = int.from_bytes(data[6:8], "little") if len(data) >= 8 else 0
        frame = int.from_bytes(data[16:24], "little") if len(data) >= 24 else 0
        fault = self._fault(frame) if kind != 3 else None
        if fault is not None:
            self.done[direction][fault] += 1
        if fault == "drop":
            pass
        elif fault == "duplicate":
            self._out(direction, data)
            self._out(direction, data)
        elif fault == "corrupt":
            damaged = bytearray(data)
            damaged[100] ^= 0x5A  # inside the analog values: only the checksum can tell
            self._out(direction, bytes(damaged))
        elif fault == "reorder":
            self._held[direction] = data
            data = None
        elif fault == "delay":
            self._later.append([self.delay, direction, data])
        else:
            self._out(direction, data)
            for held_late in self._later:
                if held_late[1] == direction:
                    held_late[0] -= 1
                    if held_late[0] == 0:
                        self._out(direction, held_late[2])
            self._later = [h for h in self._later if h[0] > 0]
        if held is not None and fault != "reorder":
            self._out(direction, held)  # the reordered one, after its successor
            self._held[direction] = None
        self.done[direction]["forwarded"] += 1

    def run(self) -> None:
        while not self._halt.is_set():
            ready, _, _ = select.select([self.front, self.back], [], [], 0.001)
            for sock in ready:
                try:
                    if sock is self.front:
                        data, self.controller = self.front.recvfrom(4096)
                        self._forward("to_rig", data)
                    else:
                        self._forward("to_controller", self.back.recv(4096))
                except ConnectionRefusedError:  # a hello before the rig listens
                    pass

    def close(self) -> None:
        self._halt.set()
        self.join(5)
        self.front.close()
        self.back.close()
