"""A run of a hardware program on its link: the real-time set-up, the stop on a signal, the link
closed however the run ends, and the report made part of the result (`LinkStats.report`).

The one way the command line (`blockc run --backend udp`, `blockc rig`) and the scenario runner
run a program on a link.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...errors import SimulationError
from ...results import Result
from ..live import Live
from . import report as run_report
from .link import Link
from .realtime import Priority, RunOutcome, run_linked

__all__ = ["Session", "run_session"]


@dataclass
class Session:
    """What a run on a link leaves: the result (its log up to the end or the stop), the error
    that stopped it (raised by the caller after it has kept what was logged), the report."""

    result: Result
    error: BaseException | None
    report: dict
    outcome: RunOutcome

    @property
    def signal(self) -> str | None:
        """The signal (SIGINT, SIGTERM) that stopped the run, if one did."""
        return self.outcome.signal


def run_session(program, link: Link, duration: float | str, *, frame=None,
                params: dict | None = None, decimate: int = 1,
                priority: Priority | None = None, setup: list[str] = (),
                live: Live | None = None) -> Session:
    """Run `program` (compiled with hardware=True) on `link` in a worker thread, with the
    real-time set-up if `priority` is given; SIGINT and SIGTERM stop it at a frame boundary;
    `live` makes it watchable and tunable (backends/live.py). The link is closed after the
    run. A run that failed without a log raises its error."""
    try:
        outcome = run_linked(
            lambda: program.run(duration, frame=frame, params=params, decimate=decimate,
                                link=link, live=live), link, priority, list(setup))
    finally:
        link.close()
    error = outcome.error
    result = error.result if isinstance(error, SimulationError) else outcome.result
    if result is None:
        raise error  # type: ignore[misc]  (nothing ran: a compile or argument error)
    report = run_report.build(result, link, outcome, realtime=link.behaviour.realtime)
    result.run_info.report = report
    return Session(result, error, report, outcome)
