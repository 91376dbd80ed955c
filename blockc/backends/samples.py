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
    EVENT,
    FIRST,
    IN_CALL,
    LIST_FIELDS,
    PHASE,
    PRESCALER,
    ROW_HEAD,
    ROWS,
    SEEN,
    WRITTEN,
    counts_at,
)

__all__ = ["MAX_LISTS", "MAX_SAMPLED", "SampleList", "SampleRing", "Taken", "bound_again",
           "check_lists"]

MAX_LISTS = 128  # lists bound at once, of every client (XCP offers 64; the polled list)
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


def bound_again(before: list[SampleList], lists: list[SampleList]) -> list[int | None]:
    """For each of `lists`, the index in `before` of an equal list (each used once; None: a
    new list): a list bound again keeps its phase and its rows not yet taken."""
    free = list(range(len(before)))
    found: list[int | None] = []
    for s in lists:
        i = next((i for i in free if before[i] == s), None)
        if i is not None:
            free.remove(i)
        found.append(i)
    return found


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
        self._counts = counts_at(n_events)
        start = self._counts + n_events
        self.DQ = np.zeros(start + 2 * bank, dtype=np.int64)
        self.DQ[ROWS] = rows
        self.DQ[BANKS], self.DQ[BANKS + 1] = start, start + bank
        self.DR = np.zeros((rows, ROW_HEAD + max(1, width)))
        self.lists: list[SampleList] = []
        self._phases: list[int] = []
        self._maps: dict[int, dict[int, int]] = {}  # earlier CONTROL -> its list -> a list now
        self.lost = 0  # rows overwritten before they were taken (the taker too slow)
        self._lock = threading.Lock()
        self._generation = 0
        self._read = 0  # rows taken (or lost) so far
        self._used = ROW_HEAD  # the columns of a row the lists bound use

    @property
    def width(self) -> int:
        return self.DR.shape[1] - ROW_HEAD

    def bind(self, lists: list[SampleList]) -> None:
        """Sample `lists` from the next frame on (none: nothing; a BlockcError for a list the
        ring cannot hold, which changes nothing). A list bound before and again keeps its
        phase, and its rows not yet taken are taken as the new list's; the other rows of the
        lists bound before are not taken after this."""
        check_lists(lists)
        for s in lists:
            unknown = [n for n in s.names if n not in self.addresses]
            if unknown or not 0 <= s.event < self.n_events or s.prescaler < 1 or \
                    len(s.names) > self.width:
                raise BlockcError(f"a sample list the run cannot sample: {s}")
        with self._lock:
            self._wait_until_unused()
            generation = self._generation + 1
            DQ = self.DQ
            base = int(DQ[BANKS + generation % 2])  # (the bank the kernel does not read now)
            at = base + LIST_FIELDS * MAX_LISTS
            phases, moved = [], {}
            for q, (s, old_q) in enumerate(zip(lists, bound_again(self.lists, lists),
                                               strict=True)):
                f = base + LIST_FIELDS * q
                if old_q is not None:  # (bound before: its phase goes on, its rows too)
                    phase = self._phases[old_q]
                    moved[old_q] = q
                else:  # (sampled at its event's next firing)
                    phase = (int(DQ[self._counts + s.event]) + 1) % s.prescaler
                phases.append(phase)
                DQ[f + EVENT], DQ[f + PRESCALER], DQ[f + PHASE] = s.event, s.prescaler, phase
                DQ[f + FIRST], DQ[f + COUNT] = at, len(s.names)
                for name in s.names:
                    DQ[at:at + 2] = self.addresses[name]
                    at += 2
            # rows sampled under earlier bindings, of a list still bound: where they go now
            maps = {c: {o: moved[q] for o, q in m.items() if q in moved}
                    for c, m in self._maps.items()}
            maps[self._control()] = moved
            self._maps = {c: m for c, m in maps.items() if m}
            self._generation, self.lists, self._phases = generation, list(lists), phases
            self._used = ROW_HEAD + max((len(s.names) for s in lists), default=0)
            DQ[CONTROL] = self._control()  # (one store: the switch)

    def _control(self) -> int:
        return self._generation * 256 + len(self.lists) if self.lists else 0

    def _wait_until_unused(self, timeout: float = 2.0) -> None:
        """Until the kernel cannot be reading the bank the next binding writes: it has read
        the latest CONTROL (a frame after the last switch), or no call runs."""
        deadline = time.perf_counter() + timeout
        DQ = self.DQ
        while DQ[IN_CALL] != 0 and DQ[SEEN] != DQ[CONTROL]:
            if time.perf_counter() > deadline:
                raise BlockcError("the run has not taken the sample lists bound before")
            time.sleep(0.0001)

    def take(self) -> list[Taken]:
        """The rows of each bound list written since the last take (in the order of `lists`)."""
        with self._lock:
            DQ, DR, rows = self.DQ, self.DR, self.DR.shape[0]
            running = DQ[IN_CALL] != 0
            written = int(DQ[WRITTEN])
            start = max(self._read, written - rows)
            self.lost += start - self._read
            if written == start:  # (nothing new: the usual case between two events)
                return [Taken(np.zeros(0, dtype=np.int64), np.zeros((0, len(s.names))))
                        for s in self.lists]
            used = self._used
            first, last = start % rows, (written - 1) % rows
            block = (DR[first:last + 1, :used].copy() if first <= last else  # (a copy)
                     DR[np.arange(start, written) % rows, :used])
            # the row a running kernel may be writing now is in the slot of row WRITTEN - rows:
            # that row, and any older one copied, may be torn
            now = int(DQ[WRITTEN])
            unsafe = now - rows + (1 if running or now != written else 0) - start
            if unsafe > 0:  # (at most the rows copied: the kernel may lap the ring meanwhile)
                unsafe = min(unsafe, len(block))
                block = block[unsafe:]
                self.lost += unsafe
            self._read = written
            target = np.where(block[:, 2] == self._control(), block[:, 1], -1)
            for control, moved in self._maps.items():
                earlier = block[:, 2] == control
                for old, new in moved.items():
                    target[earlier & (block[:, 1] == old)] = new
            taken = []
            for q, s in enumerate(self.lists):
                mine = block[target == q]
                taken.append(Taken(mine[:, 0].astype(np.int64),
                                   mine[:, ROW_HEAD:ROW_HEAD + len(s.names)]))
            return taken
