"""Where every value of the generated frame function lives, and the emit contexts of nodes.

A node outside a loop keeps its signal and states in locals (`s12`, `x12_x`). A replicated
node is emitted once, as its template, inside `for i in range(n):`; its signal and states are
arrays with one element per instance (`s12[i]`, `x12_x[i]`), and code outside the loop reads one
instance's element (`s12[2]`). Numba keeps the locals in registers; the arrays are allocated once
before the run loop.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..blocks.base import EmitContext
from ..ir import BOOL, DiagramIR, Node, Schedule
from ..passes.grouping import Group
from ..passes.typecheck import ExprTyper
from .exprs import HOIST_HEIGHT, ExprCompiler, IntTable, SlotTable
from .image import RowBlock, SignalImage

__all__ = ["Layout", "Loop", "Symbol", "DTYPES"]

BOOL_DTYPE = "b1"

DTYPES = {"f8": "np.float64", "b1": "np.bool_", "i8": "np.int64", "u8": "np.uint64"}


@dataclass(frozen=True)
class Symbol:
    """An array of the frame function, allocated once before the loop: a block's buffer, or a
    signal, state, method or task variable of a replicated subsystem (one element per
    instance). Every other value is a scalar local and needs no declaration."""

    name: str
    dtype: str  # f8 | b1 | i8 | u8
    shape: tuple[int, ...]

    def zeros(self) -> str:
        shape = f"({', '.join(map(str, self.shape))})" if len(self.shape) > 1 else \
            str(self.shape[0])
        return f"np.zeros({shape}, dtype={DTYPES[self.dtype]})"


@dataclass
class Loop:
    """Consecutive templates of one replica, emitted in one loop over its instances."""

    group: Group
    nodes: list[Node]


class Layout:
    def __init__(self, ir: DiagramIR, sched: Schedule, slots: SlotTable, ints: IntTable):
        self.ir = ir
        self.ints = ints
        self.sched = sched
        self.groups: dict[int, Group] = sched.groups
        self.group_of: dict[int, Group] = {}  # node id (any instance) -> its group
        self.template_of: dict[int, int] = {}  # node id -> its template's id
        self.sig_var: dict[str, str] = {}
        array_var: dict[str, str] = {}  # instance 0's signal -> the array of its template
        vectors: dict[tuple[str, ...], str] = {}  # every instance's signal, in order -> array
        for grp in self.groups.values():
            for t, members in grp.members.items():
                names = []
                for p, m in enumerate(members):
                    self.group_of[m] = grp
                    self.template_of[m] = t
                    self.sig_var[ir.nodes[m].name] = f"s{t}[{p}]"
                    names.append(ir.nodes[m].name)
                array_var[names[0]] = f"s{t}"
                vectors[tuple(names)] = f"s{t}"
        for node in ir.nodes:
            self.sig_var.setdefault(node.name, f"s{node.id}")
        # Task ids of a looped replica's instances map to instance 0's (the template task).
        self.task_template: dict[int, int] = {}
        self.task_group: dict[int, Group] = {}
        for grp in self.groups.values():
            for t0, ts in grp.tasks.items():
                self.task_group[t0] = grp
                for t in ts:
                    self.task_template[t] = t0
        self.exprs = ExprCompiler(ExprTyper(sched.types, ir.param_values, memo=True),
                                  self.sig_var, slots, array_var, vectors)
        self.local_outs = False  # emitting outputs inside a loop: outputs go to locals first
        self.symbols: dict[str, Symbol] = {}
        self.scalars: dict[str, str] = {}  # every scalar value declared -> its dtype
        self._arrays: list[Symbol | str] | None = None  # (made once: `arrays`)
        self.image = SignalImage()
        self.looped_signals: dict[str, list[str]] = {}  # template's array -> instances' names
        self.loop_sizes = {grp.n for grp in self.groups.values()}
        for node in ir.nodes:
            emitted = self.emitted(node)
            if emitted is None:
                continue
            grp = self.group_of.get(node.id)
            lead = (grp.n,) if grp is not None else ()
            boolean = sched.types.get(node.name) == BOOL
            if grp is not None:
                self.looped_signals[f"s{node.id}"] = [ir.nodes[m].name
                                                      for m in grp.members[node.id]]
                self.declare(f"s{node.id}", BOOL_DTYPE if boolean else "f8", lead)
            else:
                self.image.add_scalar(node.name, f"s{node.id}")
                self.scalars[f"s{node.id}"] = BOOL_DTYPE if boolean else "f8"
            for st in emitted.block.states(emitted):
                self.declare(self.state_var(emitted, st.key), st.dtype,
                             lead + ((st.size,) if st.size else ()))

    def declare(self, name: str, dtype: str, shape: tuple[int, ...]) -> None:
        """A value of the frame function; it is allocated only if it is an array."""
        if shape:
            self.symbols[name] = Symbol(name, dtype, shape)
        else:
            self.scalars[name] = dtype

    def allocations(self) -> list[str]:
        """The lines that allocate every array, once before the loop (`arrays`)."""
        return [f"{a.name} = {a.zeros()}" if isinstance(a, Symbol) else a for a in self.arrays()]

    def arrays(self) -> list[Symbol | str]:
        """Every array of the frame function, in the order it is made: an array it owns (a
        `Symbol`), or the line that names a row of one. Each one-dimensional real array of a
        replicated subsystem is a row of the block of its length (codegen/image.py), any other
        array its own; the looped signals' places in the image follow (a boolean one is copied
        into SIG with the scalars). The blocks come first, then the others in their order of
        declaration, rows and owned arrays interleaved (image.py says why that order). Made
        once, after every value is declared: it places the looped signals in the image."""
        if self._arrays is not None:
            return self._arrays
        blocks: dict[int, RowBlock] = {}
        row_of: dict[str, tuple[RowBlock, int]] = {}
        for sym in self.symbols.values():
            if len(sym.shape) == 1 and sym.dtype == "f8" and sym.shape[0] in self.loop_sizes:
                n = sym.shape[0]
                if n not in blocks:
                    blocks[n] = RowBlock(f"F{n}", n)
                    self.image.blocks.append(blocks[n])
                row_of[sym.name] = (blocks[n], len(blocks[n].rows))
                blocks[n].rows.append(sym.name)
        out: list[Symbol | str] = [Symbol(block.name, "f8", (len(block.rows), block.n))
                                   for block in blocks.values()]
        for sym in self.symbols.values():  # (in the order of declaration)
            names = self.looped_signals.get(sym.name)
            if sym.name in row_of:
                block, row = row_of[sym.name]
                out.append(f"{sym.name} = {block.name}[{row}]")
                if names is not None:
                    self.image.add_looped(names, block, row)
            else:
                out.append(sym)
                if names is not None:
                    self.image.add_copied(names, sym.name)
        self._arrays = out
        return out

    # ---- what is emitted
    def emitted(self, node: Node) -> Node | None:
        """The node that is emitted for `node`: itself, its template (for instance 0), or None
        (another instance of a looped replica)."""
        grp = self.group_of.get(node.id)
        if grp is None:
            return node
        t = self.template_of[node.id]
        return grp.templates[t] if node.id == t else None

    def items(self, nodes: list[Node]) -> list[Node | Loop]:
        """`nodes` (in schedule order) as emitted: each replica's run of templates one loop."""
        out: list[Node | Loop] = []
        for node in nodes:
            node = self.emitted(node)
            if node is None:
                continue
            grp = self.group_of.get(node.id)
            if grp is None:
                out.append(node)
            elif out and isinstance(out[-1], Loop) and out[-1].group is grp:
                out[-1].nodes.append(node)
            else:
                out.append(Loop(grp, [node]))
        return out

    def looped(self, node: Node) -> bool:
        return node.id in self.group_of

    def task_is_array(self, task: int) -> bool:
        """An event task of a looped replica fires per instance: its flags are arrays."""
        grp = self.task_group.get(task)
        return grp is not None and self.ir.tasks[task].kind == "event"

    def task_var(self, name: str, task: int) -> str:
        return f"{name}{task}[i]" if self.task_is_array(task) else f"{name}{task}"

    def emitted_tasks(self) -> list[int]:
        return [t.id for t in self.ir.tasks if self.task_template.get(t.id, t.id) == t.id]

    # ---- names of one node's values
    @staticmethod
    def state_var(node: Node, key: str) -> str:
        return f"x{node.id}_{key}"

    def ctx(self, node: Node, t: str = "t") -> EmitContext:
        looped = self.looped(node)
        idx = "[i]" if looped else ""
        # Every input is compiled now (its parameter slots are numbered in port order); one
        # nested too deep to be one expression is compiled again, into temporaries computed
        # just before the block's lines, when the block reads it (`EmitContext.prelude`).
        inputs: dict[str, str | Callable[[], str]] = {}
        prelude: list[str] = []
        for p in node.block.ports(node):
            code, height = self.exprs.measured(node.inputs[p.name], p.type)
            inputs[p.name] = code if height < HOIST_HEIGHT else self._hoisted(node, p, prelude)
        params = {name: self.exprs.real(e) for name, e in node.params.items()}
        declared = {st.key for st in node.block.states(node)}

        def state(key: str) -> str:
            if key not in declared:  # a block's bug, caught by every test that compiles it
                raise AssertionError(f"{node.kind} uses state '{key}' that its states() does "
                                     "not declare")
            return self.state_var(node, key) + idx

        def const(key: str) -> str:
            if looped:
                grp = self.group_of[node.id]
                values = [self.ir.nodes[m].block.instance_constants(self.ir.nodes[m])[key]
                          for m in grp.members[node.id]]
                return f"TI[{self.ints.add(values)} + i]"
            # a literal outside loops: a channel number LLVM can fold (a NOISE block's stream key
            # specializes its seeding helper, called once before the loop)
            return str(node.block.instance_constants(node)[key])

        # In an outputs loop a template's output is a local, stored to its array after the
        # block's lines (the generator adds the store): later templates of the same iteration
        # read the local, which LLVM keeps in a register (array elements it would reload).
        out = self.output_var(node)
        c = EmitContext(node, out, inputs, params, state, t, self.step(node), "k", "TD", const)
        c.stage = t != "t"
        c.prelude = prelude
        return c

    def _hoisted(self, node: Node, port, prelude: list[str]) -> Callable[[], str]:
        def compile_port() -> str:
            with self.exprs.hoisting(prelude, f"h{node.id}_"):
                return self.exprs.typed(node.inputs[port.name], port.type)
        return compile_port

    def lines(self, node: Node, emit: Callable[[EmitContext], list[str]], t: str = "t"
              ) -> list[str]:
        """What `emit` writes for `node` (one of its block's emitters), after the temporaries of
        the inputs it read."""
        c = self.ctx(node, t)
        body = emit(c)
        return [*c.prelude, *body]

    def output_var(self, node: Node) -> str:
        """Where a block's lines put its output (in a for loop's body, this instance's)."""
        idx = "[i]" if self.looped(node) else ""
        return f"o{node.id}" if self.local_out(node) else f"s{node.id}{idx}"

    def local_out(self, node: Node) -> bool:
        return self.local_outs and self.loop_local(node)

    def loop_local(self, node: Node) -> bool:
        """In a loop's outputs phase and stages, the node's output is the iteration's local
        (a task's outputs are held in their row between firings)."""
        return self.looped(node) and node.task is None

    def step(self, node: Node) -> str:
        """The time step a node's discrete states advance by: its task's, or the frame."""
        if node.task is None:
            return "h"
        task = self.ir.tasks[node.task]
        if task.kind == "every":
            return f"({task.period} * h)"
        return self.task_var("hev", task.id)

