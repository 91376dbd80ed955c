"""A system: a plant and a controller, each its own diagram, in one run loop.

Each part is elaborated on its own, as it would be alone, then the two IRs are merged into one:
every name gets its part's prefix (`plant.cyl[0].p`, `ctl.kp`), and the I/O blocks of each part
get their own bus, a separate region of the kernel's images. At the end of every frame the kernel
copies each output channel a part drives to the same channel of the other part's input image:
what the controller writes on AO3 in frame k, the plant reads on AI3 in frame k + 1, one frame
later, as it would through real converters (and through the UDP transport in lock-step).

Nothing of the diagrams changes: a controller compiled into a system is the same diagram that
runs against hardware. Its NOISE streams are keyed by the names within its own diagram, so a
part draws the same numbers in a system as alone.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

from ..blocks.io import IMAGE_SIZE, N_ANALOG, image_slot, input_slot
from ..errors import BlockcError
from ..ir import (
    DiagramIR,
    IExpr,
    LogItem,
    Node,
    Par,
    ParamDecl,
    Replica,
    Sig,
    Task,
    transform,
)
from ..ir.names import with_part

__all__ = ["merge_parts", "on_bus"]


def _renamer(prefix: str) -> Callable[[str], str]:
    return lambda name: with_part(prefix, name)


def rename_expr(e: IExpr, rn: Callable[[str], str]) -> IExpr:
    """`e` with every signal and parameter name passed through `rn`."""
    return transform(e, lambda x: replace(x, name=rn(x.name)) if isinstance(x, Sig | Par) else x)


def _has_continuous_states(ir: DiagramIR) -> bool:
    return any(spec.kind == "cont" for n in ir.nodes for spec in n.block.states(n))


def on_bus(node: Node, bus: int) -> dict:
    """The statics of `node` with an I/O block's channels on the part's `bus` (a copy)."""
    statics = dict(node.statics)
    if getattr(node.block, "io_kind", None) is not None:
        statics["bus"] = bus
    return statics


def merge_parts(parts: list[tuple[str, DiagramIR]], disconnected: tuple[str, ...] = ()
                ) -> DiagramIR:
    """One IR holding every part, with prefixed names, a bus per part, and the links (less the
    `disconnected` inputs, as "ctl.AI2")."""
    first = parts[0][1]
    for prefix, ir in parts[1:]:
        if ir.frame != first.frame:
            raise BlockcError(
                f"the parts of a system run at one frame: {parts[0][0]} ({first.file}) has "
                f"{first.frame * 1e6:g} us, {prefix} ({ir.file}) {ir.frame * 1e6:g} us",
                ir.frame_span)
    integrating = [(p, ir) for p, ir in parts if _has_continuous_states(ir)]
    methods = {ir.method for _, ir in integrating}
    if len(methods) > 1:
        said = ", ".join(f"{p} {ir.method}" for p, ir in integrating)
        raise BlockcError(f"the parts of a system with continuous states must use one "
                          f"integration method, got {said}")
    method = integrating[0][1].method if integrating else first.method

    nodes: list[Node] = []
    params: dict[str, ParamDecl] = {}
    structural: set[str] = set()
    logs: list[LogItem] = []
    values: dict[str, float] = {}
    inst: dict[str, list[str]] = {}
    tasks: list[Task] = []
    replicas: list[Replica] = []
    for bus, (prefix, ir) in enumerate(parts):
        rn = _renamer(prefix)
        ids, task0, rep0 = len(nodes), len(tasks), len(replicas)

        def rep(r: tuple[int, int] | None, rep0: int = rep0) -> tuple[int, int] | None:
            return None if r is None else (r[0] + rep0, r[1])

        for n in ir.nodes:
            statics = on_bus(n, bus)
            nodes.append(replace(
                n, id=n.id + ids, name=rn(n.name),
                inputs={k: rename_expr(v, rn) for k, v in n.inputs.items()},
                params={k: rename_expr(v, rn) for k, v in n.params.items()},
                statics=statics, defined_in=rn(n.defined_in) if n.defined_in else prefix,
                task=None if n.task is None else n.task + task0,
                after=[rn(a) for a in n.after], rep=rep(n.rep),
                home=f"{prefix}.{n.home}" if n.home else f"{prefix}."))
        for name, d in ir.params.items():
            params[rn(name)] = replace(d, name=rn(name), expr=rename_expr(d.expr, rn))
        structural |= {rn(s) for s in ir.structural}
        values.update({rn(k): v for k, v in ir.param_values.items()})
        logs += [replace(i, name=rn(i.name), label=rn(i.label) if i.label else "")
                 for i in ir.logs]
        inst.update({rn(k): list(vs) for k, vs in ir.instance_outputs.items()})  # (own names)
        tasks += [replace(t, id=t.id + task0, event=rn(t.event) if t.event else None,
                          rep=rep(t.rep)) for t in ir.tasks]
        replicas += [replace(r, id=r.id + rep0, prefix=f"{prefix}.{r.prefix}")
                     for r in ir.replicas]
    merged = DiagramIR(
        name="+".join(ir.name for _, ir in parts), file=first.file, frame=first.frame,
        frame_span=first.frame_span, method=method, nodes=nodes,
        signals={n.name: n.id for n in nodes}, params=params, structural=structural, logs=logs,
        param_values=values, instance_outputs=inst, tasks=tasks, replicas=replicas)
    merged.buses = len(parts)
    merged.bus_names = [prefix for prefix, _ in parts]
    merged.dims = {_renamer(prefix)(k): d for prefix, ir in parts for k, d in ir.dims.items()}
    links = _links(nodes, len(parts))
    for name in disconnected:
        slot = _input_slot(name, merged.bus_names)
        if slot not in {a for a, _ in links}:
            wired = ", ".join(_slot_name(a, merged.bus_names) for a, _ in links)
            raise BlockcError(f"disconnect '{name}': no part reads that channel from another; "
                              f"connected inputs: {wired}")
        links = [(a, b) for a, b in links if a != slot]
    merged.links = links
    return merged


def _input_slot(name: str, buses: list[str]) -> int:
    slot = input_slot(name, buses)
    if slot is None:
        raise BlockcError(f"disconnect '{name}': expected a part ({', '.join(buses)}) and an "
                          "input channel, as 'ctl.AI2' or 'ctl.DI0'")
    return slot


def _slot_name(slot: int, buses: list[str]) -> str:
    bus, rest = divmod(slot, IMAGE_SIZE)
    kind, ch = ("AI", rest) if rest < N_ANALOG else ("DI", rest - N_ANALOG)
    return f"{buses[bus]}.{kind}{ch}"


def _links(nodes: list[Node], buses: int) -> list[tuple[int, int]]:
    """(input slot, output slot) pairs: each channel a part reads that another part drives. With
    two parts, part 0's outputs feed part 1's inputs and the other way round."""
    driven: dict[int, dict[int, Node]] = {b: {} for b in range(buses)}
    read: dict[int, set[int]] = {b: set() for b in range(buses)}
    for n in nodes:
        kind = getattr(n.block, "io_kind", None)
        if kind in ("AO", "DO"):
            driven[n.statics["bus"]][image_slot(kind, n.statics["ch"])] = n
        elif kind in ("AI", "DI"):
            read[n.statics["bus"]].add(image_slot(kind, n.statics["ch"]))
    links = []
    for b in range(buses):
        other = (b + 1) % buses
        for slot in sorted(read[b]):
            if slot in driven[other]:
                links.append((b * IMAGE_SIZE + slot, other * IMAGE_SIZE + slot))
    return links
