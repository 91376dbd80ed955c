"""`gb = FMU("gearbox.fmu", u = x, T = 0.2 s)`: an FMU instance, elaborated.

The statement names an instance, as a subsystem's does: its outputs are `gb.<output>` for each
real output of the FMU whose name is an identifier. The first argument is the file (relative to
the file that says it); a second, "co-simulation" or "model exchange", chooses the interface
of an FMU that offers both (without it: co-simulation where the FMU offers it); the others
name the FMU's inputs (any expression) and parameters (constant expressions) by the FMU's own
names. Every real parameter of the FMU becomes a
parameter of the diagram, `gb.<name>`, its default the value given here or the FMU's start
value, so `--set gb.T=0.3` reaches it like any other. An input not given keeps the FMU's start
value. The model description is read here (fmi/description.py): a wrong name is a located
error with "did you mean".
"""

from __future__ import annotations

from pathlib import Path

from ..blocks.fmu import FMU, FMU_OUT
from ..blocks.fmu_exchange import AFTER_STATES, DERIVATIVES, FMU_ME, FMU_ME_IN, FMU_ME_OUT, GOT_BY
from ..errors import BlockcError, Span, did_you_mean
from ..fmi import FmuModel, read_fmu
from ..fmi.description import CO_SIMULATION, MODEL_EXCHANGE
from ..ir import IExpr, Literal, ParamDecl, Sig
from ..syntax import ast
from .consteval import require_const
from .context import ElabContext
from .lowering import lower
from .scope import Instance, Scope

__all__ = ["declare_fmu", "elaborate_fmu", "fmu_called"]

FMU_CALL = "FMU"
_PARAMETER_VARIABILITY = ("fixed", "tunable")


def fmu_called(value: ast.Expr) -> bool:
    """Whether a statement's value instantiates an FMU."""
    return isinstance(value, ast.Call) and value.func == FMU_CALL


INTERFACES = (CO_SIMULATION, MODEL_EXCHANGE)


def _file(call: ast.Call) -> tuple[Path, Span]:
    first = call.args[0] if call.args else None
    if first is None or first.name is not None or not isinstance(first.value, ast.String):
        raise BlockcError('FMU takes its file first, as a string: FMU("gearbox.fmu", u = x)',
                          first.span if first is not None else call.span)
    path = Path(first.value.value)
    if not path.is_absolute():
        path = Path(call.span.file).parent / path
    return path, first.value.span


def _interface(call: ast.Call) -> str | None:
    """The interface the second argument chooses, if it is one (a string)."""
    second = call.args[1] if len(call.args) > 1 else None
    if second is None or second.name is not None or not isinstance(second.value, ast.String):
        return None
    said = second.value.value
    if said not in INTERFACES:
        raise BlockcError(f"an FMU's interface is \"co-simulation\" or \"model exchange\", not "
                          f"\"{said[:40]}\"{did_you_mean(said, INTERFACES)}", second.value.span)
    return said


def declare_fmu(scope: Scope, target: str, call: ast.Call) -> Instance:
    """The instance `target` names: the FMU read, its outputs known."""
    path, where = _file(call)
    model = read_fmu(path, where, _interface(call))
    outputs = [name for name, v in model.variables.items()
               if v.causality == "output" and model.kind(v) and name.isidentifier()]
    definition = ast.Definition("FMU", model.name, where, (), call.span, str(path))
    return Instance(f"{scope.prefix}{target}.", definition, outputs, model)


def elaborate_fmu(ctx: ElabContext, stmt: ast.Assign, scope: Scope) -> None:
    """The instance's nodes: the one that steps it, one per output; its parameters."""
    inst = scope.instances[stmt.target]
    model: FmuModel = inst.fmu
    call = stmt.value
    assert isinstance(call, ast.Call)
    if ctx.task is not None:  # (it steps or integrates over every frame)
        raise BlockcError("an FMU runs every frame and cannot be inside a task (every, on): "
                          "instantiate it outside and give it the task's signals", stmt.span)
    inputs, given, arg_spans = {}, {}, {}
    for arg in call.args[2 if _interface(call) else 1:]:
        if arg.name is None:
            raise BlockcError("FMU takes its file first, then its interface if it chooses "
                              "one, then the FMU's inputs and parameters by name (u = x)",
                              arg.span)
        name_span = Span(arg.span.file, arg.span.line, arg.span.col, arg.span.line,
                         arg.span.col + len(arg.name))
        if arg.name in inputs or arg.name in given:
            raise BlockcError(f"argument '{arg.name}' is given twice", arg.span)
        v = model.variable(arg.name, ("input", "parameter"), "an input or a parameter",
                           name_span)
        value = lower(ctx, arg.value, scope)
        arg_spans[arg.name] = arg.value.span
        if v.causality == "input":
            inputs[arg.name] = value
        else:
            require_const(value, f"parameter '{arg.name}' of FMU '{model.name}'")
            given[arg.name] = value
    prefix = inst.prefix
    params = []
    for name, v in model.variables.items():
        if v.causality != "parameter" or model.kind(v) is None or \
                v.variability not in _PARAMETER_VARIABILITY:
            continue
        full = prefix + name
        default = given.get(name)
        if default is None:
            default = Literal(call.span, _start(v.start))
        ctx.params[full] = ParamDecl(full, default, arg_spans.get(name, call.span))
        params.append(name)
    node = prefix[:-1]
    exchange = model.interface == MODEL_EXCHANGE
    # reals first (one call gets or sets them all: blocks/fmu.py), and for model exchange
    # the outputs that depend on no input the diagram gives before the others (FmuExchange's)
    # (a model-exchange FMU's discrete inputs after its continuous ones: they are set in event
    # mode, at the next frame time, so no output depends on them within a frame)
    inputs = dict(sorted(inputs.items(), key=lambda item: (
        exchange and _discrete(model, item[0]), _KIND_ORDER[_kind(model, item[0])])))
    continuous = {n: e for n, e in inputs.items() if not _discrete(model, n)}
    outputs = sorted(inst.outputs, key=lambda name: (
        exchange and _feedthrough(model, name, continuous), _KIND_ORDER[_kind(model, name)]))
    # (no names of nodes or parameters in the statics: a system's merge renames those; the
    # instance's are its node's name, its outputs' `<node>.<output>`, its parameters likewise)
    statics = {"fmu_path": str(model.path), "fmi_version": model.fmi_version,
               "fmu_name": model.name, "fmu_fixed_step": model.fixed_step,
               "fmu_interface": model.interface,
               "fmu_inputs": list(inputs), "fmu_outputs": outputs, "fmu_params": params,
               "fmu_in_kinds": [_kind(model, n) for n in inputs],
               "fmu_in_discrete": [exchange and _discrete(model, n) for n in inputs],
               "fmu_out_kinds": [_kind(model, n) for n in outputs],
               "fmu_in_refs": [model.variables[n].value_reference for n in inputs],
               "fmu_out_refs": [model.variables[n].value_reference for n in outputs]}
    text = f"{node} = {ast.render(call)}"
    if not exchange:
        ctx.add_node(node, FMU, inputs, {}, statics, stmt.span, arg_spans, text,
                     anonymous=True)
        of = {name: {} for name in outputs}
    else:
        n_free = sum(not _feedthrough(model, name, continuous) for name in outputs)
        statics |= {"fmu_nx": len(model.states), "fmu_nz": model.n_indicators,
                    "fmu_state_names": list(model.states), "fmu_n_free": n_free}
        given_in = f"{node}.(inputs)"
        ctx.add_node(node, FMU_ME, {DERIVATIVES: Sig(stmt.span, given_in)}, {}, statics, stmt.span,
                     arg_spans, text, anonymous=True)
        ctx.add_node(given_in, FMU_ME_IN, {AFTER_STATES: Sig(stmt.span, node), **inputs}, {},
                     dict(statics), stmt.span, arg_spans,
                     f"{given_in} = the inputs of FMU {model.name}", anonymous=True)
        of = {name: {GOT_BY: Sig(stmt.span, node if j < n_free else given_in)}
              for j, name in enumerate(outputs)}
    for j, output in enumerate(outputs):
        ctx.add_node(prefix + output, FMU_ME_OUT if exchange else FMU_OUT, of[output], {},
                     {"fmu_output": j, "fmu_kind": _kind(model, output),
                      "fmi_version": model.fmi_version}, stmt.span, {},
                     f"{prefix}{output} = output {output} of FMU {model.name}")
    ctx.instance_outputs[node] = list(inst.outputs)


_KIND_ORDER = {"real": 0, "integer": 1, "boolean": 2}


def _kind(model: FmuModel, name: str) -> str:
    kind = model.kind(model.variables[name])
    assert kind is not None
    return kind


def _discrete(model: FmuModel, name: str) -> bool:
    """Whether an input may change only in event mode (all but continuous reals)."""
    return model.variables[name].variability != "continuous"


def _start(start: str | None) -> float:
    """A parameter's default from its start value: a number, or a boolean's true/false as
    1/0 (0 without one)."""
    if start is None:
        return 0.0
    said = start.strip().lower()
    return 1.0 if said == "true" else 0.0 if said == "false" else float(start)


def _feedthrough(model: FmuModel, output: str, inputs: dict[str, IExpr]) -> bool:
    """Whether a model-exchange FMU's `output` depends on an input the diagram gives, as its
    model description says (a missing list of dependencies: on every one)."""
    depends = model.dependencies.get(output)
    return bool(inputs) if depends is None else any(name in inputs for name in depends)
