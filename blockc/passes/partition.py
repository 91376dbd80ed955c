"""Cutting a large diagram into segments that compile on their own (docs/design.md, "Segments
of a large diagram").

One function of thousands of blocks makes LLVM's optimization grow faster than the code
(bench/compile_scale.py). Cut into segments of a few hundred blocks, each a part of its own
(codegen/segments.py), the segments compile in parallel processes, and each is small enough
that LLVM's cost stays near linear. The cut keeps the numbers: the segments run one after
the other within a frame, and a segment reads only values that the segments before it
computed in that frame, each at the evaluation it was computed at (a signal on the continuous
path has a value at t_k and one at each later Runge-Kutta stage).

The cut's graph has an edge for every signal a block reads, through any input, not only its
feedthrough ones: within a frame a state's value at a stage depends on its derivative at the
stage before, so a state and its readers must run in one order. The graph's strongly connected
components (feedback loops) stay whole; the cut falls between components, taken in an order
of the schedule.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import networkx as nx

from ..ir import DiagramIR, Node, Schedule, signals_in

__all__ = ["CUT_FROM", "SEGMENT_BLOCKS", "WHOLE", "Cut", "Segment", "cut", "shape"]

# Blocks per segment: a 1000-block chain compiles in 60-103 s as one function on the benchmark
# machine, in 26-42 s as four segments of 250 each compiled in a process of its own, and in
# 19-30 s as eight of 125 in one lane per core (build/parts.py), case after case in the same
# hours; 90 and 170 blocks were slower (bench/RESULTS.md). A diagram is cut from CUT_FROM
# blocks on: below that its one function compiles in a few seconds, and each segment costs
# its call in every frame. A diagram that large which cannot be cut (its for loops, its FMUs)
# is compiled as one part (build/front.py): the part's shape compiles faster than the kernel.
SEGMENT_BLOCKS = 125
CUT_FROM = 500

# How many times a frame evaluates the continuous path, by integration method.
_EVALUATIONS = {"euler": 1, "ab2": 1, "rk2": 2, "rk4": 4}

# Blocks whose code is more than its node's own values: they stay in one function (FMU blocks
# share their instance's row; an FMU's outputs are nodes of their own).
_WHOLE = ("FMU", "FMU_OUT", "FMU_ME", "FMU_ME_IN", "FMU_ME_OUT")


@dataclass
class Segment:
    """Some nodes of the diagram, in schedule order, and what crosses into and out of them."""

    nodes: list[Node]
    path: list[Node]  # of them, those re-evaluated at each Runge-Kutta stage
    imports: dict[str, int] = field(default_factory=dict)  # signal -> its place in XS
    exports: dict[str, int] = field(default_factory=dict)  # signal -> its place in XS


@dataclass
class Cut:
    segments: list[Segment]
    size: int  # the crossing values' array (XS), elements
    staged: set[str]  # the crossing signals of the continuous path: a value per evaluation
    owner: dict[str, int]  # every signal -> the segment that computes it


WHOLE = "one part"  # `shape`: a large diagram that cannot be cut


def shape(ir: DiagramIR, sched: Schedule, segment_blocks: int | None = None) -> Cut | str | None:
    """How a sim run compiles the diagram: in segments (their Cut), as one part (WHOLE: large,
    but the cut refuses it), or as one kernel (None: small). A size asked for counts as large
    from two segments of it on (the tests cut small diagrams); the default from CUT_FROM."""
    blocks = segment_blocks or SEGMENT_BLOCKS
    least = 2 * blocks if segment_blocks else CUT_FROM
    if len(sched.order) < least:
        return None
    return cut(ir, sched, blocks, least=least) or WHOLE


def cut(ir: DiagramIR, sched: Schedule, blocks: int = SEGMENT_BLOCKS,
        least: int = CUT_FROM) -> Cut | None:
    """The diagram in segments of about `blocks` nodes, or None: fewer than `least` nodes or
    two segments' worth (too small to gain from a cut), or made of what one function must
    hold (a for loop's replicas, which are emitted as one loop; FMUs; a system's bus)."""
    if blocks < 1 or len(sched.order) < max(least, 2 * blocks) or sched.groups or ir.links \
            or any(n.kind in _WHOLE for n in ir.nodes):
        return None
    g = nx.DiGraph()
    g.add_nodes_from(n.id for n in ir.nodes)
    for node in ir.nodes:
        for expr in node.inputs.values():
            for sig in signals_in(expr):
                g.add_edge(ir.signals[sig], node.id)
        for sig in node.after:  # (an event task's nodes and its detector: one segment, which
            g.add_edge(ir.signals[sig], node.id)  # keeps the event's time and flag)
            g.add_edge(node.id, ir.signals[sig])
    position = {n.id: i for i, n in enumerate(sched.order)}
    components = nx.condensation(g)
    members = nx.get_node_attributes(components, "members")
    first = {c: min(position[m] for m in ms) for c, ms in members.items()}
    groups: list[list[int]] = [[]]
    for c in nx.lexicographical_topological_sort(components, key=lambda c: first[c]):
        if len(groups[-1]) >= blocks:
            groups.append([])
        groups[-1] += members[c]
    if len(groups) > 1 and len(groups[-1]) < blocks // 2:  # (no small last segment)
        tail = groups.pop()
        groups[-1] += tail
    if len(groups) < 2:
        return None
    return _crossings(ir, sched, groups, position)


def _crossings(ir: DiagramIR, sched: Schedule, groups: list[list[int]],
               position: dict[int, int]) -> Cut:
    owner = {ir.nodes[i].name: s for s, ids in enumerate(groups) for i in ids}
    on_path = {n.id for n in sched.path}
    evaluations = _EVALUATIONS[ir.method]
    segments = []
    for ids in groups:
        ids = sorted(ids, key=position.__getitem__)
        nodes = [ir.nodes[i] for i in ids]
        segments.append(Segment(nodes, [n for n in nodes if n.id in on_path]))
    staged: set[str] = set()
    size = 0
    for s, segment in enumerate(segments):
        for node in segment.nodes:
            for expr in node.inputs.values():
                for sig in signals_in(expr):
                    source = owner[sig]
                    if source == s or sig in segment.imports:
                        continue
                    assert source < s, "a segment reads only the segments before it"
                    at = segments[source].exports.get(sig)
                    if at is None:
                        at = segments[source].exports[sig] = size
                        staged_here = ir.signals[sig] in on_path
                        if staged_here:
                            staged.add(sig)
                        size += evaluations if staged_here else 1
                    segment.imports[sig] = at
    return Cut(segments, size, staged, owner)
