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


def xcp_address(text: str) -> tuple[str, int]:
    """--xcp's [HOST:]PORT (loopback without a HOST)."""
    from ..xcp.server import DEFAULT_ADDRESS

    host, _, port = text.rpartition(":")
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise BlockcError(f"--xcp takes [HOST:]PORT (a port 0 to 65535), got '{text}'")
    return host or DEFAULT_ADDRESS[0], int(port)


def check_xcp_options(args: argparse.Namespace) -> None:
    if args.calibrate and not args.xcp:
        raise BlockcError("--calibrate needs --xcp")
    if args.xcp:
        xcp_address(args.xcp)


def served(args: argparse.Namespace, program, pace: float | None = 1.0):
    """With --xcp: the run's live interface and the XCP server on it, started; a sim run is
    paced to real time (`pace`), a hardware run by its link. (None, None) without --xcp."""
    check_xcp_options(args)
    if not args.xcp:
        return None, None
    from ..backends.live import Live
    from ..xcp.serve import serve

    live = Live(pace=pace)
    server = serve(program, live, xcp_address(args.xcp), args.calibrate)
    if not args.quiet:
        print(f"XCP on UDP at {server.address[0]}:{server.address[1]}, "
              f"{'calibration on' if args.calibrate else 'measurement only'} "
              f"(EPK {server.daq.map.epk})", flush=True)
    return live, server
