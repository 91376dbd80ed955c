"""Where a compiled kernel runs (docs/io.md).

`base` is the interface between a compiled program and a backend; `sim` runs the kernel alone
(a system's parts exchange through the kernel's own bus); `hw` exchanges the kernel's I/O images
with an I/O unit or the rig emulator every frame, over UDP or shared memory, in real time or in
lock-step. Backends import the core; the core never imports a backend.
"""

from .hw import TRANSPORTS

BACKENDS = ("sim", *TRANSPORTS)  # as a scenario's `backend:` and `--backend` name them

__all__ = ["BACKENDS"]
