"""A run served over XCP: its memory map, its A2L, its DAQ and the server, on a live run.

`serve(program, live, address, calibrate)` is what `blockc run --xcp` starts before the run
(cli/commands.py) and what the tests and the benchmark start: the server reads and writes
through `live` (backends/live.py), and its DAQ lists are the live run's sample lists.
"""

from __future__ import annotations

from ..backends.live import Live
from ..program import Program
from .a2l import write_a2l
from .daq import Daq
from .memory import MapMemory, memory_map
from .server import DEFAULT_ADDRESS, XcpServer

__all__ = ["serve"]


def serve(program: Program, live: Live, address: tuple[str, int] = DEFAULT_ADDRESS,
          calibrate: bool = False) -> XcpServer:
    """The XCP server of `program`'s run with `live`, started (calibration writes accepted
    only with `calibrate`): of its served twin (`Program.for_live`), which the run runs."""
    program = program.for_live()
    mm = memory_map(program.ir, program.generated, program.schedule.types)
    h = program.ir.frame
    daq = Daq(mm, live, program.events, h)
    memory = MapMemory(mm, "", live.values, live.sample, live.stage if calibrate else None)
    server = XcpServer(memory, address, daq)
    memory.a2l = write_a2l(mm, program.events, h, server.address)  # (the port it was given)
    return server.start()
