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
"""

from __future__ import annotations

from ..ir import Node
from ..ir.dims import UNKNOWN, D, DimQuery
from .base import ArgSpec, Block, EmitContext, StateSpec, port

__all__ = ["FMU", "FMU_OUT", "FmuOutput", "FmuStep"]


class FmuStep(Block):
    name = "FMU"
    family = "FMU"
    summary = "a co-simulation FMU, stepped once a frame (its inputs at t_k, a step over h)"
    sampled = True

    def ports(self, node: Node | None = None) -> list[ArgSpec]:
        if node is None:
            return []
        return [port(name, feedthrough=False) for name in node.statics["fmu_inputs"]]

    def states(self, node: Node) -> list[StateSpec]:
        return [StateSpec("fault", "disc", "step of the FMU")]

    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.state('fault')} = 0.0"]

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = 0.0"]  # (its value is its outputs', `gb.y`)

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        row, at_in, at_out = (node.statics[k] for k in ("fmu_row", "fmu_in_at", "fmu_out_at"))
        n_in, n_out = len(node.statics["fmu_inputs"]), len(node.statics["fmu_outputs"])
        # FMI 2.0's and 3.0's calls: the same order, their own signatures (runtime/fmi_calls)
        v3 = node.statics["fmi_version"] == "3.0"
        values = "fmi3_floats_" if v3 else "fmi2_reals_"
        step = (f"fmi3_do_step_(FMA[{row}, 3], FMA[{row}, 0], {c.t}, {c.h}, "
                f"FMV.ctypes.data + {8 * (at_out + n_out)})" if v3 else
                f"fmi2_do_step_(FMA[{row}, 3], FMA[{row}, 0], {c.t}, {c.h}, 1)")
        st = c.local("status")
        lines = [f"FMV[{at_in + j}] = {c.inp(name)}"
                 for j, name in enumerate(node.statics["fmu_inputs"])]
        lines.append(f"{st} = 0")
        if n_in:
            lines.append(f"{st} = {values}(FMA[{row}, 1], FMA[{row}, 0], FMR.ctypes.data + "
                         f"{4 * at_in}, {n_in}, FMV.ctypes.data + {8 * at_in})")
        lines += [f"if {st} == 0:", f"    {st} = {step}"]
        if n_out:
            lines += [f"if {st} == 0:",
                      f"    {st} = {values}(FMA[{row}, 2], FMA[{row}, 0], FMR.ctypes.data "
                      f"+ {4 * at_out}, {n_out}, FMV.ctypes.data + {8 * at_out})"]
        lines.append(f"{c.state('fault')} = 0.0 if {st} == 0 else math.nan")
        return lines


class FmuOutput(Block):
    name = "FMU_OUT"
    family = "FMU"
    summary = "an output of an FMU instance, as its last step left it"
    sampled = True

    def output_dim(self, node: Node, q: DimQuery) -> D:
        return UNKNOWN

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        return [f"{c.out} = FMV[{node.statics['fmu_at']}]"]


FMU = FmuStep()
FMU_OUT = FmuOutput()
