"""blockc: a block-diagram simulation language and compiler for real-time powertrain work.

    import blockc
    program = blockc.compile_file("models/examples/spring_pi.blk", kp=3.0)
    result = program.run(10.0)
    result.t, result["x"]
"""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import BlockcError, CompileErrors, SimulationError, Span  # noqa: E402
from .program import Program, Result, compile_file, compile_string, compile_system  # noqa: E402

__all__ = [
    "__version__",
    "compile_file",
    "compile_string",
    "compile_system",
    "Program",
    "Result",
    "BlockcError",
    "CompileErrors",
    "SimulationError",
    "Span",
]
