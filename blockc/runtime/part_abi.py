"""How a system's loop calls a part compiled on its own: the part's C signature and its context.

A part of a system (a plant, a controller) is compiled as a C-callable function of its own
(codegen/part.py), `int64 part(int64 k, int64 ctx, int64 mode)`, that the system's loop
(runtime/parts.py) calls through its address. `ctx` is the address of the part's context, one
row of int64 per part: the addresses of the arrays the part reads and writes, their run-time
sizes, and what the loop tells it each frame. This module is plain Python: the code generator,
the runtime and the builder all read these numbers.
"""

from __future__ import annotations

__all__ = ["ARRAYS", "CARRIED_DTYPES", "CTX", "FRAME", "INIT", "RESUME", "SAFE"]

# the modes of a call
FRAME = 0  # run frame k; returns the status (COMPLETED, or >= 0: a state became non-finite)
INIT = 1  # set the initial states (before frame 0 of a run)
SAFE = 2  # write every output its safe value (the run is stopping on another part's fault)
RESUME = 3  # a call from k0 > 0 goes on with a run: the states that follow the parameters

# the dtypes of the values a part keeps from one frame to the next, one array per dtype
CARRIED_DTYPES = ("f8", "i8", "u8", "b1")

# ctx: the index of each entry
CTX = {name: i for i, name in enumerate((
    "P", "TD", "TI", "SIG", "IN", "OUT", "LOG", "LI", "CHK", "H",  # addresses
    *(f"X{dtype}" for dtype in CARRIED_DTYPES),  # addresses of the carried values, by dtype
    "FMA", "FMV", "FMR",  # addresses of the FMU instances' addresses, values, references
    "image_size", "log_rows", "log_columns", "log_signals",  # sizes known at run time
    "n_log", "log_now",  # set by the loop before each frame: the log's row, whether it logs
    # (last: the loop's cached machine code holds the indices above, so none of them moves)
    "XS",  # address of the values that cross from a segment to later ones (codegen/segments.py)
))}
ARRAYS = len(CTX)  # the addresses of the part's own arrays follow, in the order it lists them

