"""A scenario's system on the sim backend: its plant and controller compiled as one program,
with every mistake the compile finds placed at the scenario's key (its log list, its
parameters). The scenario's runs (run.py), its study's (study_run.py) and its trim's
(trim_run.py) all start from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from ..build.front import UnknownLogSignal
from ..errors import BlockcError
from .load import Scenario, blame_param, located_log_error

if TYPE_CHECKING:
    from ..program import CompileWatcher, Program

__all__ = ["DEFAULT", "SystemOptions", "compile_scenario"]


@dataclass(frozen=True)
class SystemOptions:
    """How a scenario's system is compiled (the command line's --check-finite, --fast-math,
    --method; `merged`: one kernel, a served run's, with the live run's sampling code,
    instead of its parts)."""

    check_finite: str = "states"
    fast_math: bool = False
    method: str | None = None
    merged: bool = False


DEFAULT = SystemOptions()


def compile_scenario(scn: Scenario, progress: CompileWatcher | None = None,
                     options: SystemOptions = DEFAULT) -> Program:
    """The scenario's system, compiled (or loaded from the cache), its parameters checked."""
    from ..program import compile_system

    # the parameters are given to each run, not to the compile: the compiled system (and its
    # cache entry) is the same for every scenario of this plant, controller and log
    try:
        program = compile_system(scn.plant, scn.controller, log=scn.log,
                                 disconnected=tuple(scn.disconnect), progress=progress,
                                 check_finite=options.check_finite,
                                 fast_math=options.fast_math, method=options.method,
                                 live=options.merged)
    except UnknownLogSignal as exc:  # placed where the scenario names it
        raise located_log_error(scn, exc) from None
    try:  # a wrong name or value fails once, before any run, at the scenario's key
        program.check_params(scn.params)
    except BlockcError as exc:
        raise blame_param(scn, exc, lambda k, v: program.check_params({k: v})) from None
    return program
