"""What a scenario's runs measure, and their pictures: the summary table (rise time and lag of
the ramp, overshoot, the steady error in the holds, each cylinder's burn-duration error, the
ranges of the listed signals) and the composite of the runs (the paper's Figure 14)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..ir.names import split_shown
from ..results import Result
from ..units import ENERGY, parse_unit, unit_factor
from .load import Scenario

__all__ = ["summarize", "table", "write_summary", "composite", "FT_LBF"]

FT_LBF = 1.3558179483314004  # N m per ft lbf


def _window(r: Result, span: list[float]) -> np.ndarray:
    return (r.t >= span[0]) & (r.t <= span[1])


def _fmt(x: float, digits: int = 2) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def summarize(scn: Scenario, results: dict[int, Result],
              summary: dict | None = None) -> list[dict[str, str]]:
    """One row per run: rise time and lag of the ramp, overshoot, the steady error in the holds,
    each cylinder's burn-duration error, and the ranges of the listed signals. `summary` is the
    scenario's with its windows in seconds (scenario/windows.py); by default the scenario's
    own, whose windows must then be numbers."""
    s = summary if summary is not None else scn.summary
    if not s:
        return []
    rows = []
    for seed, r in results.items():
        row = {"seed": str(seed)}
        demand, response = r[s["demand"]], r[s["response"]]
        if "rise" in s:
            a, b = s["rise"]
            lo, hi = np.interp(a, r.t, demand), np.interp(b, r.t, demand)
            after = r.t >= a
            t10 = _first(r.t, after & (response >= lo + 0.1 * (hi - lo)))
            t90 = _first(r.t, after & (response >= lo + 0.9 * (hi - lo)))
            d90 = _first(r.t, after & (demand >= lo + 0.9 * (hi - lo)))
            row["rise 10-90% (s)"] = _fmt(t90 - t10)
            row["lag at 90% (s)"] = _fmt(t90 - d90)
            hold = (r.t >= t90) & (r.t <= t90 + 5.0) if math.isfinite(t90) else after
            over = max(0.0, float(np.max(response[hold]) - hi)) if hold.any() else math.nan
            row["overshoot (%)"] = _fmt(100 * over / abs(hi - lo) if hi != lo else math.nan, 1)
        if "holds" in s:
            steady = np.zeros(len(r), dtype=bool)
            for span in s["holds"]:
                steady |= _window(r, span)
            err = response[steady] - demand[steady]
            some = bool(steady.any())  # (a run shorter than the holds: no figure, "-")
            row["torque error rms (N m)"] = _fmt(float(np.sqrt(np.mean(err**2))) if some
                                                 else math.nan)
            row["torque error mean (N m)"] = _fmt(float(np.mean(err)) if some else math.nan)
            for i, (m, sp) in enumerate(s.get("burn_error", [])):
                rel = np.abs(r[m][steady] - r[sp][steady]) / np.abs(r[sp][steady])
                row[f"burn error {i + 1} (%)"] = _fmt(100 * float(np.mean(rel)) if some
                                                      else math.nan, 1)
        for name, unit in (s.get("ranges") or {}).items():
            x = r[name][r.t > 1.0]
            if unit == "deg":
                x = np.degrees(x)
            elif unit == "afr":  # an equivalence ratio shown as the air/fuel ratio
                x = 14.6 / x[x > 0]
            row[f"{name} ({unit})"] = (f"{_fmt(float(np.min(x)), 1)}..{_fmt(float(np.max(x)), 1)}"
                                       if len(x) else "-")
        rows.append(row)
    return rows


def _first(t: np.ndarray, mask: np.ndarray) -> float:
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if len(idx) else math.nan


def table(rows: list[dict[str, str]]) -> str:
    """The rows as a Markdown table."""
    if not rows:
        return ""
    cols = list(rows[0])
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(row.get(c, "") for c in cols) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def write_summary(scn: Scenario, rows: list[dict[str, str]]) -> list[Path]:
    if not rows:
        return []
    md = scn.out_dir / f"{scn.name}_summary.md"
    md.write_text(f"# {scn.name}: {len(rows)} runs\n\n" + table(rows), encoding="utf-8")
    csv_path = scn.out_dir / f"{scn.name}_summary.csv"
    cols = list(rows[0])
    csv_path.write_text("\n".join([",".join(cols)] + [",".join(row[c] for c in cols)
                                                     for row in rows]) + "\n", encoding="utf-8")
    return [md, csv_path]


def composite(scn: Scenario, results: dict[int, Result]) -> Path:
    """Every run's plot signal against time, and the reference once over them (Figure 14)."""
    from ..results.plot import pyplot, save_figure

    plt = pyplot()
    sig = scn.plot_signal or split_shown(scn.log[0])[0]
    first = next(iter(results.values()))
    unit = first.units.get(sig, "")
    fig, ax = plt.subplots(figsize=(9, 5), dpi=100)
    # a colour of its own for each run, from a map of as many as there are runs
    colours = plt.get_cmap("tab10" if len(results) <= 10 else "tab20" if len(results) <= 20
                           else "turbo", max(len(results), 1))
    for i, (seed, r) in enumerate(results.items()):
        ax.plot(r.t, r.shown(sig), linewidth=0.7, alpha=0.8, label=f"seed {seed}",
                color=colours(i))
    if scn.plot_reference:
        ax.plot(first.t, first.shown(scn.plot_reference), "k--", linewidth=1.5,
                label=scn.plot_reference)
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"{sig} [{unit}]" if unit else sig)
    if unit and parse_unit(unit)[1] == ENERGY:  # a torque: the paper's figure is in ft-lbf
        k = unit_factor(unit) / FT_LBF
        sec = ax.secondary_yaxis("right", functions=(lambda v: v * k, lambda v: v / k))
        sec.set_ylabel("ft-lbf")
    ax.set_title(f"{scn.name}: {sig}, {len(results)} runs")
    ax.grid(True, linewidth=0.3)
    if len(results) <= 12:
        ax.legend(loc="upper left", fontsize="x-small", ncol=2)
    return save_figure(fig, scn.out_dir / scn.plot)
