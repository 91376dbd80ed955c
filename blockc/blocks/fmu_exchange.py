"""A model-exchange FMU in a diagram (`b = FMU("ball.fmu", "model exchange")`): its continuous
states integrated by the diagram's own method, beside the diagram's.

Three kinds of node make one instance, so that the schedule sees what depends on what in a
frame (docs/semantics.md, "FMUs"):

- `FMU_ME` (the instance's own node, `b`) holds the FMU's continuous states. At each time it is
  evaluated (a frame time t_k, and each Runge-Kutta stage on the continuous path) it sets the
  FMU's time and states and gets the outputs that depend on no input the diagram gives (the
  model description's dependencies). At a frame time it also completes the integrator step and
  handles an event if one is due (runtime/fmi_exchange.py): events are found and handled at
  frame boundaries only. Its derivatives are what `FMU_ME_IN` got.
- `FMU_ME_IN` (`b.(inputs)`) follows it: it sets the inputs, gets the derivatives and the
  outputs that depend on an input. Its inputs are feedthrough: an output that depends on an
  input closes an algebraic loop if the diagram feeds it back, as any direct feedthrough does.
- `FMU_ME_OUT` (`b.h`) reads one output after the node that got it.

A failed call (a status other than OK), or the FMU's wish to end the simulation, is kept in
FMV (why it failed, runtime/fmi_exchange.WHY_*): no further call is made to the FMU, and the
frame's finiteness check stops the run, its message naming the FMU.
"""

from __future__ import annotations

from dataclasses import replace

from ..ir import Node
from ..ir.dims import UNKNOWN, D, DimQuery
from .base import ArgSpec, Block, EmitContext, StateSpec, port
from .fmu import WHY_INTEGER, FmuOutput, c_access, input_ports, slot_address, transfer

__all__ = ["AFTER_STATES", "DERIVATIVES", "EVENT_ITERATIONS", "FAILED", "WHY_FAILED",
           "WHY_ITERATIONS", "WHY_TERMINATE", "FMU_ME", "FMU_ME_IN", "FMU_ME_OUT", "FmuExchange",
           "FmuExchangeInputs", "FmuExchangeOutput", "GOT_BY"]

# the ports that order an instance's nodes (not identifiers: no input of the FMU is named so)
DERIVATIVES = "(derivatives)"  # FMU_ME's, from FMU_ME_IN: not feedthrough (INT's u)
AFTER_STATES = "(states)"  # FMU_ME_IN's, from FMU_ME: after the time and states are set
GOT_BY = "(value)"  # FMU_ME_OUT's, from the node that got its value
FAILED = "evaluation of the FMU"  # what its finiteness check guards: the FMU's calls
# why the kernel stopped calling an FMU (runtime/fmi_exchange.py's, which cannot import this
# layer: a test keeps them equal)
WHY_FAILED, WHY_TERMINATE, WHY_ITERATIONS = 1, 2, 3
EVENT_ITERATIONS = 100


def _at(node: Node, key: str) -> int:
    return node.statics[f"fmu_{key}_at"]


class FmuExchange(Block):
    name = "FMU_ME"
    family = "FMU"
    summary = ("a model-exchange FMU: its states integrated by the diagram's method, events at "
               "frame times")
    time_source = True  # (its outputs depend on time)

    def ports(self, node: Node | None = None) -> list[ArgSpec]:
        # its derivatives, which its inputs' node got: feedback through a state, as INT's u
        return [port(DERIVATIVES, feedthrough=False)]

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec(f"x{i}", "cont", f"continuous state '{name}' of the FMU")
                for i, name in enumerate(node.statics["fmu_state_names"])]

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return UNKNOWN

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        x = _at(node, "x")  # (the FMU's initial states, which its initialization computed)
        return [f"{c.state(f'x{i}')} = FMV[{x + i}]" for i in range(node.statics["fmu_nx"])]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        st = node.statics
        row, nx, x, why = st["fmu_row"], st["fmu_nx"], _at(node, "x"), _at(node, "why")
        w = c.local("why")
        states = [c.state(f"x{i}") for i in range(nx)]
        lines = [f"{c.out} = 0.0", f"if FMV[{why}] == 0.0:"]
        body = [f"FMV[{x + i}] = {s}" for i, s in enumerate(states)]
        status = c.local("status")
        if c.stage:  # a Runge-Kutta stage: the time and states of the stage, no events
            body.append(f"{w} = fmi_states_(FMA, {row}, FMV, {x}, {nx}, {c.t})")
        else:
            v3 = st["fmi_version"] == "3.0"
            where = f"FMA, {row}, FMV, {x}, {nx}, {_at(node, 'z')}, {st['fmu_nz']}, " \
                    f"{_at(node, 'info')}"
            discrete = discrete_inputs(node)
            changed = " or ".join([f"FMV[{_at(node, 'fresh')}] == 0.0",
                                   *(_differs(node, j) for j in discrete)])
            body += [f"{w} = fmi_detect_({where}, {c.t}, {c.k}, {v3})",
                     # an event: entered, the discrete inputs set (the values the inputs'
                     # node left at t_(k-1)), settled
                     f"if {c.k} > 0 and {w} <= 0 and "
                     f"({w} == -1{f' or {changed}' if discrete else ''}):",
                     f"    {w} = 0 if fmi_call_(FMA[{row}, 10], FMA[{row}, 0]) == 0 else "
                     f"{WHY_FAILED}",
                     f"    {status} = {w}",
                     *("    " + line for line in transfer(node, status, "set", discrete)),
                     *(f"    {_copy(node, j)}" for j in discrete),
                     f"    FMV[{_at(node, 'fresh')}] = 1.0",
                     f"    if {w} == 0:",
                     f"        {w} = {WHY_FAILED} if {status} != 0 else "
                     f"fmi_event_({where}, {v3})",
                     f"elif {w} == -1:",
                     f"    {w} = 0",
                     *(f"{s} = FMV[{x + i}]" for i, s in enumerate(states))]  # (an event's)
        # (the outputs' calls report FMI statuses, not why: a failed one is WHY_FAILED)
        body += [f"{status} = {w}",
                 *transfer(node, status, "get", range(st["fmu_n_free"])),
                 f"if {w} == 0 and {status} != 0:",
                 f"    {w} = {WHY_FAILED}",
                 f"FMV[{why}] = float({w})"]
        return lines + ["    " + line for line in body]

    def restarts(self, node: Node, c: EmitContext) -> str | None:
        # (an event changed the states at this frame time: a multistep method starts again)
        return f"FMV[{_at(node, 'info') + 5}] != 0.0"

    def derivatives(self, node: Node, c: EmitContext) -> dict[str, str]:
        dx = _at(node, "dx")
        return {f"x{i}": f"FMV[{dx + i}]" for i in range(node.statics["fmu_nx"])}

    def finite_checks(self, node: Node, c: EmitContext) -> list[str | tuple[str, str]]:
        # (the FMU's failure first: a failed FMU's states are whatever it left)
        return [(f"(0.0 if FMV[{_at(node, 'why')}] == 0.0 else math.nan)", FAILED),
                *((c.state(f"x{i}"), f"continuous state '{name}'")
                  for i, name in enumerate(node.statics["fmu_state_names"]))]


class FmuExchangeInputs(Block):
    name = "FMU_ME_IN"
    family = "FMU"
    summary = "a model-exchange FMU's inputs set, its derivatives and feedthrough outputs got"

    def ports(self, node: Node | None = None) -> list[ArgSpec]:
        if node is None:
            return []
        # (a discrete input is applied at the next frame time, in event mode: no feedthrough)
        discrete = set(discrete_inputs(node))
        return [port(AFTER_STATES), *(
            replace(p, feedthrough=j not in discrete)
            for j, p in enumerate(input_ports(node, feedthrough=True)))]

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return UNKNOWN

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        st = node.statics
        row, why = st["fmu_row"], _at(node, "why")
        n_in, nx = len(st["fmu_inputs"]), st["fmu_nx"]
        s = c.local("status")
        discrete = discrete_inputs(node)
        continuous = [j for j in range(n_in) if j not in discrete]
        body = [f"{s} = 0", *transfer(node, s, "set", continuous, c.inp)]
        if discrete and not c.stage:  # (kept for the next frame time's event: FMU_ME's)
            body += transfer(node, s, "set", discrete, c.inp, call=False)
        nz = st["fmu_nz"]
        if nz and not c.stage:  # frame 0: the signs to compare with, of the inputs at t_0
            body += [f"if {c.k} == 0 and {s} == 0:",
                     f"    {s} = fmi_array_(FMA[{row}, 7], FMA[{row}, 0], FMV.ctypes.data + "
                     f"{8 * (_at(node, 'z') + nz)}, {nz})"]
        if nx:
            body += [f"if {s} == 0:",
                     f"    {s} = fmi_array_(FMA[{row}, 6], FMA[{row}, 0], FMV.ctypes.data + "
                     f"{8 * _at(node, 'dx')}, {nx})"]
        n_free = st["fmu_n_free"]
        body += transfer(node, s, "get", range(n_free, len(st["fmu_outputs"])))
        body.append(f"FMV[{why}] = 0.0 if {s} == 0 else {WHY_INTEGER}.0 if {s} == "
                    f"-{WHY_INTEGER} else 1.0")
        return [f"{c.out} = 0.0", f"if FMV[{why}] == 0.0:", *("    " + b for b in body)]


def discrete_inputs(node: Node) -> list[int]:
    """The instance's inputs that are not continuous (integers, booleans, and reals the FMU
    says are discrete): they may change only in event mode."""
    return [j for j, d in enumerate(node.statics["fmu_in_discrete"]) if d]


def _slots(node: Node, j: int) -> tuple[int, int]:
    """Input j's slot (the value the inputs' node left) and the slot of its value last set."""
    return _at(node, "in") + j, _at(node, "applied") + j


def _differs(node: Node, j: int) -> str:
    """Whether discrete input j changed since it was last set (compared as its C type)."""
    now, then = _slots(node, j)
    kind = node.statics["fmu_in_kinds"][j]
    if kind == "real":
        return f"FMV[{now}] != FMV[{then}]"
    read = c_access(node, kind)[0]
    return f"{read}({slot_address(now)}) != {read}({slot_address(then)})"


def _copy(node: Node, j: int) -> str:
    now, then = _slots(node, j)
    kind = node.statics["fmu_in_kinds"][j]
    if kind == "real":
        return f"FMV[{then}] = FMV[{now}]"
    read, store = c_access(node, kind)
    return f"{store}({slot_address(then)}, {read}({slot_address(now)}))"


class FmuExchangeOutput(FmuOutput):
    """FMU_OUT's reading, but of the time it was evaluated at (not a sample held over the
    frame), after the node that got it."""

    name = "FMU_ME_OUT"
    summary = "an output of a model-exchange FMU, at the time it was evaluated at"
    sampled = False

    def ports(self, node: Node | None = None) -> list[ArgSpec]:
        return [port(GOT_BY)]


FMU_ME = FmuExchange()
FMU_ME_IN = FmuExchangeInputs()
FMU_ME_OUT = FmuExchangeOutput()
