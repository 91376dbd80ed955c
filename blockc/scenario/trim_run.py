"""A trim run (trim.py: its key): the system run window by window until steady, and the state
it ends in saved as the operating point other scenarios start from (docs/scenarios.md, "Trim
runs").

Each window goes on from the state the one before saved (build/state.py), so the trim is one
run. Once steady, its state is `NAME_op.npz`, written with the trim's log and its manifest;
not steady within `duration` is an error that names each signal's last change beside its
tolerance, with the log written. Another scenario's `initial_state: trim.yaml` starts its
runs from the trim's point: the trim runs first, or its saved state is used again when it was
made by this trim file, of this system, by this blockc (the state file says so, `made_by`).
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..backends.sim import SimBackend
from ..backends.stopping import run_stoppable
from ..build.state import annotate, load_state, metadata
from ..errors import BlockcError, Interrupted
from ..program import check_log_size
from ..results import Result
from ..terminal import REDRAW, is_terminal
from .load import Scenario, load
from .outputs import prepare_out_dir, write_manifest
from .system import DEFAULT, SystemOptions, compile_scenario
from .trim import Steady, check_window, steady_signals, tolerance

__all__ = ["Trim", "operating_point", "point_path", "run_trim", "start_point"]
_TRIMMING: set[Path] = set()  # the trims under way (one starting from another's point)
_POINTS = r"_op(_\w+)?\.npz"  # a trim's points, each checked by its fingerprint: kept


@dataclass
class Trim:
    """A trim's outcome: its operating point and where it settled."""

    state: Path | None  # None: stopped (Ctrl-C) before it settled
    steady_at: float  # s: the end of the first steady window (NaN: stopped)
    changes: dict[str, tuple[float, float]]  # signal -> (last window's change, tolerance), SI
    result: Result  # the trim's log
    files: list[Path] = field(default_factory=list)
    wall: float = 0.0
    compile_time: float = 0.0
    stopped: str | None = None  # the signal that stopped it


def _joined(parts: list[Result]) -> Result:
    """The windows' logs as one run's."""
    last = parts[-1]
    joined = Result(np.concatenate([p.data for p in parts]), last.names, last.frame,
                    last.frames, sum(p.wall_time for p in parts), last.diagram, last.units)
    joined.start_frame = parts[0].start_frame
    joined.sources, joined.provenance_of = last.sources, last.provenance_of
    joined.run_info = last.run_info
    return joined


def _recipe(scn: Scenario, depth: int = 0) -> str:
    """What a trim's point follows from besides its system's code: its file, the parameters
    the command line changed, the frame and the decimation, and the point it starts from (a
    trim's recipe again, or a state file's bytes)."""
    h = hashlib.sha256(scn.path.read_bytes())
    h.update(json.dumps([sorted((k, str(v)) for k, v in scn.params.items()), scn.frame,
                         scn.decimate, scn.seeds[:1], scn.duration]).encode())
    if scn.initial_trim is not None and depth < 16:  # (a loop of trims: refused when run)
        h.update(_recipe(load(scn.initial_trim), depth + 1).encode())
    elif scn.initial_state is not None:
        h.update(scn.initial_state.read_bytes())
    return h.hexdigest()


def _fingerprint(scn: Scenario, program) -> str:
    """What an operating point is made by: the trim's recipe, its system's code, blockc."""
    from ..version import __version__

    return hashlib.sha256((_recipe(scn) + program.content_hash + __version__).encode()
                          ).hexdigest()


class _Search:
    """The windows of a trim, one after the other, each from the state the one before saved,
    until every steady signal's mean settles."""

    def __init__(self, scn, program, backend, steady: list[tuple[Steady, str]],
                 stream) -> None:
        self.scn, self.program, self.backend, self.stream = scn, program, backend, stream
        self.steady = steady
        self.params = dict(scn.params)
        if scn.seed_param is not None:
            self.params[scn.seed_param] = float(scn.seeds[0])
        self.scratch = [scn.out_dir / f".{scn.name}_trim{i}.npz" for i in (0, 1)]
        self.parts: list[Result] = []
        self.changes: dict[str, tuple[float, float]] = {}
        self.settled: Path | None = None  # the scratch file of the steady window's end
        self._drawn = False  # a line was redrawn in place (a terminal's): end it

    def __call__(self) -> None:
        scn, spec = self.scn, self.scn.trim
        start, before, tolerances = scn.initial_state, None, {}
        for i in range(math.ceil(scn.duration / spec.window - 1e-9)):  # (two at least)
            save = self.scratch[i % 2]
            r = self.program.run(spec.window, frame=scn.frame, params=self.params,
                                 decimate=scn.decimate, backend=self.backend,
                                 initial_state=start, save_state=save)
            self.parts.append(r)
            if self.backend.stopping:
                return
            tolerances = tolerances or {n: tolerance(s, n, r.units.get(n, ""))
                                        for s, n in self.steady}
            means = {n: float(np.mean(r[n])) for n in tolerances}
            if before is not None:
                self.changes = {n: (abs(means[n] - before[n]), tolerances[n])
                                for n in tolerances}
                self._say(float(r.t[-1]))
                if all(c <= tol for c, tol in self.changes.values()):
                    self.settled = save
                    return
            start, before = save, means

    def _say(self, t: float) -> None:
        if self.stream is None:
            return
        worst = max(self.changes, key=lambda n: self.changes[n][0] / self.changes[n][1])
        change, tol = self.changes[worst]
        text = (f"  t = {t:.3f} s: the largest change, {worst}'s, is {change / tol:.2f} of its "
                "tolerance")
        if is_terminal(self.stream):  # redrawn in place, as the runs' progress bar
            self.stream.write(REDRAW.format(text))
            self._drawn = True
        else:  # a log or a pipe: a line per window
            self.stream.write(text + "\n")
        self.stream.flush()

    def finish(self) -> None:
        """The redrawn line ended (a terminal's)."""
        if self._drawn and self.stream is not None:
            self.stream.write("\n")
            self.stream.flush()


def point_path(scn: Scenario, options: SystemOptions) -> Path:
    """Where a trim's operating point goes: NAME_op.npz for the system as the scenario's runs
    compile it; another compile of it (one kernel, a served run's; another method, fast math
    or finiteness check) has its own state layout or numbers, and its own file beside it, as
    NAME_op_merged_ab2.npz."""
    tags = [*(["merged"] if options.merged else []), *([options.method] if options.method
                                                        else []),
            *(["fastmath"] if options.fast_math else []),
            *([f"check{options.check_finite}"] if options.check_finite != "states" else [])]
    return scn.out_dir / f"{scn.name}_op{''.join('_' + t for t in tags)}.npz"


def run_trim(scn: Scenario, options: SystemOptions = DEFAULT, *,
             progress: bool = True, compiling=None) -> Trim:
    """Run the trim scenario `scn` window by window until steady; write its operating point,
    its log and its manifest. Not steady within its duration: a BlockcError (the log and the
    manifest written first)."""
    t0 = time.perf_counter()
    program = compile_scenario(scn, compiling, options)
    compile_time = time.perf_counter() - t0
    h = scn.frame or program.frame
    check_window(scn.trim, scn.duration, h, scn.decimate)
    try:  # (the trim's log is its windows' together, in memory: all of them at most)
        check_log_size(math.ceil(scn.duration / h / scn.decimate) + 1,
                       len(program.log_labels) + 1)
    except BlockcError as exc:
        raise BlockcError(exc.message, scn.key_spans.get("duration")) from None
    fingerprint = _fingerprint(scn, program)  # (before a trim it starts from is resolved)
    start_point(scn, program, options, progress=progress, compiling=compiling)
    backend = SimBackend()
    search = _Search(scn, program, backend,
                     steady_signals(scn.trim, list(program.log_labels)),
                     sys.stderr if progress else None)
    prepare_out_dir(scn, keep=_POINTS)
    started = time.perf_counter()
    try:
        outcome = run_stoppable(search, backend.stop)
        search.finish()
        outcome.get()
        state = None
        if search.settled is not None:
            state = search.settled.replace(point_path(scn, options))
            annotate(state, {"made_by": fingerprint})
    finally:
        for p in search.scratch:
            p.unlink(missing_ok=True)
    wall = time.perf_counter() - started
    result = _joined(search.parts)
    log = scn.out_dir / f"{scn.name}_trim.{scn.log_format}"
    result.save(log)
    files = [log] if state is None else [state, log]
    files.append(write_manifest(scn, seeds=scn.seeds[:1], results={scn.seeds[0]: result},
                                files=files, content_hash=program.content_hash,
                                stopped=outcome.signal,
                                duration=result.frames_run * result.frame,
                                method=program.method, logs={scn.seeds[0]: log.name}))
    if state is None and outcome.signal is None:
        over = [f"{n} by {c:.3g} (tolerance {t:.3g})" for n, (c, t) in search.changes.items()
                if c > t]
        raise BlockcError(f"{scn.name} is not steady within {scn.duration:g} s: over its last "
                          f"window {', '.join(over) or 'nothing was compared'} (SI units); "
                          f"the trim's log is {log}", scn.key_spans.get("duration"))
    return Trim(state, float(result.t[-1]) if state is not None else math.nan,
                search.changes, result, files, wall, compile_time, outcome.signal)


def start_point(scn: Scenario, program, options: SystemOptions, *, progress: bool = True,
                compiling=None) -> None:
    """The point `scn`'s runs start from, made ready before any run: its trim's (run now, or
    saved before; then the state file alone, as a study's workers are given it), and a state
    file checked to be of this program, located at the key."""
    if scn.initial_trim is not None:
        scn.initial_state = operating_point(load(scn.initial_trim), program, options, scn,
                                            progress=progress, compiling=compiling)
        scn.trimmed_by, scn.initial_trim = scn.initial_trim, None
    if scn.initial_state is not None:
        try:
            load_state(scn.initial_state, program, scn.frame or program.frame)
        except BlockcError as exc:
            raise BlockcError(exc.message, scn.key_spans.get("initial_state")) from None


def operating_point(trim_scn: Scenario, program, options: SystemOptions, user: Scenario, *,
                    progress: bool = True, compiling=None) -> Path:
    """The operating point of trim scenario `trim_scn` for `program` (scenario `user`'s
    system, compiled with `options`): its saved state when this trim made it for this
    program, else the trim run now."""
    where = user.key_spans.get("initial_state")
    if trim_scn.trim is None:
        raise BlockcError(f"{trim_scn.path} is not a trim scenario (it has no 'trim:'): a "
                          "scenario starts from a state file or from a trim's operating point",
                          where)
    if (trim_scn.plant, trim_scn.controller, sorted(trim_scn.disconnect)) != (
            user.plant, user.controller, sorted(user.disconnect)):
        raise BlockcError(f"{trim_scn.path.name} trims another system (its plant, controller "
                          f"or disconnected inputs are not {user.name}'s)", where)
    state = point_path(trim_scn, options)
    if metadata(state).get("made_by") == _fingerprint(trim_scn, program):
        return state
    if trim_scn.path in _TRIMMING:
        raise BlockcError(f"{trim_scn.path} starts from its own operating point, through "
                          "another trim's initial_state")
    if progress:
        sys.stderr.write(f"  trimming to the operating point of {trim_scn.path.name}\n")
    _TRIMMING.add(trim_scn.path)
    try:
        trim = run_trim(trim_scn, options, progress=progress, compiling=compiling)
    finally:
        _TRIMMING.discard(trim_scn.path)
    if trim.state is None:  # (stopped before it settled: nothing to run)
        raise Interrupted(str(trim.stopped))
    return trim.state

