"""Replicas into loops: the instances of a for loop as one template per node.

Elaboration makes every instance of a for loop an ordinary part of the flat diagram, tagged with
its replica and position. Here the instances are checked to be copies of each other, and each
node position gets a template: instance 0's node with its arguments merged across instances.
In a merged expression a signal of the same instance becomes `Each` (element i of an array), a
constant that differs between instances becomes `PerInstance` (element i of a vector of
parameter slots), and everything else is shared. The code generator emits a template once,
inside a loop over the instances.

A replica that is not a set of copies (a static argument or a table that depends on the index,
an instance reading another instance's signal) is left as separate nodes: correct, only not
looped. `Replica.unrolled` says why; `blockc check` reports it.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..ir import (
    DiagramIR,
    Each,
    IExpr,
    Node,
    PerInstance,
    Sig,
    expr_key,
    signals_in,
)

__all__ = ["Group", "form_groups"]


@dataclass
class Group:
    """One looped replica."""

    id: int
    n: int
    members: dict[int, list[int]]  # template id (instance 0's node id) -> node id per instance
    templates: dict[int, Node]  # template id -> the merged node
    tasks: dict[int, list[int]] = field(default_factory=dict)  # template task -> per instance


class _NotCopies(Exception):
    pass


def _same_static(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.array_equal(np.asarray(a), np.asarray(b))
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_same_static(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


class _Merger:
    def __init__(self, ir: DiagramIR, n: int, by_pos: list[list[Node]]):
        self.n = n
        # signal name of instance p -> (position, instance 0's name) for this replica's nodes
        self.own: dict[str, tuple[int, str]] = {}
        for p, nodes in enumerate(by_pos):
            for j, node in enumerate(nodes):
                self.own[node.name] = (p, by_pos[0][j].name)

    def merge(self, es: list[IExpr]) -> IExpr:
        e0 = es[0]
        if not any(signals_in(e) for e in es):
            keys = [expr_key(e) for e in es]
            if all(k == keys[0] for k in keys):
                return e0
            return PerInstance(e0.span, tuple(es))
        if any(type(e) is not type(e0) for e in es):
            raise _NotCopies("an argument differs between instances")
        if isinstance(e0, Sig):
            names = [e.name for e in es]  # type: ignore[attr-defined]
            if all(n == names[0] for n in names) and names[0] not in self.own:
                return e0  # a signal from outside the loop, shared by every instance
            if all(self.own.get(n, (-1, ""))[0] == p for p, n in enumerate(names)) and \
                    len({self.own[n][1] for n in names}) == 1:
                return Each(e0.span, self.own[names[0]][1])
            if all(n in self.own for n in names):
                raise _NotCopies("an instance reads a signal of another instance")
            raise _NotCopies("the instances read different signals from outside the loop (to "
                             "be one loop, put those definitions in the same for loop)")
        # any other operation: the same operation in every instance, over merged operands
        children = [e.children() for e in es]
        if any(e.shape() != e0.shape() or len(c) != len(children[0])
               for e, c in zip(es, children, strict=True)):
            raise _NotCopies("an expression differs between instances")
        return e0.rebuild(tuple(self.merge([c[k] for c in children])
                                for k in range(len(children[0]))))


def _form(ir: DiagramIR, rid: int) -> Group:
    replica = ir.replicas[rid]
    n = len(replica.indices)
    by_pos: list[list[Node]] = [[] for _ in range(n)]
    for node in ir.nodes:
        if node.rep is not None and node.rep[0] == rid:
            by_pos[node.rep[1]].append(node)
    tasks_by_pos: list[list[int]] = [[] for _ in range(n)]
    for task in ir.tasks:
        if task.rep is not None and task.rep[0] == rid:
            tasks_by_pos[task.rep[1]].append(task.id)
    if any(len(nodes) != len(by_pos[0]) for nodes in by_pos) or \
            any(len(ts) != len(tasks_by_pos[0]) for ts in tasks_by_pos):
        raise _NotCopies("the instances have different structure")
    group = Group(rid, n, {}, {})
    task_template: dict[int, int] = {}
    for j, t0 in enumerate(tasks_by_pos[0]):
        ts = [tasks_by_pos[p][j] for p in range(n)]
        a = ir.tasks[t0]
        for t in ts:
            b = ir.tasks[t]
            if (b.kind, b.period, b.offset) != (a.kind, a.period, a.offset):
                raise _NotCopies("a task's period or offset depends on the index")
            task_template[t] = t0
        group.tasks[t0] = ts
    merger = _Merger(ir, n, by_pos)
    for j, first in enumerate(by_pos[0]):
        nodes = [by_pos[p][j] for p in range(n)]
        if first.block.family == "FMU":  # (its own row of addresses, its own values in FMV)
            raise _NotCopies("each instance has an FMU of its own")
        for other in nodes[1:]:
            if type(other.block) is not type(first.block):
                raise _NotCopies("the instances have different blocks")
            free = {"table_offset", "table_lengths", *first.block.instance_statics}
            if set(other.statics) != set(first.statics) or any(
                    k not in free and not _same_static(first.statics[k], other.statics[k])
                    for k in first.statics):
                raise _NotCopies(f"a static argument of {first.kind} depends on the index")
            if (other.task is None) != (first.task is None) or (
                    other.task is not None and task_template.get(other.task) != first.task):
                raise _NotCopies("the instances have different tasks")
        inputs = {port: merger.merge([nd.inputs[port] for nd in nodes]) for port in first.inputs}
        params = {name: merger.merge([nd.params[name] for nd in nodes]) for name in first.params}
        group.templates[first.id] = replace(first, inputs=inputs, params=params)
        group.members[first.id] = [nd.id for nd in nodes]
    return group


def form_groups(ir: DiagramIR) -> dict[int, Group]:
    """The looped replicas by id; a replica that is not a set of copies gets `unrolled`."""
    groups = {}
    for replica in ir.replicas:
        try:
            groups[replica.id] = _form(ir, replica.id)
        except _NotCopies as exc:
            replica.unrolled = str(exc)
    return groups
