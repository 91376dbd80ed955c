"""`blockc profile`: where a frame's time goes, by block, subsystem instance, definition, block
family or phase.

The diagram (or a scenario's system) is compiled twice: as it runs, to time its frame, and
instrumented (codegen/profile.py: the cycle counter read after every block), to share that time
out. A section's cycles, less the cost of its marks (measured by the kernel before its first
frame), over all sections' is its share; its microseconds per frame are that share of the real
kernel's frame. Both kernels are cached like any other.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .build.sources import SystemSource
from .codegen.profile import VIEWS, Section
from .errors import BlockcError
from .program import Program
from .units import seconds

__all__ = ["VIEWS", "Profile", "Row", "profile_program"]

_INDEX = re.compile(r"\[\d+\]")


@dataclass(frozen=True)
class Row:
    name: str
    us_per_frame: float  # of the real (uninstrumented) frame
    share: float  # of the frame, 0..1
    marks_per_frame: float  # blocks executed per frame in this row (a for loop's n times, a
    # vectorized loop's once for its instances)


@dataclass
class Profile:
    what: str  # the diagram's name
    frames: int
    us_per_frame: float  # the real kernel's frame (the best of its runs)
    instrumented_us_per_frame: float
    sections: list[Section]
    cycles: np.ndarray  # per section, less the marks' cost
    marks: np.ndarray

    def rows(self, view: str = "instance") -> list[Row]:
        if view not in VIEWS:
            raise BlockcError(f"unknown view '{view}'; choose one of {', '.join(VIEWS)}")
        total = float(self.cycles.sum()) or 1.0
        cycles: dict[str, float] = {}
        marks: dict[str, float] = {}
        for section, c, m in zip(self.sections, self.cycles, self.marks, strict=True):
            key = _key(section, view)
            if key is None:
                continue
            cycles[key] = cycles.get(key, 0.0) + float(c)
            marks[key] = marks.get(key, 0.0) + float(m)
        rows = [Row(k, c / total * self.us_per_frame, c / total, marks[k] / self.frames)
                for k, c in cycles.items()]
        return sorted(rows, key=lambda r: -r.share)

    def table(self, view: str = "instance", top: int = 25) -> str:
        rows = self.rows(view)
        shown, rest = rows[:top], rows[top:]
        width = max([len(r.name) for r in shown] + [len(VIEWS[view].split(" (")[0]), 12])
        lines = [f"{self.what}: {self.us_per_frame:.3f} us/frame ({self.frames} frames profiled; "
                 f"instrumented {self.instrumented_us_per_frame:.3f} us/frame), by "
                 f"{VIEWS[view]}",
                 f"{'':{width}}  {'us/frame':>9}  {'share':>6}  {'blocks/frame':>12}"]
        lines += [f"{r.name:{width}}  {r.us_per_frame:9.4f}  {100 * r.share:5.1f}%  "
                  f"{r.marks_per_frame:12.1f}" for r in shown]
        if rest:
            us = sum(r.us_per_frame for r in rest)
            share = sum(r.share for r in rest)
            lines.append(f"{f'({len(rest)} more)':{width}}  {us:9.4f}  {100 * share:5.1f}%")
        return "\n".join(lines) + "\n"

    def picture(self, path: str | Path, view: str = "instance", top: int = 20) -> Path:
        """The top rows of a view as bars, and the phases beside them (PNG)."""
        from .results.plot import pyplot, save_figure

        plt = pyplot()
        rows = self.rows(view)[:top][::-1]
        phases = self.rows("phase")[::-1]
        fig, (left, right) = plt.subplots(
            1, 2, figsize=(12, max(4.0, 0.32 * len(rows) + 1.5)),
            gridspec_kw={"width_ratios": [3, 1.4]})
        left.barh([r.name for r in rows], [r.us_per_frame for r in rows], color="tab:blue")
        left.set_xlabel("us per frame (of the real kernel)")
        left.set_title(f"{self.what}: {self.us_per_frame:.3f} us/frame, top {len(rows)} by "
                       f"{view}")
        right.barh([r.name for r in phases], [100 * r.share for r in phases], color="tab:orange")
        right.set_xlabel("share of the frame (%)")
        right.set_title("by phase")
        for axis in (left, right):
            axis.tick_params(axis="y", labelsize=8)
            axis.grid(axis="x", alpha=0.3)
        return save_figure(fig, path, dpi=100)


def _key(section: Section, view: str) -> str | None:
    if section.phase == "timer":
        return None  # (the calibration marks: their cost is taken off every section)
    if view == "phase":
        return section.phase
    if section.node is None:
        return f"({section.what})"
    name = _INDEX.sub("[*]", section.node, count=1) if section.looped else section.node
    if view == "block":
        return name
    if view == "family":
        return section.kind
    if view == "subsystem":
        return section.defined_in
    if "." in name:
        prefix = name.rsplit(".", 1)[0]
        if prefix == "_" or prefix.endswith("._"):  # a block called inside an expression
            return (prefix[:-2] or "(top level)") + " (block calls in expressions)"
        return prefix
    return "(top level, in a for loop)" if section.looped else "(top level)"


def profile_program(source: Path | SystemSource, duration: float | str, *,
                    params: Mapping[str, object] | None = None, frame: float | None = None,
                    log: list[str] | None = None, reps: int = 5, progress=None,
                    method: str | None = None, loops: bool = True) -> Profile:
    """Profile a diagram file or a system over `duration` simulated seconds (`method` and
    `loops` as Program takes them)."""
    T = seconds("duration", duration)
    # (a system as one merged kernel, timed as it is instrumented: like for like)
    plain = Program(source, log=log, progress=progress, parts=False, method=method,
                    loops=loops)
    timed = Program(source, log=log, progress=progress, profile=True, method=method,
                    loops=loops)
    run_params = dict(params or {})
    # the real frame: the best of `reps` runs (the least disturbed by the machine)
    walls = []
    for _ in range(max(1, reps)):
        r = plain.run(T, frame=frame, params=run_params)
        walls.append(r.wall_time / max(r.frames, 1))
    # the instrumented kernel twice, the second kept: the first pays for the log's fresh pages
    timed.run(T, frame=frame, params=run_params)
    result = timed.run(T, frame=frame, params=run_params)
    cycles, marks = result.profile
    sections = timed.generated.profile
    timer = next(i for i, s in enumerate(sections) if s.phase == "timer")
    per_mark = cycles[timer] / max(marks[timer], 1)
    net = np.maximum(cycles - marks * per_mark, 0.0)
    net[timer] = 0.0
    return Profile(plain.ir.name, result.frames, min(walls) * 1e6,
                   result.wall_time / max(result.frames, 1) * 1e6, sections, net,
                   marks.astype(np.float64))
