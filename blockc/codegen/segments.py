"""The segments of a large diagram as parts of their own (passes/partition.py cuts them).

Each segment is a part (codegen/part.py): a C function of one frame, compiled and cached on its
own, called in order by the system's loop (runtime/parts.py). What a segment computes that a
later one reads crosses through one array, XS, which every segment's context points at:

- the segment that computes the signal stores it after its lines, into its place in XS; a
  signal of the continuous path is stored at each evaluation of the path in the frame (at t_k,
  then at each Runge-Kutta stage), each into a place of its own (`xst`, the evaluation's
  number, counts them);
- a segment that reads it has a node of its own in its place (`SegmentInput`: the same id and
  name, so its readers' code is unchanged) that loads it, at the same evaluations.

The frame's order within each segment is the diagram's, and a segment reads only the segments
before it, so every block computes what it computes in the one kernel, bit for bit (tests
compare the logs).
"""

from __future__ import annotations

from dataclasses import replace

from ..blocks.base import Block, EmitContext
from ..ir import BOOL, DiagramIR, Node, Schedule
from ..passes.partition import Cut, Segment
from .emitter import Emitter
from .module import LinesOf
from .part import PART_HOOKS, PartGenerator, PartModule, SystemModule, generate_part

__all__ = ["SegmentInput", "generate_segments", "generate_whole"]


class SegmentInput(Block):
    """A signal an earlier segment computed, loaded from XS (not a block of the language)."""

    name = "SEGMENT_INPUT"
    family = "segments"
    summary = "a signal of an earlier segment of the diagram"

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        value = f"XS[{_place(node.statics['xs_at'], node.statics['xs_staged'])}]"
        boolean = node.statics["xs_bool"]
        return [f"{c.out} = {value} != 0.0" if boolean else f"{c.out} = {value}"]


_SEGMENT_INPUT = SegmentInput()


def _place(at: int, staged: bool) -> str:
    """A crossing value's index in XS: one place, or one per evaluation of the path."""
    if not staged:
        return str(at)
    return f"{at} + xst" if at else "xst"


class _SegmentGen(PartGenerator):
    def __init__(self, ir: DiagramIR, sched: Schedule, segment: Segment, cut: Cut,
                 check_all: bool, fast_math: bool, lanes: bool):
        super().__init__(ir, sched, PART_HOOKS, check_all, False, fast_math, sampling=False,
                         lanes=lanes)
        self.exports = segment.exports
        self.staged = cut.staged
        self.cross_size = cut.size
        self.cont.stage_mark = lambda e: e("xst += 1")  # (a Runge-Kutta stage: the next place)

    @property
    def what(self) -> str:
        return f"a segment of diagram '{self.ir.name}'"

    def checks_output(self, node: Node) -> bool:
        return not isinstance(node.block, SegmentInput) and super().checks_output(node)

    def frame(self, e: Emitter) -> None:
        e("xst = 0  # (the evaluation of the continuous path: XS's place of a staged value)")
        super().frame(e)

    def outputs_of(self, t: str = "t") -> LinesOf:
        lines_of = super().outputs_of(t)

        def lines(node: Node) -> list[str]:
            at = self.exports.get(node.name)
            if at is None:
                return lines_of(node)
            out = self.layout.output_var(node)
            value = f"1.0 if {out} else 0.0" if self.sched.types.get(node.name) == BOOL else out
            return [*lines_of(node), f"XS[{_place(at, node.name in self.staged)}] = {value}"]

        return lines


def _segment_ir(ir: DiagramIR, sched: Schedule, segment: Segment,
                cut: Cut) -> tuple[DiagramIR, Schedule]:
    """The diagram of one segment: its nodes (statics copied: the generator places tables in
    them), after an input node for each signal it reads from the segments before it."""
    inputs = []
    for sig in segment.imports:
        source = ir.nodes[ir.signals[sig]]
        inputs.append(Node(source.id, source.name, _SEGMENT_INPUT, {}, {},
                           {"xs_at": segment.imports[sig], "xs_staged": sig in cut.staged,
                            "xs_bool": sched.types.get(sig) == BOOL},
                           source.span, text=f"{source.name} (from an earlier segment)",
                           out_type=source.out_type, defined_in=source.defined_in,
                           home=source.home))
    own = {n.id: replace(n, statics=dict(n.statics)) for n in segment.nodes}
    nodes = inputs + list(own.values())
    staged = [n for n in inputs if n.statics["xs_staged"]]
    # (the tasks stay, by their ids: each segment computes the flags of `every` tasks itself)
    sub = replace(ir, nodes=nodes, signals={n.name: n.id for n in nodes}, logs=[], replicas=[])
    return sub, Schedule(inputs + [own[n.id] for n in segment.nodes],
                         staged + [own[n.id] for n in segment.path], sched.types)


def generate_segments(ir: DiagramIR, sched: Schedule, cut: Cut, check_all: bool = False,
                      fast_math: bool = False, lanes: bool = True) -> SystemModule:
    """The modules of a diagram's segments, in the order they run in a frame."""
    modules: list[tuple[str, PartModule]] = []
    for segment in cut.segments:
        sub, sub_sched = _segment_ir(ir, sched, segment, cut)
        modules.append(("", _SegmentGen(sub, sub_sched, segment, cut, check_all,
                                        fast_math, lanes).generate_part()))
    # (a fault names the check the one kernel would: the first in its order, sched.order's)
    position = {n.name: i for i, n in enumerate(sched.order)}
    ranks = [(position[c.node], j) for _, m in modules for j, c in enumerate(m.checks)]
    return SystemModule(modules, [], owners=cut.owner, cross_size=cut.size,
                        check_ranks=ranks)


def generate_whole(ir: DiagramIR, sched: Schedule, check_all: bool = False,
                   fast_math: bool = False, lanes: bool = True) -> SystemModule:
    """A large diagram that cannot be cut (its for loops, which are one loop in the code; its
    FMUs) as one part: the part's shape compiles faster than a kernel of the same code, and its
    text is that of the diagram as a system's part, so the two share one cache entry (the
    engine run alone loads the machine code of the paper's system's plant)."""
    module = generate_part(ir, sched, check_all, fast_math, lanes)
    return SystemModule([("", module)], [], owners={n.name: 0 for n in ir.nodes})
