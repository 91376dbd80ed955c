"""Operating points: a run's whole state, saved at its end and loaded to start another run
from it (`Program.run(..., save_state=, initial_state=)`, `blockc run --save-state`,
`--initial-state`; docs/semantics.md, "Operating points").

A kernel carries from one frame to the next exactly what a call of it leaves for the next
(build/kernel.py: the X arrays, the signal image, the output image; a system's parts the
same, and the images between them), so a run that starts from a state file goes on as the
run that saved it would have gone on, bit for bit: a run split in two at a saved state is the
run in one piece. The file is an .npz: those arrays in order, the frame the state is before
(the saved run's frames), the frame time, and the content hash of the program and blockc's
version, so a state of another program (another diagram, other code, another blockc) is
refused with a message instead of being read into the wrong places. A program with FMUs has
state inside them that no array holds: its state is not saved.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import BlockcError
from ..version import __version__

__all__ = ["State", "annotate", "load_state", "metadata", "save_state"]

_KIND = "blockc operating point"


@dataclass(frozen=True)
class State:
    frames: int  # the run that saved it ran frames 0 .. frames - 1: this starts at `frames`
    frame: float  # s
    arrays: list[np.ndarray]
    decimate: int = 1  # the saved run's: another run's log goes on in step with it if the same


def _meta(program, frames: int, frame: float, decimate: int) -> dict:
    return {"kind": _KIND, "blockc": __version__, "program": program.content_hash,
            "diagram": program.ir.name, "frames": frames, "frame_s": frame,
            "decimate": decimate, "segments": _segments(program)}


def _segments(program) -> int:
    """How many segments the program's diagram is cut in (0: not cut; codegen/segments.py)."""
    return getattr(program.generated, "segments", 0)


def _cut_as(segments: int) -> str:
    return "as one part" if segments == 1 else f"cut in {segments} segments" if segments else \
        "as one kernel"


def save_state(path: str | Path, program, run, frames: int, frame: float,
               decimate: int = 1) -> Path:
    """Write the state `run` (a KernelRun or SystemRun) ended in, after `frames` frames of a
    run logged every `decimate`."""
    p = Path(path)
    if p.suffix.lower() != ".npz":
        raise BlockcError(f"a state file is an .npz, got '{p.name}'")
    return _write(p, _meta(program, frames, frame, decimate), run.state_arrays())


def _read(p: Path) -> tuple[object, list[np.ndarray]]:
    """A state file's metadata (as its JSON says it) and its arrays, in order."""
    with np.load(p, allow_pickle=False) as data:
        return json.loads(str(data["meta"])), [data[f"a{i}"] for i in range(len(data.files) - 1)]


def load_state(path: str | Path, program, frame: float) -> State:
    """The state in `path`, if it is one of this program's at this frame time; a BlockcError
    saying why not otherwise."""
    p = Path(path)
    try:
        meta, arrays = _read(p)
    except FileNotFoundError:
        raise BlockcError(f"no state file {p}") from None
    except (OSError, ValueError, KeyError, json.JSONDecodeError) as exc:
        raise BlockcError(f"{p} is not a blockc state file ({exc})") from None
    if not isinstance(meta, dict) or meta.get("kind") != _KIND:
        raise BlockcError(f"{p} is not a blockc state file")
    if meta.get("program") != program.content_hash or meta.get("blockc") != __version__:
        saved, here = meta.get("segments", 0), _segments(program)
        why = ""
        if meta.get("diagram") == program.ir.name and bool(saved) != bool(here):
            # (a served run compiles a large diagram as one kernel, a plain run in segments)
            why = (f"; it was saved by the diagram {_cut_as(saved)}, this run compiles it "
                   f"{_cut_as(here)} (a run served with --xcp or --console is one kernel)")
        raise BlockcError(
            f"{p} is the state of another program: diagram '{meta.get('diagram')}', compiled "
            f"by blockc {meta.get('blockc')} (content hash {str(meta.get('program'))[:12]}), "
            f"not of '{program.ir.name}' as blockc {__version__} compiled it "
            f"({program.content_hash[:12]}){why}: save the state again with this program")
    if meta.get("frame_s") != frame:
        raise BlockcError(f"{p} was saved at frames of {meta.get('frame_s')} s; this run's "
                          f"frame is {frame} s")
    return State(int(meta["frames"]), frame, arrays, int(meta.get("decimate", 1)))


def restore(run, state: State, path: str | Path, decimate: int) -> None:
    """Put `state` into a new run's arrays (the same program's: the same arrays, in order). Its
    log goes on in step with the saved run's when both log every `decimate` frames, and
    starts at its first frame otherwise."""
    into = run.state_arrays()
    if len(into) != len(state.arrays) or any(
            a.shape != b.shape or a.dtype != b.dtype for a, b in zip(into, state.arrays,
                                                                     strict=False)):
        raise BlockcError(f"{path} does not fit this run's state (another build of the "
                          "program?)")
    for a, b in zip(into, state.arrays, strict=True):
        np.copyto(a, b)
    if decimate != state.decimate:
        run.restart_decimation()


def metadata(path: str | Path) -> dict:
    """A state file's metadata; {} for a missing file or one that is not a state."""
    try:
        meta, _ = _read(Path(path))
    except (OSError, ValueError, KeyError, json.JSONDecodeError):
        return {}
    return meta if isinstance(meta, dict) and meta.get("kind") == _KIND else {}


def annotate(path: str | Path, extra: dict) -> None:
    """Add `extra` to a state file's metadata (what made it: a trim's fingerprint)."""
    p = Path(path)
    meta, arrays = _read(p)
    _write(p, {**meta, **extra}, arrays)  # type: ignore[dict-item]


def _write(p: Path, meta: dict, arrays: list[np.ndarray]) -> Path:
    try:
        with p.open("wb") as f:
            np.savez(f, meta=np.array(json.dumps(meta)),
                     **{f"a{i}": np.asarray(a) for i, a in enumerate(arrays)})
    except OSError as exc:
        raise BlockcError(f"cannot write the state file {p}: {exc.strerror}") from None
    return p
