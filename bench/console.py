"""The console's cost to a run, the samples it delivers, and an edit's latency (issue 18).

1. The kernel's frame time (its calls alone, `result.wall_time`) and the run's whole wall time,
   interleaved over `--reps` rounds in this one process, for `--diagram` (default the engine,
   models/engine, alone at its 100 us frame), `--seconds` of simulated time, not paced:

   (a) the plain run (no live interface, no server);
   (b) a live run with the console's server up and no page;
   (c) the same with a page (a websocket client in another thread, as a browser's script)
       watching `--signals` signals at 50 Hz of simulated time.

   (c) against (b) is the page's cost; (b) against (a) the live interface's (bench/xcp.py).
   Then (b) and (c) paced to real time (`--paced-seconds`, `--paced-reps` rounds): the kernel's
   frame time is a watched run's headroom.

2. Samples delivered: the page watches the same signals at every frame of a run not paced;
   rows the page received per second of wall time, against the rows the kernel sampled.

3. An edit's latency: a run paced to real time, the page sends `--edits` writes of a
   parameter at random moments; for each, the wall time to the server's answer, and the
   simulated time from the moment it was sent (on the run's pace clock) to the frame that
   applied it.

    python bench/console.py [--diagram engine|four_cylinders] [--seconds 5] [--reps 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DIAGRAMS = {"engine": ROOT / "models" / "engine" / "engine4.blk",
            "four_cylinders": ROOT / "models" / "examples" / "four_cylinders.blk"}
EDITED = "speed"  # the parameter the edits write (both diagrams have it, in rpm)


# A page's script by hand, in a process of its own as a browser's is (in this process, its
# decoding would compete with the run's thread for the GIL, which a browser's does not): a
# scope of the first N signals at a rate; with `edits`, writes of a parameter at random
# moments, each send and answer timed (perf_counter: CLOCK_MONOTONIC, one clock for every
# process on Linux). It prints "ready", then its counts when the server goes.
PAGE = r"""
import json, random, sys, threading, time
from websockets.sync.client import connect
url, name = sys.argv[1], sys.argv[5]
n, rate, edits = int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
rows, sent, answered = 0, [], []
with connect(url, max_size=None) as ws:
    hello = json.loads(ws.recv())
    ws.send(json.dumps({"type": "scope", "signals": [s["name"] for s in hello["signals"]][:n],
                        "rate": rate}))
    value = next((p["value"] for p in hello["params"] if p["name"] == name), 0.0)
    print("ready", flush=True)

    def edit():
        sys.stdin.readline()  # (the run has begun)
        for i in range(edits):
            time.sleep(random.uniform(0.02, 0.08))
            sent.append(time.perf_counter())
            edit = {"type": "set", "name": name, "value": value * (0.99 + 0.02 * (i % 2))}
            ws.send(json.dumps(edit))
            while len(answered) <= i:
                time.sleep(0.0002)

    if edits:
        threading.Thread(target=edit, daemon=True).start()
    while True:
        try:
            m = json.loads(ws.recv())
        except Exception:
            break
        if m["type"] == "samples":
            rows += len(m["frames"])
        elif m["type"] == "set":
            answered.append(time.perf_counter())
print(json.dumps({"rows": rows, "sent": sent, "answered": answered}), flush=True)
"""


class Page:
    """The page's process: started on a console's websocket, its counts read when it ends."""

    def __init__(self, url: str, signals: int, rate: float, edits: int = 0) -> None:
        self.process = subprocess.Popen([sys.executable, "-c", PAGE, url, str(signals),
                                         str(rate), str(edits), EDITED], stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, text=True)
        assert self.process.stdout.readline().strip() == "ready"

    def go(self) -> None:
        self.process.stdin.write("go\n")
        self.process.stdin.flush()

    def counts(self) -> dict:
        """After the server has closed: what the page got."""
        out, _ = self.process.communicate(timeout=60)
        return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--diagram", choices=list(DIAGRAMS), default="engine")
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--reps", type=int, default=11)
    ap.add_argument("--signals", type=int, default=10)
    ap.add_argument("--edits", type=int, default=40)
    ap.add_argument("--paced-seconds", type=float, default=2.0)
    ap.add_argument("--paced-reps", type=int, default=7)
    args = ap.parse_args(argv)

    import blockc
    from blockc.backends.live import Live
    from blockc.console import ConsoleServer

    program = blockc.compile_file(DIAGRAMS[args.diagram])
    program.run(0.001)  # (loaded)
    h = program.frame
    frames = int(round(args.seconds / h)) + 1

    def served(pace: float | None) -> tuple[Live, ConsoleServer, str]:
        live = Live(pace=pace)
        server = ConsoleServer(program, live).start()
        return live, server, f"ws://{server.address[0]}:{server.address[1]}/ws"

    n = args.signals

    def rounds(pace: float | None, seconds: float, reps: int) -> tuple[dict, dict]:
        """us/frame of the kernel and of the whole run, by what watched it, interleaved."""
        count = int(round(seconds / h)) + 1
        kernel: dict[str, list[float]] = {k: [] for k in ("plain", "none", "page")}
        whole: dict[str, list[float]] = {k: [] for k in kernel}
        for _ in range(reps):
            if pace is None:  # (a paced plain run is not a thing: nothing paces it)
                t0 = time.perf_counter()
                r = program.run(seconds)
                whole["plain"].append((time.perf_counter() - t0) / count * 1e6)
                kernel["plain"].append(r.wall_time / count * 1e6)
            for key in ("none", "page"):
                live, server, url = served(pace)
                page = Page(url, n, 50.0) if key == "page" else None
                try:
                    t0 = time.perf_counter()
                    r = program.run(seconds, live=live)
                    whole[key].append((time.perf_counter() - t0) / count * 1e6)
                    kernel[key].append(r.wall_time / count * 1e6)
                finally:
                    server.close()
                    if page is not None:
                        page.counts()
        return kernel, whole

    def paired(per: dict[str, list[float]]) -> str:
        ratios = sorted(c / b for b, c in zip(per["none"], per["page"], strict=True))
        return (f"{100 * (statistics.median(ratios) - 1):+.1f}% (rounds from "
                f"{100 * (ratios[0] - 1):+.1f}% to {100 * (ratios[-1] - 1):+.1f}%)")

    labels = {"plain": "(a) plain run", "none": "(b) live, console up, no page",
              "page": f"(c) live, a page watching {n} at 50 Hz"}
    kernel, whole = rounds(None, args.seconds, args.reps)
    print(f"{args.diagram}, {args.seconds:g} s simulated ({frames} frames), not paced, "
          f"{args.reps} interleaved rounds, medians (us/frame):")
    base_k, base_w = statistics.median(kernel["plain"]), statistics.median(whole["plain"])
    for key, label in labels.items():
        k, w = statistics.median(kernel[key]), statistics.median(whole[key])
        print(f"  {label:44s} kernel {k:7.3f} ({k / base_k:5.3f}x)   whole run {w:7.3f} "
              f"({w / base_w:5.3f}x)")
    print(f"  the page's cost, (c) against (b) of the same round, median: kernel "
          f"{paired(kernel)}, whole run {paired(whole)}")
    kernel, _ = rounds(1.0, args.paced_seconds, args.paced_reps)
    print(f"paced to real time, {args.paced_seconds:g} s, {args.paced_reps} rounds: kernel "
          f"{statistics.median(kernel['none']):.3f} us/frame with no page, "
          f"{statistics.median(kernel['page']):.3f} with one; the page's cost {paired(kernel)}")

    # 2. samples delivered at every frame, not paced
    live, server, url = served(None)
    page = Page(url, n, 1.0 / h)
    try:
        t0 = time.perf_counter()
        program.run(args.seconds, live=live)
        wall = time.perf_counter() - t0
        time.sleep(1.0)  # (the last rows sent)
    finally:
        server.close()
    rows = page.counts()["rows"]
    print(f"every frame, {n} signals, not paced: {rows} of {frames} rows delivered "
          f"({live.dropped} dropped by the run), {rows / wall:,.0f} rows/s, "
          f"{rows * n / wall:,.0f} values/s over the run's {wall:.2f} s")

    # 3. an edit's latency, paced to real time
    live, server, url = served(1.0)
    page = Page(url, 1, 50.0, edits=args.edits)
    runner = threading.Thread(target=lambda: program.run(args.edits * 0.1 + 1.0, live=live))
    try:
        runner.start()
        while not live.running:
            time.sleep(0.001)
        page.go()
        runner.join()
    finally:
        server.close()
    got = page.counts()
    sent, answered = got["sent"], got["answered"]
    answer_ms = sorted(1e3 * (a - s) for a, s in zip(answered, sent, strict=True))
    applied_ms = sorted(1e3 * (k * h - (s - live.started))
                        for (k, _), s in zip(live.applied, sent, strict=True))

    def pct(xs: list[float], p: float) -> float:
        return xs[min(len(xs) - 1, int(p / 100 * len(xs)))]

    print(f"edits of {EDITED}, paced to real time, {len(sent)} writes: answered in p50 "
          f"{pct(answer_ms, 50):.2f} ms, p99 {pct(answer_ms, 99):.2f} ms; applied "
          f"{pct(applied_ms, 50):.2f} ms (p50), {pct(applied_ms, 99):.2f} ms (p99), "
          f"{max(applied_ms):.2f} ms (max) of simulated time after they were sent")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
