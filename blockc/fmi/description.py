"""What an FMU says of itself, read and checked through fmpy before anything is compiled.

`read_fmu(path, where)` opens the FMU (a zip), reads its model description and checks what a
diagram needs of it: that it is FMI 2.0 or 3.0, that it has the interface asked for
(co-simulation or model exchange) and a binary for this machine. `FmuModel.variable(name,
causality)` finds a variable by name for an FMU block's input, output or parameter. Each
mistake is one message at `where` (the FMU block's path argument, or the argument naming the
variable), with "did you mean" where a name is close to one the FMU has.

fmpy is imported here, and only here and where an FMU runs: a diagram without an FMU does not
pay for its import (about 0.12 s).
"""

from __future__ import annotations

import functools
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path

from ..errors import BlockcError, Span, clip, did_you_mean

__all__ = ["CO_SIMULATION", "FmuModel", "FmuVariable", "MODEL_EXCHANGE", "check_step", "read_fmu"]

CO_SIMULATION = "co-simulation"
MODEL_EXCHANGE = "model exchange"
VERSIONS = ("2.0", "3.0")
# the kinds of variable an FMU block reads and writes (real, integer, boolean), by each FMI
# version's names of the types it maps to them: FMI 2.0's Integer and Enumeration are C ints,
# FMI 3.0's Int32 a C int (its Enumeration is an Int64, not read)
KINDS = {"2.0": {"Real": "real", "Integer": "integer", "Enumeration": "integer",
                 "Boolean": "boolean"},
         "3.0": {"Float64": "real", "Int32": "integer", "Boolean": "boolean"}}


@dataclass(frozen=True)
class FmuVariable:
    name: str
    value_reference: int
    causality: str  # input | output | parameter | calculatedParameter | local | independent
    variability: str  # constant | fixed | tunable | discrete | continuous
    type: str  # Real (FMI 2), Float64 (FMI 3), Integer, Boolean, ...
    start: str | None  # as the description writes it
    unit: str | None
    array: bool = False  # FMI 3.0: an array variable (its dimensions), not read


@dataclass
class FmuModel:
    """An FMU's model description, as a diagram uses it."""

    path: Path
    name: str  # the model's name
    fmi_version: str  # "2.0" | "3.0"
    guid: str  # FMI 2's guid, FMI 3's instantiationToken
    interfaces: dict[str, str]  # co-simulation / model exchange -> its model identifier
    interface: str = CO_SIMULATION  # the one a diagram uses
    variables: dict[str, FmuVariable] = field(default_factory=dict)
    step_size: float | None = None  # the default experiment's, if it says one
    variable_step: bool = True  # co-simulation: whether it takes a step other than its default
    fixed_step: float | None = None  # FMI 3.0's fixedInternalStepSize: a frame is a multiple
    where: Span | None = None  # the block argument that named the file
    # model exchange: its continuous states (their variables' names, in the order of its
    # derivatives), how many event indicators it has, and what each output depends on (the
    # names of the variables; None: on every one, as the standard reads a missing list)
    states: list[str] = field(default_factory=list)
    n_indicators: int = 0
    dependencies: dict[str, tuple[str, ...] | None] = field(default_factory=dict)

    def kind(self, v: FmuVariable) -> str | None:
        """real, integer or boolean: how a diagram sees `v` (None: a type it does not read)."""
        return None if v.array else KINDS[self.fmi_version].get(v.type)

    def variable(self, name: str, causality: tuple[str, ...], what: str,
                 where: Span | None) -> FmuVariable:
        """The variable `name`, which must be of one of `causality` (`what` says it, as "an
        input") and of a type a diagram reads (`kind`); else a message at `where`."""
        v = self.variables.get(name)
        if v is None:
            of_kind = [n for n, x in self.variables.items() if x.causality in causality]
            raise BlockcError(f"FMU '{self.name}' has no variable '{clip(name)}'"
                              f"{did_you_mean(name, of_kind or self.variables)}", where)
        if v.causality not in causality:
            raise BlockcError(f"'{clip(name)}' is {_article(v.causality)} of FMU '{self.name}', "
                              f"not {what}", where)
        if v.array:
            raise BlockcError(f"'{clip(name)}' of FMU '{self.name}' is an array: an FMU block "
                              "reads and writes scalar variables only", where)
        if self.kind(v) is None:
            types = ", ".join(KINDS[self.fmi_version])
            raise BlockcError(f"'{clip(name)}' of FMU '{self.name}' is of type {v.type}: an FMU "
                              f"block reads and writes FMI {self.fmi_version}'s {types} "
                              "variables only", where)
        return v


def _article(causality: str) -> str:
    return {"input": "an input", "output": "an output", "parameter": "a parameter",
            "calculatedParameter": "a calculated parameter", "independent": "the independent "
            "variable", "local": "a local variable"}.get(causality, f"a {causality} variable")


def read_fmu(path: Path, where: Span | None, interface: str | None = None) -> FmuModel:
    """The FMU at `path`, checked to offer `interface` (None: co-simulation if it offers it,
    else model exchange) with a binary for this machine. Read
    once for each content of the file (by its size and time of change): the compile and each
    run that instantiates it share what it says (2 ms of fmpy's parsing, beside an
    instantiation's 6)."""
    if not path.is_file():
        raise BlockcError(f"FMU file not found: {path}", where)
    stat = path.stat()
    try:
        model = _described(path.resolve(), path, stat.st_size, stat.st_mtime_ns, interface)
    except BlockcError as exc:  # (made at no place: it is at this call's)
        raise BlockcError(exc.message, where) from None
    return replace(model, where=where)


@functools.lru_cache(maxsize=64)
def _described(key: Path, path: Path, size: int, mtime_ns: int,
               interface: str | None) -> FmuModel:
    """The model of the file `key` with that size and time of change (`path`, as the diagram
    names it, is what its messages say)."""
    return _read(path, interface)


def _read(path: Path, interface: str | None) -> FmuModel:
    if not zipfile.is_zipfile(path):
        raise BlockcError(f"{path} is not an FMU (an FMU is a zip archive)")
    import fmpy
    from fmpy.model_description import read_model_description

    try:
        md = read_model_description(str(path), validate=True)
    except KeyError:
        raise BlockcError(f"{path} is not an FMU: it has no modelDescription.xml") from None
    except Exception as exc:  # (fmpy raises its own kinds, and lxml's, for a bad description)
        text = " ".join(str(exc).split())
        raise BlockcError(f"{path}: the model description is not valid: "
                          f"{clip(text, 200)}") from None
    if md.fmiVersion not in VERSIONS:
        raise BlockcError(f"{path} is an FMI {md.fmiVersion} FMU; blockc runs FMI 2.0 and 3.0")
    interfaces = {kind: element.modelIdentifier for kind, element in
                  ((CO_SIMULATION, md.coSimulation), (MODEL_EXCHANGE, md.modelExchange))
                  if element is not None}
    if interface is None:
        interface = CO_SIMULATION if CO_SIMULATION in interfaces else MODEL_EXCHANGE
    if interface not in interfaces:
        offered = " and ".join(interfaces) or "no interface"
        raise BlockcError(f"FMU '{md.modelName}' offers {offered}, not {interface}")
    # (fmpy names a platform as FMI 2.0 does, linux64, whichever folder the FMU uses)
    platforms = fmpy.supported_platforms(str(path))
    if fmpy.platform not in platforms:
        folder = fmpy.platform if md.fmiVersion == "2.0" else fmpy.platform_tuple
        has = f"it has {', '.join(platforms)}" if platforms else "it has none"
        raise BlockcError(f"FMU '{md.modelName}' has no binary for this machine "
                          f"(binaries/{folder}); {has}")
    model = FmuModel(path, md.modelName, md.fmiVersion,
                     md.guid if md.fmiVersion == "2.0" else md.instantiationToken, interfaces,
                     interface=interface)
    for v in md.modelVariables:
        model.variables[v.name] = FmuVariable(v.name, int(v.valueReference), v.causality,
                                              v.variability, v.type, v.start,
                                              getattr(v, "unit", None),
                                              bool(getattr(v, "dimensions", None)))
    experiment = md.defaultExperiment
    if experiment is not None and experiment.stepSize is not None:
        model.step_size = float(experiment.stepSize)
    if md.coSimulation is not None:
        model.variable_step = bool(md.coSimulation.canHandleVariableCommunicationStepSize)
        fixed = getattr(md.coSimulation, "fixedInternalStepSize", None)
        model.fixed_step = float(fixed) if fixed else None
    if interface == MODEL_EXCHANGE:
        arrays = [d.variable.derivative.name for d in md.derivatives
                  if getattr(d.variable.derivative, "dimensions", None)]
        if arrays or any(getattr(e.variable, "dimensions", None) for e in md.eventIndicators):
            raise BlockcError(f"FMU '{md.modelName}' has array states or event indicators "
                              f"({', '.join(clip(a) for a in arrays) or 'its indicators'}): "
                              "blockc integrates scalar ones only")
        model.states = [d.variable.derivative.name for d in md.derivatives]
        model.n_indicators = int(md.numberOfEventIndicators)
        model.dependencies = {
            o.variable.name: None if o.dependencies is None else
            tuple(v.name for v in o.dependencies) for o in md.outputs}
    return model


def check_step(name: str, fixed: float | None, frame: float, where: Span | None) -> None:
    """A frame an FMU that steps internally by `fixed` s cannot take: not a whole multiple."""
    if fixed is None:
        return
    n = round(frame / fixed)
    if n < 1 or abs(n * fixed - frame) > 1e-9 * frame:
        raise BlockcError(f"FMU '{name}' steps internally by {fixed:g} s: the frame "
                          f"({frame:g} s) must be a whole multiple of it", where)
