"""A console attached to a run's XCP server (`blockc console --attach HOST:PORT`): the page is
one more client of the protocol, as CANape or pyxcp would be.

`XcpSource(("127.0.0.1", 5555))` connects as a master (xcp/master.py), uploads the A2L by
GET_ID and reads it (xcp/a2l_read.py: the names, addresses and units, the events and so the
frame time), and reads every parameter's value. A page's scope is a DAQ list of its own on
the frame event, its prescaler the page's rate, with timestamps: a row's frame is its
timestamp (the run's simulated microseconds) over the frame time. Every change of any page's
scope sets all the lists up again (XCP's dynamic DAQ is allocated as a whole). An edit is a
SHORT_DOWNLOAD of the value: the server checks it as `--set` does, but XCP says only
ERR_OUT_OF_RANGE, not the check's words, so that is what the page shows. The run's state is
what the protocol tells: its DAQ clock going (running), standing (waiting or idle), or no
answer (gone); XCP cannot pause or stop a run.
"""

from __future__ import annotations

import struct
import threading
import time
from collections.abc import Sequence

import numpy as np

from ..errors import BlockcError
from ..xcp.a2l_read import read_a2l
from ..xcp.master import MOST_PRESCALER, DaqListSetup, XcpError, XcpMaster

__all__ = ["XcpSource"]

_CLOCK_EVERY = 0.04  # s: the DAQ clock is asked at most this often, however many pages
_IDLE = 0.5  # s of a clock standing still after which a run that went is idle
_WRAP = 1 << 32  # (a 4-byte timestamp of microseconds)


class XcpSource:
    def __init__(self, address: tuple[str, int], timeout: float = 1.0):
        self.address = address
        self._lock = threading.Lock()  # (what the receiver's thread shares)
        self._setup = threading.Lock()  # (one DAQ setup, one clock read at a time)
        self._scopes: dict[str, tuple[tuple[str, ...], int]] = {}  # by client
        self._pids: dict[int, str] = {}  # a list's PID: whose
        self._rows: dict[str, list[tuple[int, np.ndarray]]] = {}
        self._dto_time, self._clock_time = _Unwrapped(), _Unwrapped()  # (us of the run)
        self._clock: tuple[float, int] | None = None  # (when asked, the clock)
        self._moved = -1.0  # when the clock was last seen going
        self._went = False
        self._gone = ""
        self.master = XcpMaster(address, timeout, on_dto=self._dto)
        try:
            self.master.connect()
            program = read_a2l(self.master.a2l())
            self.frame = program.frame
            self.params_at = {p.name: p for p in program.map.params}
            self._values = {p.name: self.master.read_double(p.address)
                            for p in program.map.params}
        except BaseException:
            self.master.close()
            raise
        self.map = program.map
        self.events = [(e.name, e.period) for e in program.events]
        self._signals = {s.name: s for s in self.map.signals}

    def close(self) -> None:
        self.master.close()

    # ---- the source
    def values(self) -> dict[str, float]:
        with self._lock:
            return dict(self._values)

    def scope(self, client: str, names: Sequence[str], every: int) -> int:
        # (the lock is not held over a command: the receiver's thread, which hands the
        # master its answers, takes it for each DTO)
        every = min(every, MOST_PRESCALER)
        with self._lock:
            if not names and client not in self._scopes:
                return every  # (a page without a scope left: nothing to set up again)
        most = self.master.values_per_odt()
        if len(names) > most:  # (refused before anything changes: the other pages go on)
            raise BlockcError(f"a scope attached over XCP holds up to {most} signals (one "
                              f"DAQ list of one ODT), not {len(names)}")
        with self._setup:
            with self._lock:
                before = dict(self._scopes)
                if names:
                    self._scopes[client] = (tuple(names), every)
                else:
                    self._scopes.pop(client, None)
                self._rows[client] = []
            try:
                self._set_up()
            except BlockcError:
                with self._lock:
                    self._scopes = before
                self._set_up()
                raise
        return every

    def _set_up(self) -> None:
        """Every page's DAQ list, from scratch (the setup's lock held)."""
        with self._lock:
            clients = list(self._scopes)
            lists = [DaqListSetup(0, self._scopes[c][1], tuple(
                self._signals[n].address for n in self._scopes[c][0])) for c in clients]
            self._pids = {}
        pids = self.master.daq(lists)
        with self._lock:
            self._pids = dict(zip(pids, clients, strict=True))

    def take(self, client: str) -> tuple[np.ndarray, np.ndarray]:
        with self._lock:
            rows, self._rows[client] = self._rows.get(client, []), []
            n = len(self._scopes.get(client, ((), 1))[0])
        if not rows:
            return np.zeros(0, dtype=np.int64), np.zeros((0, n))
        return (np.array([f for f, _ in rows], dtype=np.int64),
                np.array([v for _, v in rows]).reshape(len(rows), n))

    def stage(self, values: dict[str, float]) -> None:
        for name, value in values.items():
            item = self.params_at.get(name)
            if item is None:
                raise BlockcError(f"no parameter {name!r} in {self.map.name}")
            if not item.writable:
                raise BlockcError(f"'{name}' cannot change while the run goes (a structural "
                                  "parameter)")
            try:
                self.master.write_double(item.address, value)
            except XcpError as exc:
                raise BlockcError(_refusal(name, exc)) from None
            with self._lock:
                self._values[name] = value

    def control(self, action: str) -> None:
        raise BlockcError(f"over XCP a run is watched and tuned, not paused or stopped: "
                          f"{action} it where it runs")

    def status(self) -> dict:
        now = time.perf_counter()
        with self._setup:  # (one page asks the clock; the others take its answer)
            if not self._gone and (self._clock is None or now - self._clock[0] > _CLOCK_EVERY):
                try:
                    stamp = self.master.daq_clock()
                except XcpError as exc:
                    self._gone = f"{exc.message}: the run has ended, or its server has gone"
                else:
                    stamp = self._clock_time(stamp)
                    if self._clock is not None and stamp != self._clock[1]:
                        self._moved, self._went = now, True
                    self._clock = (now, stamp)
            stamp = self._clock[1] if self._clock is not None else -1
            going = not self._gone and now - self._moved < _IDLE
            state = "gone" if self._gone else "running" if going else \
                "idle" if self._went else "waiting"
        frame = round(stamp * 1e-6 / self.frame) if stamp >= 0 else -1
        return {"frame": frame, "running": going, "state": state, "fault": self._gone,
                "pausable": False, "link": {}}

    # ---- the receiver's thread
    def _dto(self, pid: int, payload: bytes) -> None:
        with self._lock:
            client = self._pids.get(pid)
            if client is None:
                return  # (a list of a setup before this one)
            n = len(self._scopes[client][0])
            if len(payload) < 4 + 8 * n:
                return
            frame = round(self._dto_time(struct.unpack_from("<I", payload)[0]) * 1e-6
                          / self.frame)
            self._rows[client].append((frame, np.frombuffer(payload, "<f8", n, 4).copy()))


class _Unwrapped:
    """A 4-byte clock of microseconds, unwrapped: a fall by more than half its range is a
    wrap (after 71.6 min); a smaller one is a run that began again (a scenario's next)."""

    def __init__(self) -> None:
        self.epoch, self.last = 0, -1

    def __call__(self, raw: int) -> int:
        if raw < self.last - _WRAP // 2:
            self.epoch += _WRAP
        self.last = raw
        return self.epoch + raw


def _refusal(name: str, exc: XcpError) -> str:
    if exc.code == 0x22:
        return (f"the run refused {name!r}: ERR_OUT_OF_RANGE (a value its blocks' checks "
                "refuse; the run's own messages say which)")
    if exc.code == 0x23:
        return (f"the run refused {name!r}: ERR_WRITE_PROTECTED (it is served without "
                "--calibrate, or the parameter is structural)")
    return f"{name!r} not written: {exc.message}"
