"""Where the log reads each signal: the signal image, and the kernel's row blocks.

The log request is data: the kernel's column j + 1 of LOG is the signal at address LI[j] =
(source, index), so a changed log list runs the same machine code. The sources are:

- 0, SIG (an argument, float64; a boolean as 0 or 1): the signals outside for loops, and the
  boolean signals of replicated subsystems. The former are locals of the kernel (registers);
  at each logged frame it stores them here (about 150 stores for the paper's system, and one
  loop per instance count for the boolean arrays), on one frame in `decim`.
- 1, 2, ...: the row blocks. Every one-dimensional real array of a replicated subsystem (one
  element per instance: a template's signal, state or method variable) is a row of one
  two-dimensional array per instance count, allocated once in the kernel (`F4`). A looped
  signal is in its row as it is computed; the log reads it there (index row * n + instance).

Measured on the paper's system against one array per template (bench/ab_kernels.py, figures in
bench/RESULTS.md): the row blocks compile in the same time and run in 0.84 of it (one
allocation instead of 450; likely, not verified: LLVM sees that rows of one block do not
overlap, where separately allocated arrays may). The arrays must be allocated in their order of
declaration, rows and others interleaved: all the others first, then the rows, compiled
1.25-1.35 times slower (why was not found). Rejected: the rows as views of the image (compile
1.07 times the old one, run 0.96: LLVM must assume that a store to the image may change any
row), and copying each row into the image at logged frames (compile 1.15-1.32).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["RowBlock", "SignalImage", "log_addresses"]


@dataclass
class RowBlock:
    """One-dimensional real arrays of one length as the rows of one array."""

    name: str  # F4: four instances
    n: int
    rows: list[str] = field(default_factory=list)  # the arrays, in row order


@dataclass
class SignalImage:
    """Where each signal is for the log, and the size of SIG."""

    size: int = 0
    address: dict[str, tuple[int, int]] = field(default_factory=dict)  # name -> (source, index)
    scalars: list[tuple[str, int]] = field(default_factory=list)  # (local, SIG index)
    # instance count -> (array, SIG index of instance 0) of each copied array
    copied: dict[int, list[tuple[str, int]]] = field(default_factory=dict)
    blocks: list[RowBlock] = field(default_factory=list)  # sources 1, 2, ...

    def add_scalar(self, name: str, local: str) -> None:
        self.address[name] = (0, self.size)
        self.scalars.append((local, self.size))
        self.size += 1

    def add_copied(self, names: list[str], array: str) -> None:
        """A template's signal in an array of its own (a boolean one), instance by instance
        (`names`): copied at logged frames, in one loop per instance count."""
        for p, name in enumerate(names):
            self.address[name] = (0, self.size + p)
        self.copied.setdefault(len(names), []).append((array, self.size))
        self.size += len(names)

    def add_looped(self, names: list[str], block: RowBlock, row: int) -> None:
        """The instances (`names`) of a template's signal, in `row` of `block`."""
        source = 1 + self.blocks.index(block)
        for p, name in enumerate(names):
            self.address[name] = (source, row * block.n + p)

    def copies(self) -> list[str]:
        """The lines that store the scalar signals, and the copied arrays, into SIG (`i`: the
        loop variable; numba stores a boolean as 0.0 or 1.0)."""
        lines = [f"SIG[{index}] = {local}" for local, index in self.scalars]
        for n, arrays in self.copied.items():
            lines.append(f"for i in range({n}):")
            lines += [f"    SIG[{first} + i] = {array}[i]" for array, first in arrays]
        return lines

    def gather(self, columns: bool = False) -> list[str]:
        """The lines that fill row n_log of LOG from the addresses in LI: its column j + 1 from
        LI[j] = (source, index); with `columns` (a part of a system, which fills only its own
        columns), the column from LI[j] = (column, source, index)."""
        at, column = ("1", "LI[j, 0]") if columns else ("0", "j + 1")
        source, index = f"LI[j, {int(at)}]", f"LI[j, {int(at) + 1}]"
        return ["for j in range(LI.shape[0]):",
                *("    " + line for line in self.read(f"LOG[n_log, {column}]", source, index))]

    def read(self, target: str, source: str, index: str) -> list[str]:
        """The lines that set `target` to the signal at address (`source`, `index`)."""
        if not self.blocks:  # (a diagram without for loops: no branch)
            return [f"{target} = SIG[{index}]"]
        lines = [f"w = {source}", f"a = {index}", "if w == 0:", f"    {target} = SIG[a]"]
        for w, b in enumerate(self.blocks, start=1):
            lines += [f"elif w == {w}:", f"    {target} = {b.name}[a // {b.n}, a % {b.n}]"]
        return lines


def log_addresses(image: SignalImage, names: list[str]) -> np.ndarray:
    """LI: the (source, index) of each logged signal, one row per column of the log."""
    return np.array([image.address[name] for name in names], dtype=np.int64).reshape(-1, 2)
