"""Where the log reads each signal: the signal image, and the kernel's row blocks.

The log request is data: the kernel's column j + 1 of LOG is the signal at address LI[j] =
(source, index), so a changed log list runs the same machine code. The sources are:

- SIG and SIGB (arguments; real and boolean): the signals outside for loops, and the boolean
  signals of replicated subsystems. The former are locals of the kernel (registers); at each
  logged frame it stores them here (about 150 stores for the paper's system, and one loop per
  instance count for the boolean arrays), on one frame in `decim`.
- the row blocks: every one-dimensional real array of a replicated subsystem (one element per
  instance: a template's signal, state or method variable) is a row of one two-dimensional
  array per instance count, allocated once in the kernel (`F4`). A looped signal is in its row
  as it is computed; the log reads it there (index row * n + instance).

Measured on the paper's system against one array per template (bench/ab_kernels.py, figures in
bench/RESULTS.md): the row blocks compile in 0.93-0.97 of the time and run in about 0.83 of
it: one allocation instead of 450, whose reference counts numba keeps. The arrays must be
allocated in their order of declaration, rows and others interleaved: all the others first, then
the rows, compiled 1.25-1.35 times slower than one array per template (why was not found).
Rejected: the rows as views of the image (compile 1.07 times the old one, run 0.96: LLVM must
assume that a store to the image may change any row), and copying each row into the image at
logged frames (compile 1.16).
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["RowBlock", "SignalImage", "log_addresses"]

REAL_SOURCE, BOOL_SOURCE = 0, 1  # SIG, SIGB; the row blocks follow


@dataclass
class RowBlock:
    """One-dimensional arrays of one type and length as the rows of one array."""

    name: str  # F4: four instances
    n: int
    rows: list[str] = field(default_factory=list)  # the arrays, in row order

    def allocation(self) -> str:
        return f"{self.name} = np.zeros(({len(self.rows)}, {self.n}), dtype=np.float64)"


@dataclass
class SignalImage:
    """Where each signal is for the log, and the sizes of SIG and SIGB."""

    n_real: int = 0
    n_bool: int = 0
    address: dict[str, tuple[int, int]] = field(default_factory=dict)  # name -> (source, index)
    scalars: list[tuple[str, str]] = field(default_factory=list)  # (local, image element)
    blocks: list[RowBlock] = field(default_factory=list)  # sources 2, 3, ...
    # instance count -> (array, SIG or SIGB, index of instance 0) of each copied array
    copied: dict[int, list[tuple[str, str, int]]] = field(default_factory=dict)

    def add_scalar(self, name: str, local: str, boolean: bool) -> None:
        if boolean:
            index, self.n_bool = self.n_bool, self.n_bool + 1
            self.scalars.append((local, f"SIGB[{index}]"))
        else:
            index, self.n_real = self.n_real, self.n_real + 1
            self.scalars.append((local, f"SIG[{index}]"))
        self.address[name] = (BOOL_SOURCE if boolean else REAL_SOURCE, index)

    def add_copied(self, names: list[str], array: str, boolean: bool) -> None:
        """A template's signal in an array of its own (a boolean one), instance by instance
        (`names`): copied at logged frames, in one loop per instance count."""
        target = "SIGB" if boolean else "SIG"
        first = self.n_bool if boolean else self.n_real
        for p, name in enumerate(names):
            self.address[name] = (BOOL_SOURCE if boolean else REAL_SOURCE, first + p)
        if boolean:
            self.n_bool += len(names)
        else:
            self.n_real += len(names)
        self.copied.setdefault(len(names), []).append((array, target, first))

    def add_looped(self, names: list[str], block: RowBlock, row: int) -> None:
        """The instances (`names`) of a template's signal, in `row` of `block`."""
        source = 2 + self.blocks.index(block)
        for p, name in enumerate(names):
            self.address[name] = (source, row * block.n + p)

    def copies(self) -> list[str]:
        """The lines that store the scalar signals, and the copied arrays, into SIG and SIGB
        (`i`: the loop variable)."""
        lines = [f"{element} = {local}" for local, element in self.scalars]
        for n, arrays in self.copied.items():
            lines.append(f"for i in range({n}):")
            lines += [f"    {target}[{first} + i] = {array}[i]" for array, target, first in arrays]
        return lines

    def gather(self) -> list[str]:
        """The lines that fill row n_log of LOG from the addresses in LI."""
        reads = [("SIG[a]", False), ("SIGB[a]", True)]
        reads += [(f"{b.name}[a // {b.n}, a % {b.n}]", False) for b in self.blocks]
        lines = ["for j in range(LI.shape[0]):", "    w = LI[j, 0]", "    a = LI[j, 1]"]
        for w, (read, boolean) in enumerate(reads):
            value = f"1.0 if {read} else 0.0" if boolean else read
            lines += [f"    {'if' if w == 0 else 'elif'} w == {w}:",
                      f"        LOG[n_log, j + 1] = {value}"]
        return lines


def log_addresses(image: SignalImage, names: list[str]) -> list[tuple[int, int]]:
    """The (source, index) of each logged signal, in log order (the rows of LI)."""
    return [image.address[name] for name in names]
