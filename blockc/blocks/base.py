"""What a block is: its arguments, ports, states, feedthrough, checks and emitted code.

A block class is stateless; what differs between two INT blocks lives in their `Node`. Code is
emitted as Python source lines through an `EmitContext`, which maps ports, parameters and states of
one node to the local variable names of the generated frame function. Only those names, numeric
literals and the helper names of `blockc.runtime` ever appear in what a block emits.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar

from ..errors import BlockcError
from ..ir import BOOL, REAL, Node
from ..ir.dims import UNKNOWN, D, DimQuery, dimensionless
from ..units import Dim

__all__ = ["ArgSpec", "StateSpec", "Block", "EmitContext", "port", "param", "static", "choice",
           "array", "matrix", "string", "REQUIRED"]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED: Any = _Required()


@dataclass(frozen=True)
class ArgSpec:
    """One argument of a block call.

    kind:
      port    a signal input: any expression; `feedthrough` says whether the block's output in
              the same frame depends on it (this is what the scheduler sorts on)
      param   a number fixed for a run (a constant expression); tunable with --set, no recompile
      static  a number fixed at compile time (a count, an index): it shapes the generated code
      choice  one of a few names (`extrap = clamp`)
      array   a list of numbers, inline
      matrix  a list of rows, each a list of numbers of the same length: [[1, 2], [3, 4]]
      string  a text such as a file path (never reaches generated code)
    """

    name: str
    kind: str
    default: Any = REQUIRED
    doc: str = ""
    feedthrough: bool = True
    type: str = REAL  # port type: real | bool | any
    dim: Dim | None = None  # expected dimension of a param/static literal
    choices: tuple[str, ...] = ()
    integer: bool = False
    minimum: float | None = None
    maximum: float | None = None

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


def port(name: str, doc: str = "", *, feedthrough: bool = True, type: str = REAL,
         default: Any = REQUIRED) -> ArgSpec:
    return ArgSpec(name, "port", default, doc, feedthrough=feedthrough, type=type)


def param(name: str, default: Any = REQUIRED, doc: str = "", *, dim: Dim | None = None) -> ArgSpec:
    return ArgSpec(name, "param", default, doc, dim=dim)


def static(name: str, default: Any = REQUIRED, doc: str = "", *, integer: bool = True,
           minimum: float | None = None, maximum: float | None = None) -> ArgSpec:
    return ArgSpec(name, "static", default, doc, integer=integer, minimum=minimum, maximum=maximum)


def choice(name: str, choices: tuple[str, ...], default: str, doc: str = "") -> ArgSpec:
    return ArgSpec(name, "choice", default, doc, choices=choices)


def array(name: str, default: Any = REQUIRED, doc: str = "", *,
          dim: Dim | None = None) -> ArgSpec:
    return ArgSpec(name, "array", default, doc, dim=dim)


def matrix(name: str, default: Any = REQUIRED, doc: str = "") -> ArgSpec:
    return ArgSpec(name, "matrix", default, doc)


def string(name: str, default: Any = REQUIRED, doc: str = "") -> ArgSpec:
    return ArgSpec(name, "string", default, doc)


@dataclass(frozen=True)
class StateSpec:
    """A variable of one node that lives across phases or frames.

    Every name a block emits through `EmitContext.state` is declared here, with its type and
    size: a replicated node keeps it in an array with one element (or row) per instance.
    """

    key: str  # suffix of the state's variable name
    # "cont" integrated by the method | "disc" updated once per frame | "temp" a value the
    # outputs phase hands to the update phase of the same frame (not a state: never checked)
    kind: str
    what: str = ""  # human description for messages ("integrator state")
    dtype: str = "f8"  # f8 (float) | b1 (bool) | i8 (integer)
    size: int = 0  # 0: a scalar; n > 0: an array of n numbers

    @property
    def checked(self) -> bool:
        """Part of the default finiteness check: a scalar float state."""
        return self.kind != "temp" and self.dtype == "f8" and self.size == 0


class EmitContext:
    """Names of one node's variables in the generated code (filled in by the code generator)."""

    def __init__(self, node: Node, out: str, inputs: dict[str, str | Callable[[], str]],
                 params: dict[str, str],
                 state_name: Callable[[str], str], t: str, h: str, k: str, table_base: str,
                 const: Callable[[str], str] | None = None):
        self.node = node
        self._const = const or (lambda key: str(node.block.instance_constants(node)[key]))
        self.out = out
        self._inputs = inputs
        self._params = params
        self._state_name = state_name
        self.t = t
        self.h = h
        self.k = k
        self.td = table_base
        self.stage = False  # True while re-evaluating the continuous path at a Runge-Kutta stage
        self.image_in = "IN"  # the input image (I/O blocks read it)
        self.image_out = "OUT"  # the output image (I/O blocks write it)
        # lines that compute temporaries of deep inputs, to be emitted before the block's own
        # (the code generator places them: Layout.lines)
        self.prelude: list[str] = []

    def inp(self, port_name: str) -> str:
        code = self._inputs[port_name]
        if callable(code):  # a deep input, compiled into temporaries when first read
            code = self._inputs[port_name] = code()
        return code

    def par(self, name: str) -> str:
        return self._params[name]

    def state(self, key: str) -> str:
        """A declared state (`Block.states`) of this node."""
        return self._state_name(key)

    def local(self, key: str) -> str:
        """A scratch variable used within one phase's lines only (a loop counter)."""
        return f"l{self.node.id}_{key}"

    def static(self, name: str) -> Any:
        return self.node.statics[name]

    def table_int(self, k: int) -> str:
        """The offset (k = 0) or the length of array k - 1 of this node's table data in TD, as
        a literal: numba specializes the look-up helper for it, and LLVM folds the constants
        into the search (a 1.6 times faster spring_pi than the same numbers read from TI)."""
        offset, lengths = self.node.statics["table_offset"], self.node.statics["table_lengths"]
        return str(offset if k == 0 else lengths[k - 1])

    def const(self, key: str) -> str:
        """An integer of `Block.instance_constants` (a channel, a stream key) as code."""
        return self._const(key)


class Block:
    """Base class of every block. Subclasses set the class attributes and override emitters."""

    name: ClassVar[str]
    family: ClassVar[str]
    summary: ClassVar[str]
    details: ClassVar[str] = ""  # semantics beyond the summary, for docs/blocks.md
    args: ClassVar[tuple[ArgSpec, ...]] = ()
    # The output is a sample held for the whole frame (discrete and I/O blocks): never
    # recomputed at the intermediate stages of a Runge-Kutta step.
    sampled: ClassVar[bool] = False
    # The output depends on time: recomputed at stage times when it feeds a continuous state.
    time_source: ClassVar[bool] = False
    output_type: ClassVar[str] = REAL
    # Statics that reach the code only through `instance_constants` (an I/O channel): they may
    # differ between the instances of a for loop that is emitted as one loop.
    instance_statics: ClassVar[tuple[str, ...]] = ()

    # ---- declarations
    def arg(self, name: str) -> ArgSpec:
        for a in self.args:
            if a.name == name:
                return a
        raise KeyError(name)

    def ports(self, node: Node | None = None) -> list[ArgSpec]:
        """The input ports: the declared ones (a block whose ports depend on what it is given,
        an FMU's, says them for `node`)."""
        return [a for a in self.args if a.kind == "port"]

    def feedthrough_ports(self, node: Node) -> list[str]:
        return [a.name for a in self.ports(node) if a.feedthrough]

    def states(self, node: Node) -> list[StateSpec]:
        return []

    def out_type(self, node: Node, in_types: dict[str, str]) -> str:
        return self.output_type

    def output_dim(self, node: Node, q: DimQuery) -> D:
        """The output's dimension from the arguments' (blockc/ir/dims.py, checked by
        passes/dims.py); arguments that must agree are checked here too. A condition's output
        is dimensionless; a block whose output follows its inputs overrides this."""
        return dimensionless() if self.output_type == BOOL else UNKNOWN

    def instance_constants(self, node: Node) -> dict[str, int]:
        """Integers the emitted code uses that may differ between the instances of a for loop
        (an I/O channel): emitted through `EmitContext.const`, from an array when replicated."""
        return {}

    # ---- checks (raise BlockcError at node.arg_spans[...] / node.span)
    def check(self, node: Node) -> None:
        """Compile-time checks of static arguments and literal parameters."""

    def check_values(self, node: Node, values: dict[str, float]) -> None:
        """Checks of run-time parameter values, repeated whenever parameters change."""

    def fail(self, node: Node, arg: str | None, message: str) -> BlockcError:
        span = node.arg_spans.get(arg, node.span) if arg else node.span
        return BlockcError(f"{self.name}: {message}", span)

    def require_positive(self, node: Node, values: dict[str, float], name: str,
                         what: str) -> None:
        v = values[name]
        if not (v > 0.0 and math.isfinite(v)):  # also rejects nan
            raise self.fail(node, name, f"{what} '{name}' must be positive and finite, got {v:g}")

    def require_finite(self, node: Node, values: dict[str, float], *names: str) -> None:
        for name in names:
            if not math.isfinite(values[name]):
                raise self.fail(node, name, f"'{name}' must be finite, got {values[name]:g}")

    # ---- code
    def emit_init(self, node: Node, c: EmitContext) -> list[str]:
        return []

    def emit_output(self, node: Node, c: EmitContext) -> list[str]:
        raise NotImplementedError

    def derivatives(self, node: Node, c: EmitContext) -> dict[str, str]:
        """Continuous state key -> derivative expression (inputs read at the current stage)."""
        return {}

    def clamp(self, node: Node, c: EmitContext, key: str) -> list[str]:
        """Lines applied to a continuous state after each stage and step (limits)."""
        return []

    def emit_update(self, node: Node, c: EmitContext) -> list[str]:
        """Discrete state update, once per frame, from inputs at t_k."""
        return []

    def restarts(self, node: Node, c: EmitContext) -> str | None:
        """An expression true in a frame whose continuous states something other than the
        integration set (an FMU's event): a multistep method (ab2) starts its states again
        from one step, as at frame 0. None: never."""
        return None

    def emit_retune(self, node: Node, c: EmitContext) -> list[str]:
        """Lines that bring a state that follows a parameter's value, not the past, to the
        values in force: run where a call resumes a run (from a saved state, or the next
        stretch of one) and where a live run's parameter write lands. A NOISE's stream follows
        its seed: a run from a saved state with another seed draws that seed's numbers."""
        return []

    def emit_safe(self, node: Node, c: EmitContext) -> list[str]:
        """Lines that write the block's safe output (run on a fault, before the run stops)."""
        return []

    def finite_checks(self, node: Node, c: EmitContext) -> list[str | tuple[str, str]]:
        """Expressions that must stay finite after the update phase (default: scalar states),
        each on its own or with what it guards for a message (else the first state's what)."""
        return [c.state(s.key) for s in self.states(node) if s.checked]

