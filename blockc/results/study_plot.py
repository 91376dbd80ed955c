"""Pictures of a parameter study (docs/studies.md): a metric against a parameter, a line per
value of a second one (the mean over the seeds, each seed's run a point), from the study's
table; and the composite of one signal over the cases, a line per case, from the runs' logs,
as the paper's Figure 10 shows parameter variations of the engine model.

`read_table(path)` reads a study's table (`NAME_study.npz` or `.csv`); a column is found by
its name with or without its unit (`ctl.spark_sched` is `ctl.spark_sched (deg)`). Only rows
whose status is ok are drawn.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from ..errors import BlockcError, did_you_mean
from .plot import pyplot, save_figure

__all__ = ["composite_of_cases", "is_table", "metric_picture", "read_table"]

_KEYS = ("run", "case", "seed", "status")  # (the columns every study's table has)


def is_table(path: str | Path) -> bool:
    """A study's table (not a run's log): its name, or its columns, say so."""
    p = Path(path)
    return p.stem.endswith("_study") and p.suffix.lower() in (".npz", ".csv")


def read_table(path: str | Path) -> dict[str, np.ndarray]:
    p = Path(path)
    if not p.is_file():
        raise BlockcError(f"study table not found: {p}")
    try:
        if p.suffix.lower() == ".npz":
            with np.load(p, allow_pickle=False) as data:
                columns = {k: np.asarray(data[k]) for k in data.files}
        else:
            with p.open(newline="", encoding="utf-8") as f:
                rows = list(csv.reader(f))
            head, body = rows[0], rows[1:]
            columns = {}
            for i, name in enumerate(head):
                cells = [r[i] if i < len(r) else "" for r in body]
                try:
                    columns[name] = np.array([float(c) if c else math.nan for c in cells])
                except ValueError:
                    columns[name] = np.array(cells)
    except (OSError, ValueError, IndexError) as exc:
        raise BlockcError(f"{p}: not a readable study table ({exc})") from None
    if not all(k in columns for k in _KEYS):
        raise BlockcError(f"{p}: not a study's table (it has no {', '.join(_KEYS)} columns)")
    return columns


def column(columns: Mapping[str, np.ndarray], name: str) -> str:
    """The table's column of `name`, with or without its unit."""
    if name in columns:
        return name
    found = [c for c in columns if c.startswith(f"{name} (")]
    if len(found) == 1:
        return found[0]
    bare = [c.split(" (")[0] for c in columns]
    raise BlockcError(f"the study's table has no column '{name}'{did_you_mean(name, bare)}; "
                      f"its columns: {', '.join(columns)}")


def metric_picture(columns: Mapping[str, np.ndarray], y: str, x: str, by: str | None,
                   out: Path, title: str) -> Path:
    """`y` against `x`, a line per value of `by` (none: one line), into a PNG."""
    plt = pyplot()
    xc, yc = column(columns, x), column(columns, y)
    bc = column(columns, by) if by else None
    ok = np.asarray(columns["status"]).astype(str) == "ok"
    xs, ys = np.asarray(columns[xc], dtype=float), np.asarray(columns[yc], dtype=float)
    groups = np.asarray(columns[bc], dtype=float) if bc else np.zeros(len(xs))
    fig, ax = plt.subplots(figsize=(8, 5), dpi=100)
    values = sorted({g for g in groups[ok] if math.isfinite(g)}) or [math.nan]
    colours = plt.get_cmap("viridis", max(len(values), 2))
    for i, g in enumerate(values):
        mine = ok & ((groups == g) if math.isfinite(g) else ~np.isfinite(groups))
        if not mine.any():
            continue
        at = sorted(set(xs[mine]))
        mean = [float(np.nanmean(ys[mine & (xs == v)])) for v in at]
        label = f"{bc} = {g:g}" if bc else None
        ax.plot(at, mean, "-", color=colours(i), label=label)
        ax.plot(xs[mine], ys[mine], "o", color=colours(i), markersize=3, alpha=0.6)
    ax.set_xlabel(xc)
    ax.set_ylabel(yc)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    if bc:
        ax.legend(fontsize=8)
    return save_figure(fig, out)


def composite_of_cases(logs: Sequence[tuple[str, Mapping[str, np.ndarray]]], signal: str,
                       unit: str, out: Path, title: str) -> Path:
    """`signal` against time in each case's log (a label and its columns), into a PNG."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 5), dpi=100)
    colours = plt.get_cmap("viridis", max(len(logs), 2))
    for i, (label, log) in enumerate(logs):
        t = next(log[k] for k in ("t", "time") if k in log)
        ax.plot(t, log[signal], color=colours(i), linewidth=1, label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{signal} ({unit})" if unit else signal)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return save_figure(fig, out)
