"""blockc: a block-diagram simulation language and compiler for real-time powertrain work.

    import blockc
    blockc.check("models/examples/spring_pi.blk")            # the front end only: no numba
    program = blockc.compile_file("models/examples/spring_pi.blk", kp=3.0)
    result = program.run(10.0)
    result.t, result["x"]

The package reads as the pipeline (docs/architecture.md): syntax -> elab -> passes -> codegen
-> build, with the IR (ir) and the blocks (blocks) between them, runtime for what generated
kernels call, backends for where they run, scenario for experiments and cli for the command.
The hardware backend's API is reached as `blockc.udp`, `blockc.shm` and `blockc.Behaviour`
(loaded on first use: it loads numba and libc's bindings).
"""

from __future__ import annotations

import os as _os

# While numba types a call it tries overloads and discards the ones that fail, and each failure
# is an error whose message numba highlights through colorama, wrapping the console's streams
# again, even in its default "no_color" scheme: 15-30% of a compile (bench/RESULTS.md). Its own
# switch turns the highlighting off; it must be set before numba is imported, which blockc
# does only after this (a user's setting is kept).
_os.environ.setdefault("NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING", "1")

from .build.check import CheckReport, check
from .errors import BlockcError, CompileErrors, SimulationError, Span
from .program import Program, Result, compile_file, compile_string, compile_system
from .units import Quantity, parse_quantity
from .version import __version__

__all__ = [
    "__version__",
    "check",
    "CheckReport",
    "compile_file",
    "compile_string",
    "compile_system",
    "parse_quantity",
    "Quantity",
    "Program",
    "Result",
    "BlockcError",
    "CompileErrors",
    "SimulationError",
    "Span",
    "udp",
    "shm",
    "Behaviour",
]

_HARDWARE = {"udp": ("blockc.backends.hw", "udp"), "shm": ("blockc.backends.hw", "shm"),
             "Behaviour": ("blockc.backends.hw.behaviour", "Behaviour")}


def __getattr__(name: str):
    if name in _HARDWARE:
        import importlib

        module, attr = _HARDWARE[name]
        value = getattr(importlib.import_module(module), attr, None)
        if value is None:  # a submodule of the package
            value = importlib.import_module(f"{module}.{attr}")
        globals()[name] = value
        return value
    raise AttributeError(f"module 'blockc' has no attribute {name!r}")
