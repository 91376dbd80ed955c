"""The `blockc` command: check, run, codegen, dump.

User errors print as `file:line:col: error: message` with the source line and a caret, and exit 1;
a bad command line exits 2 (argparse). A Python traceback is shown only for an internal error, and
only with BLOCKC_TRACEBACK=1.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .. import __version__
from ..errors import BlockcError, SimulationError
from .link_options import add_link_options

__all__ = ["main"]


def _pairs(items: list[str], option: str, example: str) -> dict[str, str]:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name or not value.strip():
            raise BlockcError(f"{option} expects NAME=VALUE (such as {example}), got '{item}'")
        out[name] = value.strip()
    return out


def _set_pairs(items: list[str]) -> dict[str, str]:
    return _pairs(items, "--set", "kp=2.5 or m=2kg")


def _log_list(text: str | None) -> list[str] | None:
    if text is None:
        return None
    names = [n.strip() for n in text.split(",") if n.strip()]
    if not names:
        raise BlockcError("--log expects signal names separated by commas")
    return names


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="blockc", description="Block-diagram simulation compiler "
                                "for real-time powertrain work.")
    p.add_argument("--version", action="version", version=f"blockc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def common(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("file", help="a .blk diagram file")
        sp.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter (units allowed: m=2kg); repeatable")
        sp.add_argument("--method", choices=["euler", "ab2", "rk2", "rk4"],
                        help="integration method (default: the diagram's)")
        sp.add_argument("--log", metavar="SIG,...", help="signals to record (default: the "
                        "diagram's log statements)")
        sp.add_argument("--unroll", action="store_true", help="emit each instance of a for "
                        "loop as its own code instead of one loop (same results)")

    sp = sub.add_parser("check", help="parse, elaborate and sort a diagram; report errors")
    common(sp)
    sp = sub.add_parser("run", help="compile and run a diagram at its fixed frame, or a "
                        "scenario (.yaml): a plant and a controller, a run per seed")
    common(sp)
    sp.add_argument("--duration", help="simulated time (default 10s, or the scenario's)")
    sp.add_argument("--runs", type=int, metavar="N",
                    help="a scenario: run only its first N seeds")
    sp.add_argument("--frame", help="frame time, such as 100us (default: the diagram's)")
    sp.add_argument("--input", action="append", default=[], metavar="CH=VALUE",
                    help="input image for a diagram run alone: AI3=2.5 (volts), DI1=1; "
                         "repeatable")
    sp.add_argument("--decimate", type=int, default=1, metavar="N",
                    help="log every N-th frame (default 1)")
    sp.add_argument("--out", metavar="FILE", help="write the log as .csv or .npz")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    sp.add_argument("--backend", choices=["sim", "udp", "shm"],
                    help="sim (the diagram alone; the default), or the hardware backend: its I/O "
                         "images exchanged every frame with an I/O unit or `blockc rig` over UDP "
                         "or shared memory (docs/io.md); for a scenario, instead of its own")
    sp.add_argument("--connect", metavar="ADDRESS",
                    help="the I/O unit: HOST:PORT (udp) or NAME (shm)")
    add_link_options(sp, "controller")
    sp = sub.add_parser("rig", help="the rig emulator: serve a plant diagram behind the I/O "
                        "protocol (docs/io.md), lock-step or --realtime")
    common(sp)
    sp.add_argument("--listen", default="127.0.0.1:5555", metavar="ADDRESS",
                    help="where to wait for the controller: HOST:PORT (UDP, default "
                         "127.0.0.1:5555, loopback) or shm:NAME (shared memory)")
    sp.add_argument("--duration", default="10s", help="simulated time (default 10s)")
    sp.add_argument("--frame", help="frame time, such as 100us (default: the diagram's)")
    sp.add_argument("--decimate", type=int, default=1, metavar="N")
    sp.add_argument("--out", metavar="FILE", help="write the plant's log as .csv or .npz")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    add_link_options(sp, "rig")
    sp = sub.add_parser("codegen", help="print the generated Python module")
    common(sp)
    sp = sub.add_parser("dump", help="print the elaborated diagram and its schedule")
    common(sp)
    sp = sub.add_parser("plot", help="draw logged signals (a .csv or .npz from run --out) "
                        "into a PNG")
    sp.add_argument("log", help="a .csv or .npz log written by blockc run --out")
    sp.add_argument("--y", required=True, metavar="SIG,...", help="the signals to draw")
    sp.add_argument("--x", default="t", metavar="SIG", help="the horizontal axis (default: t)")
    sp.add_argument("--deg", action="store_true", help="x is an angle in radians: show degrees")
    sp.add_argument("--from", dest="start", type=float, metavar="T",
                    help="draw from time T (s)")
    sp.add_argument("--to", dest="stop", type=float, metavar="T", help="draw up to time T (s)")
    sp.add_argument("--title", help="the picture's title (default: the log's file name)")
    sp.add_argument("--out", metavar="FILE.png", help="the picture (default: the log's name, "
                    ".png)")
    sp = sub.add_parser("blocks", help="list every block with its arguments")
    sp.add_argument("--markdown", action="store_true", help="print docs/blocks.md")
    return p


def _program(args: argparse.Namespace, hardware: bool = False):
    from ..program import Program

    path = Path(args.file)
    return Program(path, _set_pairs(args.set), method=args.method, log=_log_list(args.log),
                   loops=not args.unroll, hardware=hardware)


def _cmd_rig(args: argparse.Namespace) -> int:
    from .link_options import check_options, open_for, run_on_link

    _check_out(args)
    from ..backends.hw.realtime import lock_memory

    behaviour, priority = check_options(args, rig=True)
    program = _program(args, hardware=True)
    setup = lock_memory(priority)
    if not args.quiet:
        print(f"rig: {program.ir.name} waiting on {args.listen}", flush=True)
    return run_on_link(args, program, open_for(args, args.listen, True, "udp", behaviour),
                       priority, setup)


def _check_out(args: argparse.Namespace) -> None:
    """A bad --out is refused before the run, not after it."""
    if args.out and Path(args.out).suffix.lower() not in (".csv", ".npz"):
        raise BlockcError(f"--out must name a .csv or .npz file, got '{args.out}'")


def _library_harness(files):
    """A diagram instantiating every subsystem of a library once, inputs tied to 0, so that
    `blockc check lib.blk` elaborates and sorts each one (errors point into the library)."""
    from ..syntax import ast

    body = []
    for name, unit in files.own.items():
        span = unit.name_span
        n_inputs = sum(len(s.names) for s in unit.body
                       if isinstance(s, ast.PortStmt) and s.kind == "input")
        zeros = tuple(ast.Arg(None, ast.Number(span, 0.0), span) for _ in range(n_inputs))
        body.append(ast.Assign(span, f"check_{name}", span, ast.Call(span, name, zeros, span)))
    first = next(iter(files.own.values()))
    return ast.Unit("diagram", "library_check", first.name_span, tuple(body), first.span,
                    files.path)


def _cmd_check(args: argparse.Namespace) -> int:
    from ..elab.elaborate import elaborate
    from ..passes.schedule import schedule
    from ..program import _quantity
    from ..syntax.loader import Loader

    overrides = {k: _quantity(k, v) for k, v in _set_pairs(args.set).items()}
    loader = Loader()
    files = loader.load(Path(args.file))
    if not files.diagrams and files.own:  # a library: check each subsystem in a harness
        files.diagrams = [_library_harness(files)]
        ir = elaborate(files, loader, overrides)
        schedule(ir)
        print(f"{args.file}: ok: library of {len(files.own)} subsystems "
              f"({', '.join(files.own)}), {len(ir.nodes)} blocks when each is instantiated once")
        return 0
    ir = elaborate(files, loader, overrides)
    sched = schedule(ir, loops=not args.unroll)
    states = sum(1 for n in ir.nodes for s in n.block.states(n) if s.kind != "temp")
    print(f"{args.file}: ok: diagram '{ir.name}', {len(ir.nodes)} blocks, {states} states, "
          f"{len(ir.params)} parameters, {len(sched.path)} on the continuous path")
    for rep in ir.replicas:
        how = ("unrolled (--unroll)" if args.unroll else f"unrolled: {rep.unrolled}"
               if rep.unrolled else "one loop in the generated code")
        print(f"  {rep.span}: for {rep.var} in {rep.indices[0]}..{rep.indices[-1]}: "
              f"{len(rep.indices)} instances, {how}")
    return 0


def _cmd_scenario(args: argparse.Namespace) -> int:
    from ..scenario import load as scenario
    from ..scenario import run as experiment

    scn = scenario.load(args.file)
    scn.params.update(_pairs(args.set, "--set", "plant.speed=2000rpm"))
    if args.backend is not None:
        if args.backend != "sim" and scn.disconnect:
            raise BlockcError(f"{args.file}: 'disconnect' is a wiring fault the sim backend "
                              f"simulates; it cannot run on the {args.backend} backend")
        scn.backend = args.backend
    if args.realtime:
        if scn.backend == "sim":
            raise BlockcError("--realtime is for the hardware backends (--backend udp or shm)")
        scn.link["realtime"] = True
    if args.runs is not None and args.runs < 1:
        raise BlockcError(f"--runs must be a whole number >= 1, got {args.runs}")
    duration = None if args.duration is None else _seconds_arg("--duration", args.duration)
    if not args.quiet:
        print(f"{scn.name}: {scn.plant.name} + {scn.controller.name} on the {scn.backend} "
              f"backend, {_count(len(scn.seeds[:args.runs] if args.runs else scn.seeds), 'run')}")
    exp = experiment.run(scn, duration=duration, runs=args.runs, progress=not args.quiet)
    if not args.quiet:
        frames = sum(r.frames for r in exp.results.values())
        per_frame = sum(r.wall_time for r in exp.results.values()) / max(frames, 1) * 1e6
        first = next(iter(exp.results.values()))
        print(f"compile and load {exp.compile_time:.2f} s; {_count(len(exp.results), 'run')} of "
              f"{first.frames} frames in {exp.wall:.2f} s ({per_frame:.3f} us/frame, "
              f"{first.frame * 1e6 / per_frame:.0f}x real time per run)")
        if scn.backend != "sim":
            from ..backends.hw import report as rtreport

            for r in exp.results.values():
                print(rtreport.text(r.report), end="")
        print(experiment.table(exp.rows), end="")
        print(f"wrote {len(exp.files)} files to {scn.out_dir}")
    if exp.stopped:
        import signal

        print(f"{scn.name}: stopped by {exp.stopped} after {_count(len(exp.results), 'run')} "
              f"(the last one up to the stop); the logs are written", file=sys.stderr)
        return 128 + signal.Signals[exp.stopped].value
    return 0


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _seconds_arg(option: str, text: str) -> float:
    """A time option's value in seconds ("100ms", "2 s"), or a clear error naming it."""
    from ..program import _seconds

    return _seconds(option, text)


def _cmd_run(args: argparse.Namespace) -> int:
    if Path(args.file).suffix.lower() in (".yaml", ".yml"):
        return _cmd_scenario(args)
    _check_out(args)
    if args.backend in ("udp", "shm"):
        from .link_options import check_options, open_for, run_on_link

        if not args.connect:
            where = "HOST:PORT" if args.backend == "udp" else "NAME"
            raise BlockcError(f"--backend {args.backend} needs --connect {where} (the I/O unit)")
        from ..backends.hw.realtime import lock_memory

        behaviour, priority = check_options(args, rig=False)
        program = _program(args, hardware=True)
        setup = lock_memory(priority)
        link = open_for(args, args.connect, False, args.backend, behaviour)
        return run_on_link(args, program, link, priority, setup)
    program = _program(args)
    try:
        inputs = {k: v for k, v in _pairs(args.input, "--input", "AI3=2.5").items()}
        result = program.run(args.duration or "10s", frame=args.frame, decimate=args.decimate,
                             inputs=inputs)
    except SimulationError as exc:
        if args.out:
            exc.result.save(args.out)
            print(f"wrote {args.out} ({len(exc.result)} rows up to the fault)", file=sys.stderr)
        raise
    if args.out:
        result.save(args.out)
    if not args.quiet:
        h_us = result.frame * 1e6
        print(f"{program.ir.name}: {result.frames} frames of {h_us:g} us "
              f"({(result.frames - 1) * result.frame:g} s simulated) in {result.wall_time:.3f} s: "
              f"{result.us_per_frame:.3f} us/frame, {result.realtime_factor:.0f}x real time "
              f"(compile and load {program.compile_time:.2f} s)")
        if result.names and len(result):
            finals = ", ".join(f"{n} = {result[n][-1]:.6g}" for n in result.names[:8])
            print(f"at t = {result.t[-1]:g} s: {finals}")
        if args.out:
            print(f"wrote {args.out} ({len(result)} rows, {len(result.names) + 1} columns)")
    return 0


def _cmd_codegen(args: argparse.Namespace) -> int:
    sys.stdout.write(_program(args).source)
    return 0


def _cmd_dump(args: argparse.Namespace) -> int:
    sys.stdout.write(_program(args).dump())
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from ..results.plot import plot_log

    names = [n.strip() for n in args.y.split(",") if n.strip()]
    out = plot_log(args.log, names, x=args.x, out=args.out, degrees=args.deg, start=args.start,
                   stop=args.stop, title=args.title)
    print(f"wrote {out}")
    return 0


def _cmd_blocks(args: argparse.Namespace) -> int:
    from ..blocks.reference import blocks_markdown, blocks_text

    sys.stdout.write(blocks_markdown() if args.markdown else blocks_text())
    return 0


_COMMANDS = {"check": _cmd_check, "run": _cmd_run, "rig": _cmd_rig, "codegen": _cmd_codegen,
             "dump": _cmd_dump,
             "plot": _cmd_plot, "blocks": _cmd_blocks}


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except BlockcError as exc:
        print(exc.render(), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("blockc: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # the reader went away (`blockc run ... | head -1`); anything to a file is already
        # written. Point stdout at /dev/null so that the interpreter's last flush stays quiet.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # an internal error: a bug in blockc, not in the diagram
        if os.environ.get("BLOCKC_TRACEBACK"):
            raise
        print(f"blockc: internal error: {type(exc).__name__}: {exc}\n"
              "(this is a bug in blockc; set BLOCKC_TRACEBACK=1 to see where)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
