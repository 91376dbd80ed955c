"""A part of a system as a function of its own: one frame per call, through its address.

The generated `part(k, ctx, mode)` is numba's `cfunc` (a C function, cached beside its module
like a kernel): the system's loop (runtime/parts.py) calls it once per frame, so numba compiles
each part alone and an edited controller does not compile the engine again (docs/design.md,
"Parts compiled on their own"). Its code is a merged kernel's, phase for phase (module.py): the
same emitters write the initial states, the frame and the safe outputs. What differs is where
the values live between frames. In a kernel they are locals of its loop; here a call is one
frame, so every value the frame reads from the frame before (a state, a held task output, a
task's flags) is loaded from memory at entry and stored at exit (`carried`), and every array is
memory the caller allocated, given by address in the context (part_abi.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..blocks.io import IMAGE_SIZE
from ..fmi.instance import ADDRESSES
from ..ir import DiagramIR, IExpr, Schedule, render
from ..ir.names import split_part, with_part
from ..passes.merge import rename_expr
from ..runtime.part_abi import ARRAYS, CTX, FRAME, INIT, RESUME, SAFE
from .emitter import Emitter, safe_comment
from .hooks import COMPLETED, KernelHooks
from .image import SignalImage
from .lanes import LoopVectorizer
from .layout import Symbol
from .module import FmuSlot, StateCheck, _Gen, _helper_imports
from .stores import resolve_stores

__all__ = ["PART_HOOKS", "PartGenerator", "PartModule", "SystemModule", "generate_part"]

# A part has no hooks: the system's loop tests the stop flag (runtime/parts.py).
PART_HOOKS = KernelHooks(backend="sim")

_POINTER = {"f8": "f8ptr_", "i8": "i8ptr_", "u8": "u8ptr_", "b1": "b1ptr_"}


@dataclass
class PartModule:
    """The generated module of one part, and what its caller must allocate."""

    source: str
    slots: list[IExpr]
    table_data: np.ndarray
    int_data: np.ndarray
    image: SignalImage
    checks: list[StateCheck]
    arrays: list[Symbol]  # the part's own arrays, in the order of their addresses in ctx
    carried: dict[str, int] = field(default_factory=dict)  # dtype -> values carried
    fmus: list[FmuSlot] = field(default_factory=list)  # (as a kernel's: codegen/module.py)
    fmu_refs: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.uint32))


@dataclass
class SystemModule:
    """The modules of a system's parts, in bus order, and what they share: one parameter
    vector, one CHK (each part's slots and checks after the previous part's), the links.
    The segments of one diagram (codegen/segments.py) are parts too: their names have no
    prefix, `owners` says which segment computes each signal, and they share the values that
    cross from one to the next (`cross_size` of them)."""

    parts: list[tuple[str, PartModule]]  # (prefix, module); a segment's prefix is ""
    links: list[tuple[int, int]]  # (input slot, output slot), as DiagramIR.links
    owners: dict[str, int] | None = None  # a diagram's segments: signal -> its segment
    cross_size: int = 0
    # a diagram's segments: each check's place in the one kernel's order (its fault names the
    # first failed check in that order, not in the segments')
    check_ranks: list[tuple[int, int]] | None = None
    slots: list[IExpr] = field(init=False)  # every part's, its names with the part's prefix
    checks: list[StateCheck] = field(init=False)
    slot_offsets: list[int] = field(init=False)
    check_offsets: list[int] = field(init=False)
    profile: list = field(default_factory=list)  # (a system of parts is not instrumented)

    def __post_init__(self) -> None:
        self._prefixes = [prefix for prefix, _ in self.parts]
        self.slots, self.checks, self.slot_offsets, self.check_offsets = [], [], [], []
        for prefix, module in self.parts:
            self.slot_offsets.append(len(self.slots))
            self.check_offsets.append(len(self.checks))
            self.slots += [rename_expr(e, lambda n, p=prefix: _named(p, n))
                           for e in module.slots]
            self.checks += [StateCheck(_named(prefix, c.node), c.kind, c.what, c.span)
                            for c in module.checks]

    @property
    def segments(self) -> int:
        """How many segments of one diagram these parts are (0: a system's parts)."""
        return len(self.parts) if self.owners is not None else 0

    bus_size = IMAGE_SIZE  # what a part sees of each I/O image: its one bus

    def image_offset(self, p: int) -> int:
        """Where part p's bus begins in the I/O images (elements): a system's part p is on bus
        p (merge.py), a diagram's segments on the diagram's one bus. A part's code addresses
        its own bus only (the loop hands it that region of the images, `bus_size` long), so
        its text is the same on any bus."""
        return 0 if self.owners is not None else p * IMAGE_SIZE

    def first_fault(self, failed: list[int]) -> int:
        """Of the checks that `failed` (CHK's indices), the one a fault names."""
        ranks = self.check_ranks
        return failed[0] if ranks is None else min(failed, key=ranks.__getitem__)

    @property
    def labels(self) -> list[str]:
        """What each part is called in messages: its prefix, or a segment's number."""
        if self.owners is not None:
            if len(self.parts) == 1:
                return ["the diagram"]
            return [f"segment {p + 1} of {len(self.parts)}" for p in range(len(self.parts))]
        return list(self._prefixes)

    def part_of(self, name: str) -> int:
        """The part that computes signal `name` (the program's name)."""
        if self.owners is not None:
            return self.owners[name]
        return self._prefixes.index(split_part(name)[0])

    @property
    def source(self) -> str:
        """Every part's module, one after the other (`Program.source` of a system)."""
        return "\n\n".join(module.source for _, module in self.parts)

    def log_addresses(self, names: list[str]) -> list[np.ndarray]:
        """Each part's LI: (column, source, index) of each logged signal that is the part's."""
        rows: list[list[tuple[int, int, int]]] = [[] for _ in self.parts]
        for column, name in enumerate(names, start=1):
            p = self.part_of(name)
            local = name if self.owners is not None else split_part(name)[1]
            rows[p].append((column, *self.parts[p][1].image.address[local]))
        return [np.array(r, dtype=np.int64).reshape(-1, 3) for r in rows]


def _named(prefix: str, name: str) -> str:
    """A part's name as the program's: with the part's prefix (a segment has none)."""
    return with_part(prefix, name) if prefix else name


class PartGenerator(_Gen):
    # A fault ends the call (the run stops: the values it would carry are not needed).
    leave_frame = "return status"
    logged = "log_now"  # (the loop says which frames are logged: C[CTX["log_now"]])
    # The loop that calls the parts writes every part's outputs safe after a fault, as a
    # kernel does after the frame's outputs went out (runtime/parts.py; on the hardware
    # backend, after this frame's datagram: backends/hw/parts_loop.py).
    safe_on_fault = False
    cross_size = 0  # the values crossing between a diagram's segments (codegen/segments.py)

    @property
    def what(self) -> str:
        """What the module's banner says it is."""
        # (a system's part and the same diagram compiled alone as one part are the same text,
        # so they share one entry of the cache: codegen/segments.py, generate_whole)
        return f"diagram '{self.ir.name}' as a part"

    def log(self, e: Emitter) -> None:
        # The loop writes the time column and counts the rows; the part fills its own columns.
        e("# ---- log (signals at t_k): the image, then this part's logged columns from it",
          f"if {self.logged}:")
        with e.indent():
            e(*self.layout.image.copies())
            e(*self.layout.image.gather(columns=True))

    def generate_part(self) -> PartModule:
        self.slots.read_in_place = True
        self._place_tables()
        self._place_fmus()
        lay = self.layout
        self.declare_values()
        arrays = [a for a in lay.arrays() if isinstance(a, Symbol)]
        init = Emitter()
        self.initial_states(init)
        frame = Emitter()
        self.frame(frame)
        safe = Emitter()
        self.safe_outputs(safe)
        resumed = Emitter()
        self.retune(resumed)
        resolve_stores([init, frame, safe, resumed], self.logged)
        if self.lanes:
            lanes = LoopVectorizer(lay.symbols)
            for em in (init, frame, safe, resumed):
                em.lines = lanes.lines(em.lines)
        by_dtype = self.carried(init.text(), frame.text() + safe.text() + resumed.text())

        e = Emitter()
        e(*self.banner(self.what),
          "import math", "", "import numpy as np", "from numba import carray, cfunc, types", "",
          *_helper_imports(init.text() + frame.text() + safe.text() + resumed.text()),
          "from blockc.runtime.parts import b1ptr_, f8ptr_, i8ptr_, u4ptr_, u8ptr_",
          "from blockc.runtime.pipeline import KernelPipeline", "", "",
          "@cfunc(types.int64(types.int64, types.int64, types.int64), cache=True, "
          + self.compiler_options(),
          "def part(k, ctx, mode):")
        with e.indent():
            e(f'"""Mode {FRAME}: run frame k, return the status ({COMPLETED}, or 0: a checked '
              "state became non-finite,",
              f"its value in CHK). Mode {INIT}: the initial states. Mode {SAFE}: the outputs to "
              f"their safe values. Mode {RESUME}: a run goes on (the states that follow the "
              "parameters).",
              "ctx holds the addresses and sizes of runtime/part_abi.py's CTX, then the "
              'addresses of the part\'s arrays."""')
            self._views(e, arrays, by_dtype)
            # (a part reads each parameter where it uses it: numba compiles fewer locals)
            e(*(f"# P[{i}] = {safe_comment(render(self.slots.exprs[i]))}"
                for i in self.slots.scalar_slots()))
            self._arrays(e, arrays)
            e(f"if mode == {INIT}:")
            with e.indent():
                e(*init.lines)
                self.carry(e, by_dtype, store=True)
                e(f"return {COMPLETED}")
            self.carry(e, by_dtype, store=False)
            e(f"if mode != {FRAME}:  # (one test a frame for the modes that are not one)")
            with e.indent():
                e(f"if mode == {SAFE}:")
                with e.indent():
                    e(*safe.lines)
                    e(f"return {COMPLETED}")
                e(f"# mode {RESUME}")
                e(*resumed.lines)
                self.carry(e, by_dtype, store=True)
                e(f"return {COMPLETED}")
            e(f"status = {COMPLETED}", f"n_log = C[{CTX['n_log']}]",
              f"log_now = C[{CTX['log_now']}] != 0")
            e(*frame.lines)
            self.carry(e, by_dtype, store=True)
            e("return status")
        data = np.concatenate(self.tables) if self.tables else np.zeros(1)
        ints = np.array(self.ints.values or [0], dtype=np.int64)
        return PartModule(e.text(), list(self.slots.exprs), data, ints, lay.image, self._checks,
                          arrays, {d: len(v) for d, v in by_dtype.items()}, self.fmus,
                          self.fmu_refs)

    def _views(self, e: Emitter, arrays: list[Symbol], by_dtype: dict[str, list[str]]) -> None:
        """The context, and the arrays every part has, as views of the caller's memory."""
        def at(name: str) -> str:
            return f"C[{CTX[name]}]"
        n_checks = max(1, len(self._checks))
        e(f"C = carray(i8ptr_(ctx), ({ARRAYS + len(arrays)},))",
          f"P = carray(f8ptr_({at('P')}), ({max(1, len(self.slots.exprs))},))",
          f"TD = carray(f8ptr_({at('TD')}), ({max(1, self.table_len)},))",
          f"TI = carray(i8ptr_({at('TI')}), ({max(1, len(self.ints.values))},))",
          f"SIG = carray(f8ptr_({at('SIG')}), ({max(1, self.layout.image.size)},))",
          f"IN = carray(f8ptr_({at('IN')}), ({at('image_size')},))",
          f"OUT = carray(f8ptr_({at('OUT')}), ({at('image_size')},))",
          f"LOG = carray(f8ptr_({at('LOG')}), ({at('log_rows')}, {at('log_columns')}))",
          f"LI = carray(i8ptr_({at('LI')}), ({at('log_signals')}, 3))",
          f"CHK = carray(f8ptr_({at('CHK')}), ({n_checks},))",
          f"h = carray(f8ptr_({at('H')}), (1,))[0]")
        if self.fmus:  # (the FMU instances of this part: blocks/fmu.py)
            e(f"FMA = carray(i8ptr_({at('FMA')}), ({len(self.fmus)}, {len(ADDRESSES)}))",
              f"FMV = carray(f8ptr_({at('FMV')}), ({len(self.fmu_refs)},))",
              f"FMR = carray(u4ptr_({at('FMR')}), ({len(self.fmu_refs)},))")
        for dtype, names in by_dtype.items():
            if names:
                e(f"X{dtype} = carray({_POINTER[dtype]}({at('X' + dtype)}), ({len(names)},))")
        if self.cross_size:
            e(f"XS = carray(f8ptr_({at('XS')}), ({self.cross_size},))")

    def _arrays(self, e: Emitter, arrays: list[Symbol]) -> None:
        """The part's arrays as views of the caller's memory, then the rows of the blocks."""
        if not arrays:
            return
        e("# ---- arrays: buffers, and the values of replicated subsystems (one per instance)")
        index = {a.name: ARRAYS + j for j, a in enumerate(arrays)}
        for a in self.layout.arrays():
            if isinstance(a, Symbol):
                shape = f"({a.shape[0]},)" if len(a.shape) == 1 else str(a.shape)
                e(f"{a.name} = carray({_POINTER[a.dtype]}(C[{index[a.name]}]), {shape})")
            else:
                e(a)


def generate_part(ir: DiagramIR, sched: Schedule, check_all: bool = False,
                  fast_math: bool = False, lanes: bool = True) -> PartModule:
    """The module of one part of a system (its I/O blocks already on its own bus)."""
    # (a part is not sampled: a live run is of one diagram's kernel, for now)
    return PartGenerator(ir, sched, PART_HOOKS, check_all, False, fast_math,
                         sampling=False, lanes=lanes).generate_part()
