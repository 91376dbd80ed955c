"""The host's side of a kernel's samples: what it samples (DQ) and the rows it wrote (DR).

`SampleRing(addresses, n_events)` makes the two arrays a kernel of a live run is given
(runtime/sampling.py has their layout and codegen/sampling.py the kernel's code). A master
binds lists of signals to events (`bind`), and takes the rows written since it last took them
(`take`), from any thread, while the kernel runs. A row is one frame's values: the kernel
writes it whole before it counts it, and a row it may have overwritten while the host copied
it is dropped and counted (`lost`), never returned torn.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from ..errors import BlockcError
from ..runtime.sampling import (
    BANKS,
    CONTROL,
    COUNT,
    COUNTDOWN,
    EVENT,
    FIRST,
    HEAD,
    LIST_FIELDS,
    PRESCALER,
    ROW_HEAD,
    ROWS,
    WRITTEN,
)

__all__ = ["MAX_LISTS", "MAX_SAMPLED", "SampleList", "SampleRing", "Taken", "check_lists"]

MAX_LISTS = 64  # lists bound at once
MAX_SAMPLED = 4096  # signals in all lists together (a signal in two lists counts twice)
_ROWS = 2048  # the ring's rows: 0.2 s of a list on the frame at 10 kHz


@dataclass(frozen=True)
class SampleList:
    """Signals sampled together at an event (its index in the kernel's `events`), at every
    `prescaler`-th firing of it."""

    event: int
    names: tuple[str, ...]
    prescaler: int = 1


@dataclass
class Taken:
    """The rows of one list taken at once: the frame of each, and its values (a row each, in
    the list's order of its names)."""

    frames: np.ndarray  # int64
    values: np.ndarray  # float64, rows x names


def check_lists(lists: list[SampleList]) -> None:
    """A BlockcError for more lists, or more signals in them, than a ring holds."""
    if len(lists) > MAX_LISTS:
        raise BlockcError(f"at most {MAX_LISTS} sample lists at once, not {len(lists)}")
    if sum(len(s.names) for s in lists) > MAX_SAMPLED:
        raise BlockcError(f"at most {MAX_SAMPLED} signals sampled at once")


class SampleRing:
    def __init__(self, addresses: dict[str, tuple[int, int]], n_events: int,
                 rows: int = _ROWS):
        self.addresses, self.n_events = addresses, n_events
        width = min(len(addresses), MAX_SAMPLED)  # (the most signals one list can hold)
        bank = LIST_FIELDS * MAX_LISTS + 2 * MAX_SAMPLED
        start = HEAD + n_events
        self.DQ = np.zeros(start + 2 * bank, dtype=np.int64)
        self.DQ[ROWS] = rows
        self.DQ[BANKS], self.DQ[BANKS + 1] = start, start + bank
        self.DR = np.zeros((rows, ROW_HEAD + max(1, width)))
        self.lists: list[SampleList] = []
        self.lost = 0  # rows overwritten before they were taken (the taker too slow)
        self._lock = threading.Lock()
        self._generation = 0
        self._read = 0  # rows taken (or lost) so far

    @property
    def width(self) -> int:
        return self.DR.shape[1] - ROW_HEAD

    def bind(self, lists: list[SampleList]) -> None:
        """Sample `lists` from the next frame on (none: nothing; a BlockcError for a list the
        ring cannot hold, which changes nothing). Rows of the lists bound before are not taken
        after this."""
        check_lists(lists)
        for s in lists:
            unknown = [n for n in s.names if n not in self.addresses]
            if unknown or not 0 <= s.event < self.n_events or s.prescaler < 1 or \
                    len(s.names) > self.width:
                raise BlockcError(f"a sample list the run cannot sample: {s}")
        with self._lock:
            generation = self._generation + 1
            DQ = self.DQ
            base = int(DQ[BANKS + generation % 2])  # (the bank the kernel does not read now)
            at = base + LIST_FIELDS * MAX_LISTS
            for q, s in enumerate(lists):
                f = base + LIST_FIELDS * q
                DQ[f + EVENT], DQ[f + PRESCALER], DQ[f + COUNTDOWN] = s.event, s.prescaler, 1
                DQ[f + FIRST], DQ[f + COUNT] = at, len(s.names)
                for name in s.names:
                    DQ[at:at + 2] = self.addresses[name]
                    at += 2
            self._generation, self.lists = generation, list(lists)
            self._read = int(DQ[WRITTEN])  # (what was sampled before is not this binding's)
            DQ[CONTROL] = generation * 256 + len(lists) if lists else 0  # (one store: the switch)

    def take(self) -> list[Taken]:
        """The rows of each bound list written since the last take (in the order of `lists`)."""
        with self._lock:
            DQ, DR, rows = self.DQ, self.DR, self.DR.shape[0]
            written = int(DQ[WRITTEN])
            start = max(self._read, written - rows)
            self.lost += start - self._read
            used = ROW_HEAD + max((len(s.names) for s in self.lists), default=0)
            block = DR[np.arange(start, written) % rows, :used]  # (a copy)
            overwritten = int(DQ[WRITTEN]) - rows - start  # (rows the kernel wrote meanwhile)
            if overwritten > 0:
                block = block[overwritten:]
                self.lost += overwritten
            self._read = written
            control = self._generation * 256 + len(self.lists)
            ours = block[block[:, 2] == control]
            taken = []
            for q, s in enumerate(self.lists):
                mine = ours[ours[:, 1] == q]
                taken.append(Taken(mine[:, 0].astype(np.int64),
                                   mine[:, ROW_HEAD:ROW_HEAD + len(s.names)]))
            return taken

    def backlog(self) -> int:
        """Rows written and not yet taken."""
        return int(self.DQ[WRITTEN]) - self._read

    def wait_for_room(self, timeout: float = 1.0) -> None:
        """Wait while the ring is more than half full and a taker is bound (a sim run lets its
        master keep up; a real-time run never waits: its rows may be lost, and are counted)."""
        deadline = time.perf_counter() + timeout
        while self.lists and self.backlog() > self.DR.shape[0] // 2 and \
                time.perf_counter() < deadline:
            time.sleep(0.0005)
