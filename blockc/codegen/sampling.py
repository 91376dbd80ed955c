"""The kernel's samples for a live run's master: its events, and the code that fills the ring.

A live run's master binds lists of signals to events (runtime/sampling.py has the layout of
the arrays, DQ and DR, and why it is safe to change them while the kernel runs). The events of
a kernel are the frame, then each task of the diagram: an `every` task fires at its frames, an
`on` task at its events, and each instance of an `on` task inside a for loop is an event of its
own (a cylinder's end of burn; the instances of an `every` task fire together: one event).
The code runs after the log, with the signals at t_k in the signal image. It is compiled only
into a served kernel (`Program(..., live=True)`, which a live run asks for: it is about a third
of a small kernel's compile); a served run without a master pays a load and a test a frame for
it, and another for a parameter write (module.py's frame; bench/sampling.py measures both).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import Span
from ..ir import DiagramIR
from ..runtime.sampling import (
    BANKS,
    COUNT,
    EVENT,
    FIRED_AT,
    FIRST,
    LIST_FIELDS,
    PHASE,
    PRESCALER,
    ROW_HEAD,
    ROWS,
    WRITTEN,
    counts_at,
)
from .image import SignalImage
from .layout import Layout

__all__ = ["EventFlags", "SampleEvent", "sample_events", "sampling_lines"]


@dataclass(frozen=True)
class SampleEvent:
    """An event a sample list can be bound to."""

    name: str  # "frame", "every 10 frames at f.blk:12:3", "on cross at f.blk:11:3 [i=2]"
    period: int  # frames from one firing to the next; 0: when it happens (an `on` event)
    span: Span | None = None


@dataclass(frozen=True)
class EventFlags:
    """Events whose flags are one value of the kernel (`flag`), or one array of them, an
    element per instance of a for loop (the next `len(events)` events of DQ's flags)."""

    events: list[SampleEvent]
    flag: str  # "True" (the frame), "fire3", or the array "fire3" (`array`)
    array: bool = False


def sample_events(ir: DiagramIR, layout: Layout) -> list[EventFlags]:
    """The kernel's events with their flags: the frame, then each task as emitted (a task of
    a for loop once: an `every` task is one event for all instances, which fire together;
    an `on` task is an event per instance, its flag in the array of the loop's)."""
    groups = [EventFlags([SampleEvent("frame", 1)], "True")]
    kinds = {n.name: n.kind.lower() for n in ir.nodes}

    def event(task_id: int, all_instances: bool = False) -> SampleEvent:
        task = ir.tasks[task_id]
        s = task.span
        where = f" at {s.file}:{s.line}:{s.col}"
        if task.rep is not None:
            rep = ir.replicas[task.rep[0]]
            index = "*" if all_instances else rep.indices[task.rep[1]]
            where += f" [{rep.var}={index}]"
        if task.kind == "every":
            offset = f" offset {task.offset}" if task.offset else ""
            return SampleEvent(f"every {task.period} frames{offset}{where}", task.period, s)
        return SampleEvent(f"on {kinds.get(task.event or '', 'event')}{where}", 0, s)

    for tid in layout.emitted_tasks():
        if layout.task_is_array(tid):
            instances = layout.task_group[tid].tasks[tid]
            groups.append(EventFlags([event(t) for t in instances], f"fire{tid}", True))
        else:
            groups.append(EventFlags([event(tid, tid in layout.task_group)], f"fire{tid}"))
    return groups


def sampling_lines(image: SignalImage, groups: list[EventFlags]) -> list[str]:
    """The lines that sample the lists of DQ's bank into DR, after the signal image is filled
    (`dq` holds DQ[CONTROL], read once this frame; `groups`, the events' flags)."""
    counts = counts_at(sum(len(group.events) for group in groups))
    lines, at = [], FIRED_AT
    for group in groups:
        n = len(group.events)
        if group.array:
            lines += [f"for i in range({n}):",
                      f"    DQ[{at} + i] = 1 if {group.flag}[i] else 0",
                      f"    DQ[{counts + at - FIRED_AT} + i] += DQ[{at} + i]"]
        else:
            lines += [f"DQ[{at}] = " + ("1" if group.flag == "True" else
                                        f"1 if {group.flag} else 0"),
                      f"DQ[{counts + at - FIRED_AT}] += DQ[{at}]"]
        at += n
    read = image.read("DR[dqr, dqc]", "DQ[dqa + 2 * dqj]", "DQ[dqa + 2 * dqj + 1]")
    lines += [f"dqb = DQ[{BANKS} + (dq >> 8) % 2]",
              "for dql in range(dq % 256):",
              f"    dqf = dqb + {LIST_FIELDS} * dql",
              f"    dqe = DQ[dqf + {EVENT}]",
              f"    if DQ[{FIRED_AT} + dqe] != 0 and "
              f"DQ[{counts} + dqe] % DQ[dqf + {PRESCALER}] == DQ[dqf + {PHASE}]:",
              f"        dqr = DQ[{WRITTEN}] % DQ[{ROWS}]",
              "        DR[dqr, 0] = k",
              "        DR[dqr, 1] = dql",
              "        DR[dqr, 2] = dq",
              f"        dqa = DQ[dqf + {FIRST}]",
              f"        for dqj in range(DQ[dqf + {COUNT}]):",
              f"            dqc = {ROW_HEAD} + dqj",
              *("            " + line for line in read),
              f"        DQ[{WRITTEN}] += 1"]  # (after the row: a reader takes rows below it)
    return lines
