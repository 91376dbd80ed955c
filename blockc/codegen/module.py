"""The generated module: one `run` function holding the whole fixed-step loop.

Signals, states and parameters are locals of `run` (numba keeps them in registers); the frame is
straight-line code in schedule order, except that the templates of a replicated subsystem run in
a loop over its instances (`layout.py`). See docs/semantics.md for the phases emitted here.
"""

from __future__ import annotations

import ast
import re
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..errors import Span
from ..ir import DiagramIR, IExpr, Node, Schedule, render
from ..runtime import HELPERS
from ..runtime.part_abi import CARRIED_DTYPES
from ..runtime.sampling import APPLIED, CONTROL, IN_CALL, SEEN, STAGED
from ..version import __version__, build_id
from .emitter import Emitter, safe_comment
from .exprs import IntTable, SlotTable
from .hooks import COMPLETED, SIM_HOOKS, KernelHooks
from .image import SignalImage
from .lanes import LOOP_MARK, LoopVectorizer
from .layout import Layout, Loop, Symbol
from .methods import ContinuousUpdate
from .profile import PROFILE_ARGS, Profiler, Section
from .sampling import SampleEvent, sample_events, sampling_lines
from .stores import STORE_MARK, resolve_stores

__all__ = ["FAST_MATH", "FmuSlot", "GeneratedModule", "KERNEL_ARGS", "StateCheck",
           "fast_math_literal", "fixed_while_running", "generate"]

# The kernel's parameters every backend gives it (a backend's own come after: KernelHooks.args).
# An opt-in kernel of looser arithmetic (docs/semantics.md, "Fast math"): the compiler may
# reassociate sums and products, contract a multiply and an add into one rounding, use
# reciprocals and faster library functions, and ignore the sign of zero. Not "nnan" or "ninf":
# the finiteness check must still see a NaN.
FAST_MATH = frozenset({"afn", "arcp", "contract", "nsz", "reassoc"})


def fast_math_literal() -> str:
    """FAST_MATH as the set literal of the kernel's decorator (numba takes a set, not a list)."""
    return "{" + ", ".join(repr(flag) for flag in sorted(FAST_MATH)) + "}"


# k0 is the first frame of the call, n_frames the frame it ends before: a run in several calls
# (Program.run with out=, its log written as it goes) resumes at k0 > 0 from the values the
# previous call left in the X arrays, one per dtype (`_Gen.carry`).
# FMA, FMV and FMR are the FMU instances' addresses (a row each), values and value references
# (blocks/fmu.py; one element each in a kernel without FMUs).
# DQ and DR are what a live run's master samples and where the kernel puts the samples
# (runtime/sampling.py; DQ[0] == 0 in a run without one).
KERNEL_ARGS = ("P", "TD", "TI", "h", "k0", "n_frames", "decim", "LOG", "LI", "SIG", "IN", "OUT",
               "CHK", *(f"X{dtype}" for dtype in CARRIED_DTYPES), "FMA", "FMV", "FMR", "DQ",
               "DR")


@dataclass(frozen=True)
class FmuSlot:
    """One FMU instance of a kernel: its row of FMA, where its inputs and outputs lie in FMV
    (and their value references in FMR), and the parameters it is instantiated with."""

    node: str
    path: str
    row: int
    in_at: int
    n_in: int
    out_at: int
    n_out: int
    params: tuple[tuple[str, str], ...]  # (the FMU's variable, the diagram's parameter)
    span: Span
    fixed_step: float | None = None  # FMI 3.0's fixedInternalStepSize
    interface: str = "co-simulation"
    # model exchange: where its states, event indicators (now, then at the previous frame
    # time), its scratch and next time event (blocks/fmu_exchange.py) and why it failed lie
    x_at: int = -1
    nx: int = 0
    z_at: int = -1
    nz: int = 0
    info_at: int = -1
    why_at: int = -1  # (why the kernel stopped calling it: blocks/fmu.py, fmu_exchange.py)
    outputs: tuple[str, ...] = ()  # the FMU's variables, in FMV's order
    out_kinds: tuple[str, ...] = ()  # real, integer, boolean: each of `outputs`'


@dataclass(frozen=True)
class StateCheck:
    """One finiteness check after the update phase: which block's state it guards."""

    node: str
    kind: str
    what: str
    span: Span


@dataclass
class GeneratedModule:
    source: str
    slots: list[IExpr]
    table_data: np.ndarray
    int_data: np.ndarray  # TI: table offsets and lengths, per-instance integers (int64)
    image: SignalImage  # where the log (LI) reads each signal: SIG or a row block
    checks: list[StateCheck] = field(default_factory=list)
    profile: list[Section] = field(default_factory=list)  # a profiled kernel's sections
    carried: dict[str, int] = field(default_factory=dict)  # dtype -> length of its X array
    fmus: list[FmuSlot] = field(default_factory=list)
    fmu_refs: np.ndarray = field(default_factory=lambda: np.zeros(1, dtype=np.uint32))  # FMR
    events: list[SampleEvent] = field(default_factory=list)  # what samples bind to (DQ's)
    countdown_at: int = 0  # the decimation's countdown: its place in the carried Xi8


def fixed_while_running(ir: DiagramIR, generated: GeneratedModule) -> set[str]:
    """The parameters a running kernel cannot take (a live write of one is refused, and the
    A2L says READ_ONLY): a structural one (it shapes the code: another compile) and an FMU's
    (the FMU took it when it was made)."""
    return ir.structural | {param for slot in generated.fmus for _, param in slot.params}


LinesOf = Callable[[Node], list[str]]
_RELOAD = "# (the parameter locals, loaded again)"  # (spliced in when the slots are known)


class _Gen:
    leave_frame = "break"  # how the frame's code stops the run on a fault: out of the loop
    logged = "countdown == 0"  # the condition of a frame that is logged
    safe_on_fault = True  # a fault writes the outputs safe here (not in a part: its caller does)

    def __init__(self, ir: DiagramIR, sched: Schedule, hooks: KernelHooks,
                 check_all: bool = False, profile: bool = False, fast_math: bool = False,
                 sampling: bool = False, lanes: bool = True):
        self.ir = ir
        self.lanes = lanes  # a for loop's body vectorized where it can be (codegen/lanes.py)
        # the samples and staged writes of a live run: only in a served kernel (they are a
        # third of a small kernel's compile)
        self.sampling = sampling
        self.fast_math = fast_math  # the kernel compiled with FAST_MATH's flags
        self.prof = Profiler() if profile else None  # an instrumented kernel (codegen/profile)
        self.prof_phase = ""  # the phase being emitted, for its marks ("": before the loop)
        self.check_all = check_all  # every real signal checked finite, not only the states
        self.hooks = hooks
        self.sched = sched
        self.slots = SlotTable()
        self.ints = IntTable()
        self.layout = Layout(ir, sched, self.slots, self.ints)
        self.tables: list[np.ndarray] = []
        self.table_len = 0
        self.event_tasks = {t.event: t.id for t in ir.tasks if t.kind == "event"}
        self.items = self.layout.items(sched.order)
        self._checks: list[StateCheck] = []
        self.cont = ContinuousUpdate(self.layout, self.items, self.phase, self.comment)

    def _place_tables(self) -> None:
        for node in self.ir.nodes:
            table = node.statics.get("table")
            if table is not None:
                node.statics["table_offset"] = self.table_len
                node.statics["table_lengths"] = [len(arr) for arr in table]
                for arr in table:
                    self.tables.append(np.asarray(arr, dtype=np.float64))
                    self.table_len += len(arr)

    def _place_fmus(self) -> None:
        """Each FMU instance's row, and its inputs' then outputs' places in FMV and FMR (then a
        model-exchange FMU's states, derivatives, event indicators, scratch and why)."""
        self.fmus: list[FmuSlot] = []
        refs: list[int] = []
        out_at: dict[str, int] = {}
        placed: dict[str, dict] = {}
        for node in self.ir.nodes:
            if node.kind not in ("FMU", "FMU_ME"):
                continue
            st = node.statics
            n_in, n_out = len(st["fmu_inputs"]), len(st["fmu_outputs"])
            at = {"fmu_row": len(self.fmus), "fmu_in_at": len(refs),
                  "fmu_out_at": len(refs) + n_in}
            refs += st["fmu_in_refs"] + st["fmu_out_refs"]
            if node.kind == "FMU":
                if st["fmi_version"] == "3.0":  # (two slots of FMV for what fmi3DoStep says)
                    refs += [0, 0]
                at["fmu_why_at"] = len(refs)
                refs.append(0)
            else:
                nx, nz = st["fmu_nx"], st["fmu_nz"]
                for key, size in (("x", nx), ("dx", nx), ("z", 2 * nz), ("info", 6),
                                  ("why", 1), ("applied", n_in), ("fresh", 1)):
                    at[f"fmu_{key}_at"] = len(refs)
                    refs += [0] * size
            st |= at
            placed[node.name] = at
            out_at[node.name] = st["fmu_out_at"]
            self.fmus.append(FmuSlot(
                node.name, st["fmu_path"], st["fmu_row"], st["fmu_in_at"], n_in,
                st["fmu_out_at"], n_out,
                tuple((v, f"{node.name}.{v}") for v in st["fmu_params"]), node.span,
                st["fmu_fixed_step"], st["fmu_interface"],
                *((at["fmu_x_at"], st["fmu_nx"], at["fmu_z_at"], st["fmu_nz"],
                   at["fmu_info_at"]) if node.kind == "FMU_ME" else (-1, 0, -1, 0, -1)),
                at["fmu_why_at"], tuple(st["fmu_outputs"]), tuple(st["fmu_out_kinds"])))
        for node in self.ir.nodes:
            instance = node.name.rpartition(".")[0]  # (`<instance>.<output>`, its node's)
            if node.kind in ("FMU_OUT", "FMU_ME_OUT"):
                node.statics["fmu_at"] = out_at[instance] + node.statics["fmu_output"]
            elif node.kind == "FMU_ME_IN":
                node.statics |= placed[instance]
        self.fmu_refs = np.array(refs or [0], dtype=np.uint32)

    # ---- emission of node code, phase by phase
    def comment(self, e: Emitter, node: Node) -> None:
        # Line and column, and the (validated) name of the defining diagram or subsystem: never a
        # file name, which is text a user chose.
        where = f"{node.kind} @ {node.defined_in}:{node.span.line}:{node.span.col}"
        e("# " + safe_comment(f"{node.text or node.name}    [{where}]"))

    def phase(self, e: Emitter, items: list[Node | Loop], lines_of: LinesOf,
              outputs: bool = False, guard: bool = True, local: bool = False) -> None:
        """Emit each item's lines in order (`Layout.items`: a node, or a `Loop`): a replica's
        templates inside one loop over its instances, a task's nodes under its firing flag."""
        run: list[tuple[Node, list[str]]] = []
        for item in items:
            if isinstance(item, Loop):
                self.guarded(e, run, outputs, guard)
                run = []
                body = self.loop_body(item, lines_of, outputs or local, outputs)
                if any(lines for _, lines in body):
                    e(f"for i in range({item.group.n}):  {LOOP_MARK}")
                    with e.indent():
                        self.guarded(e, body, outputs, guard)
            else:
                run.append((item, lines_of(item)))
        self.guarded(e, run, outputs, guard)

    def loop_body(self, item: Loop, lines_of: LinesOf, local: bool,
                  outputs: bool = False) -> list[tuple[Node, list[str]]]:
        """The templates' lines for one iteration; with `local` (the outputs phase, a
        Runge-Kutta stage), each output is computed into a local and stored to its array once.
        The store is marked with the phase (`resolve_stores`), except in a served kernel, whose
        samples read any array at any frame."""
        lay = self.layout
        body = []
        lay.local_outs = local
        mark = "" if self.sampling else STORE_MARK.format(phase="logged" if outputs else "stage")
        try:
            for node in item.nodes:
                lines = lines_of(node)
                if lay.local_out(node) and lines:
                    lines = [*lines, f"s{node.id}[i] = o{node.id}{mark}"]
                    lay.exprs.local_each[node.name] = f"o{node.id}"
                body.append((node, lines))
        finally:
            lay.local_outs = False
            lay.exprs.local_each = {}
        return body

    def guarded(self, e: Emitter, items: list[tuple[Node, list[str]]], outputs: bool,
                guard: bool = True) -> None:
        """Emit node code in order; the code of a task's nodes runs only when the task fires
        (`guard`: not the initial states and safe outputs, which are set once)."""
        lay = self.layout
        current: int | None = None
        for node, lines in items:
            if not lines:
                continue
            if guard and node.task != current:
                if current is not None:
                    e.level -= 1
                if node.task is not None:
                    e(f"if {lay.task_var('fire', node.task)}:")
                    e.level += 1
                current = node.task
            self.comment(e, node)
            e(*lines)
            if self.prof is not None and self.prof_phase:  # (not in the code before frame 0)
                group = self.layout.group_of.get(node.id)
                if self.prof_phase == "update":
                    out = None
                elif self.layout.loop_local(node):
                    # (a loop's outputs and stages: the iteration's local, so that the mark does
                    # not read the row, which would keep the row's store: codegen/stores.py)
                    out = f"o{node.id}"
                else:
                    out = self.layout.output_var(node)
                self.prof.block(e, self.prof_phase, node, group.n if group is not None else 0,
                                out)
            task = self.event_tasks.get(node.name)
            if task is not None and outputs:
                ev = f"s{node.id}[i]" if lay.looped(node) else f"s{node.id}"
                fire, tev, hev, tlast = (lay.task_var(v, task)
                                         for v in ("fire", "tev", "hev", "tlast"))
                e(f"{fire} = {ev} >= 0.0",
                  f"if {fire}:",
                  f"    {tev} = t - (1.0 - {ev}) * h  # when the event happened",
                  f"    {hev} = {tev} - {tlast}",
                  f"    {tlast} = {tev}")
        if current is not None:
            e.level -= 1

    def outputs_of(self, t: str = "t") -> LinesOf:
        return lambda node: self.layout.lines(node, lambda c: node.block.emit_output(node, c), t)

    # ---- finiteness checks
    def checks(self) -> tuple[list[str], list[tuple[int, list[str]]], list[StateCheck]]:
        """Scalar check expressions, per-replica template checks (loop count, expressions per
        instance), and what each element of CHK guards (scalars first, then each replica's
        instances in order)."""
        lay = self.layout
        scalar: list[str] = []
        info: list[StateCheck] = []
        looped: list[tuple[int, list[str]]] = []
        looped_info: list[StateCheck] = []
        for item in self.items:
            nodes = item.nodes if isinstance(item, Loop) else [item]
            exprs_of = []
            for node in nodes:
                states = node.block.states(node)
                what = states[0].what if states else "state"
                c = lay.ctx(node)
                exprs = []
                for check in node.block.finite_checks(node, c):  # (an expression, or one
                    if isinstance(check, tuple):  # with what it guards)
                        exprs_of.append((node, check[1], [check[0]]))
                    else:
                        exprs.append(check)
                assert not c.prelude, f"{node.kind}: a finiteness check reads a deep input"
                exprs_of.append((node, what, exprs))
                if self.checks_output(node):
                    exprs_of.append((node, "output", [c.out]))
            if isinstance(item, Loop):
                exprs = [x for _, _, xs in exprs_of for x in xs]
                if not exprs:
                    continue
                looped.append((item.group.n, exprs))
                for p in range(item.group.n):
                    for node, what, xs in exprs_of:
                        member = self.ir.nodes[item.group.members[node.id][p]]
                        looped_info += [StateCheck(member.name, node.kind, what, node.span)
                                        for _ in xs]
            else:
                for node, what, xs in exprs_of:
                    scalar += xs
                    info += [StateCheck(node.name, node.kind, what, node.span) for _ in xs]
        return scalar, looped, info + looped_info

    def checks_output(self, node: Node) -> bool:
        """Whether `node`'s output is checked finite each frame (`--check-finite all`)."""
        return self.check_all and self.sched.types[node.name] == "real"

    def emit_checks(self, e: Emitter) -> None:
        scalar, looped, self._checks = self.checks()
        if not scalar and not looped:
            return
        # x*0.0 is 0 for a finite x and nan otherwise: one sum tells whether every state is
        # finite without a branch per state (branches are what makes numba's compile time grow
        # faster than the code). Which one failed is found after the run.
        e("# ---- a non-finite state stops the run (the log so far is kept)")
        terms = [f"{x} * 0.0" for x in scalar]
        parts = [" + ".join(terms[i:i + 32]) for i in range(0, len(terms), 32)]
        names = []
        for i, part in enumerate(parts):
            e(f"chk{i} = {part}")
            names.append(f"chk{i}")
        for j, (n, exprs) in enumerate(looped):
            e(f"chkr{j} = 0.0", f"for i in range({n}):")
            e(f"    chkr{j} = chkr{j} + " + " + ".join(f"{x} * 0.0" for x in exprs))
            names.append(f"chkr{j}")
        e(f"if {' + '.join(names)} != 0.0:")
        with e.indent():
            for i, x in enumerate(scalar):
                e(f"CHK[{i}] = {x}")
            base = len(scalar)
            for n, exprs in looped:
                m = len(exprs)
                e(f"for i in range({n}):")
                for j, x in enumerate(exprs):
                    e(f"    CHK[{base} + i * {m} + {j}] = {x}")
                base += n * m
            e("status = 0")
            if self.safe_on_fault:
                self.safe_outputs(e)
            e(self.leave_frame)

    def safe_outputs(self, e: Emitter) -> None:
        """Every output to its declared safe value (before a run stops on a fault)."""
        safe = Emitter()
        safe.level = e.level
        self.phase(safe, self.items,
                   lambda node: self.layout.lines(node, lambda c: node.block.emit_safe(node, c)),
                   guard=False)
        if safe.lines:
            e("# outputs to their safe values before stopping")
            e.lines += safe.lines

    # ---- the values carried from one frame to the next (a part's call; a kernel's resumption)
    def carried(self, init: str, frame: str) -> dict[str, list[str]]:
        """What the frame reads that the initial code set, by dtype: the values a call must load
        at entry and store at exit, by name. (The generated frame reads nothing it neither sets
        nor gets from the initial code: numba would not type it.)"""
        set_before, _ = _names(init)
        _, read = _names(frame)
        local = {"k", "t", "status", "n_log", "log_now", "h"}
        by_dtype: dict[str, list[str]] = {d: [] for d in CARRIED_DTYPES}
        for name in sorted((set_before & read) - local):
            dtype = self.layout.scalars.get(name)
            if dtype is None:
                raise AssertionError(f"{self.ir.name}: the carried value {name} was never "
                                     "declared (Layout.declare)")
            by_dtype[dtype].append(name)
        return by_dtype

    @staticmethod
    def carry(e: Emitter, by_dtype: dict[str, list[str]], store: bool) -> None:
        """The carried values stored into their arrays (at an exit), or loaded (at entry)."""
        for dtype, names in by_dtype.items():
            for j, name in enumerate(names):
                e(f"X{dtype}[{j}] = {name}" if store else f"{name} = X{dtype}[{j}]")

    def carry_arrays(self, e: Emitter, by_dtype: dict[str, list[str]], store: bool
                     ) -> dict[str, int]:
        """Every array the kernel owns, element by element after the carried scalars of its
        dtype, stored (at exit) or loaded (at entry); the length of each X array. The arrays of
        one shape share one loop (numba's slice assignment, or a loop per array, made the
        engine's compile 40% and 10% slower)."""
        sizes = {dtype: len(names) for dtype, names in by_dtype.items()}
        by_shape: dict[tuple[int, ...], list[str]] = {}
        for a in self.layout.arrays():
            if not isinstance(a, Symbol):
                continue  # (a row of a block: carried with its block)
            at, x = sizes[a.dtype], f"X{a.dtype}"
            if len(a.shape) == 1:
                element, index = f"{a.name}[j]", f"{x}[{at} + j]"
            else:
                element, index = f"{a.name}[j, m]", f"{x}[{at} + j * {a.shape[1]} + m]"
            by_shape.setdefault(a.shape, []).append(f"{index} = {element}" if store else
                                                    f"{element} = {index}")
            sizes[a.dtype] += int(np.prod(a.shape))
        for shape, lines in by_shape.items():
            e(f"for j in range({shape[0]}):")
            if len(shape) == 1:
                e(*(f"    {line}" for line in lines))
            else:
                e(f"    for m in range({shape[1]}):")
                e(*(f"        {line}" for line in lines))
        return sizes

    # ---- the module
    @staticmethod
    def banner(what: str) -> list[str]:
        """The first lines of a generated module: what it is for, and why its name is a hash."""
        return [f"# Generated by blockc {__version__} (build {build_id()}) for {what}. Do not "
                "edit:",
                "# the file name is the hash of this text, which is the compile cache key."]

    def compiler_options(self) -> str:
        """The end of a generated function's decorator: numba's options for every kernel."""
        return ('error_model="numpy", pipeline_class=KernelPipeline'
                + (f", fastmath={fast_math_literal()})" if self.fast_math else ")"))

    @property
    def profile_args(self) -> tuple[str, ...]:
        return PROFILE_ARGS if self.prof is not None else ()

    def generate(self) -> GeneratedModule:
        self._place_tables()
        self._place_fmus()
        body = Emitter()
        with body.indent():
            self.loop(body)
        scalars = [f"p{i} = P[{i}]" for i in self.slots.scalar_slots()]
        body.lines = [line for raw in body.lines for line in (
            [raw[:-len(_RELOAD)] + s for s in scalars or ["pass"]]
            if raw.endswith(_RELOAD) else [raw])]  # (the slots' locals, known only now)
        resolve_stores([body], self.logged)
        if self.lanes:
            body.lines = LoopVectorizer(self.layout.symbols).lines(body.lines)
        hooks = self.hooks
        head = Emitter()
        head(*self.banner(f"diagram '{self.ir.name}'"),
             "import math", "", "import numpy as np", "from numba import njit", "",
             *_helper_imports(body.text()), *hooks.imports,
             "from blockc.runtime.pipeline import KernelPipeline", "",
             f"N_SLOTS = {len(self.slots.exprs)}", f"N_SIG = {self.layout.image.size}", "", "",
             "@njit(cache=True, nogil=True, " + self.compiler_options(),
             f"def run({', '.join((*KERNEL_ARGS, *hooks.args, *self.profile_args))}):")
        with head.indent():
            head('"""Run n_frames frames; return (frames done, rows logged, status).',
                 "",
                 "IN and OUT are the I/O bus images (analog channels in volts, then digital",
                 "lines as 0/1): IN is read by ADC and DIN blocks, OUT written by DAC and DOUT.",
                 "TD holds table data (float64), TI table offsets and other integers (int64).",
                 "SIG is the signal image; LOG's column j + 1 records the signal at address LI[j]",
                 "(codegen/image.py).",
                 f"Status {COMPLETED}: every frame was run; status i >= 0: the checked state i "
                 "(in CHK)",
                 "became non-finite." + (f" {hooks.doc}" if hooks.doc else "") + '"""')
            for i in self.slots.scalar_slots():
                what = safe_comment(render(self.slots.exprs[i]))
                head(f"p{i} = P[{i}]  # {what}")
        data = np.concatenate(self.tables) if self.tables else np.zeros(1)
        ints = np.array(self.ints.values or [0], dtype=np.int64)
        return GeneratedModule(head.text() + body.text(), list(self.slots.exprs), data, ints,
                               self.layout.image, self._checks,
                               self.prof.sections if self.prof is not None else [],
                               self.carried_sizes, self.fmus, self.fmu_refs,
                               [e for group in sample_events(self.ir, self.layout)
                                for e in group.events], self.countdown_at)

    def init(self, e: Emitter) -> Emitter:
        """The arrays (into `e`), and the initial states (returned: the kernel sets them only
        for a run's first call)."""
        self.declare_values()
        arrays = self.layout.allocations()
        if arrays:
            e("# ---- arrays: buffers, and the values of replicated subsystems (one per instance)")
            e(*arrays)
        states = Emitter()
        states.level = e.level + 1
        self.initial_states(states)
        return states

    def declare_values(self) -> None:
        """The values of the tasks and of the integration method, beside the blocks' own."""
        lay = self.layout
        if self.ir.tasks:
            for tid in lay.emitted_tasks():
                shape = (lay.task_group[tid].n,) if lay.task_is_array(tid) else ()
                lay.declare(f"fire{tid}", "b1", shape)
                if self.ir.tasks[tid].kind == "event":
                    for v in ("tev", "tlast", "hev"):
                        lay.declare(f"{v}{tid}", "f8", shape)
        self.cont.declare()

    def initial_states(self, e: Emitter) -> None:
        lay = self.layout
        e("# ---- initial states")
        self.phase(e, self.items,
                   lambda node: lay.lines(node, lambda c: node.block.emit_init(node, c)),
                   guard=False)
        self.cont.init(e)
        if self.ir.tasks:
            e("# ---- tasks: outputs hold their value until the task first runs")
            for item in self.items:
                if not isinstance(item, Loop) and item.task is not None:
                    zero = "False" if self.sched.types[item.name] == "bool" else "0.0"
                    e(f"s{item.id} = {zero}")
            for tid in lay.emitted_tasks():
                task = self.ir.tasks[tid]
                if not lay.task_is_array(tid):  # (arrays start as zeros)
                    e(f"fire{tid} = False")
                    if task.kind == "event":
                        e(f"tev{tid} = 0.0", f"tlast{tid} = 0.0", f"hev{tid} = 0.0")

    def retune(self, e: Emitter) -> None:
        """The states that follow a parameter's value brought to the values in force (Block.
        emit_retune): where a call resumes a run, and where a live write lands."""
        lay = self.layout
        self.phase(e, self.items,
                   lambda node: lay.lines(node, lambda c: node.block.emit_retune(node, c)),
                   guard=False)

    def loop(self, e: Emitter) -> None:
        states = self.init(e)
        states("countdown = 0")
        resumed = Emitter()
        resumed.level = e.level + 1
        self.retune(resumed)
        loop = Emitter()
        loop.level = e.level
        prof = self.prof
        if prof is not None:
            prof.start(loop)
        loop("while k < n_frames:")
        with loop.indent():
            self.frame(loop)
        if self.hooks.finish:
            # however the run ended (not the warm-up call of no frames): outputs safe first
            loop(f"if k > 0 or status != {COMPLETED}:")
            with loop.indent():
                self.safe_outputs(loop)
                loop(*self.hooks.finish)
        self.layout.declare("countdown", "i8", ())  # (the decimation goes on across calls)
        carried = self.carried(states.text(), loop.text() + resumed.text())
        # A run's first call sets the initial states and stores them; every call then loads
        # what it starts from. (Loaded in one place, each value has one definition before the
        # loop: a branch that either sets or loads them made the engine's compile 36% slower.)
        e("if k0 == 0:")
        e.lines += states.lines
        with e.indent():
            self.carry(e, carried, store=True)
        self.carry(e, carried, store=False)
        arrays = Emitter()
        arrays.level = e.level + 1
        self.carry_arrays(arrays, carried, store=False)
        if arrays.lines or resumed.lines:
            e("if k0 > 0:  # a resumed run: the arrays as the previous call left them; the "
              "states that follow the parameters in force")
            e.lines += arrays.lines + resumed.lines
        e("n_log = 0", f"status = {COMPLETED}", "k = k0")
        if self.sampling:
            e(f"DQ[{IN_CALL}] = 1  # (runtime/sampling.py)")
        e.lines += loop.lines
        if self.sampling:
            e(f"DQ[{IN_CALL}] = 0")
        e("# ---- what a resumed call starts from")
        self.carry(e, carried, store=True)
        self.carried_sizes = self.carry_arrays(e, carried, store=True)
        self.countdown_at = carried["i8"].index("countdown")
        e("return k, n_log, status")

    def frame(self, e: Emitter) -> None:
        """One frame, from its time to `k += 1` and the finiteness check (which may `break`)."""
        prof = self.prof
        e("t = k * h")
        e(*self.hooks.frame_start)
        if self.sampling:
            e(f"if DQ[{STAGED}] != 0:  # a live run's parameter write, staged in P[N_SLOTS:]: "
              "it holds from this frame")
            with e.indent():
                e("for j in range(N_SLOTS):", "    P[j] = P[N_SLOTS + j]", _RELOAD)
                self.retune(e)
                e(f"DQ[{APPLIED}] = k", f"DQ[{STAGED}] = 0")
        for tid in self.layout.emitted_tasks():
            task = self.ir.tasks[tid]
            if task.kind == "every":
                e(f"fire{tid} = k >= {task.offset} and "
                  f"(k - {task.offset}) % {task.period} == 0")
        if prof is not None:
            prof.frame_code(e, "frame", "the frame loop, task flags, I/O in")
        e("# ---- outputs phase")
        self.prof_phase = "outputs"
        self.phase(e, self.items, self.outputs_of(), outputs=True)
        self.prof_phase = "stages"
        self.cont.derivatives_at_tk(e)
        if prof is not None:
            prof.frame_code(e, "stages", "integration arithmetic")
        self.log(e)
        if prof is not None:
            prof.frame_code(e, "log", "logging")
        self.prof_phase = "update"
        update = Emitter()
        update.level = e.level
        self.phase(update, self.items,
                   lambda node: self.layout.lines(
                       node, lambda c: node.block.emit_update(node, c)))
        if update.lines:
            e("# ---- discrete update (inputs at t_k)")
            e.lines += update.lines
        self.prof_phase = "stages"
        self.cont.method(e, self.ir.method, self.outputs_of("ts"))
        if prof is not None:
            prof.frame_code(e, "stages", "integration arithmetic")
        if self.ir.links:
            e("# ---- the system's bus: what each part wrote, the other reads next frame")
            e(*(f"IN[{a}] = OUT[{b}]" for a, b in self.ir.links))
        if self.hooks.hold_safe:
            e(f"if {self.hooks.hold_safe}:  # the outputs held safe")
            with e.indent():
                self.safe_outputs(e)
                e("pass")
        e(*self.hooks.frame_end)
        e("k += 1")
        if prof is not None:
            prof.frame_code(e, "frame", "the bus, I/O out")
        self.emit_checks(e)
        if prof is not None:
            prof.frame_code(e, "checks", "the finiteness check")

    def log(self, e: Emitter) -> None:
        image = self.layout.image
        if not self.sampling:
            e("# ---- log (signals at t_k): the image, then the logged columns from it",
              f"if {self.logged}:")
            with e.indent():
                e(*image.copies(), "LOG[n_log, 0] = t", *image.gather())
                e("n_log += 1", "countdown = decim")
            e("countdown -= 1")
            return
        e("# ---- log (signals at t_k): the image, then the logged columns from it; and the",
          "# samples of a live run's master (codegen/sampling.py)",
          f"dq = DQ[{CONTROL}]", f"if {self.logged} or dq != 0:")
        with e.indent():
            e(*image.copies(), f"if {self.logged}:")
            with e.indent():
                e("LOG[n_log, 0] = t", *image.gather())
                e("n_log += 1", "countdown = decim")
            e("if dq != 0:")
            with e.indent():
                e(*sampling_lines(image, sample_events(self.ir, self.layout)))
        e(f"DQ[{SEEN}] = dq", "countdown -= 1")


def generate(ir: DiagramIR, sched: Schedule, hooks: KernelHooks = SIM_HOOKS,
             check_all: bool = False, profile: bool = False,
             fast_math: bool = False, sampling: bool = False,
             lanes: bool = True) -> GeneratedModule:
    """The module of one kernel: `ir` in the order of `sched`, with what the backend it is
    compiled for adds (`hooks`); `check_all` checks every real signal at the end of each
    frame, not only the states; `sampling`, the code of a live run's samples and staged
    writes (a served kernel's: codegen/sampling.py). What it logs is data
    (`image.log_addresses`)."""
    return _Gen(ir, sched, hooks, check_all, profile, fast_math, sampling, lanes).generate()


def _names(code: str) -> tuple[set[str], set[str]]:
    """The names `code` (one block of statements) assigns, and the names it reads anywhere (so
    a value the frame sets before it reads it may be carried too: a few loads and stores more,
    never a value lost); a loop's variable counts as neither (it is set where it is used)."""
    stored: set[str] = set()
    loaded: set[str] = set()
    loop_vars: set[str] = set()
    for node in ast.walk(ast.parse(textwrap.dedent(code))):
        if isinstance(node, ast.For) and isinstance(node.target, ast.Name):
            loop_vars.add(node.target.id)
        elif isinstance(node, ast.Name):
            (stored if isinstance(node.ctx, ast.Store) else loaded).add(node.id)
    return stored - loop_vars, loaded - loop_vars


def _helper_imports(body: str) -> list[str]:
    """The import lines of the runtime helpers `body` calls, one line per runtime module."""
    called = set(re.findall(r"\b([a-z][a-z0-9_]*_)\(", body))
    by_module: dict[str, list[str]] = {}
    for name in sorted(called & set(HELPERS)):
        by_module.setdefault(HELPERS[name], []).append(name)
    return [f"from blockc.runtime.{module} import {', '.join(names)}"
            for module, names in sorted(by_module.items())]
