"""Where a study's runs go: threads of this process, worker processes, or a Dask cluster.

- `threads` (the default): one per core. The kernels release the GIL, so two runs take two
  cores; Ctrl-C ends the runs in progress at their next frame boundary.
- `processes`: a pool of worker processes (spawned: numba and threads do not survive a fork),
  each loading the compiled program from the cache once (study_run.remote); Ctrl-C starts no
  other run and waits for the ones in progress, whose rows are kept.
- `dask:local:N` starts a LocalCluster of N worker processes on loopback, `dask:tcp://HOST:
  PORT` joins a running scheduler (dask.distributed, installed as blockc's `cluster` extra).
  A worker loads the program from the cache, or compiles it once (a worker of another
  machine, without the cache), never per run; logs are written where the worker runs, so a
  remote cluster wants `logs: false` or a shared directory. Ctrl-C cancels the runs not
  started.

`run_all(executor, runner, specs, workers, tick)` gives the rows of the runs that ran, and the
signal that stopped them (None: all ran).
"""

from __future__ import annotations

import os
import signal
import threading
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from typing import Any

from ..backends.stopping import map_stoppable, run_stoppable
from ..errors import BlockcError
from .study_run import RunSpec, StudyRunner, remote

__all__ = ["check_executor", "run_all"]

Rows = list[dict[str, Any]]


def check_executor(text: str) -> str:
    """`text` if it names an executor; a BlockcError saying which there are otherwise."""
    if text in ("threads", "processes"):
        return text
    if text.startswith("dask:local:") and text[len("dask:local:"):].isdigit() and \
            int(text[len("dask:local:"):]) >= 1:
        return text
    if text.startswith("dask:tcp://") and text.rpartition(":")[2].isdigit():
        return text
    raise BlockcError(f"no executor '{text}': threads, processes, dask:local:N (N workers) or "
                      "dask:tcp://HOST:PORT (a running scheduler)")


def run_all(executor: str, runner: StudyRunner, specs: list[RunSpec], workers: int | None,
            tick: Callable[[int], None] | None) -> tuple[Rows, str | None]:
    check_executor(executor)
    n = workers or min(len(specs), os.cpu_count() or 1)
    if executor == "threads":
        return _threads(runner, specs, n, tick)
    if executor == "processes":
        return _processes(runner, specs, n, tick)
    return _dask(executor, runner, specs, tick)


def _threads(runner: StudyRunner, specs: list[RunSpec], n: int,
             tick: Callable[[int], None] | None) -> tuple[Rows, str | None]:
    outcome = map_stoppable(runner, specs, n, runner.stop, lambda: runner.stopping, tick)
    return [row for row in outcome.get() if row is not None], outcome.signal


_WORKER: dict[str, Any] = {}  # (a pool worker's study: its scenario and options)


def _start_worker(scn, options) -> None:
    """A pool worker's start: signals left to the study's process (it decides what a stop
    does), and the study's program loaded before the first run is given."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _WORKER.update(scn=scn, options=options)
    remote(scn, options, None)


def _run_here(spec: RunSpec) -> dict[str, Any] | None:
    return remote(_WORKER["scn"], _WORKER["options"], spec)


def _run_job(job: tuple, spec: RunSpec) -> dict[str, Any] | None:
    return remote(*job, spec)


def _collect(futures: list, some: Callable[[set], tuple[set, set]],
             cancel: Callable[[list], None], tick: Callable[[int], None] | None
             ) -> tuple[Rows, str | None]:
    """The rows of `futures` as they finish (`some(pending)`: those done, the others);
    SIGINT or SIGTERM cancels the ones not started and waits for the others."""
    rows: Rows = []
    stopping = threading.Event()

    def result(future) -> Any:
        return None if future.cancelled() else future.result()

    def all_runs() -> None:
        pending, finished = set(futures), 0
        while pending:
            done, pending = some(pending)
            for future in done:
                row = result(future)
                finished += 1
                if row is not None:
                    rows.append(row)
                if tick is not None and not stopping.is_set():
                    tick(finished)
            if stopping.is_set():
                cancel(list(pending))

    def stop() -> None:
        stopping.set()
        cancel(futures)

    stopped = run_stoppable(all_runs, stop)
    stopped.get()
    return rows, stopped.signal


def _some_of(pending: set) -> tuple[set, set]:
    done, rest = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
    return set(done), set(rest)


def _processes(runner: StudyRunner, specs: list[RunSpec], n: int,
               tick: Callable[[int], None] | None) -> tuple[Rows, str | None]:
    with ProcessPoolExecutor(max_workers=n, mp_context=get_context("spawn"),
                             initializer=_start_worker,
                             initargs=(runner.scn, runner.options)) as pool:
        futures = [pool.submit(_run_here, s) for s in specs]
        return _collect(futures, _some_of, lambda fs: [f.cancel() for f in fs], tick)


def _dask(executor: str, runner: StudyRunner, specs: list[RunSpec],
          tick: Callable[[int], None] | None) -> tuple[Rows, str | None]:
    try:
        from distributed import Client, LocalCluster
        from distributed import wait as dask_wait
    except ImportError:
        raise BlockcError("a Dask executor needs dask.distributed: pip install "
                          "'blockc[cluster]'") from None
    where = executor[len("dask:"):]
    if where.startswith("local:"):
        cluster = LocalCluster(n_workers=int(where[len("local:"):]), threads_per_worker=1,
                               processes=True, host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
    else:
        cluster = None
        try:
            client = Client(where, timeout=10)
        except OSError as exc:
            raise BlockcError(f"no Dask scheduler answers at {where}: {exc}") from None
    try:
        # (the scenario sent to each worker once, not with every run)
        job = client.scatter((runner.scn, runner.options), broadcast=True)
        futures = [client.submit(_run_job, job, s, pure=False) for s in specs]
        def some(pending: set) -> tuple[set, set]:
            done, rest = dask_wait(list(pending), timeout=None, return_when="FIRST_COMPLETED")
            return set(done), set(rest)

        return _collect(futures, some, lambda fs: client.cancel(fs), tick)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
