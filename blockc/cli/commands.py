"""The commands of `blockc`: each takes the parsed command line and returns the exit status.

Heavy parts (the compiler's back end, numba, matplotlib) are imported inside the commands that
need them, so `blockc check` and `blockc blocks` start quickly.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import BlockcError, SimulationError, exit_status
from ..results.writers import LOG_SUFFIXES
from .options import log_list, pairs, set_pairs
from .serving import check_xcp_options, is_served, served, xcp_address

__all__ = ["a2l", "check", "run", "rig", "profile", "codegen", "dump", "plot", "blocks"]

SCENARIO_SUFFIXES = (".yaml", ".yml")


def _program(args: argparse.Namespace, hardware: bool = False):
    from ..program import Program
    from .progress import CompileProgress

    return Program(Path(args.file), set_pairs(args.set), method=args.method,
                   log=log_list(args.log), loops=not args.unroll, hardware=hardware,
                   progress=None if getattr(args, "quiet", False) else CompileProgress(),
                   check_finite=getattr(args, "check_finite", "states"),
                   fast_math=getattr(args, "fast_math", False),
                   live=is_served(args))


def _check_out(args: argparse.Namespace) -> None:
    """A bad --out is refused before the run, not after it."""
    if args.out and Path(args.out).suffix.lower() not in LOG_SUFFIXES:
        raise BlockcError(f"--out must name a .csv, .npz or .mf4 file, got '{args.out}'")


def check(args: argparse.Namespace) -> int:
    if Path(args.file).suffix.lower() in SCENARIO_SUFFIXES:
        from ..scenario.check import check_scenario
        from .scenario import refuse_diagram_options

        refuse_diagram_options(args)
        if args.method is not None:
            raise BlockcError("--method is for running a scenario (blockc run): a check "
                              "takes each diagram's own method")
        _, reports, line = check_scenario(args.file, pairs(args.set, "--set",
                                                           "plant.speed=2000rpm"))
        sys.stdout.write("".join(r.summary() for r in reports) + line)
        return 0
    from ..build.check import check as check_file

    report = check_file(args.file, set_pairs(args.set), unroll=args.unroll)
    sys.stdout.write(report.summary())
    return 0


def run(args: argparse.Namespace) -> int:
    check_xcp_options(args)
    if Path(args.file).suffix.lower() in SCENARIO_SUFFIXES:
        from .scenario import run_scenario

        return run_scenario(args)
    _check_out(args)
    if args.backend not in (None, "sim"):
        if args.save_state or args.initial_state:
            raise BlockcError("--save-state and --initial-state are for a sim run: a hardware "
                              "run's state is its plant's")
        return _run_on_link(args)
    from ..backends.sim import SimBackend
    from ..backends.stopping import run_stoppable
    from ..units import seconds
    from .progress import RunProgress

    program = _program(args)
    inputs = pairs(args.input, "--input", "AI3=2.5")
    duration = seconds("duration", args.duration or "10s", allow_zero=True)
    sim = SimBackend(watched=not args.quiet)
    live, server = served(args, program)
    shown = RunProgress(program.ir.name, duration, sim.simulated) if not args.quiet else None
    try:
        outcome = run_stoppable(  # (the log file written as the run goes)
            lambda: program.run(duration, frame=args.frame, decimate=args.decimate,
                                inputs=inputs, backend=sim, out=args.out, live=live,
                                save_state=args.save_state, initial_state=args.initial_state),
            sim.stop, shown)
    finally:
        if shown is not None:
            shown.end()
        if server is not None:
            server.close()
    try:
        result = outcome.get()
    except SimulationError as exc:
        if args.out:
            print(f"wrote {args.out} ({exc.result.rows} rows up to the fault)", file=sys.stderr)
        raise
    if outcome.signal:
        return _stopped(args, result, outcome.signal)
    if not args.quiet:
        h_us = result.frame * 1e6
        # (a run from rest computes frame 0 at t = 0 too: its frames span one frame less)
        simulated = (result.frames_run - (0 if result.start_frame else 1)) * result.frame
        print(f"{program.ir.name}: {result.frames_run} frames of {h_us:g} us "
              f"({simulated:g} s simulated) in {result.wall_time:.3f} s: "
              f"{result.us_per_frame:.3f} us/frame, {result.realtime_factor:.0f}x real time "
              f"(compile and load {program.compile_time:.2f} s)")
        if result.names and len(result):
            finals = ", ".join(
                f"{n} = {result.shown(n)[-1]:.6g}" + (f" {u}" if (u := result.units[n]) else "")
                for n in result.names[:8])
            print(f"at t = {result.t[-1]:g} s: {finals}")
        if args.out:
            print(f"wrote {args.out} ({result.rows} rows, {len(result.names) + 1} columns)")
    return 0


def _stopped(args: argparse.Namespace, result, name: str) -> int:
    """A run that a signal ended at a frame boundary: what it kept, and 128 + the signal."""

    kept = f"; wrote {args.out} ({result.rows} rows)" if args.out else ""
    print(f"{result.diagram}: stopped by {name} at t = {result.frames * result.frame:.9g} s "
          f"(frame {result.frames}); the log up to t = "
          f"{(result.frames - 1) * result.frame:.9g} s is kept{kept}", file=sys.stderr)
    return exit_status(name)


def _run_on_link(args: argparse.Namespace) -> int:
    """`blockc run --backend udp|shm`: the diagram as the controller of an I/O unit."""
    from .link_options import check_options, open_for, run_on_link

    if not args.connect:
        where = "HOST:PORT" if args.backend == "udp" else "NAME"
        raise BlockcError(f"--backend {args.backend} needs --connect {where} (the I/O unit)")
    behaviour, priority = check_options(args, rig=False)
    program = _program(args, hardware=True)
    from ..backends.hw.realtime import lock_memory

    setup = lock_memory(priority)
    live, server = served(args, program, paced=False)  # (before the link: its port may be taken)
    link = _opened(server, lambda: open_for(args.connect, listen=False, transport=args.backend,
                                            behaviour=behaviour))
    return run_on_link(args, program, link, priority, setup, live, server)


def _opened(server, open_link):
    """The link `open_link()` opens; the XCP server closed if it cannot be opened."""
    try:
        return open_link()
    except BaseException:
        if server is not None:
            server.close()
        raise


def rig(args: argparse.Namespace) -> int:
    """`blockc rig`: the plant behind the I/O protocol, waiting for its controller."""
    from .link_options import check_options, open_for, run_on_link

    _check_out(args)
    check_xcp_options(args)
    behaviour, priority = check_options(args, rig=True)
    program = _program(args, hardware=True)
    from ..backends.hw.realtime import lock_memory

    setup = lock_memory(priority)
    live, server = served(args, program, paced=False)
    if not args.quiet:
        print(f"rig: {program.ir.name} waiting on {args.listen}", flush=True)
    link = _opened(server, lambda: open_for(args.listen, listen=True, transport="udp",
                                            behaviour=behaviour))
    return run_on_link(args, program, link, priority, setup, live, server)


def _listing(args: argparse.Namespace, live: bool = False):
    from ..program import listing

    return listing(args.file, set_pairs(args.set), method=args.method, log=log_list(args.log),
                   loops=not args.unroll, live=live)


def profile(args: argparse.Namespace) -> int:
    """`blockc profile`: the table (and the picture) of where a frame's time goes."""
    from ..profiling import profile_program
    from .progress import CompileProgress

    if args.top < 1:
        raise BlockcError(f"--top must be a whole number >= 1, got {args.top}")
    if args.out and Path(args.out).suffix.lower() != ".png":
        raise BlockcError(f"--out must name a .png file, got '{args.out}'")
    source, params, frame, log = _profiled(args)
    found = profile_program(source, args.duration, params=params, frame=frame, log=log,
                            progress=CompileProgress(), method=args.method,
                            loops=not args.unroll)
    sys.stdout.write(found.table(args.by, args.top))
    if args.by != "phase":
        sys.stdout.write("\n" + found.table("phase"))
    if args.out:
        print(f"wrote {found.picture(args.out, args.by)}")
    return 0


def _profiled(args: argparse.Namespace):
    """What `blockc profile` compiles: a diagram, or a scenario's system with its parameters
    (the first seed's), frame and log."""
    if Path(args.file).suffix.lower() not in SCENARIO_SUFFIXES:
        return Path(args.file), set_pairs(args.set), args.frame, log_list(args.log)
    from ..build.sources import SystemSource
    from ..scenario.load import load

    scn = load(args.file)
    params = {**scn.params, **pairs(args.set, "--set", "plant.speed=2000rpm")}
    if scn.seed_param:
        params[scn.seed_param] = float(scn.seeds[0])
    source = SystemSource((("plant", scn.plant), ("ctl", scn.controller)),
                          tuple(scn.disconnect))
    return source, params, args.frame or scn.frame, log_list(args.log) or scn.log


def codegen(args: argparse.Namespace) -> int:
    sys.stdout.write(_listing(args, live=args.live).generated.source)
    return 0


def dump(args: argparse.Namespace) -> int:
    from ..program import dump_text

    front = _listing(args)
    sys.stdout.write(dump_text(front.ir, front.sorted(), front.log_labels))
    return 0


def plot(args: argparse.Namespace) -> int:
    from ..results.plot import plot_log
    from ..results.study_plot import is_table, metric_picture, read_table

    if is_table(args.log):  # (a study's: a metric against a parameter)
        out = Path(args.out) if args.out else Path(args.log).with_suffix(".png")
        metric_picture(read_table(args.log), args.y, args.x, args.by, out,
                       args.title or Path(args.log).stem)
        print(f"wrote {out}")
        return 0
    if args.by is not None:
        raise BlockcError("--by is for a study's table (NAME_study.npz or .csv), not a log")
    names = [n.strip() for n in args.y.split(",") if n.strip()]
    out = plot_log(args.log, names, x=args.x, out=args.out, degrees=args.deg, start=args.start,
                   stop=args.stop, title=args.title)
    print(f"wrote {out}")
    return 0


def blocks(args: argparse.Namespace) -> int:
    from ..blocks.reference import blocks_markdown, blocks_text

    sys.stdout.write(blocks_markdown() if args.markdown else blocks_text())
    return 0


def a2l(args: argparse.Namespace) -> int:
    """`blockc a2l`: the A2L file of the compiled diagram (its parameters and signals at
    their addresses in the XCP memory map, docs/xcp.md); no numba compile is needed."""
    from ..xcp import memory_map, write_a2l

    if Path(args.file).suffix.lower() in (".yaml", ".yml"):
        raise BlockcError(f"{args.file}: blockc a2l describes one diagram (.blk); a scenario's "
                          "system (plant and controller) is not described yet: give it each "
                          "diagram")
    front = _listing(args, live=True)  # (the served kernel: its EPK is the server's)
    mm = memory_map(front.ir, front.generated, front.sorted().types)
    text = write_a2l(mm, front.generated.events, front.ir.frame, xcp_address(args.xcp))
    if args.output in (None, "-"):
        sys.stdout.write(text)
        return 0
    out = Path(args.output)
    try:
        out.write_text(text, encoding="ascii")
    except OSError as exc:
        raise BlockcError(f"cannot write {out}: {exc.strerror}") from None
    print(f"wrote {out}: {text.count('/begin CHARACTERISTIC')} parameters, "
          f"{text.count('/begin MEASUREMENT')} signals")
    return 0
