"""`blockc plot`: signals of a run's log (CSV or NPZ, as `blockc run --out` writes them) against
time or against another signal, such as a crank angle, drawn with matplotlib into a PNG.

The log's first column is the time (`t`, or `time` when a signal is named `t`, as written by
`Result.save`); every other column is a signal.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from ..errors import BlockcError, did_you_mean
from ..units import unit_factor
from .mdf import SUFFIX, read_mdf
from .writers import LOG_SUFFIXES, META, split_header

__all__ = ["broken_at_wraps", "plot_log", "pyplot", "read_log", "read_shown", "read_units",
           "save_figure"]

TIME_COLUMNS = ("t", "time", "time_s", "_t")


def read_log(path: str | Path) -> dict[str, np.ndarray]:
    """The columns of a log file by name, in file order (the time column first)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in LOG_SUFFIXES:
        raise BlockcError(f"a log is a .csv, .npz or .mf4 file (as blockc run --out writes), "
                          f"got '{p.name}'")
    if not p.is_file():
        raise BlockcError(f"log file not found: {p}")
    if suffix == SUFFIX:
        columns = read_mdf(p)[0]
    elif suffix == ".npz":
        try:
            with np.load(p, allow_pickle=False) as data:
                # (`rt:` arrays are a link run's report and timing, `meta:` what the log
                # says of itself: not signals)
                columns = {name: np.asarray(data[name], dtype=float) for name in data.files
                           if not name.startswith(("rt:", "meta:"))}
        except (OSError, ValueError) as exc:
            raise BlockcError(f"{p}: not a readable .npz log ({exc})") from None
    else:
        columns = {split_header(h)[0]: v for h, v in _read_csv(p).items()}
    lengths = {len(v) for v in columns.values()}
    if not columns or len(lengths) != 1 or any(v.ndim != 1 for v in columns.values()):
        raise BlockcError(f"{p}: not a log of equally long columns")
    return columns


def read_units(path: str | Path) -> dict[str, str]:
    """The unit each column of a log is shown in ('' a number or unknown): a CSV's headers
    (`p [bar]`, its values in bar), an NPZ's metadata (its values SI)."""
    p = Path(path)
    if p.suffix.lower() == SUFFIX:
        return read_mdf(p)[1]
    if p.suffix.lower() == ".npz":
        try:
            with np.load(p, allow_pickle=False) as data:
                if META not in data.files:
                    return {}
                meta = json.loads(str(data[META]))
        except (OSError, ValueError) as exc:
            raise BlockcError(f"{p}: not a readable .npz log ({exc})") from None
        return {**{meta["time"]["name"]: meta["time"]["unit"]}, **meta["units"]}
    try:
        with p.open(newline="", encoding="utf-8") as f:
            header = next(csv.reader(f), [])
    except (OSError, UnicodeDecodeError) as exc:
        raise BlockcError(f"cannot read {p}: {exc}") from None
    return dict(split_header(h) for h in header)


def read_shown(path: Path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """The columns of a log in the units they are shown in, and those units."""
    columns, units = read_log(path), read_units(path)
    if path.suffix.lower() == ".npz":  # SI values: divided by their unit's factor
        columns = {n: (v / unit_factor(units[n]) if units.get(n) else v)
                   for n, v in columns.items()}
    return columns, units


def _read_csv(p: Path) -> dict[str, np.ndarray]:
    try:
        with p.open(newline="", encoding="utf-8") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as exc:
        raise BlockcError(f"cannot read {p}: {exc}") from None
    if not rows:
        raise BlockcError(f"{p}: empty file")
    header = rows[0]
    values = []
    for line, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise BlockcError(f"{p}:{line}: {len(row)} values, the header has {len(header)}")
        try:
            values.append([float(v) for v in row])
        except ValueError:
            raise BlockcError(f"{p}:{line}: a value is not a number") from None
    data = np.array(values, dtype=float).reshape(len(values), len(header))
    return {name: data[:, i] for i, name in enumerate(header)}


def _labelled(name: str, unit: str) -> str:
    """An axis label: the name and its unit in brackets (`p [bar]`)."""
    return f"{name} [{unit}]" if unit else name


def broken_at_wraps(xs: np.ndarray, *ys: np.ndarray) -> list[np.ndarray]:
    """x and each y with a nan inserted wherever x jumps back by more than half its span (a
    wrapped angle starting its next cycle), so that a line is not drawn across the plot at the
    wrap. An x that goes back smoothly (a volume in a p-V loop) is drawn as one line."""
    xs = np.asarray(xs, dtype=float)
    span = float(np.nanmax(xs) - np.nanmin(xs)) if xs.size else 0.0
    breaks = np.flatnonzero(np.diff(xs) < -0.5 * span) + 1
    return [np.insert(np.asarray(a, dtype=float), breaks, np.nan) for a in (xs, *ys)]


def _column(columns: dict[str, np.ndarray], name: str, path: Path) -> np.ndarray:
    if name in columns:
        return columns[name]
    if name in ("t", "time"):  # the time column under whichever name the file gave it
        first = next(iter(columns))
        if first in TIME_COLUMNS:
            return columns[first]
    raise BlockcError(f"{path}: no signal '{name}'{did_you_mean(name, columns)}; the log has "
                      f"{', '.join(columns)}")


def plot_log(path: str | Path, ys: list[str], x: str = "t", out: str | Path | None = None,
             degrees: bool = False, start: float | None = None, stop: float | None = None,
             title: str | None = None) -> Path:
    """Draw the signals `ys` of the log against `x` into a PNG; returns its path.

    `degrees` shows an x in radians (an angle) in degrees; `start` and `stop` keep the samples
    whose time lies between them."""
    p = Path(path)
    if not ys:
        raise BlockcError("plot: name at least one signal to draw (--y x,v)")
    columns, units = read_shown(p)
    t = _column(columns, "t", p)
    keep = np.ones(len(t), dtype=bool)
    if start is not None:
        keep &= t >= start
    if stop is not None:
        keep &= t <= stop
    if not keep.any():
        chosen = " ".join(f"--{w} {v:g} s" for w, v in (("from", start), ("to", stop))
                          if v is not None)
        raise BlockcError(f"plot: no samples in the chosen time range ({chosen}); the log "
                          f"covers {t[0]:g} to {t[-1]:g} s")
    xs = _column(columns, x, p)[keep]
    x_unit = units.get(x, "")
    if degrees and x_unit != "deg":  # (an angle already shown in degrees stays so)
        xs = np.degrees(xs)
        x_unit = "deg"
    target = Path(out) if out is not None else p.with_suffix(".png")
    if target.suffix.lower() != ".png":
        raise BlockcError(f"plot: the picture is written as PNG: --out must end in .png, got "
                          f"'{target.name}'")
    series = [(name, _column(columns, name, p)[keep]) for name in ys]

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=100)
    # each cycle of a wrapped angle is drawn over the previous one
    drawn = broken_at_wraps(xs, *(s for _, s in series))
    # one axis per unit, the first two units on the left and right; more share the left one,
    # each signal's unit in the legend then
    shown = list(dict.fromkeys(units.get(name, "") for name, _ in series))
    axes = {shown[0]: ax}
    if len(shown) == 2:
        axes[shown[1]] = ax.twinx()
    colours = plt.get_cmap("tab10" if len(series) <= 10 else "tab20")
    lines = []
    for i, ((name, _), ys_) in enumerate(zip(series, drawn[1:], strict=True)):
        unit = units.get(name, "")
        on = axes.get(unit, ax)
        label = name if on is not ax or len(shown) <= 2 else _labelled(name, unit)
        lines += on.plot(drawn[0], ys_, label=label, linewidth=1.0, color=colours(i % 20))
    is_time = x in ("t", "time") or x in TIME_COLUMNS
    ax.set_xlabel(_labelled("time", "s") if is_time else _labelled(x, x_unit))
    if len(series) == 1:
        ax.set_ylabel(_labelled(series[0][0], shown[0]))
    elif len(shown) <= 2:
        for unit, on in axes.items():
            names = [n for n, _ in series if units.get(n, "") == unit]
            on.set_ylabel(_labelled(", ".join(names) if len(names) <= 3 else "value", unit))
    else:
        ax.set_ylabel("value (each in its unit)")
    ax.set_title(title or p.name)
    if len(series) > 1:
        ax.legend(lines, [ln.get_label() for ln in lines], loc="best", fontsize="small")
    ax.grid(True, linewidth=0.3)
    if not all(math.isfinite(float(v)) for _, s in series for v in (np.nanmin(s), np.nanmax(s))):
        ax.text(0.01, 0.01, "non-finite values not drawn", transform=ax.transAxes,
                fontsize="small")
    return save_figure(fig, target)


def pyplot():
    """matplotlib's pyplot, drawing into files only (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig, out: str | Path, dpi: float | None = None) -> Path:
    """`fig`, laid out, into `out` (a BlockcError if it cannot be written, or not in a format
    matplotlib writes), then closed."""
    out = Path(out)
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=dpi)
    except OSError as exc:
        raise BlockcError(f"cannot write {out}: {exc.strerror or exc}") from None
    except ValueError as exc:  # (matplotlib: "Format 'xyz' is not supported ...")
        raise BlockcError(f"cannot write {out}: {exc}") from None
    finally:
        pyplot().close(fig)
    return out
