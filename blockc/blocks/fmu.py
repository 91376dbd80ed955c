"""An FMU in a diagram (`gb = FMU("gearbox.fmu", u = x)`): the node that steps it, and one node
per output it shows.

`FMU` (the instance's own node, `gb`) takes the FMU's inputs as ports and steps the FMU in the
update phase of each frame: its inputs set from the signals at t_k, a step from t_k = k*h over
h, its outputs got into the kernel's FMU values (FMV). `FMU_OUT` (`gb.y`) reads one output
from there, so it holds over frame k + 1 what the step of frame k computed (frame 0: what the
FMU's initialization computed). No input reaches an output within a frame: an FMU never closes
an algebraic loop (docs/semantics.md). The FMU's C functions are called through the addresses
of its instance (FMA, a row per instance) and its value references (FMR), both given to the
kernel at run time (runtime/fmi_calls.py, fmi/instance.py).

Where each instance's values and references lie (its row, the offsets of its inputs and
outputs in FMV and FMR) the code generator places (codegen/module.py, like table data); a
failed call (a status other than OK) makes the node's `fault` state NaN, which the frame's
finiteness check turns into the run's stop, its message naming the FMU.

Real, integer and boolean variables (fmi/description.KINDS): the reals of an instance's inputs
come first and go in one call, as do its outputs'; each integer or boolean goes in a call of
its own, its value in its slot of FMV as the C type (an integer input rounded to the nearest
whole number, halves away from zero; one that is not finite or beyond a C int stops the run).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from ..ir import BOOL, REAL, Node
from ..ir.dims import UNKNOWN, D, DimQuery
from .base import ArgSpec, Block, EmitContext, StateSpec, port

__all__ = ["FMU", "FMU_OUT", "FmuOutput", "FmuStep", "WHY_INTEGER", "transfer"]

# FMA's columns of the calls that set and get values, by kind (fmi/instance.py's ADDRESSES:
# a test keeps them equal)
SET_COLUMN = {"real": 1, "integer": 13, "boolean": 15}
GET_COLUMN = {"real": 2, "integer": 14, "boolean": 16}
WHY_INTEGER = 4  # why the kernel stopped: an integer input not finite or beyond a C int
INT32_LIMIT = 2147483647.5  # (runtime/fmi_calls.py's: a rounded input is a C int within
# (-INT32_LIMIT - 1, INT32_LIMIT))


def transfer(node: Node, status: str, direction: str, indices: Iterable[int],
             value_of: Callable[[str], str] | None = None, call: bool = True) -> list[str]:
    """Lines that set (direction "set": the inputs `indices`, their values `value_of(name)`,
    or those already in their slots without it) or get (outputs) an instance's variables,
    each call made only while `status` is 0: each run of adjacent reals in one call, the
    others one call each. Without `call`, the values are only written to their slots (a
    model-exchange FMU's discrete inputs, set in event mode later: blocks/fmu_exchange.py)."""
    st = node.statics
    row, v3 = st["fmu_row"], st["fmi_version"] == "3.0"
    names, kinds = (st["fmu_inputs"], st["fmu_in_kinds"]) if direction == "set" else \
        (st["fmu_outputs"], st["fmu_out_kinds"])
    base = st["fmu_in_at"] if direction == "set" else st["fmu_out_at"]
    columns = SET_COLUMN if direction == "set" else GET_COLUMN
    function = "fmi3_floats_" if v3 else "fmi2_reals_"

    def one(kind: str, at: int, count: int) -> list[str]:
        return [f"    {status} = {function}(FMA[{row}, {columns[kind]}], FMA[{row}, 0], "
                f"FMR.ctypes.data + {4 * at}, {count}, FMV.ctypes.data + {8 * at})"] \
            if call else []

    lines: list[str] = []
    runs: list[list[int]] = []  # (adjacent reals, one call each run)
    for j in indices:
        kind, at = kinds[j], base + j
        if kind == "real":
            if value_of is not None:
                lines.append(f"FMV[{at}] = {value_of(names[j])}")
            if runs and runs[-1][-1] == j - 1:
                runs[-1].append(j)
            else:
                runs.append([j])
            continue
        address = slot_address(at)
        lines.append(f"if {status} == 0:")
        if value_of is not None and kind == "integer":
            value = f"{status}_v{j}"
            lines += [f"    {value} = {value_of(names[j])}",
                      f"    if {-INT32_LIMIT - 1.0} < {value} < {INT32_LIMIT}:",
                      f"        store_int32_({address}, fmi_round_({value}))",
                      *("    " + line for line in one(kind, at, 1)),
                      "    else:",
                      f"        {status} = -{WHY_INTEGER}"]
        elif value_of is not None:
            store = c_access(node, kind)[1]
            lines += [f"    {store}({address}, 1 if {value_of(names[j])} else 0)",
                      *one(kind, at, 1)]
        else:
            lines += one(kind, at, 1) or ["    pass"]
    for run in runs:
        if call:
            lines += [f"if {status} == 0:", *one("real", base + run[0], len(run))]
    return lines


def c_access(node: Node, kind: str) -> tuple[str, str]:
    """The runtime helpers that read and write a non-real slot of FMV as its C type: a C int
    (an integer, an FMI 2.0 boolean) or one byte (an FMI 3.0 boolean)."""
    byte = kind == "boolean" and node.statics["fmi_version"] == "3.0"
    return ("byte_at_", "store_byte_") if byte else ("int32_at_", "store_int32_")


def slot_address(at: int) -> str:
    return f"FMV.ctypes.data + {8 * at}"


def output_value(node: Node, at: int, kind: str) -> str:
    """An output's value from its slot of FMV, as the diagram sees it."""
    if kind == "real":
        return f"FMV[{at}]"
    read = f"{c_access(node, kind)[0]}({slot_address(at)})"
    return f"float({read})" if kind == "integer" else f"{read} != 0"


class FmuStep(Block):
    name = "FMU"
    family = "FMU"
    summary = "a co-simulation FMU, stepped once a frame (its inputs at t_k, a step over h)"
    sampled = True

    def ports(self, node: Node | None = None) -> list[ArgSpec]:
        if node is None:
            return []
        return input_ports(node, feedthrough=False)

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("fault", "disc", "step of the FMU")]

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('fault')} = 0.0"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = 0.0"]  # (its value is its outputs', `gb.y`)

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        st = node.statics
        row, at_out, why = st["fmu_row"], st["fmu_out_at"], st["fmu_why_at"]
        n_in, n_out = len(st["fmu_inputs"]), len(st["fmu_outputs"])
        # FMI 2.0's and 3.0's calls: the same order, their own signatures (runtime/fmi_calls)
        v3 = st["fmi_version"] == "3.0"
        step = (f"fmi3_do_step_(FMA[{row}, 3], FMA[{row}, 0], {c.t}, {c.h}, "
                f"FMV.ctypes.data + {8 * (at_out + n_out)})" if v3 else
                f"fmi2_do_step_(FMA[{row}, 3], FMA[{row}, 0], {c.t}, {c.h}, 1)")
        s = c.local("status")
        lines = [f"{s} = 0", *transfer(node, s, "set", range(n_in), c.inp),
                 f"if {s} == 0:", f"    {s} = {step}", *transfer(node, s, "get", range(n_out)),
                 f"{c.state('fault')} = 0.0 if {s} == 0 else math.nan",
                 f"if {s} != 0:",  # (why, for the message: an integer input's range, or 1)
                 f"    FMV[{why}] = {WHY_INTEGER}.0 if {s} == -{WHY_INTEGER} else 1.0"]
        return lines


class FmuOutput(Block):
    name = "FMU_OUT"
    family = "FMU"
    summary = "an output of an FMU instance, as its last step left it"
    sampled = True

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return UNKNOWN

    def out_type(self, node: Node, in_types: dict[str, str]) -> str:
        return output_type(node)

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = {output_value(node, node.statics['fmu_at'], node.statics['fmu_kind'])}"]


def input_ports(node: Node, feedthrough: bool) -> list[ArgSpec]:
    """An instance's inputs as ports: a boolean variable's a condition."""
    return [port(name, feedthrough=feedthrough, type=BOOL if kind == "boolean" else REAL)
            for name, kind in zip(node.statics["fmu_inputs"], node.statics["fmu_in_kinds"],
                                  strict=True)]


def output_type(node: Node) -> str:
    return BOOL if node.statics["fmu_kind"] == "boolean" else REAL


FMU = FmuStep()
FMU_OUT = FmuOutput()
