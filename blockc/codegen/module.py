"""The generated module: one `run` function holding the whole fixed-step loop.

Signals, states and parameters are locals of `run` (numba keeps them in registers); the frame is
straight-line code in schedule order. See docs/semantics.md for the phases emitted here.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..blocks.base import EmitContext
from ..cache import build_id
from ..errors import Span
from ..ir import DiagramIR, IExpr, Node, Schedule
from ..runtime import HELPERS
from ..typecheck import ExprTyper
from .emitter import Emitter, safe_comment
from .exprs import ExprCompiler, SlotTable

__all__ = ["GeneratedModule", "generate", "StateCheck"]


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
    log_names: list[str]
    checks: list[StateCheck] = field(default_factory=list)


class _Gen:
    def __init__(self, ir: DiagramIR, sched: Schedule, log_names: list[str]):
        self.ir = ir
        self.sched = sched
        self.log_names = log_names
        self.slots = SlotTable()
        self.sig_var = {node.name: f"s{node.id}" for node in ir.nodes}
        self.exprs = ExprCompiler(ExprTyper(sched.types, ir.param_values), self.sig_var,
                                  self.slots)
        self.tables: list[np.ndarray] = []
        self.table_len = 0
        self.event_tasks = {t.event: t.id for t in ir.tasks if t.kind == "event"}
        self._phase = ""
        self.cont: list[tuple[Node, str, str]] = []  # (node, state key, variable)
        for node in sched.order:
            for st in node.block.states(node):
                if st.kind == "cont":
                    self.cont.append((node, st.key, self._state_var(node, st.key)))

    # ---- names
    @staticmethod
    def _state_var(node: Node, key: str) -> str:
        return f"x{node.id}_{key}"

    def ctx(self, node: Node, t: str = "t") -> EmitContext:
        inputs = {}
        for p in node.block.ports():
            inputs[p.name] = self.exprs.typed(node.inputs[p.name], p.type)
        params = {name: self.exprs.real(e) for name, e in node.params.items()}
        declared = {st.key for st in node.block.states(node)}

        def state(key: str, n: Node = node) -> str:
            if key not in declared:  # a block's bug, caught by every test that compiles it
                raise AssertionError(f"{n.kind} uses state '{key}' that its states() does not "
                                     "declare")
            return self._state_var(n, key)

        c = EmitContext(node, self.sig_var[node.name], inputs, params, state, t,
                        self._step(node), "k", "TD")
        c.stage = t != "t"
        return c

    def _step(self, node: Node) -> str:
        """The time step a node's discrete states advance by: its task's, or the frame."""
        if node.task is None:
            return "h"
        task = self.ir.tasks[node.task]
        return f"({task.period} * h)" if task.kind == "every" else f"hev{task.id}"

    def guarded(self, e: Emitter, items: list[tuple[Node, list[str]]]) -> None:
        """Emit node code in order; the code of a task's nodes runs only when the task fires."""
        current: int | None = None
        for node, lines in items:
            if not lines:
                continue
            if node.task != current:
                if current is not None:
                    e.level -= 1
                if node.task is not None:
                    e(f"if fire{node.task}:")
                    e.level += 1
                current = node.task
            self.comment(e, node)
            e(*lines)
            task = self.event_tasks.get(node.name)
            if task is not None and self._phase == "outputs":
                ev = self.sig_var[node.name]
                e(f"fire{task} = {ev} >= 0.0",
                  f"if fire{task}:",
                  f"    tev{task} = t - (1.0 - {ev}) * h  # when the event happened",
                  f"    hev{task} = tev{task} - tlast{task}",
                  f"    tlast{task} = tev{task}")
        if current is not None:
            e.level -= 1

    def _place_tables(self) -> None:
        for node in self.ir.nodes:
            table = node.statics.get("table")
            if table is not None:
                node.statics["table_offset"] = self.table_len
                for arr in table:
                    self.tables.append(np.asarray(arr, dtype=np.float64))
                    self.table_len += len(arr)

    # ---- emission
    def comment(self, e: Emitter, node: Node) -> None:
        # Line and column, and the (validated) name of the defining diagram or subsystem: never a
        # file name, which is text a user chose.
        where = f"{node.kind} @ {node.unit}:{node.span.line}:{node.span.col}"
        e("# " + safe_comment(f"{node.text or node.name}    [{where}]"))

    def node_code(self, e: Emitter, node: Node, t: str = "t") -> None:
        self.comment(e, node)
        e(*node.block.emit_output(node, self.ctx(node, t)))

    def node_lines(self, node: Node) -> list[str]:
        return node.block.emit_output(node, self.ctx(node))

    def derivative_lines(self, stage: int) -> list[str]:
        lines = []
        for j, (node, key, _) in enumerate(self.cont):
            expr = node.block.derivatives(node, self.ctx(node))[key]
            lines.append(f"d{j}_{stage} = {expr}")
        return lines

    def set_states(self, e: Emitter, fmt: str) -> None:
        """Assign every continuous state from `fmt` ({x}, {x0}, {d1}.. placeholders), clamped."""
        for j, (node, key, var) in enumerate(self.cont):
            names = {f"d{s}": f"d{j}_{s}" for s in range(1, 5)}
            e(f"{var} = " + fmt.format(x=var, x0=f"x0_{j}", dp=f"dp_{j}", dd=f"dd_{j}",
                                        acc=f"acc_{j}", **names))
            e(*node.block.clamp(node, self.ctx(node), key))

    def stage(self, e: Emitter, ts: str, number: int) -> None:
        e(f"# stage {number}: re-evaluate the continuous path at ts = {ts}")
        e(f"ts = {ts}")
        for node in self.sched.path:
            self.node_code(e, node, "ts")
        e(*self.derivative_lines(number))

    def method(self, e: Emitter) -> None:
        if not self.cont:
            return
        m = self.ir.method
        e(f"# ---- continuous update ({m})")
        if m == "euler":
            self.set_states(e, "{x} + h * {d1}")
        elif m == "ab2":
            e("if k == 0:")
            with e.indent():
                self.set_states(e, "{x} + h * {d1}")
            e("else:")
            with e.indent():
                self.set_states(e, "{x} + h * (1.5 * {d1} - 0.5 * {dp})")
            for j in range(len(self.cont)):
                e(f"dp_{j} = d{j}_1")
        else:
            for j, (_, _, var) in enumerate(self.cont):
                e(f"x0_{j} = {var}")
            if m == "rk2":
                self.set_states(e, "{x0} + h * {d1}")
                self.stage(e, "t + h", 2)
                self.set_states(e, "{x0} + 0.5 * h * ({d1} + {d2})")
            else:
                self.rk4(e)

    def rk4(self, e: Emitter) -> None:
        """Classic RK4 with its three later stages as one loop: the continuous path is emitted
        once, not three times (compile time grows faster than the code). The arithmetic is the
        textbook formula's, term by term: x0 + (c*h)*d for the stages (c = 1/2, 1/2, 1), and
        x0 + h/6*(((d1 + 2*d2) + 2*d3) + d4) for the step."""
        n = len(self.cont)
        for j in range(n):
            e(f"acc_{j} = d{j}_1", f"dd_{j} = d{j}_1")
        e("for stage in range(3):")
        with e.indent():
            e("c = 0.5 if stage < 2 else 1.0", "w = 2.0 if stage < 2 else 1.0")
            self.set_states(e, "{x0} + c * h * {dd}")
            e("# re-evaluate the continuous path at the stage time", "ts = t + c * h")
            for node in self.sched.path:
                self.node_code(e, node, "ts")
            for j, line in enumerate(self.derivative_lines(0)):
                e(line.replace(f"d{j}_0 = ", f"dd_{j} = ", 1))
            for j in range(n):
                e(f"acc_{j} = acc_{j} + w * dd_{j}")
        self.set_states(e, "{x0} + h / 6.0 * {acc}")

    def checks(self) -> list[tuple[str, StateCheck]]:
        out = []
        for node in self.sched.order:
            states = node.block.states(node)
            exprs = node.block.finite_checks(node, self.ctx(node))
            what = states[0].what if states else "state"
            for x in exprs:
                out.append((x, StateCheck(node.name, node.kind, what, node.span)))
        return out

    def generate(self) -> GeneratedModule:
        self._place_tables()
        body = Emitter()
        with body.indent():
            self.loop(body)
        head = Emitter()
        head(f"# Generated by blockc {__version__} (build {build_id()}) for diagram "
             f"'{self.ir.name}'. Do not edit:",
             "# the file name is the hash of this text, which is the compile cache key.",
             "import math", "", "import numpy as np", "from numba import njit", "",
             f"from blockc.runtime import {', '.join(HELPERS)}",
             "from blockc.runtime.pipeline import KernelPipeline", "",
             f"N_SLOTS = {len(self.slots.exprs)}", f"N_LOG = {len(self.log_names) + 1}", "", "",
             '@njit(cache=True, nogil=True, error_model="numpy", pipeline_class=KernelPipeline)',
             "def run(P, TD, h, n_frames, decim, LOG, IN, OUT, CHK):")
        with head.indent():
            head('"""Run n_frames frames; return (frames done, rows logged, status).',
                 "",
                 "IN and OUT are the I/O bus images (analog channels in volts, then digital",
                 "lines as 0/1): IN is read by ADC and DIN blocks, OUT written by DAC and DOUT.",
                 'On a fault, CHK receives the checked states (status 0)."""')
            for i in range(len(self.slots.exprs)):
                head(f"p{i} = P[{i}]")
        data = np.concatenate(self.tables) if self.tables else np.zeros(1)
        checks = [c for _, c in self._checks]
        return GeneratedModule(head.text() + body.text(), list(self.slots.exprs), data,
                               self.log_names, checks)

    def loop(self, e: Emitter) -> None:
        e("# ---- initial states")
        for node in self.sched.order:
            lines = node.block.emit_init(node, self.ctx(node))
            if lines:
                self.comment(e, node)
                e(*lines)
        for j in range(len(self.cont)):
            e(f"dp_{j} = 0.0")
        if self.ir.tasks:
            e("# ---- tasks: outputs hold their value until the task first runs")
            for node in self.sched.order:
                if node.task is not None:
                    e(f"{self.sig_var[node.name]} = "
                      f"{'False' if self.sched.types[node.name] == 'bool' else '0.0'}")
            for task in self.ir.tasks:
                e(f"fire{task.id} = False")
                if task.kind == "event":
                    e(f"tev{task.id} = 0.0", f"tlast{task.id} = 0.0", f"hev{task.id} = 0.0")
        e("n_log = 0", "countdown = 0", "status = -1", "k = 0")
        e("while k < n_frames:")
        with e.indent():
            e("t = k * h")
            for task in self.ir.tasks:
                if task.kind == "every":
                    e(f"fire{task.id} = k >= {task.offset} and "
                      f"(k - {task.offset}) % {task.period} == 0")
            e("# ---- outputs phase")
            self._phase = "outputs"
            self.guarded(e, [(n, self.node_lines(n)) for n in self.sched.order])
            self._phase = "update"
            if self.cont:
                e("# ---- derivatives at t_k")
                e(*self.derivative_lines(1))
            e("# ---- log (signals at t_k)", "if countdown == 0:")
            with e.indent():
                e("LOG[n_log, 0] = t")
                for i, name in enumerate(self.log_names, start=1):
                    e(f"LOG[n_log, {i}] = {self.sig_var[name]}")
                e("n_log += 1", "countdown = decim")
            e("countdown -= 1")
            updates = [(n, n.block.emit_update(n, self.ctx(n))) for n in self.sched.order]
            if any(lines for _, lines in updates):
                e("# ---- discrete update (inputs at t_k)")
                self.guarded(e, updates)
            self.method(e)
            e("k += 1")
            self._checks = self.checks()
            if self._checks:
                # x*0.0 is 0 for a finite x and nan otherwise: one sum tells whether every state
                # is finite without a branch per state (branches are what makes numba's compile
                # time grow faster than the code). Which one failed is found after the run.
                e("# ---- a non-finite state stops the run (the log so far is kept)")
                terms = [f"{x} * 0.0" for x, _ in self._checks]
                parts = [" + ".join(terms[i:i + 32]) for i in range(0, len(terms), 32)]
                for i, part in enumerate(parts):
                    e(f"chk{i} = {part}")
                e(f"if {' + '.join(f'chk{i}' for i in range(len(parts)))} != 0.0:")
                with e.indent():
                    for i, (x, _) in enumerate(self._checks):
                        e(f"CHK[{i}] = {x}")
                    e("status = 0")
                    safe = [line for n in self.sched.order
                            for line in n.block.emit_safe(n, self.ctx(n))]
                    if safe:
                        e("# outputs to their safe values before stopping", *safe)
                    e("break")
        e("return k, n_log, status")


def generate(ir: DiagramIR, sched: Schedule, log_names: list[str]) -> GeneratedModule:
    return _Gen(ir, sched, log_names).generate()
