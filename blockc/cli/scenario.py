"""`blockc run SCENARIO.yaml`: a scenario's runs, with the command line's changes to it, and
what they measured printed."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..errors import BlockcError, exit_status
from ..units import seconds, unit_factor
from .options import pairs
from .serving import is_served

__all__ = ["run_scenario"]


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


# The options of `blockc run` that a scenario does not take, and what says it in a scenario:
# given for one, each is refused, never ignored.
# (dest: the option, its default, where a scenario says it)
_NOT_FOR_A_SCENARIO = {
    "log": ("--log", None, "its 'log:' list"),
    "unroll": ("--unroll", False, None),
    "frame": ("--frame", None, "its 'frame:'"),
    "input": ("--input", [], "its plant's outputs"),
    "decimate": ("--decimate", 1, "its 'decimate:'"),
    "out": ("--out", None, "its 'outputs:' (a file per run)"),
    "connect": ("--connect", None, "its 'link:' settings"),
    "save_state": ("--save-state", None, None),
}


def refuse_diagram_options(args: argparse.Namespace) -> None:
    """A BlockcError for the first option given that a scenario does not take (`blockc run` and
    `blockc check` of a scenario)."""
    for dest, (option, default, instead) in _NOT_FOR_A_SCENARIO.items():
        value = getattr(args, dest, default)
        if value != default:
            said = f"; a scenario says it in {instead}" if instead else ""
            raise BlockcError(f"{option} is for a diagram run alone, not for a scenario "
                              f"({args.file}){said}")


def run_scenario(args: argparse.Namespace) -> int:
    from ..scenario import load as scenario
    from ..scenario import run as experiment

    refuse_diagram_options(args)
    scn = scenario.load(args.file)
    scn.params.update(pairs(args.set, "--set", "plant.speed=2000rpm"))
    if args.backend is not None:
        if args.backend != "sim" and scn.disconnect:
            raise BlockcError(f"{args.file}: 'disconnect' is a wiring fault the sim backend "
                              f"simulates; it cannot run on the {args.backend} backend")
        scn.backend = args.backend
    _initial_state(scn, args)
    if args.method is not None and scn.backend != "sim":  # (the file's backend, or --backend)
        raise BlockcError(f"--method is for a scenario on the sim backend; {args.file} runs on "
                          f"the {scn.backend} backend, where each diagram integrates by its own "
                          "method")
    if args.realtime:
        if scn.backend == "sim":
            raise BlockcError("--realtime is for the hardware backends (--backend udp or shm)")
        scn.link["realtime"] = True
    if args.runs is not None and args.runs < 1:
        raise BlockcError(f"--runs must be a whole number >= 1, got {args.runs}")
    duration = None if args.duration is None else seconds("--duration", args.duration)
    from .progress import CompileProgress
    from .serving import served

    executor = _executor(args)
    if executor is not None and not scn.study:
        raise BlockcError(f"--executor and --cluster are for a study (a scenario with a "
                          f"'sweep:' or 'metrics:'); {args.file} runs its seeds in threads")
    if scn.trim is not None:
        return _trim(scn, args, duration)
    if scn.study:
        if is_served(args):
            raise BlockcError(f"--xcp and --console serve a scenario's runs one at a time; "
                              f"{args.file} is a study: serve one of its cases as a scenario")
        return _study(scn, args, duration, executor or "threads")
    if not args.quiet:
        n = len(scn.seeds[:args.runs] if args.runs else scn.seeds)
        print(f"{scn.name}: {scn.plant.name} + {scn.controller.name} on the {scn.backend} "
              f"backend, {_count(n, 'run')}")

    servers = []
    if is_served(args) and scn.backend != "sim":
        raise BlockcError(f"--xcp and --console serve a scenario's runs on the sim backend; "
                          f"{args.file} runs "
                          f"on the {scn.backend} backend: serve its diagrams instead (blockc rig "
                          "--xcp, blockc run --backend ... --xcp)")

    def serve(program):  # (the runs one at a time, served, in real time: docs/xcp.md)
        live, server = served(args, program)
        servers.append(server)
        return live

    try:
        exp = experiment.run(scn, duration=duration, runs=args.runs, progress=not args.quiet,
                             compiling=None if args.quiet else CompileProgress(),
                             check_finite=args.check_finite, fast_math=args.fast_math,
                             method=args.method,
                             serve=serve if is_served(args) else None)
    finally:
        for server in servers:
            server.close()
    if not args.quiet and exp.results:
        frames = sum(r.frames_run for r in exp.results.values())
        per_frame = sum(r.wall_time for r in exp.results.values()) / max(frames, 1) * 1e6
        first = next(iter(exp.results.values()))
        print(f"compile and load {exp.compile_time:.2f} s; {_count(len(exp.results), 'run')} of "
              f"{first.frames_run} frames in {exp.wall:.2f} s ({per_frame:.3f} us/frame, "
              f"{first.frame * 1e6 / per_frame:.0f}x real time per run)")
        if scn.backend != "sim":
            from ..backends.hw import report as run_report

            for r in exp.results.values():
                print(run_report.text(r.run_info.report), end="")
        print(experiment.table(exp.rows), end="")
    if not args.quiet or exp.stopped:
        print(f"wrote {len(exp.files)} files to {scn.out_dir} (listed in "
              f"{experiment.manifest_path(scn).name})")
    if exp.stopped:
        cut = sum(experiment.was_stopped(r) for r in exp.results.values())
        complete = len(exp.results) - cut
        asked = len(exp.seeds)
        print(f"{scn.name}: stopped by {exp.stopped}: {complete} of {asked} runs complete, "
              f"{cut} stopped part-way (its log up to the stop), "
              f"{asked - len(exp.results)} not run; the logs, the summary of the complete runs "
              f"and the manifest are written", file=sys.stderr)
        return exit_status(exp.stopped)
    return 0


def _executor(args: argparse.Namespace) -> str | None:
    """--executor or --cluster, checked (None: neither given)."""
    from ..scenario.executors import check_executor

    executor, cluster = getattr(args, "executor", None), getattr(args, "cluster", None)
    if executor is not None and cluster is not None:
        raise BlockcError("give --executor or --cluster, not both")
    if cluster is not None:
        return check_executor(f"dask:{cluster}")
    return check_executor(executor) if executor is not None else None


def _initial_state(scn, args: argparse.Namespace) -> None:
    """--initial-state for a scenario: `rest`, or a state file or trim scenario instead of
    the file's; and a hardware backend refuses an operating point (its plant is the rig's)."""
    if args.initial_state == "rest":
        scn.initial_state = scn.initial_trim = None
    elif args.initial_state is not None:
        path = Path(args.initial_state).resolve()
        if not path.is_file():
            raise BlockcError(f"--initial-state: no such file {args.initial_state}")
        trim = path.suffix.lower() in (".yaml", ".yml")
        scn.initial_state, scn.initial_trim = (None, path) if trim else (path, None)
        scn.key_spans.pop("initial_state", None)  # (its messages are the option's)
    from ..scenario.run import refuse_a_point_on_hardware

    refuse_a_point_on_hardware(scn, args.file, hint="; --initial-state rest runs it from rest")


def _trim(scn, args: argparse.Namespace, duration: float | None) -> int:
    """A trim scenario: its run to a steady operating point, and the state it saved."""
    from ..scenario.system import SystemOptions
    from ..scenario.trim_run import run_trim
    from .progress import CompileProgress

    for given, option in ((is_served(args), "--xcp and --console"),
                          (args.runs is not None, "--runs")):
        if given:
            raise BlockcError(f"{option} are not for a trim scenario ({args.file}): it is one "
                              "run, window by window")
    if duration is not None:
        scn.duration = duration
    if not args.quiet:
        print(f"{scn.name}: {scn.plant.name} + {scn.controller.name}, trimmed to steady in "
              f"windows of {scn.trim.window:g} s (at most {scn.duration:g} s)")
    options = SystemOptions(args.check_finite, args.fast_math, args.method)
    trim = run_trim(scn, options, progress=not args.quiet,
                    compiling=None if args.quiet else CompileProgress())
    if trim.stopped:
        print(f"{scn.name}: stopped by {trim.stopped} before it was steady: its log is "
              f"written, no operating point", file=sys.stderr)
        return exit_status(trim.stopped)
    if not args.quiet:
        print(f"compile and load {trim.compile_time:.2f} s; steady at t = "
              f"{trim.steady_at:.3f} s after {trim.wall:.2f} s")
        for name, (change, tol) in trim.changes.items():
            unit = trim.result.units.get(name, "")
            factor = unit_factor(unit)
            print(f"  {name}: {trim.result.shown(name)[-1]:.6g}{' ' + unit if unit else ''}"
                  " at the end; its "
                  f"window's mean moved {change / factor:.3g} (tolerance {tol / factor:.3g})")
        print(f"the operating point is {trim.state}")
    return 0


def _study(scn, args: argparse.Namespace, duration: float | None, executor: str) -> int:
    """A parameter study: its runs, its table (the first rows printed), its files."""
    from ..scenario.study import run_study, runs_of
    from .progress import CompileProgress

    specs = runs_of(scn, args.runs)
    if not args.quiet:
        cases = len(scn.sweep.cases) if scn.sweep is not None else 1
        print(f"{scn.name}: a study of {_count(cases, 'case')} x {_count(len(scn.seeds), 'seed')}"
              f" = {_count(len(specs), 'run')} on the sim backend, in {executor}")
    study = run_study(scn, duration=duration, runs=args.runs, progress=not args.quiet,
                      compiling=None if args.quiet else CompileProgress(),
                      check_finite=args.check_finite, fast_math=args.fast_math,
                      method=args.method, executor=executor)
    failed = [r for r in study.rows if r["status"] == "failed"]
    if not args.quiet:
        print(f"compile and load {study.compile_time:.2f} s; {_count(len(study.rows), 'run')} "
              f"in {study.wall:.2f} s ({len(failed)} failed)")
        shown = [c for c in study.columns if c not in ("message", "wall_s")]
        print("  " + " | ".join(shown))
        for row in study.rows[:20]:
            print("  " + " | ".join(_shown(row.get(c, "")) for c in shown))
        if len(study.rows) > 20:
            print(f"  ... {len(study.rows) - 20} more rows in the table")
    for row in failed[:5]:
        print(f"{scn.name}: run {row['run']} (case {row['case']}, seed {row['seed']}) failed: "
              f"{row['message']}", file=sys.stderr)
    if not args.quiet or study.stopped:
        print(f"wrote {len(study.files)} files to {scn.out_dir} (the table in "
              f"{scn.name}_study.csv and .npz)")
    if study.stopped:
        print(f"{scn.name}: stopped by {study.stopped}: {len(study.rows)} of {len(specs)} runs "
              "in the table; the table and the manifest are written", file=sys.stderr)
        return exit_status(study.stopped)
    return 0


def _shown(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)
