"""`--xcp` and `--calibrate` on the command line: the options, the address, and a run's server.

`blockc run` (a diagram on either backend, or a scenario's runs on the sim backend) and
`blockc rig` serve their runs over XCP with them (docs/xcp.md).
"""

from __future__ import annotations

import argparse

from ..errors import BlockcError

__all__ = ["add_xcp_options", "check_xcp_options", "served", "xcp_address"]


def add_xcp_options(sp: argparse.ArgumentParser) -> None:
    sp.add_argument("--xcp", metavar="[HOST:]PORT", help="serve the run to XCP masters on UDP "
                    "(loopback unless HOST says otherwise; a sim run then goes in real time; "
                    "docs/xcp.md)")
    sp.add_argument("--calibrate", action="store_true", help="with --xcp: let masters write "
                    "parameters (read-only measurement otherwise)")
    sp.add_argument("--console", metavar="[HOST:]PORT", nargs="?", const="0",
                    help="serve a web page that watches and steers the run (loopback unless "
                         "HOST says otherwise; a port chosen if none is given; a sim run then "
                         "goes in real time; docs/console.md)")


def xcp_address(text: str, option: str = "--xcp") -> tuple[str, int]:
    """--xcp's (or --console's) [HOST:]PORT (loopback without a HOST)."""
    host, _, port = text.rpartition(":")
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise BlockcError(f"{option} takes [HOST:]PORT (a port 0 to 65535), got '{text}'")
    return host or "127.0.0.1", int(port)


def check_xcp_options(args: argparse.Namespace) -> None:
    if args.calibrate and not args.xcp:
        raise BlockcError("--calibrate needs --xcp")
    if args.xcp:
        xcp_address(args.xcp)
    if getattr(args, "console", None):
        xcp_address(args.console, "--console")


class Servers:
    """The servers of one live run (XCP's, the console's), closed together."""

    def __init__(self) -> None:
        self.all: list = []

    def close(self) -> None:
        for server in self.all:
            server.close()


def served(args: argparse.Namespace, program, pace: float | None = 1.0):
    """With --xcp or --console: the run's live interface and its servers on it, started; a
    sim run is paced to real time (`pace`), a hardware run by its link. (None, None) without
    either."""
    check_xcp_options(args)
    console = getattr(args, "console", None)
    if not args.xcp and not console:
        return None, None
    from ..backends.live import Live

    live, servers = Live(pace=pace), Servers()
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
            print(f"console at {page.url}", flush=True)  # (printed even with --quiet)
    except BaseException:
        servers.close()
        raise
    return live, servers
