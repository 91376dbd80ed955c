"""The `blockc` command: the parser of its command line, and the one place where errors become
messages and exit statuses.

User errors print as `file:line:col: error: message` with the source line and a caret, and exit 1;
a bad command line exits 2 (argparse). A Python traceback is shown only for an internal error, and
only with BLOCKC_TRACEBACK=1.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..backends import BACKENDS
from ..codegen.profile import VIEWS
from ..errors import BlockcError, Interrupted, exit_status, internal_error
from ..ir import CHECK_FINITE, METHODS
from ..version import __version__
from . import commands
from .link_options import add_link_options
from .serving import add_console_command, add_xcp_options, attach

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="blockc", description="Block-diagram simulation compiler "
                                "for real-time powertrain work.")
    p.add_argument("--version", action="version", version=f"blockc {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def common(sp: argparse.ArgumentParser, what: str = "a .blk diagram file") -> None:
        sp.add_argument("file", help=what)
        sp.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                        help="override a parameter (units allowed: m=2kg); repeatable")
        sp.add_argument("--method", choices=METHODS,
                        help="integration method (default: the diagram's)")
        sp.add_argument("--log", metavar="SIG,...", help="signals to record (default: the "
                        "diagram's log statements)")
        sp.add_argument("--unroll", action="store_true", help="emit each instance of a for "
                        "loop as its own code instead of one loop (same results)")

    sp = sub.add_parser("check", help="parse, elaborate and sort a diagram, or check a "
                        "scenario (.yaml) and both its diagrams; report errors")
    common(sp, "a .blk diagram file, or a scenario (.yaml)")
    sp = sub.add_parser("run", help="compile and run a diagram at its fixed frame, or a "
                        "scenario (.yaml): a plant and a controller, a run per seed")
    common(sp, "a .blk diagram file, or a scenario (.yaml)")
    sp.add_argument("--duration", help="simulated time (default 10s, or the scenario's)")
    sp.add_argument("--runs", type=int, metavar="N",
                    help="a scenario: run only its first N seeds")
    sp.add_argument("--frame", help="frame time, such as 100us (default: the diagram's)")
    sp.add_argument("--input", action="append", default=[], metavar="CH=VALUE",
                    help="input image for a diagram run alone: AI3=2.5 (volts), DI1=1; "
                         "repeatable")
    sp.add_argument("--decimate", type=int, default=1, metavar="N",
                    help="log every N-th frame (default 1)")
    sp.add_argument("--out", metavar="FILE", help="write the log as .csv, .npz or .mf4 (MDF4); "
                    "a .csv or .mf4 is written as the run goes, in bounded memory")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    sp.add_argument("--save-state", metavar="FILE.npz", help="write the state the run ends "
                    "in: an operating point another run can start from")
    sp.add_argument("--initial-state", metavar="FILE.npz", help="start from a saved state, "
                    "at the frame after its run's last, for --duration more; a scenario: a "
                    "state, a trim scenario (.yaml) or 'rest', instead of its initial_state:")
    sp.add_argument("--executor", metavar="WHERE", help="a study: where its runs go: threads "
                    "(the default, one per core), processes, dask:local:N or "
                    "dask:tcp://HOST:PORT (docs/studies.md)")
    sp.add_argument("--cluster", metavar="local:N|tcp://HOST:PORT",
                    help="a study's runs on a Dask cluster: the same as --executor dask:...")
    add_xcp_options(sp)
    sp.add_argument("--fast-math", action="store_true",
                    help="compile the kernel with looser floating-point rules (reassociation, "
                         "contraction, fast library functions): faster, not bit for bit the "
                         "same (docs/semantics.md, \"Fast math\")")
    sp.add_argument("--check-finite", choices=CHECK_FINITE, default="states",
                    help="what a run checks finite at each frame's end, stopping at the first "
                         "NaN or infinity with its block: the states (default), or all: every "
                         "real signal (slower)")
    sp.add_argument("--backend", choices=BACKENDS,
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
    sp.add_argument("--out", metavar="FILE",
                    help="write the plant's log as .csv, .npz or .mf4 (MDF4)")
    sp.add_argument("--quiet", action="store_true", help="print nothing but errors")
    add_xcp_options(sp)
    add_link_options(sp, "rig")
    sp = sub.add_parser("codegen", help="print the generated Python module")
    common(sp)
    sp.add_argument("--live", action="store_true",
                    help="the served kernel's (--xcp, --console): with the live run's sampling "
                         "code")
    sp = sub.add_parser("dump", help="print the elaborated diagram and its schedule")
    common(sp)
    sp = sub.add_parser("a2l", help="write the A2L file (ASAM MCD-2 MC) of a diagram: its "
                        "parameters and signals in the XCP memory map")
    common(sp)
    sp.add_argument("-o", "--output", metavar="FILE.a2l", help="the file (default: print it)")
    sp.add_argument("--xcp", metavar="[HOST:]PORT", default="5555",
                    help="where the file says the XCP server is (default 127.0.0.1:5555, the "
                         "address of `blockc run --xcp 5555`)")
    sp = sub.add_parser("plot", help="draw logged signals (a .csv, .npz or .mf4 from run --out) "
                        "into a PNG, or a metric of a study's table (NAME_study.npz or .csv)")
    sp.add_argument("log", help="a .csv, .npz or .mf4 log written by blockc run --out, or a "
                    "study's table")
    sp.add_argument("--y", required=True, metavar="SIG,...", help="the signals to draw")
    sp.add_argument("--x", default="t", metavar="SIG", help="the horizontal axis (default: t; "
                    "for a study's table, a parameter)")
    sp.add_argument("--by", metavar="PARAM", help="a study's table: a line per value of this "
                    "parameter")
    sp.add_argument("--deg", action="store_true", help="x is an angle in radians: show degrees")
    sp.add_argument("--from", dest="start", type=float, metavar="T",
                    help="draw from time T (s)")
    sp.add_argument("--to", dest="stop", type=float, metavar="T", help="draw up to time T (s)")
    sp.add_argument("--title", help="the picture's title (default: the log's file name)")
    sp.add_argument("--out", metavar="FILE.png", help="the picture (default: the log's name, "
                    ".png)")
    sp = sub.add_parser("profile", help="where a frame's time goes: by subsystem instance, "
                        "block, definition, family or phase (a diagram, or a scenario's system)")
    common(sp, "a .blk diagram file, or a scenario (.yaml): its plant and controller")
    sp.add_argument("--duration", default="2s", help="simulated time profiled (default 2s)")
    sp.add_argument("--frame", help="frame time, such as 100us (default: the diagram's)")
    sp.add_argument("--by", choices=list(VIEWS), default="instance",
                    help="how the table groups the time (default instance); the phases are "
                         "printed too")
    sp.add_argument("--top", type=int, default=25, metavar="N", help="rows shown (default 25)")
    sp.add_argument("--out", metavar="FILE.png", help="draw the top rows and the phases")
    add_console_command(sub)
    sp = sub.add_parser("blocks", help="list every block with its arguments")
    sp.add_argument("--markdown", action="store_true", help="print docs/blocks.md")
    return p


_COMMANDS = {"check": commands.check, "run": commands.run, "rig": commands.rig,
             "profile": commands.profile,
             "codegen": commands.codegen, "dump": commands.dump, "plot": commands.plot,
             "a2l": commands.a2l, "console": attach,
             "blocks": commands.blocks}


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
    except Interrupted as exc:  # (a signal stopped work that had nothing to keep yet)
        print(f"blockc: stopped by {exc.signal_name}", file=sys.stderr)
        return exit_status(exc.signal_name)
    except BrokenPipeError:
        # the reader went away (`blockc run ... | head -1`); anything to a file is already
        # written. Point stdout at /dev/null so that the interpreter's last flush stays quiet.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:  # an internal error: a bug in blockc, not in the diagram
        if os.environ.get("BLOCKC_TRACEBACK"):
            raise
        print(f"blockc: {internal_error(exc)}\n"
              "(this is a bug in blockc; set BLOCKC_TRACEBACK=1 to see where)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
