"""The continuous update of the generated frame: euler, ab2, rk2 and rk4 over every
continuous state, a replicated subsystem's states in one loop over its instances."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..ir import Node
from ..passes.grouping import Group
from .emitter import Emitter
from .lanes import LOOP_MARK
from .layout import Layout, Loop

__all__ = ["ContinuousUpdate"]


@dataclass
class _State:
    j: int  # number of the state in the update's variables (d{j}_1, x0_{j}, ...)
    node: Node  # the node, or the template of a replicated node
    key: str
    group: Group | None


class ContinuousUpdate:
    def __init__(self, layout: Layout, items: list[Node | Loop], phase: Callable,
                 comment: Callable):
        self.layout = layout
        self.phase = phase
        self.comment = comment
        self.states: list[_State] = []
        for item in items:
            group = item.group if isinstance(item, Loop) else None
            for node in item.nodes if isinstance(item, Loop) else [item]:
                for st in node.block.states(node):
                    if st.kind == "cont":
                        self.states.append(_State(len(self.states), node, st.key, group))
        path = layout.sched.path
        self.path_items = layout.items(path)
        # (a diagram's segment, codegen/segments.py, marks each stage: its crossing values
        # have a place per evaluation of the path)
        self.stage_mark: Callable[[Emitter], None] = lambda e: None

    def each(self, e: Emitter, lines_of: Callable[[_State, str], list[str]],
             states: list[_State] | None = None) -> None:
        """Lines for every state (or `states`): scalars directly, a replica's states in one
        loop (idx [i])."""
        loops: dict[int, list[_State]] = {}
        for s in self.states if states is None else states:
            if s.group is None:
                e(*lines_of(s, ""))
            else:
                loops.setdefault(s.group.id, []).append(s)
        for states in loops.values():
            body = [line for s in states for line in lines_of(s, "[i]")]
            if body:
                # (one instance's state in each iteration: a loop the vectorizer may take)
                e(f"for i in range({states[0].group.n}):  {LOOP_MARK}")  # type: ignore[union-attr]
                with e.indent():
                    e(*body)

    def var(self, s: _State, idx: str) -> str:
        return self.layout.state_var(s.node, s.key) + idx

    def declare(self) -> None:
        """The method's variables per state: arrays for a replica's states."""
        for s in self.states:
            shape = () if s.group is None else (s.group.n,)
            for v in (f"d{s.j}_1", f"d{s.j}_2", f"dd_{s.j}", f"acc_{s.j}", f"x0_{s.j}",
                      f"dp_{s.j}"):
                self.layout.declare(v, "f8", shape)

    def init(self, e: Emitter) -> None:
        self.each(e, lambda s, idx: [] if idx else [f"dp_{s.j} = 0.0"])  # arrays: zeros

    def derivative(self, s: _State, target: str, idx: str) -> list[str]:
        return self.layout.lines(
            s.node, lambda c: [f"{target}{idx} = {s.node.block.derivatives(s.node, c)[s.key]}"])

    def derivatives_at_tk(self, e: Emitter) -> None:
        if self.states:
            e("# ---- derivatives at t_k")
            self.each(e, lambda s, idx: self.derivative(s, f"d{s.j}_1", idx))

    def set_states(self, e: Emitter, fmt: str, states: list[_State] | None = None) -> None:
        """Assign every continuous state (or `states`) from `fmt` ({x}, {x0}, {d1}..
        placeholders), clamped."""
        def lines(s: _State, idx: str) -> list[str]:
            j = s.j
            names = {f"d{k}": f"d{j}_{k}{idx}" for k in range(1, 5)}
            x = self.var(s, idx)
            line = f"{x} = " + fmt.format(x=x, x0=f"x0_{j}{idx}", dp=f"dp_{j}{idx}",
                                          dd=f"dd_{j}{idx}", acc=f"acc_{j}{idx}", **names)
            clamp = s.node.block.clamp
            return [line, *self.layout.lines(s.node, lambda c: clamp(s.node, c, s.key))]
        self.each(e, lines, states)

    def copy(self, e: Emitter, target: str, source: str) -> None:
        """target_j = source_j for every state (`{j}` placeholders; "{x}" is the state)."""
        def lines(s: _State, idx: str) -> list[str]:
            src = self.var(s, idx) if source == "{x}" else source.format(j=s.j) + idx
            return [f"{target.format(j=s.j)}{idx} = {src}"]
        self.each(e, lines)

    def stage(self, e: Emitter, outputs_ts: Callable, target: str) -> None:
        """Re-evaluate the continuous path at ts and the derivatives into `target`."""
        self.stage_mark(e)
        self.phase(e, self.path_items, outputs_ts, local=True)
        self.each(e, lambda s, idx: self.derivative(s, target.format(j=s.j), idx))

    def method(self, e: Emitter, m: str, outputs_ts: Callable) -> None:
        # (a path without states is a diagram's segment's: later segments read its stages)
        if not self.states and not self.path_items:
            return
        e(f"# ---- continuous update ({m})")
        if m == "euler":
            self.set_states(e, "{x} + h * {d1}")
        elif m == "ab2":
            # (a state something else set in this frame, an FMU's at an event, starts again
            # from one step, as every state at frame 0: Block.restarts)
            restart = {s.j: r for s in self.states if s.group is None and
                       (r := s.node.block.restarts(s.node, self.layout.ctx(s.node)))}
            plain = [s for s in self.states if s.j not in restart]
            for condition, states in (("", plain), *(
                    (f" or {r}", [s for s in self.states if restart.get(s.j) == r])
                    for r in dict.fromkeys(restart.values()))):
                if not states:
                    continue
                e(f"if k == 0{condition}:")
                with e.indent():
                    self.set_states(e, "{x} + h * {d1}", states)
                e("else:")
                with e.indent():
                    self.set_states(e, "{x} + h * (1.5 * {d1} - 0.5 * {dp})", states)
            self.copy(e, "dp_{j}", "d{j}_1")
        else:
            self.copy(e, "x0_{j}", "{x}")
            if m == "rk2":
                self.set_states(e, "{x0} + h * {d1}")
                e("# stage 2: re-evaluate the continuous path at ts = t + h", "ts = t + h")
                self.stage(e, outputs_ts, "d{j}_2")
                self.set_states(e, "{x0} + 0.5 * h * ({d1} + {d2})")
            else:
                self.rk4(e, outputs_ts)

    def rk4(self, e: Emitter, outputs_ts: Callable) -> None:
        """Classic RK4 with its three later stages as one loop: the continuous path is emitted
        once, not three times (compile time grows faster than the code). The arithmetic is the
        textbook formula's, term by term: x0 + (c*h)*d for the stages (c = 1/2, 1/2, 1), and
        x0 + h/6*(((d1 + 2*d2) + 2*d3) + d4) for the step."""
        self.copy(e, "acc_{j}", "d{j}_1")
        self.copy(e, "dd_{j}", "d{j}_1")
        e("for stage in range(3):")
        with e.indent():
            e("c = 0.5 if stage < 2 else 1.0", "w = 2.0 if stage < 2 else 1.0")
            self.set_states(e, "{x0} + c * h * {dd}")
            e("# re-evaluate the continuous path at the stage time", "ts = t + c * h")
            self.stage(e, outputs_ts, "dd_{j}")
            self.each(e, lambda s, idx: [f"acc_{s.j}{idx} = acc_{s.j}{idx} + w * dd_{s.j}{idx}"])
        self.set_states(e, "{x0} + h / 6.0 * {acc}")
