"""`--xcp` and `--calibrate` on the command line: the options, the address, and a run's server.

`blockc run` (a diagram on either backend, or a scenario's runs on the sim backend) and
`blockc rig` serve their runs over XCP with them (docs/xcp.md).
"""

from __future__ import annotations

import argparse
import math

from ..errors import BlockcError

__all__ = ["add_console_command", "add_xcp_options", "attach", "check_xcp_options",
           "is_served", "pace", "served", "xcp_address"]


def add_xcp_options(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("--xcp", metavar="[HOST:]PORT", help="serve the run to XCP masters on UDP "
                    "(loopback unless HOST says otherwise; a sim run then goes in real time; "
                    "docs/xcp.md)")
    sp.add_argument("--calibrate", action="store_true", help="with --xcp: let masters write "
                    "parameters (read-only measurement otherwise)")
    sp.add_argument("--pace", metavar="Nx", help="with --console or --xcp, a sim run paced to N "
                    "times real time (default 1x)")
    sp.add_argument("--paused", action="store_true", help="with --console, a sim run waits "
                    "at frame 0 until a page starts it")
    sp.add_argument("--console", metavar="[HOST:]PORT", nargs="?", const="0",
                    help="serve a web page that watches and steers the run (loopback unless "
                         "HOST says otherwise; a port chosen if none is given; a sim run then "
                         "goes in real time; docs/console.md)")


def add_console_command(sub) -> None:
    sp = sub.add_parser("console", help="serve the operator's web page for a run that serves "
                        "XCP elsewhere (blockc run --xcp): the page one more XCP client")
    sp.add_argument("--attach", required=True, metavar="HOST:PORT",
                    help="the run's XCP server (on UDP)")
    sp.add_argument("--listen", metavar="[HOST:]PORT", default="0",
                    help="where the page is served (loopback unless HOST says otherwise; a "
                         "free port by default)")


def attach(args: argparse.Namespace) -> int:
    """`blockc console --attach HOST:PORT`: the page on a run's XCP server, until Ctrl-C."""
    import signal
    import threading

    from ..console import ConsoleServer
    from ..console.attach import XcpSource

    where = xcp_address(args.attach, "--attach")
    page_at = xcp_address(args.listen, "--listen")
    source = XcpSource(where)
    try:
        page = ConsoleServer(source, address=page_at).start()
        print(f"console at {page.url} (attached to the XCP server at {where[0]}:{where[1]}: "
              f"{source.map.name}, {len(source.map.params)} parameters, "
              f"{len(source.map.signals)} signals)", flush=True)
        stop = threading.Event()
        signal.signal(signal.SIGINT, lambda *_: stop.set())
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        stop.wait()
        page.close()
    finally:
        source.close()
    print("console closed", flush=True)
    return 0


def xcp_address(text: str, option: str = "--xcp") -> tuple[str, int]:
    """--xcp's (or --console's) [HOST:]PORT (loopback without a HOST)."""
    host, _, port = text.rpartition(":")
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise BlockcError(f"{option} takes [HOST:]PORT (a port 0 to 65535), got '{text}'")
    return host or "127.0.0.1", int(port)


def pace(args: argparse.Namespace) -> float:
    """--pace's Nx: the multiple of real time a served sim run goes at (1x without it)."""
    text = getattr(args, "pace", None)
    if text is None:
        return 1.0
    try:
        value = float(text[:-1]) if text.endswith("x") else math.nan
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise BlockcError(f"--pace takes a multiple of real time, as 1x or 10x, got '{text}'")
    return value


def is_served(args: argparse.Namespace) -> bool:
    """Whether the command serves its run live (--xcp, --console): one kernel with the live
    run's sampling code, behind a server."""
    return bool(getattr(args, "xcp", None) or getattr(args, "console", None))


def check_xcp_options(args: argparse.Namespace) -> None:
    if args.calibrate and not args.xcp:
        raise BlockcError("--calibrate needs --xcp")
    if args.xcp:
        xcp_address(args.xcp)
    if getattr(args, "console", None):
        xcp_address(args.console, "--console")
    if getattr(args, "paused", False) and not getattr(args, "console", None):
        raise BlockcError("--paused is for a run served with --console (its page starts it)")
    if getattr(args, "pace", None) is not None:
        pace(args)
        if not is_served(args):
            raise BlockcError("--pace is for a run served with --console or --xcp (a run "
                              "alone goes as fast as it can)")


class Servers:
    """The servers of one live run (XCP's, the console's), closed together."""

    def __init__(self) -> None:
        self.all: list = []

    def close(self) -> None:
        for server in self.all:
            server.close()


def served(args: argparse.Namespace, program, paced: bool = True):
    """With --xcp or --console: the run's live interface and its servers on it, started; a
    sim run is paced (`paced`: to real time, or --pace), a hardware run by its link. (None,
    None) without either."""
    check_xcp_options(args)
    if not paced and getattr(args, "pace", None) is not None:
        raise BlockcError("--pace is for a sim run: a hardware run goes at its link's frame")
    if not paced and getattr(args, "paused", False):
        raise BlockcError("--paused is for a sim run: a hardware run starts with its link")
    if not is_served(args):
        return None, None
    console = getattr(args, "console", None)
    from ..backends.live import Live

    live = Live(pace=pace(args) if paced else None, start_paused=getattr(args, "paused", False))
    servers = Servers()
    try:
        if args.xcp:
            from ..xcp.serve import serve

            server = serve(program, live, xcp_address(args.xcp), args.calibrate)
            servers.all.append(server)
            if not args.quiet:
                print(f"XCP on UDP at {server.address[0]}:{server.address[1]}, "
                      f"{'calibration on' if args.calibrate else 'measurement only'} "
                      f"(EPK {server.daq.map.epk})", flush=True)
        if console:
            from ..console import ConsoleServer

            page = ConsoleServer(program, live, xcp_address(console, "--console")).start()
            servers.all.append(page)
            print(f"console at {page.url}" + (" (the run waits there for its start)"
                                              if live.start_paused else ""),
                  flush=True)  # (printed even with --quiet)
    except BaseException:
        servers.close()
        raise
    return live, servers
