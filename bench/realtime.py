"""The hardware backend in real time: the engine controller against the rig emulator serving the
engine model, both free running at the 100 us frame, in two processes, as a user runs them:

    blockc rig models/engine/engine4.blk --listen ADDRESS --realtime --set bus=1 ...
    blockc run controllers/engine_ctl.blk --backend udp|shm --connect ADDRESS --realtime

What is measured, from the reports both ends write into their logs (docs/io.md, "The report"):

  overruns     frames that ran past the next tick (and the ticks skipped), per 10,000 frames
  lateness     wake-up after each tick: p50, p99, p99.9, max (us)
  compute      the frame's own work (us)
  I/O          receive and send within the frame (us)
  stale        frames in which no new input had arrived
  CPU use      of the controller's real-time thread, of one core
  round trip   a separate lock-step run: the controller's I/O time per frame is its send, the
               rig's receive, frame and send, and its own receive (p50, p99)
  the floor    the machine's own: the same sleep-and-spin to each tick in a bare numba loop (no
               diagram, no I/O), same set-up, same length, in this process, before the runs;
               "missed" there is a wake-up a whole frame late

The machine's load average is printed before each run. Goal (issue 6): fewer than 1 missed frame
in 10,000 on a quiet machine, lateness p99 under 20 us.

With `--xcp N`: N more pairs of real-time runs over the first transport, one without a server
and one with the controller served (`--xcp`) and a master (blockc's own, in this process)
streaming `--signals` of its signals on the frame event at 1 kHz, one after the other: the
server must not delay the kernel's frame (issue 17).

Run: python bench/realtime.py [--duration S] [--transports udp,shm] [--spin 20us] [--xcp N]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from blockc.backends.hw.address import local_address
from blockc.backends.hw.report import read as _report

ROOT = Path(__file__).resolve().parent.parent
PLANT = ROOT / "models" / "engine" / "engine4.blk"
CONTROLLER = ROOT / "controllers" / "engine_ctl.blk"
PLANT_SET = ["--set", "bus=1", "--set", "throttle_deg=5"]  # as scenarios/torque_ramp.yaml


def one(transport: str, duration: float, realtime: bool, spin: str, tmp: Path,
        streamed: int = 0) -> tuple:
    """The controller's report and the rig's; with `streamed`, the controller is served over
    XCP and a master streams that many of its signals at 1 kHz (the report gets "dtos")."""
    address = local_address(transport)
    rt = ["--realtime", "--spin", spin] if realtime else []
    blockc = [sys.executable, "-m", "blockc"]
    xcp = ("127.0.0.1", _free_udp_port())
    served = ["--xcp", f"{xcp[0]}:{xcp[1]}"] if streamed else []
    rig = subprocess.Popen(
        [*blockc, "rig", str(PLANT), "--listen", address, "--duration", f"{duration + 0.5}s",
         "--out", str(tmp / "rig.npz"), "--quiet", "--log", "t_brake", *PLANT_SET, *rt],
        cwd=ROOT, stderr=subprocess.PIPE, text=True)
    ctl = subprocess.Popen(
        [*blockc, "run", str(CONTROLLER), "--backend", transport, "--connect", address,
         "--duration", f"{duration}s", "--out", str(tmp / "ctl.npz"), "--quiet",
         "--log", "torque", *rt, *served], cwd=ROOT, stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    master, counted = _stream(xcp, streamed) if streamed else (None, {})
    _, ctl_err = ctl.communicate(timeout=600)
    _, rig_err = rig.communicate(timeout=600)
    if ctl.returncode != 0 or rig.returncode != 0:
        raise SystemExit(f"run failed:\n{ctl_err}\n{rig_err}")
    report = _report(tmp / "ctl.npz")
    if master is not None:
        report["dtos"] = counted["dtos"]
        master.close()
    return report, _report(tmp / "rig.npz")


def _free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stream(address: tuple[str, int], signals: int):
    """blockc's XCP master on the served controller, once its server answers: `signals` of
    its signals on the frame event at 1 kHz, timestamped; the master, and its DTOs' count
    (`dtos`)."""
    import time

    from blockc.xcp.a2l_read import read_a2l
    from blockc.xcp.master import DaqListSetup, XcpError, XcpMaster

    counted = {"dtos": 0}
    master = XcpMaster(address, on_dto=lambda pid, data: counted.__setitem__(
        "dtos", counted["dtos"] + 1))
    for _ in range(600):
        try:
            master.connect()
            break
        except XcpError:
            time.sleep(0.1)
    program = read_a2l(master.a2l())
    addresses = tuple(s.address for s in program.map.signals[:signals])
    master.daq([DaqListSetup(0, round(1e-3 / program.frame), addresses)])
    return master, counted


def _row(name: str, r: dict) -> str:
    lat, comp, io = r.get("lateness_us", {}), r["compute_us"], r["io_us"]
    link = r["link"]
    def fmt(s: dict) -> str:
        return f"{s['p50']:.1f} / {s['p99']:.1f} / {s['p99.9']:.1f} / {s['max']:.0f}"

    return (f"| {name} | {r['frames']} | {r.get('overruns', '-')} ({r.get('skipped_ticks', '-')})"
            f" | {r.get('missed_per_10000', float('nan')):.2f} | {fmt(lat) if lat else '-'} | "
            f"{fmt(comp)} | {fmt(io)} | {link['stale']} | {100 * r['cpu_use']:.0f}% |")


def bare_pacing(duration: float, spin: str) -> dict:
    """The pacing loop alone, at the real-time set-up of a controller: the machine's floor."""
    import threading

    from numba import njit

    from blockc.backends.hw.pacing import now_ns, sleep_until
    from blockc.backends.hw.realtime import Priority, apply_priority, lock_memory, unlock_memory
    from blockc.units import seconds

    @njit(nogil=True)
    def loop(IO, period, spin_ns, late):
        t0 = now_ns(IO) + period
        for k in range(late.size):
            late[k] = sleep_until(IO, t0 + k * period, spin_ns) - (t0 + k * period)

    period, spin_ns = 100_000, round(seconds("--spin", spin) * 1e9)
    io, late = np.zeros(64, dtype=np.int64), np.zeros(int(duration * 1e4), dtype=np.int64)
    loop(io, period, spin_ns, late[:10])  # compile
    setup: list[str] = []

    def work() -> None:
        setup.extend(apply_priority(Priority()) + lock_memory(Priority()))
        loop(io, period, spin_ns, late)
        unlock_memory()

    t = threading.Thread(target=work)
    t.start()
    t.join()
    us = late / 1e3
    return {"frames": late.size, "missed": int((late >= period).sum()),
            "p": [float(np.percentile(us, q)) for q in (50, 99, 99.9)], "max": float(us.max()),
            "setup": setup}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--transports", default="udp,shm")
    ap.add_argument("--spin", default="20us")
    ap.add_argument("--xcp", type=int, default=0, metavar="N",
                    help="N pairs of runs without and with a streaming XCP master")
    ap.add_argument("--signals", type=int, default=32)
    args = ap.parse_args(argv)
    transports = args.transports.split(",")
    print(f"# bench/realtime.py: {args.duration:g} s at 10 kHz, spin {args.spin}\n")
    print("| run | frames | overruns (ticks skipped) | missed per 10,000 | lateness p50 / p99 / "
          "p99.9 / max (us) | compute (us) | I/O (us) | stale frames | CPU |")
    print("|---|---|---|---|---|---|---|---|---|")
    rows, setup = [], ""
    load = os.getloadavg()[0]
    floor = bare_pacing(args.duration, args.spin)
    p = floor["p"]
    print(f"| the floor: bare pacing loop (load {load:.2f}) | {floor['frames']} | "
          f"{floor['missed']} missed | {1e4 * floor['missed'] / floor['frames']:.2f} | "
          f"{p[0]:.1f} / {p[1]:.1f} / {p[2]:.1f} / {floor['max']:.0f} | - | - | - | - |")
    with tempfile.TemporaryDirectory() as tmp:
        for transport in transports:
            load = os.getloadavg()[0]
            ctl, rig = one(transport, args.duration, True, args.spin, Path(tmp))
            setup = "; ".join(ctl["setup"]) + " | rig: " + "; ".join(rig["setup"])
            print(_row(f"{transport} controller (load {load:.2f})", ctl))
            print(_row(f"{transport} rig", rig))
        for transport in transports:
            ctl, _ = one(transport, 1.0, False, args.spin, Path(tmp))
            io = ctl["io_us"]
            rows.append(f"- lock-step round trip over {transport}: p50 {io['p50']:.1f} us, "
                        f"p99 {io['p99']:.1f} us, max {io['max']:.0f} us "
                        f"({ctl['frames']} frames)")
        for pair in range(args.xcp):
            for streamed in (0, args.signals):
                load = os.getloadavg()[0]
                ctl, _ = one(transports[0], args.duration, True, args.spin, Path(tmp),
                             streamed)
                what = (f"served, {streamed} signals at 1 kHz over XCP ({ctl['dtos']} DTOs)"
                        if streamed else "no server")
                print(_row(f"pair {pair + 1}: {transports[0]} controller, {what} "
                           f"(load {load:.2f})", ctl))
    print("\nset-up: " + setup)
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
