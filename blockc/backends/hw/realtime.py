"""Running a hardware kernel on its link (docs/io.md, "Real time"): the thread's real-time set-up
where it is permitted, and a stop on SIGINT or SIGTERM that still sends the safe outputs and
keeps everything logged.

The kernel runs in a worker thread (it releases the GIL), so the main thread stays free to take
signals: a handler sets the link's stop word, and the kernel stops at its next frame boundary,
writes and sends its safe outputs, and returns the log so far.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import resource
import time
from dataclasses import dataclass, field

from ...errors import BlockcError
from ..stopping import run_stoppable

__all__ = ["Priority", "RunOutcome", "apply_priority", "lock_memory", "run_linked", "unlock_memory"]

_PR_SET_TIMERSLACK = 29
_MCL_CURRENT, _MCL_FUTURE = 1, 2
_libc = ctypes.CDLL(ctypes.util.find_library("c"), use_errno=True)


@dataclass(frozen=True)
class Priority:
    """How the real-time thread asks the OS for time: SCHED_FIFO at `fifo` (0: normal
    scheduling), pinned to `cpu` (None: the last CPU it may use, or for the rig the one before
    it, so that a controller and a rig on one machine do not share a core), memory locked."""

    fifo: int = 80
    cpu: int | None = None
    lock_memory: bool = True
    rig: bool = False

    def __post_init__(self) -> None:
        lo, hi = os.sched_get_priority_min(os.SCHED_FIFO), os.sched_get_priority_max(os.SCHED_FIFO)
        if self.fifo != 0 and not lo <= self.fifo <= hi:
            raise BlockcError(f"the SCHED_FIFO priority is {lo}..{hi} (or 0: normal "
                              f"scheduling), got {self.fifo}")
        allowed = os.sched_getaffinity(0)
        if self.cpu is not None and self.cpu not in allowed:
            raise BlockcError(f"CPU {self.cpu} is not one this process may use "
                              f"({', '.join(map(str, sorted(allowed)))})")


def apply_priority(priority: Priority) -> list[str]:
    """Set up the calling thread; what was and was not granted, one line each."""
    notes = []
    if _libc.prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0) != 0:
        notes.append("timer slack: left at the default (prctl refused)")
    allowed = sorted(os.sched_getaffinity(0))
    cpu = priority.cpu if priority.cpu is not None else \
        allowed[-2 if priority.rig and len(allowed) > 1 else -1]
    try:
        os.sched_setaffinity(0, {cpu})
        notes.append(f"pinned to CPU {cpu}")
    except OSError as exc:
        notes.append(f"not pinned to CPU {cpu}: {exc.strerror}")
    if priority.fifo:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority.fifo))
            notes.append(f"SCHED_FIFO priority {priority.fifo}")
        except OSError as exc:
            notes.append(f"SCHED_FIFO {priority.fifo} not permitted ({exc.strerror}: it needs "
                         "CAP_SYS_NICE or an rtprio limit): running at normal priority")
    else:
        notes.append("normal scheduling (--priority 0)")
    return notes


def lock_memory(priority: Priority | None) -> list[str]:
    """Lock the process's memory (mlockall), before the link opens: locking a process with
    LLVM loaded takes a while, and the peer's clock may already run."""
    if priority is None or not priority.lock_memory:
        return []
    if _libc.mlockall(_MCL_CURRENT | _MCL_FUTURE) == 0:
        return ["memory locked"]
    return [f"memory not locked ({os.strerror(ctypes.get_errno())}: it needs CAP_IPC_LOCK or a "
            "memlock limit)"]


def unlock_memory() -> None:
    """Undo what outlives the worker thread: the process-wide memory lock."""
    _libc.munlockall()


@dataclass
class RunOutcome:
    """What the worker thread brings back."""

    result: object = None
    error: BaseException | None = None
    setup: list[str] = field(default_factory=list)
    cpu_seconds: float = 0.0  # the worker thread's CPU time during the run
    wall: float = 0.0
    signal: str | None = None  # the signal that stopped the run


def run_linked(run, link, priority: Priority | None, setup: list[str] = ()) -> RunOutcome:
    """Call `run()` (a Program.run bound to `link`) in a worker thread, with the real-time set-up
    if `priority` is given; SIGINT and SIGTERM stop it at a frame boundary. What `run` raised
    is in the outcome's `error`, for the caller to write what was logged first. `setup` is what
    lock_memory said."""
    outcome = RunOutcome()

    def work() -> None:
        if priority is not None:
            outcome.setup = apply_priority(priority) + list(setup)
        t0, c0 = time.perf_counter(), resource.getrusage(resource.RUSAGE_THREAD)
        try:
            outcome.result = run()
        except BaseException as exc:  # brought back to the caller's thread
            outcome.error = exc
        finally:
            c1 = resource.getrusage(resource.RUSAGE_THREAD)
            outcome.wall = time.perf_counter() - t0
            outcome.cpu_seconds = (c1.ru_utime - c0.ru_utime) + (c1.ru_stime - c0.ru_stime)
            if priority is not None:
                unlock_memory()

    stopped = run_stoppable(work, link.stop)
    outcome.signal = stopped.signal
    return outcome
