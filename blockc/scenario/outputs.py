"""A scenario's files and their manifest: what one invocation wrote, never mixed with an earlier
one's.

The files go where the scenario says (`outputs.dir`), under the scenario's name: a log per run
(`<name>_seed<N>.npz`), the summary (`_summary.md`, `_summary.csv`), the picture, and the manifest
(`<name>_manifest.json`): the scenario, the parameters with the command line's changes, the seeds
asked for and each run's status (complete, or stopped at a time), blockc's version, the compiled
program's content hash and the time. Before writing, the files of the directory's previous
manifest and any earlier `<name>_seed<N>` logs are removed: what lies beside a manifest is
exactly what it lists. Other files in the directory are left alone.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import time
from pathlib import Path
from typing import Any

from ..errors import BlockcError
from ..results import Result
from ..version import __version__
from .load import Scenario

__all__ = ["check_out_dir", "manifest_path", "prepare_out_dir", "remove_earlier",
           "was_stopped", "write_manifest"]


def manifest_path(scn: Scenario) -> Path:
    return scn.out_dir / f"{scn.name}_manifest.json"


def was_stopped(result: Result) -> bool:
    """A run that a stop request ended before its last frame (any backend)."""
    return getattr(result.run_info, "stopped_at", None) is not None


def prepare_out_dir(scn: Scenario, keep: str | None = None) -> None:
    """The output directory made, and what an earlier invocation wrote there removed, but
    for the names `keep` matches after the scenario's name (a trim's points)."""
    _make(scn)
    remove_earlier(scn, keep)


def check_out_dir(scn: Scenario) -> None:
    """Before a scenario's runs: the output directory made, and nothing there that would stop
    its files after the runs (a directory where one goes, a directory it cannot write in);
    what an earlier invocation wrote stays until the runs are done."""
    _make(scn)
    for path in sorted(_earlier(scn)):
        if path.is_dir():
            raise _cannot_remove(scn, path, "Is a directory")
    if not os.access(scn.out_dir, os.W_OK | os.X_OK):
        raise BlockcError(f"cannot write in the output directory {scn.out_dir}")


def _make(scn: Scenario) -> None:
    try:
        scn.out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BlockcError(f"cannot create the output directory {scn.out_dir}: "
                          f"{exc.strerror}") from None


def remove_earlier(scn: Scenario, keep: str | None = None) -> list[str]:
    """Remove what an earlier invocation of this scenario wrote here (but for the names `keep`
    matches after the scenario's name); the names removed."""
    removed = []
    kept = re.compile(re.escape(scn.name) + keep) if keep else None
    for path in sorted(_earlier(scn)):
        if kept is not None and kept.fullmatch(path.name):
            continue
        try:
            path.unlink()
            removed.append(path.name)
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise _cannot_remove(scn, path, exc.strerror) from None
    return removed


def _cannot_remove(scn: Scenario, path: Path, why: str | None) -> BlockcError:
    return BlockcError(f"cannot remove {path}, written by an earlier run of {scn.name}: {why}")


def _earlier(scn: Scenario) -> set[Path]:
    """What an earlier invocation of this scenario wrote here: its manifest's files, and the
    names of ours."""
    earlier: set[Path] = set()
    manifest = manifest_path(scn)
    try:
        listed = json.loads(manifest.read_text(encoding="utf-8")).get("files", [])
        earlier |= {scn.out_dir / Path(name).name for name in listed if isinstance(name, str)}
        earlier.add(manifest)
    except (OSError, ValueError, AttributeError):
        pass  # no manifest, or not one of ours: only our own names below
    ours = re.compile(rf"{re.escape(scn.name)}_((?:case\d+_)?seed\d+\.(?:npz|mf4|csv)|"
                      r"seed\d+\.report\.json|summary\.md|summary\.csv|study\.csv|study\.npz|cases\.png)")
    with contextlib.suppress(OSError):  # (no directory yet: nothing of ours in it)
        earlier |= {p for p in scn.out_dir.iterdir() if ours.fullmatch(p.name)}
    if scn.plot:
        earlier.add(scn.out_dir / scn.plot)
    return earlier


def write_manifest(scn: Scenario, *, seeds: list[int], results: dict[int, Result],
                   files: list[Path], content_hash: str, stopped: str | None,
                   duration: float, method: str | None = None,
                   study: dict[str, Any] | None = None, logs: dict[int, str] | None = None
                   ) -> Path:
    """The manifest; a study's (`study`: its counts) lists its runs in its table, not here.
    `logs`: a run's log file when it is not NAME_seedN (a trim's)."""
    runs: list[dict[str, Any]] = []
    for seed in seeds if study is None else []:
        r = results.get(seed)
        if r is None:
            runs.append({"seed": seed, "status": "not run"})
            continue
        entry: dict[str, Any] = {"seed": seed, "file": (logs or {}).get(
                                     seed, f"{scn.name}_seed{seed}.{scn.log_format}"),
                                 "frames": r.frames, "status": "complete"}
        if was_stopped(r):
            entry["status"] = "stopped"
            entry["stopped_at_time"] = r.frames * r.frame
        runs.append(entry)
    path = manifest_path(scn)
    manifest = {
        "scenario": str(scn.path.resolve()), "name": scn.name,
        "plant": str(scn.plant.resolve()), "controller": str(scn.controller.resolve()),
        "backend": scn.backend, "duration_s": duration, "frame_s": scn.frame,
        "method": method,  # the integration method of a sim backend's system
        "params": {k: v for k, v in scn.params.items()}, "seed_param": scn.seed_param,
        "seeds": list(seeds), "runs": runs, "stopped_by": stopped,
        # the operating point the runs started from (None: from rest), and the trim that made it
        "initial_state": str(scn.initial_state) if scn.initial_state else None,
        "initial_trim": str(scn.initial_trim or scn.trimmed_by or "") or None,
        **({"study": study} if study is not None else {}),
        "blockc_version": __version__, "content_hash": content_hash,
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "files": [p.name for p in files] + [path.name],
    }
    try:
        path.write_text(json.dumps(manifest, indent=1) + "\n", encoding="utf-8")
    except OSError as exc:
        raise BlockcError(f"cannot write {path}: {exc.strerror}") from None
    return path
