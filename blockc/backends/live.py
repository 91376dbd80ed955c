"""A run that can be watched and tuned while it goes: the kernel's live interface (issue 17).

`Program.run(..., live=Live())` gives its kernel the arrays of a live run (backends/samples.py,
runtime/sampling.py), through which the kernel itself, at frame boundaries and on every
backend (the hardware backend's kernel runs in one call, paced by its link):

- **applies parameter writes** (`stage`): a write is checked first with the program's own
  checks (those of `--set`; a refused one changes nothing), then the new parameter vector is
  put beside the kernel's and flagged; the kernel takes all of it at the start of its next
  frame, and `applied` records from which frame each write holds. A write waits for the one
  before to be taken;
- **samples lists of signals at events** (`bind`, `take`, each by client: XCP's DAQ lists and
  a console page's scopes are bound side by side): the frame, each `every` task, each `on`
  event; a row is one frame's values, never a mix of two;
- **samples every named signal every `poll` s of simulated time** (`sample`), in a list of its
  own: what a master polling with SHORT_UPLOAD reads, all of one frame.

On the sim backend a live run calls its kernel in stretches of about `seconds_per_call` of
simulated time; between two it takes the ring's rows, waits while a client has more than a
thousand rows of a list not taken (for a second at most: a client that takes nothing then
loses its oldest, counted in `dropped`), and with `pace` waits until the wall clock has caught
up with the simulated time (1.0: real time). A real-time run (the hardware backend) waits for
nobody: rows overwritten in the ring before anyone took them are counted (`lost`).

A run without a `Live` has nothing bound: its kernel pays a load and a test a frame.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ..errors import BlockcError
from ..runtime.sampling import APPLIED, STAGED
from .samples import MAX_SAMPLED, SampleList, SampleRing, Taken, bound_again, check_lists

__all__ = ["Live", "RunSeries", "SampleList", "Taken"]

_WRITE_WAIT = 2.0  # s a write waits for the kernel to take the one before
_KEPT = 1024  # rows of a list a client may leave untaken before a sim run waits for it
_ROOM_WAIT = 1.0  # s a sim run waits for a client, at most, before it drops its oldest rows


@dataclass
class RunSeries:
    """Runs that go one after another through one live interface (a served scenario's): which
    is going (1-based; 0 before the first) and each finished run's summary row."""

    title: str
    runs: int
    current: int = 0
    rows: list[dict[str, str]] = field(default_factory=list)


class Live:
    def __init__(self, seconds_per_call: float = 0.01, pace: float | None = None,
                 poll: float = 0.01, start_paused: bool = False):
        self.seconds_per_call, self.pace, self.poll = seconds_per_call, pace, poll
        self.start_paused = start_paused  # (the next sim run waits at frame 0 for a resume)
        self._applied: list[tuple[int, dict[str, float]]] = []  # (frame from which, values)
        self._frame = -1
        self.running = False
        self.fault = ""  # the located message of the fault that ended the run ("": none)
        self.paused = self.pausable = False
        self._stop: Callable[[], None] | None = None
        self._begun = False
        self.dropped = 0  # rows a client left untaken past `_KEPT` and a sim run's wait
        self.ring: SampleRing | None = None
        self.frame_time = 0.0  # s, the run's frame (once it has begun)
        self._lock = threading.RLock()
        self._values: dict[str, float] | None = {}  # every parameter's value now (None:
        # not yet derived since the last write was taken: derived when read, not on the way)
        self._given: dict[str, object] = {}  # the run's own values and the writes taken since
        self._derive: Callable[[Mapping[str, object]], dict[str, float]] | None = None
        self._in_flight: dict[str, float] | None = None  # staged, not yet taken by the kernel
        self._check: Callable[[Mapping[str, float], Mapping[str, object]], np.ndarray] | None \
            = None
        self._write: Callable[[np.ndarray], None] | None = None
        self._lists: dict[str, list[SampleList]] = {}  # by client (XCP's DAQ, a console page)
        self._polled: tuple[str, ...] = ()
        self._sample = np.zeros(0)  # the latest polled row (a dict only when asked for)
        self._rows: dict[str, list[list[Taken]]] = {}  # drained, not yet taken, by client
        self._pending: dict[str, int] = {}  # how many rows, by client
        self._slow: set[str] = set()  # clients a sim run waited for in vain (until they take)
        self._started = 0.0
        self._first = 0  # the frame the run began at (its pace's zero)
        self._link_view: Callable[[int], dict] | None = None
        self._stopped = False  # (the run was ended by a client's stop)
        self.series: RunSeries | None = None  # set by whoever runs a series through this

    # ---- what a master (the XCP server, the console) calls, from its own threads
    def stage(self, values: Mapping[str, float]) -> None:
        """Write parameters: checked now (a BlockcError for a refused value or an unknown or
        fixed parameter, and nothing changes), taken by the kernel together at the start of
        its next frame. (A write the run ends before taking holds nowhere.)"""
        deadline = time.perf_counter() + _WRITE_WAIT
        while True:
            with self._lock:
                if not self.running or self._check is None or self._write is None:
                    raise BlockcError("the run has not started, or has ended: nothing to "
                                      "write to")
                self._settle()
                if self._in_flight is None:
                    # (on the run's own values and the writes before: a parameter that
                    # follows from a written one follows it, unless it was written itself)
                    merged = {**self._given, **values}
                    vector = self._check(values, merged)
                    self._write(vector)  # (the new vector beside the kernel's, then the flag)
                    self._in_flight = dict(values)
                    self.ring.DQ[STAGED] = 1
                    return
            if time.perf_counter() > deadline:  # (waited for without the lock held)
                raise BlockcError("the run has not taken the write before this one")
            time.sleep(0.0002)

    @property
    def applied(self) -> list[tuple[int, dict[str, float]]]:
        """The writes the kernel has taken: (the frame from which they hold, the values)."""
        with self._lock:
            self._settle()
            return list(self._applied)

    def values(self) -> dict[str, float]:
        """The parameters' values now (a written one from the frame it was taken at)."""
        with self._lock:
            self._settle()
            if self._values is None:
                assert self._derive is not None
                self._values = self._derive(self._given)
            return dict(self._values)

    def sample(self) -> dict[str, float]:
        """Every named signal at the latest polled frame (`frame`), by name."""
        with self._lock:
            self._drain()
            return dict(zip(self._polled, map(float, self._sample), strict=False))

    @property
    def frame(self) -> int:
        """The frame of the latest polled sample (-1: none yet)."""
        with self._lock:
            self._drain()
            return self._frame

    def bind(self, lists: list[SampleList], client: str = "master") -> None:
        """Sample `lists` (each at its event: the program's `events`) for `client` from the
        next frame on, instead of the lists it bound before (before the run: from its first
        frame); the other clients' lists stay bound, and a list bound again keeps its phase and
        its rows not yet taken. A BlockcError for lists the run cannot sample, which changes
        nothing."""
        with self._lock:
            bound = {**self._lists, client: list(lists)}
            if not lists:
                del bound[client]
            every = [s for mine in bound.values() for s in mine]
            if self.ring is not None and self.running:
                self._drain()
                self.ring.bind([*every, self._poll_list()])
            else:
                check_lists([*every, SampleList(0, self._polled)])
            # the rows not yet taken of a list bound again stay the client's
            earlier = self._merged(client)
            kept = [earlier[i] if i is not None else
                    Taken(np.zeros(0, dtype=np.int64), np.zeros((0, len(s.names))))
                    for s, i in zip(lists, bound_again(self._lists.get(client, []), lists),
                                    strict=True)]
            self._lists = bound
            self._keep(client, [kept])

    def take(self, client: str = "master") -> list[Taken]:
        """The rows of `client`'s lists sampled since its last take, in the order of its lists
        (each row a frame's values)."""
        with self._lock:
            self._drain()
            taken = self._merged(client)
            self._keep(client, [])
            self._slow.discard(client)
            return taken

    @property
    def state(self) -> str:
        """"waiting" (not begun), "running", "paused", "stopped" (a client's stop ended it),
        "ended" (it ran its duration, or its peer ended it) or "faulted" (`fault` says
        how)."""
        if self.running:
            return "paused" if self.paused else "running"
        if self.fault:
            return "faulted"
        if self._stopped:
            return "stopped"
        return "ended" if self._begun else "waiting"

    @property
    def started(self) -> float:
        """The wall clock (time.perf_counter) the run's pace counts from: when it began,
        moved on by the time it stood paused."""
        return self._started

    def link(self) -> dict:
        """A hardware run's link now: its counters and its last frames' timing percentiles
        (backends/hw/link.py, `live_view`); {} for a sim run or before a run."""
        view = self._link_view
        return view(self.frame) if view is not None and self._begun else {}

    @property
    def lost(self) -> int:
        """Sampled rows overwritten before they were taken (a real-time run's master too
        slow)."""
        return self.ring.lost if self.ring is not None else 0

    # ---- what the run calls
    def begin(self, given: Mapping[str, object],
              derive: Callable[[Mapping[str, object]], dict[str, float]],
              check: Callable[[Mapping[str, float], Mapping[str, object]], np.ndarray],
              write: Callable[[np.ndarray], None], ring: SampleRing,
              polled: list[str], h: float, stop: Callable[[], None] | None = None,
              pausable: bool = False, link_view: Callable[[int], dict] | None = None,
              first_frame: int = 0) -> None:
        """The run's own parameter values (its `params=`) and every parameter's value for
        such values (`derive`); its check of a write (the request, and the run's values with
        it: the parameter vector, or a BlockcError for a refused value) and how the vector
        reaches its kernel (`write` puts it beside the kernel's); the ring its kernel
        samples into, the signals `sample` polls, and its frame time; how to stop it at a
        frame boundary (its backend's `stop`), whether it can pause (a sim run), a hardware
        run's view of its link (`link`), and the frame it begins at (a run from a saved state:
        its pace counts from there)."""
        with self._lock:
            self.ring, self._check, self._write, self.frame_time = ring, check, write, h
            self._stop, self.pausable = stop, pausable
            self.paused = pausable and self.start_paused
            self.start_paused = False  # (the first run waits; a series' next ones go on)
            self._link_view = link_view
            self._given, self._derive = dict(given), derive
            self._values, self._in_flight, self._applied = derive(self._given), None, []
            self._polled = tuple(polled[:MAX_SAMPLED // 2])
            self._every = max(1, round(self.poll / h))
            self._sample, self._frame = np.zeros(0), -1
            self._rows, self._pending = {client: [] for client in self._lists}, {}
            ring.bind([*(s for mine in self._lists.values() for s in mine), self._poll_list()])
            self.running, self._started, self._begun, self.fault = (
                True, time.perf_counter(), True, "")
            self._stopped = False
            self._first = first_frame

    def pause(self, paused: bool = True) -> None:
        """Hold a sim run at its next boundary (False: let it go on); a BlockcError for a run
        that cannot pause (a real-time run can only stop, with safe outputs)."""
        with self._lock:
            if not self.running:
                raise BlockcError("the run has not started, or has ended")
            if not self.pausable:
                raise BlockcError("a real-time run cannot pause: it can only stop")
            self.paused = paused

    def stop(self) -> None:
        """End the run at a frame boundary (its log kept; a hardware run's outputs safe)."""
        with self._lock:
            if not self.running or self._stop is None:
                raise BlockcError("the run has not started, or has ended")
            self.paused = False
            self._stopped = True
            self._stop()

    def boundary(self, k: int, h: float) -> None:
        """On the sim backend, between two calls (before frame k): the ring drained, and a
        wait while a client has more rows than `_KEPT` not taken (up to `_ROOM_WAIT`; then
        its oldest are dropped and counted in `dropped`); with `pace`, a wait for the wall
        clock."""
        deadline = time.perf_counter() + _ROOM_WAIT
        while True:
            with self._lock:
                self._drain()
                full = [c for c in self._lists if self._backlog(c) > _KEPT]
                waited = [c for c in full if c not in self._slow]
                if not waited or time.perf_counter() > deadline:
                    for client in full:  # (not waited for again until it takes)
                        self._trim(client)
                        self._slow.add(client)
                    break
            time.sleep(0.0005)
        if self.paused:
            held = time.perf_counter()
            while self.paused and self.running:
                time.sleep(0.005)
            self._started += time.perf_counter() - held  # (the pace's clock stood still)
        if self.pace:
            ahead = (k - self._first) * h / self.pace - (time.perf_counter() - self._started)
            if ahead > 0:
                time.sleep(ahead)

    def failed(self, message: str) -> None:
        """The run ended on a fault: its located message, for the clients."""
        with self._lock:
            self.fault = message

    def end(self) -> None:
        with self._lock:
            self._settle()
            self._drain()
            self.running = False

    # ---- inside
    def _backlog(self, client: str) -> int:
        return self._pending.get(client, 0)

    def _keep(self, client: str, rows: list[list[Taken]]) -> None:
        """`client`'s rows not yet taken are `rows` (their count kept beside them)."""
        self._rows[client] = rows
        self._pending[client] = sum(len(part.frames) for taken in rows for part in taken)

    def _merged(self, client: str) -> list[Taken]:
        """`client`'s rows not yet taken, one Taken per list."""
        rows = self._rows.get(client, [])
        merged = []
        for q, s in enumerate(self._lists.get(client, [])):
            parts = [taken[q] for taken in rows if q < len(taken)]
            merged.append(Taken(np.concatenate([p.frames for p in parts]) if parts else
                                np.zeros(0, dtype=np.int64),
                                np.concatenate([p.values for p in parts]) if parts else
                                np.zeros((0, len(s.names)))))
        return merged

    def _trim(self, client: str) -> None:
        """Keep the newest `_KEPT` rows of each of `client`'s lists; count the others."""
        kept = []
        for taken in self._merged(client):
            extra = len(taken.frames) - _KEPT
            if extra > 0:
                self.dropped += extra
                taken = Taken(taken.frames[extra:], taken.values[extra:])
            kept.append(taken)
        self._keep(client, [kept])

    def _poll_list(self) -> SampleList:
        return SampleList(0, self._polled, self._every)

    def _settle(self) -> None:
        """A staged write the kernel has taken: its values now hold, from its frame."""
        if self._in_flight is not None and self.ring is not None and \
                self.ring.DQ[STAGED] == 0:
            self._given.update(self._in_flight)
            self._values = None
            self._applied.append((int(self.ring.DQ[APPLIED]), self._in_flight))
            self._in_flight = None

    def _drain(self) -> None:
        """The ring's new rows: the polled list's latest row is the sample, the master's rows
        are kept for `take`."""
        if self.ring is None:
            return
        taken = self.ring.take()
        if not taken:
            return
        polled = taken[-1]
        if len(polled.frames):
            self._frame = int(polled.frames[-1])
            self._sample = polled.values[-1]
        at = 0
        for client, mine in self._lists.items():  # (the ring's lists: each client's in turn)
            part = taken[at:at + len(mine)]
            at += len(mine)
            count = sum(len(t.frames) for t in part)
            if count:
                self._rows.setdefault(client, []).append(part)
                self._pending[client] = self._pending.get(client, 0) + count
