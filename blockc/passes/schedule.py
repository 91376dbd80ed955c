"""Sorting the flat diagram: per-port feedthrough edges, algebraic loops, phase membership.

An edge producer -> consumer exists only where the consumer's output depends on that input in the
same frame (a feedthrough port). Inputs that only feed a state (INT.u, DINT.u, DELAY.u) make no
edge, so feedback through a state never forms a loop, and since subsystems are flattened before
sorting, a subsystem never creates a false loop between an input and an unrelated output.
"""

from __future__ import annotations

import networkx as nx

from ..errors import BlockcError, Note
from ..ir import BOOL, REAL, DiagramIR, Node, Schedule, signals_in
from .grouping import Group, form_groups
from .typecheck import ExprTyper

__all__ = ["Schedule", "schedule"]


def _graph(ir: DiagramIR) -> nx.DiGraph:
    g = nx.DiGraph()
    for node in ir.nodes:
        g.add_node(node.id)
    for node in ir.nodes:
        for port in node.block.feedthrough_ports(node):
            for sig in signals_in(node.inputs[port]):
                g.add_edge(ir.signals[sig], node.id, port=port, signal=sig)
        for sig in node.after:  # a task's statements follow the detector of its event
            g.add_edge(ir.signals[sig], node.id, port="(event)", signal=sig)
    return g


def _loop_error(ir: DiagramIR, g: nx.DiGraph, component: set[int]) -> BlockcError:
    sub = g.subgraph(component)
    start = min(component)
    try:
        edges = nx.find_cycle(sub, source=start)
    except nx.NetworkXNoCycle:  # pragma: no cover - a component always has one
        edges = list(sub.edges())
    ids = [u for u, _ in edges]
    names = [ir.nodes[i].name for i in ids]
    notes = []
    for u, v in edges:
        a, b = ir.nodes[u], ir.nodes[v]
        notes.append(Note(f"'{b.name}' ({b.kind}) depends on '{a.name}' in the same frame "
                          f"through its input '{g.edges[u, v]['port']}'", b.span))
    first = ir.nodes[ids[0]]
    return BlockcError(
        f"algebraic loop: {' -> '.join(names + [names[0]])}; break it with a state "
        "(INT, DINT or DELAY) or rewrite the equations", first.span, notes)


def _continuous_path(ir: DiagramIR, g: nx.DiGraph, order: list[Node]) -> list[Node]:
    origins = {n.id for n in ir.nodes
               if n.block.time_source or any(s.kind == "cont" for s in n.block.states(n))}
    varying: set[int] = set()
    stack = list(origins)
    while stack:
        i = stack.pop()
        if i in varying:
            continue
        varying.add(i)
        stack.extend(j for j in g.successors(i)
                     if not ir.nodes[j].block.sampled and ir.nodes[j].task is None)
    needed: set[int] = set()
    for n in ir.nodes:
        if any(s.kind == "cont" for s in n.block.states(n)):
            # every input of a continuous block may enter its derivative (DERIV and LEADLAG
            # read their feedthrough input there too)
            for port in n.block.ports(n):
                for sig in signals_in(n.inputs[port.name]):
                    src = ir.signals[sig]
                    needed.add(src)
                    needed |= nx.ancestors(g, src)
    # Task nodes run at their own rate: held over the frame like any sampled block.
    return [n for n in order if n.id in varying and n.id in needed and not n.block.sampled
            and n.task is None]


def schedule(ir: DiagramIR, loops: bool = True) -> Schedule:
    """Sort the flat diagram; with `loops`, a replicated subsystem becomes loop templates."""
    g = _graph(ir)
    cycles = [c for c in nx.strongly_connected_components(g)
              if len(c) > 1 or g.has_edge(next(iter(c)), next(iter(c)))]
    if cycles:
        from ..errors import CompileErrors

        cycles.sort(key=min)
        raise CompileErrors([_loop_error(ir, g, c) for c in cycles])
    order = [ir.nodes[i] for i in nx.lexicographical_topological_sort(g, key=lambda i: i)]
    types = _types(ir, order)
    groups = form_groups(ir) if loops else {}
    if groups:
        order = _looped_order(ir, g, groups)
    return Schedule(order, _continuous_path(ir, g, order), types, g, groups)


def _looped_order(ir: DiagramIR, g: nx.DiGraph, groups: dict[int, Group]) -> list[Node]:
    """An order in which each template's instances are adjacent, so that the code generator can
    emit consecutive templates of a replica as one loop over its instances.

    The flat graph is contracted, each template's instances into one vertex. A replica whose
    instances depend on each other within a frame (a self-loop or a cycle of the contraction,
    through nodes outside the loop) cannot be evaluated instance by instance: it is unrolled.
    """
    while True:
        rep = {m: t for grp in groups.values() for t, ms in grp.members.items() for m in ms}
        owner = {t: grp.id for grp in groups.values() for t in grp.members}
        q = nx.DiGraph()
        q.add_nodes_from(rep.get(n.id, n.id) for n in ir.nodes)
        coupled: int | None = None
        for u, v in g.edges:
            a, b = rep.get(u, u), rep.get(v, v)
            if a == b:
                coupled = owner[a]
                break
            q.add_edge(a, b)
        if coupled is None:
            try:
                cycle = nx.find_cycle(q)
                coupled = next(owner[a] for a, _ in cycle if a in owner)
            except nx.NetworkXNoCycle:
                break
        ir.replicas[coupled].unrolled = ("its instances depend on each other within a frame")
        del groups[coupled]
    members = {t: ms for grp in groups.values() for t, ms in grp.members.items()}
    return [ir.nodes[m] for t in nx.lexicographical_topological_sort(q, key=lambda i: i)
            for m in members.get(t, [t])]


def _types(ir: DiagramIR, order: list[Node]) -> dict[str, str]:
    """Output types in sorted order, then a check of every port against its declared type."""
    typer = ExprTyper({}, ir.param_values)
    errors: list[BlockcError] = []
    for node in order:
        in_types = {}
        for port in node.block.ports(node):
            if port.feedthrough:
                try:
                    in_types[port.name] = typer.type_of(node.inputs[port.name])
                except BlockcError as exc:
                    errors.append(exc)
                    in_types[port.name] = REAL
        try:
            typer.types[node.name] = node.out_type = node.block.out_type(node, in_types)
        except BlockcError as exc:
            errors.append(exc)
            typer.types[node.name] = REAL
    for node in order:
        for port in node.block.ports(node):
            try:
                t = typer.type_of(node.inputs[port.name])
            except BlockcError as exc:
                if not port.feedthrough:
                    errors.append(exc)
                continue
            if port.type == BOOL and t != BOOL:
                errors.append(BlockcError(
                    f"{node.kind}: input '{port.name}' must be a condition (boolean), got a real "
                    "value; compare it, as x > 0", node.inputs[port.name].span))
    if errors:
        from ..errors import CompileErrors

        raise CompileErrors(errors)
    return typer.types
