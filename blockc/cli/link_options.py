"""The command line of the hardware backend (docs/io.md): `blockc rig`, and `blockc run` with
`--backend udp` or `--backend shm`. Both run a hardware kernel on a link and end with the same
report, log and histogram, also when a signal or the watchdog stops them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..backends.hw.behaviour import OVERRUN_POLICIES, WATCHDOG_POLICIES, Behaviour
from ..backends.hw.channel_map import load as load_channel_map
from ..errors import BlockcError, exit_status
from ..units import seconds

__all__ = ["add_link_options", "check_options", "open_for", "run_on_link"]


def add_link_options(sp: argparse.ArgumentParser, role: str) -> None:
    """The options of a run on a link; `role` is "controller" or "rig" (their defaults)."""
    rig = role == "rig"
    sp.add_argument("--timeout", default="100ms",
                    help="lock-step: wait this long for each frame's input (default 100ms)")
    sp.add_argument("--watchdog", type=int, default=0, metavar="N",
                    help="N frames in a row without new input trip the watchdog: outputs "
                         + ("and plant inputs " if rig else "") + "safe (default 0: never)")
    sp.add_argument("--on-watchdog", choices=WATCHDOG_POLICIES,
                    default="continue" if rig else "stop",
                    help="after a trip: stop the run, or continue with safe values until the "
                         f"input returns (default {'continue' if rig else 'stop'})")
    sp.add_argument("--realtime", action="store_true",
                    help="pace each frame at its deadline and take the newest input (free "
                         "running); without it: lock-step, as fast as the peer goes")
    sp.add_argument("--overrun", choices=OVERRUN_POLICIES, default="skip",
                    help="--realtime: a frame that runs past the next tick skips the ticks "
                         "that passed (counted), or stops the run (default skip)")
    sp.add_argument("--spin", default="20us",
                    help="--realtime: sleep until this long before each tick, then spin to it "
                         "(default 20us; more costs CPU but hides a slow wake-up)")
    sp.add_argument("--priority", type=int, default=80, metavar="P",
                    help="--realtime: SCHED_FIFO priority, 0 for normal scheduling "
                         "(default 80; falls back to normal where not permitted)")
    sp.add_argument("--cpu", type=int, metavar="N",
                    help="--realtime: the CPU to pin to (default: the last one; the rig: the one "
                         "before it)")
    sp.add_argument("--map", metavar="FILE.yaml",
                    help="a channel map: the diagram's channels to the unit's, calibrated")
    sp.add_argument("--histogram", metavar="FILE.png",
                    help="draw the frames' timing histograms (default with --out: "
                         "OUT_timing.png)")


def check_options(args: argparse.Namespace, rig: bool):
    """The link's behaviour and the real-time set-up from the options, every mistake reported
    before anything compiles or connects."""
    from ..backends.hw.realtime import Priority

    if args.histogram and Path(args.histogram).suffix.lower() != ".png":
        raise BlockcError(f"--histogram must name a .png file, got '{args.histogram}'")
    behaviour = Behaviour(timeout=seconds("--timeout", args.timeout), watchdog=args.watchdog,
                          on_watchdog=args.on_watchdog, safe_inputs=rig,
                          realtime=args.realtime, on_overrun=args.overrun,
                          spin=seconds("--spin", args.spin, True),
                          channel_map=load_channel_map(args.map) if args.map else None)
    priority = Priority(args.priority, args.cpu, rig=rig) if args.realtime else None
    return behaviour, priority


def open_for(address: str, *, listen: bool, transport: str, behaviour: Behaviour):
    """Open the link: listen (the rig) or connect (a controller); with `--backend shm` the
    address may be the bare NAME."""
    from ..backends.hw.address import open_at
    from .progress import PeerWait

    if transport == "shm" and not address.startswith("shm:"):
        address = f"shm:{address}"
    waiting = None if listen else PeerWait(f"the I/O unit at {address}")
    try:
        return open_at(address, behaviour, listen=listen,
                       what="--listen" if listen else "--connect", waiting=waiting)
    finally:
        if waiting is not None:
            waiting.end()


def run_on_link(args: argparse.Namespace, program, link, priority, setup: list[str],
                live=None, server=None) -> int:
    """Run on the link (served live over XCP with `live` and its `server`, closed after the
    run); write the log (also up to a fault or a stop), the report and the histogram; exit
    128 + the signal's number after a stop by SIGINT or SIGTERM."""
    from ..backends.hw import report as run_report
    from ..backends.hw.session import run_session

    if not args.quiet:
        mode = "real time, free running" if args.realtime else "lock-step"
        print(f"{program.ir.name}: running on {link.transport} with {link.peer}, {mode}",
              flush=True)
    try:
        session = run_session(program, link, args.duration or "10s", frame=args.frame,
                              decimate=args.decimate, priority=priority, setup=setup, live=live)
    finally:
        if server is not None:
            server.close()
    result, report = session.result, session.report
    if args.out:
        result.save(args.out)
    picture = args.histogram or (str(Path(args.out).with_suffix("")) + "_timing.png"
                                 if args.out else None)
    if picture:
        run_report.histogram(result, report, picture)
    if not args.quiet or session.signal:
        print(run_report.text(report), end="", file=sys.stdout if not args.quiet else sys.stderr)
        if args.out:
            print(f"wrote {args.out} ({len(result)} rows, the report inside)"
                  + (f" and {picture}" if picture else ""))
    if session.error is not None:
        raise session.error
    if session.signal:
        return exit_status(session.signal)
    return 0
