"""XCP's dynamic DAQ: the lists a master allocates and fills, sampled by the kernel, sent as DTOs.

A master frees the DAQ memory, allocates lists, ODTs and their entries in that order, points
the entries at addresses of the signals in the memory map (memory.py), binds each list to an
event with a prescaler (SET_DAQ_LIST_MODE), and starts them (START_STOP_DAQ_LIST,
START_STOP_SYNCH). Running lists are sample lists of the live run (backends/live.py): the
kernel copies their signals at the frames their events fire, a row per firing, so every DTO of
one sample holds values of one frame (the events' consistency is "DAQ": a whole list). Each
sample is sent as one DTO per ODT: its absolute ODT number (the list's first PID plus the ODT's
index), on the first ODT the timestamp when the list asks for it, then the entries' bytes.

The timestamp is the simulated time of the frame sampled, in microseconds, four bytes (it wraps
after 71 minutes, as a slave's clock does); GET_DAQ_CLOCK answers the latest frame's. Not
offered: STIM, bit-wise entries, PID_OFF, prescaler-free overload handling, resume mode.
"""

from __future__ import annotations

import struct
import threading
from dataclasses import dataclass, field
from typing import Protocol

from ..backends.samples import SampleList, Taken
from ..codegen.sampling import SampleEvent
from ..errors import BlockcError
from .memory import SIGNALS_BASE, SIZE, MemoryMap
from .protocol import (
    ERR_ACCESS_DENIED,
    ERR_DAQ_ACTIVE,
    ERR_DAQ_CONFIG,
    ERR_MEMORY_OVERFLOW,
    ERR_MODE_NOT_VALID,
    ERR_OUT_OF_RANGE,
    ERR_SEQUENCE,
    MAX_DTO,
    RES,
    XcpRefusal,
)

__all__ = ["DAQ_COMMANDS", "Daq", "SampleSource"]

# commands (the standard's codes)
CLEAR_DAQ_LIST, SET_DAQ_PTR, WRITE_DAQ, SET_DAQ_LIST_MODE = 0xE3, 0xE2, 0xE1, 0xE0
GET_DAQ_LIST_MODE, START_STOP_DAQ_LIST, START_STOP_SYNCH, GET_DAQ_CLOCK = 0xDF, 0xDE, 0xDD, 0xDC
GET_DAQ_PROCESSOR_INFO, GET_DAQ_RESOLUTION_INFO, GET_DAQ_EVENT_INFO = 0xDA, 0xD9, 0xD7
FREE_DAQ, ALLOC_DAQ, ALLOC_ODT, ALLOC_ODT_ENTRY = 0xD6, 0xD5, 0xD4, 0xD3
DAQ_COMMANDS = frozenset((CLEAR_DAQ_LIST, SET_DAQ_PTR, WRITE_DAQ, SET_DAQ_LIST_MODE,
                          GET_DAQ_LIST_MODE, START_STOP_DAQ_LIST, START_STOP_SYNCH,
                          GET_DAQ_CLOCK, GET_DAQ_PROCESSOR_INFO, GET_DAQ_RESOLUTION_INFO,
                          GET_DAQ_EVENT_INFO, FREE_DAQ, ALLOC_DAQ, ALLOC_ODT, ALLOC_ODT_ENTRY))

_CLIENT = "xcp"  # (its lists beside other clients' of the live run: the console's)
MAX_DAQ = 64  # lists (the live run's sample lists: backends/samples.py)
MAX_PID = 0xFB  # absolute ODT numbers 0 .. 0xFB (0xFC .. 0xFF are the slave's CTOs)
MAX_ENTRY = 0xF8  # bytes of one ODT entry (31 values)
MAX_ENTRIES = 4096  # ODT entries in all lists
_TIMESTAMP = 4  # bytes
# the list modes a master sets and reads
MODE_ALTERNATING, MODE_DIRECTION, MODE_TIMESTAMP, MODE_PID_OFF = 0x01, 0x02, 0x10, 0x20
MODE_SELECTED, MODE_RUNNING = 0x01, 0x40  # (GET_DAQ_LIST_MODE's)
# GET_DAQ_PROCESSOR_INFO: dynamic, prescaler, timestamps; absolute ODT numbers
_PROPERTIES = 0x01 | 0x02 | 0x10
# GET_DAQ_RESOLUTION_INFO's timestamp mode: 4 bytes, not fixed, in units of 1 us
_TIMESTAMP_MODE = (3 << 4) | 0b100
_EVENT_DAQ_CONSISTENT = 0x40 | 0x04  # (GET_DAQ_EVENT_INFO: DAQ; consistency of a whole list)
# an event's cycle as XCP's units: (unit code, seconds)
_UNITS = [(0, 1e-9), (1, 1e-8), (2, 1e-7), (3, 1e-6), (4, 1e-5), (5, 1e-4), (6, 1e-3),
          (7, 1e-2), (8, 1e-1), (9, 1.0)]


class SampleSource(Protocol):
    """What the DAQ samples: a live run (backends/live.py)."""

    frame: int  # the latest frame it has reached
    frame_time: float  # s, its frame (0 before it has begun)

    def bind(self, lists: list[SampleList], client: str) -> None: ...

    def take(self, client: str) -> list[Taken]: ...


@dataclass
class DaqList:
    odts: list[list[tuple[int, int] | None]] = field(default_factory=list)  # (address, size)
    mode: int = 0
    event: int = 0
    prescaler: int = 1
    priority: int = 0
    selected: bool = False
    running: bool = False
    first_pid: int = 0


def event_cycle(event: SampleEvent, h: float) -> tuple[int, int]:
    """An event's cycle in XCP's terms (cycle, unit code), in the largest unit it is a whole
    number of (1 ms, not 100 x 10 us); 0 for one that is not periodic."""
    seconds = event.period * h
    if seconds <= 0:
        return 0, 0
    for code, unit in reversed(_UNITS):
        cycle = seconds / unit
        if 1 <= round(cycle) <= 255 and abs(cycle - round(cycle)) < 1e-9 * cycle:
            return round(cycle), code
    for code, unit in _UNITS:  # (not a whole number of any unit: the nearest that fits)
        if seconds / unit <= 255:
            return max(1, round(seconds / unit)), code
    return 255, 9


def event_name(event: SampleEvent) -> bytes:
    return event.name.encode("ascii", "replace")[:255]


class Daq:
    """The DAQ of one slave: its lists, the commands that change them, and the DTOs of their
    samples (`packets`, called by the server's DAQ thread)."""

    commands = DAQ_COMMANDS

    def __init__(self, mm: MemoryMap, source: SampleSource, events: list[SampleEvent],
                 frame_time: float):
        self.map, self.source = mm, source
        self.events, self._frame_time = events, frame_time
        self.lists: list[DaqList] = []
        self._stage = 0  # 0 freed, 1 lists, 2 ODTs, 3 entries: the allocation's order
        self._ptr: tuple[int, int, int] | None = None
        self._bound: list[tuple[DaqList, list[list[tuple[int, int]]]]] = []  # (list, slices)
        self._lock = threading.Lock()  # (the commands' thread and the DAQ thread)
        self._changed = threading.Condition(self._lock)  # (lists started or stopped)
        self.sent = 0  # DTOs
        self.name_for_upload = b""

    @property
    def frame_time(self) -> float:
        """The run's frame (the compiled one before it has begun)."""
        return self.source.frame_time or self._frame_time

    @property
    def running(self) -> bool:
        return any(d.running for d in self.lists)

    def reset(self) -> None:
        with self._lock:
            self._answer(FREE_DAQ, bytes((FREE_DAQ,)))

    def wait_running(self, stop: threading.Event) -> bool:
        """Wait, without waking, until a list runs (True) or `stop` is set and `wake()` called
        (False): an idle server's DAQ thread takes no time from the kernel's core."""
        with self._changed:
            self._changed.wait_for(lambda: self.running or stop.is_set())
        return not stop.is_set()

    def wake(self) -> None:
        with self._changed:
            self._changed.notify_all()

    # ---- the commands
    def answer(self, code: int, p: bytes) -> bytes:
        with self._lock:
            return self._answer(code, p)

    def _answer(self, code: int, p: bytes) -> bytes:
        if code == GET_DAQ_PROCESSOR_INFO:
            # (dynamic: MAX_DAQ is MIN_DAQ + the lists allocated, as the standard says)
            return struct.pack("<BBHHBB", RES, _PROPERTIES, len(self.lists), len(self.events),
                               0, 0)
        if code == GET_DAQ_RESOLUTION_INFO:
            return struct.pack("<BBBBBBH", RES, 1, MAX_ENTRY, 1, 0, _TIMESTAMP_MODE, 1)
        if code == GET_DAQ_EVENT_INFO:
            number = struct.unpack_from("<H", p, 2)[0]
            if number >= len(self.events):
                raise XcpRefusal(ERR_OUT_OF_RANGE)
            event = self.events[number]
            cycle, unit = event_cycle(event, self.frame_time)
            self.name_for_upload = event_name(event)
            return struct.pack("<BBBBBBB", RES, _EVENT_DAQ_CONSISTENT, 0xFF,
                               len(self.name_for_upload), cycle, unit, 0)
        if code == GET_DAQ_CLOCK:
            return struct.pack("<BBBBI", RES, 0, 0, 0, self._timestamp(self.source.frame))
        if code == FREE_DAQ:
            self._stop_all()
            self.lists, self._stage, self._ptr = [], 0, None
            return bytes((RES,))
        if code == ALLOC_DAQ:
            count = struct.unpack_from("<H", p, 2)[0]
            self._allocating(0, 0)
            if count > MAX_DAQ:
                raise XcpRefusal(ERR_MEMORY_OVERFLOW)
            self.lists, self._stage = [DaqList() for _ in range(count)], 1
            return bytes((RES,))
        if code == ALLOC_ODT:
            number, count = struct.unpack_from("<HB", p, 2)
            self._allocating(1, 2)
            daq = self._list(number)
            if daq.odts or sum(len(d.odts) for d in self.lists) + count > MAX_PID + 1:
                raise XcpRefusal(ERR_MEMORY_OVERFLOW if not daq.odts else ERR_SEQUENCE)
            daq.odts, self._stage = [[] for _ in range(count)], 2
            return bytes((RES,))
        if code == ALLOC_ODT_ENTRY:
            number, odt, count = struct.unpack_from("<HBB", p, 2)
            self._allocating(2, 3)
            daq = self._list(number)
            if odt >= len(daq.odts):
                raise XcpRefusal(ERR_OUT_OF_RANGE)
            if sum(len(o) for d in self.lists for o in d.odts) + count > MAX_ENTRIES:
                raise XcpRefusal(ERR_MEMORY_OVERFLOW)
            daq.odts[odt], self._stage = [None] * count, 3
            return bytes((RES,))
        if code == SET_DAQ_PTR:
            number, odt, entry = struct.unpack_from("<HBB", p, 2)
            daq = self._list(number)
            if daq.running:
                raise XcpRefusal(ERR_DAQ_ACTIVE)
            if odt >= len(daq.odts) or entry >= len(daq.odts[odt]):
                raise XcpRefusal(ERR_OUT_OF_RANGE)
            self._ptr = (number, odt, entry)
            return bytes((RES,))
        if code == WRITE_DAQ:
            bit, size, _extension, address = struct.unpack_from("<BBBI", p, 1)
            self._write_entry(bit, size, address)
            return bytes((RES,))
        if code == CLEAR_DAQ_LIST:
            daq = self._list(struct.unpack_from("<H", p, 2)[0])
            if daq.running:
                raise XcpRefusal(ERR_DAQ_ACTIVE)
            daq.odts = [[None] * len(o) for o in daq.odts]
            return bytes((RES,))
        if code == SET_DAQ_LIST_MODE:
            mode, number, event, prescaler, priority = struct.unpack_from("<BHHBB", p, 1)
            daq = self._list(number)
            if daq.running:
                raise XcpRefusal(ERR_DAQ_ACTIVE)
            if mode & (MODE_ALTERNATING | MODE_DIRECTION | MODE_PID_OFF):
                raise XcpRefusal(ERR_MODE_NOT_VALID)  # (no STIM, no PID_OFF)
            if event >= len(self.events) or prescaler < 1:
                raise XcpRefusal(ERR_OUT_OF_RANGE)
            daq.mode, daq.event, daq.prescaler, daq.priority = mode, event, prescaler, priority
            return bytes((RES,))
        if code == GET_DAQ_LIST_MODE:
            daq = self._list(struct.unpack_from("<H", p, 2)[0])
            mode = (daq.mode & MODE_TIMESTAMP) | (MODE_SELECTED if daq.selected else 0) | \
                (MODE_RUNNING if daq.running else 0)
            return struct.pack("<BBHHBB", RES, mode, 0, daq.event, daq.prescaler, daq.priority)
        if code == START_STOP_DAQ_LIST:
            mode, number = struct.unpack_from("<BH", p, 1)
            daq = self._list(number)
            if mode > 2:
                raise XcpRefusal(ERR_MODE_NOT_VALID)
            if mode:  # (start or select: whole; a stop is always taken)
                self._check_list(daq)
            daq.first_pid = sum(len(d.odts) for d in self.lists[:number])
            if mode == 2:
                daq.selected = True
            else:
                daq.running = mode == 1
                self._rebind()
            return struct.pack("<BB", RES, daq.first_pid)
        if code == START_STOP_SYNCH:
            mode = p[1]
            if mode > 2:
                raise XcpRefusal(ERR_MODE_NOT_VALID)
            if mode == 1:
                for daq in self.lists:
                    if daq.selected:
                        self._check_list(daq)  # (its mode may have changed since the select)
            for daq in self.lists:
                if mode == 0:
                    daq.running = daq.selected = False
                elif daq.selected:
                    daq.running, daq.selected = mode == 1, False
            self._rebind()
            return bytes((RES,))
        raise AssertionError(f"not a DAQ command: {code:#x}")

    def _allocating(self, *stages: int) -> None:
        if any(d.running for d in self.lists):
            raise XcpRefusal(ERR_DAQ_ACTIVE)
        if self._stage not in stages and not (stages[0] == 0 and self._stage == 0):
            raise XcpRefusal(ERR_SEQUENCE)

    def _list(self, number: int) -> DaqList:
        if number >= len(self.lists):
            raise XcpRefusal(ERR_OUT_OF_RANGE)
        return self.lists[number]

    def _write_entry(self, bit: int, size: int, address: int) -> None:
        if self._ptr is None:
            raise XcpRefusal(ERR_SEQUENCE)
        number, odt, entry = self._ptr
        daq = self.lists[number]
        if daq.running:
            raise XcpRefusal(ERR_DAQ_ACTIVE)
        if entry >= len(daq.odts[odt]):
            raise XcpRefusal(ERR_OUT_OF_RANGE)  # (past the ODT's entries)
        if bit != 0xFF or not 1 <= size <= MAX_ENTRY:
            raise XcpRefusal(ERR_OUT_OF_RANGE)
        first, last = address - SIGNALS_BASE, address + size - SIGNALS_BASE
        if first < 0 or last > SIZE * len(self.map.signals):
            raise XcpRefusal(ERR_ACCESS_DENIED)  # (only the signals are measured by DAQ)
        daq.odts[odt][entry] = (address, size)
        self._ptr = (number, odt, entry + 1)

    @staticmethod
    def _check_list(daq: DaqList) -> None:
        """A list is started only whole: each ODT's entries written, its DTO within MAX_DTO."""
        for i, odt in enumerate(daq.odts):
            room = MAX_DTO - 1 - (_TIMESTAMP if i == 0 and daq.mode & MODE_TIMESTAMP else 0)
            if any(e is None for e in odt) or sum(e[1] for e in odt if e) > room:
                raise XcpRefusal(ERR_DAQ_CONFIG)

    def _stop_all(self) -> None:
        for daq in self.lists:
            daq.running = daq.selected = False
        self._rebind()

    def _rebind(self) -> None:
        """The running lists as the run's sample lists: each the signals its entries cover
        (in address order), with where each entry's bytes lie in their values."""
        bound, lists = [], []
        for daq in self.lists:
            if not daq.running:
                continue
            entries = [e for odt in daq.odts for e in odt if e is not None]
            covered = sorted({i for a, n in entries for i in range(
                (a - SIGNALS_BASE) // SIZE, (a + n - 1 - SIGNALS_BASE) // SIZE + 1)})
            where = {index: SIZE * k for k, index in enumerate(covered)}
            slices = [[(where[(a - SIGNALS_BASE) // SIZE] + (a - SIGNALS_BASE) % SIZE, n)
                       for a, n in (e for e in odt if e is not None)] for odt in daq.odts]
            bound.append((daq, slices))
            lists.append(SampleList(daq.event, tuple(self.map.signals[i].name for i in covered),
                                    daq.prescaler))
        try:
            self.source.bind(lists, _CLIENT)
        except BlockcError:  # (more than the run can sample: nothing of this DAQ runs)
            for daq in self.lists:
                daq.running = False
            self._bound = []
            self.source.bind([], _CLIENT)
            raise XcpRefusal(ERR_DAQ_CONFIG) from None
        self._bound = bound
        self._changed.notify_all()

    # ---- the samples
    def _timestamp(self, frame: int) -> int:
        return round(max(frame, 0) * self.frame_time * 1e6) & 0xFFFF_FFFF

    def packets(self) -> list[bytes]:
        """The DTOs of the samples taken since the last call (made under the lock: never of a
        configuration a command has just changed)."""
        with self._lock:
            bound = self._bound
            taken = self.source.take(_CLIENT) if bound else []
            out = []
            for (daq, slices), rows in zip(bound, taken, strict=False):
                stamped = bool(daq.mode & MODE_TIMESTAMP)
                for frame, values in zip(rows.frames, rows.values, strict=True):
                    data = values.astype("<f8").tobytes()
                    for i, odt in enumerate(slices):
                        head = bytes((daq.first_pid + i,))
                        if i == 0 and stamped:
                            head += struct.pack("<I", self._timestamp(int(frame)))
                        out.append(head + b"".join(data[at:at + n] for at, n in odt))
            self.sent += len(out)
            return out
