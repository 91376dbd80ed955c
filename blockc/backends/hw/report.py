"""The report of a run on an I/O link (docs/io.md, "The report"): frames, overruns, the link's
counts, and the percentiles of each frame's wake-up lateness, compute time and I/O time; as
text, as JSON inside the run's log, and as a histogram PNG.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .exchange import DURATIONS

__all__ = ["PERCENTILES", "build", "histogram", "percentiles_us", "read", "text"]

PERCENTILES = (50.0, 99.0, 99.9)


def percentiles_us(ns: np.ndarray) -> dict[str, float]:
    """The percentiles, max and mean of durations in ns, in us ({} for none)."""
    if len(ns) == 0:
        return {}
    us = ns / 1e3
    out = {f"p{p:g}": float(np.percentile(us, p)) for p in PERCENTILES}
    out["max"] = float(us.max())
    out["mean"] = float(us.mean())
    return out


def build(result, link, outcome, *, realtime: bool) -> dict:
    """The report of `result` (a Result of a run on `link`, RunOutcome `outcome`)."""
    info = result.run_info
    stats = info.frame_stats
    counts = dict(info.counts)
    frames = int(result.frames)
    report: dict = {
        "diagram": result.diagram, "transport": link.transport, "peer": link.peer,
        "mode": "real time, free running" if realtime else "lock-step",
        "frame_us": result.frame * 1e6, "frames": frames,
        "stopped": outcome.signal, "peer_ended_at": info.peer_ended_at,
        "setup": outcome.setup,
        "wall_s": outcome.wall, "cpu_s": outcome.cpu_seconds,
        "cpu_use": outcome.cpu_seconds / outcome.wall if outcome.wall > 0 else 0.0,
        "load_average": list(os.getloadavg()), "link": counts,
    }
    # the first frame starts the clock and has no input: it is left out of the figures
    body = stats[1:frames]
    for i, name in enumerate(DURATIONS):
        if name == "lateness" and not realtime:
            continue
        report[f"{name}_us"] = percentiles_us(body[:, i])
    if realtime:
        report["overruns"] = counts.get("overruns", 0)
        report["skipped_ticks"] = counts.get("skipped", 0)
        report["missed_per_10000"] = 1e4 * counts.get("overruns", 0) / max(frames, 1)
    return report


def text(report: dict) -> str:
    """The report as a few lines for the terminal."""
    lines = [f"{report['diagram']}: {report['frames']} frames of {report['frame_us']:g} us over "
             f"{report['transport']} with {report['peer']}, {report['mode']}"
             + (f"; stopped by {report['stopped']}" if report["stopped"] else "")
             + (f"; the peer ended the session before frame {report['peer_ended_at']}"
                if report["peer_ended_at"] is not None else "")]
    if report["setup"]:
        lines.append("  set-up: " + "; ".join(report["setup"]))
    if "overruns" in report:
        lines.append(f"  overruns {report['overruns']} ({report['missed_per_10000']:.2f} per "
                     f"10,000 frames), ticks skipped {report['skipped_ticks']}")
    for name in DURATIONS:
        s = report.get(f"{name}_us")
        if s:
            lines.append(f"  {name:9s} us: " + ", ".join(
                f"{k} {v:.2f}" for k, v in s.items() if k != "mean"))
    counts = report["link"]
    bad = ", ".join(f"{k} {v}" for k, v in counts.items()
                    if v and k not in ("accepted", "overruns", "skipped"))
    lines.append(f"  link: {counts.get('accepted', 0)} inputs accepted" + (f", {bad}" if bad
                                                                            else ""))
    la = report["load_average"]
    lines.append(f"  CPU use {100 * report['cpu_use']:.0f}% of a core; load average "
                 f"{la[0]:.2f} {la[1]:.2f} {la[2]:.2f}")
    return "\n".join(lines) + "\n"


def histogram(result, report: dict, path: str | Path) -> Path:
    """Histograms of the lateness, compute and I/O times (log counts) into a PNG."""
    from ...results.plot import pyplot, save_figure

    plt = pyplot()
    stats = result.run_info.frame_stats[1:result.frames] / 1e3
    shown = [(i, n) for i, n in enumerate(DURATIONS) if f"{n}_us" in report]
    fig, axes = plt.subplots(len(shown), 1, figsize=(8, 2.4 * len(shown)), squeeze=False)
    for ax, (i, name) in zip(axes[:, 0], shown, strict=True):
        values = stats[:, i]
        hi = max(float(values.max()) if len(values) else 1.0, 1e-3)
        ax.hist(values, bins=np.linspace(0.0, hi, 200), color="tab:blue")
        ax.set_yscale("log")
        s = report[f"{name}_us"]
        for key, style in (("p50", ":"), ("p99", "--"), ("p99.9", "-.")):
            ax.axvline(s[key], color="tab:red", linestyle=style, label=f"{key} {s[key]:.1f} us")
        ax.set_xlabel(f"{name} (us)")
        ax.set_ylabel("frames")
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"{report['diagram']}: {report['frames']} frames, {report['mode']}, "
                 f"{report['transport']}", fontsize=10)
    return save_figure(fig, path, dpi=90)


def read(path: str | Path) -> dict:
    """The report inside a run's .npz log."""
    with np.load(path) as data:
        return json.loads(str(data["rt:report"]))
