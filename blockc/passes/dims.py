"""The dimension of every signal, inferred from literals, parameters and the blocks' rules.

Each node's output dimension follows from its arguments' by its block's `output_dim` (INT
multiplies by time, TAB1 maps x's dimension to y's, ...); an expression's, by the operator table
(blockc/ir/ops.py). Feedback makes the graph cyclic, so the nodes are visited again until no
signal learns a dimension: a signal not known yet counts as unknown (it neither conflicts nor
propagates through a product). A mismatch between two known dimensions is a located error with a
note at the place each side's dimension came from.

Two modes (docs/language.md, "Units"):
- `check` (the default): a bare number (`2`, `x + 1`, a gain `kp = 4`) may be of any dimension
  (`0.5 * v` may be a rate times a speed), and so is a product with it: only what the units
  written in the diagram decide is checked, so a diagram without units passes as before.
- `strict`: a bare number is dimensionless, except zero, which stands for a zero of any
  dimension; so every addition of a dimensioned signal and a number needs the number's unit.
Inside `e as unit` nothing is checked: the value is stated to be in the unit.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import replace

from ..errors import BlockcError, CompileErrors, Note, Span
from ..ir import (
    Bin,
    DiagramIR,
    Fn,
    IExpr,
    Literal,
    Node,
    Par,
    PerInstance,
    Reduce,
    Sig,
    Un,
    signals_in,
)
from ..ir.dims import FREE, UNKNOWN, WILD, D, agrees, dimensionless, known, same
from ..ir.ops import STATED, operator_of
from ..units import Dim

__all__ = ["UNIT_MODES", "infer_dims"]

UNIT_MODES = ("check", "strict", "off")
_MAX_ERRORS = 20


def infer_dims(ir: DiagramIR, mode: str = "check", files: Mapping[str, str] | None = None
               ) -> dict[str, Dim | None]:
    """Every signal's dimension (None: a bare number's, or not known); raises the mismatches.
    `mode` strict makes every file strict, off checks nothing; else each file is checked as
    it says (`files`: path -> check, strict or off, from its `units` statement)."""
    if mode == "off":
        return {}
    return _Inference(ir, mode == "strict", dict(files or {})).run()


class _Inference:
    def __init__(self, ir: DiagramIR, strict: bool, files: dict[str, str]):
        self.ir, self.all_strict, self.files = ir, strict, files
        self.dims: dict[str, D] = {}
        self.errors: dict[int, BlockcError] = {}  # node id -> its first error
        self.guess = False  # close feedback loops (the second phase of `run`)
        self.users: dict[str, list[Node]] = {}  # signal -> the nodes that read it
        for node in ir.nodes:
            for e in (*node.inputs.values(), *node.params.values()):
                for name in signals_in(e):
                    self.users.setdefault(name, []).append(node)

    def run(self) -> dict[str, Dim | None]:
        # First only what follows from known dimensions (an operation with an operand not
        # known yet is not known), until nothing changes: a mismatch found there has both sides
        # known. Then feedback loops are closed by taking a sum's dimension from its known
        # operands. A guess next to a mistake can be wrong, so after each mismatch found while
        # guessing, the guesses start over without the failed node: one mistake, one message.
        self._settle(guess=False)
        settled = dict(self.dims)
        while len(self.errors) < _MAX_ERRORS:
            before = len(self.errors)
            self._settle(guess=True, stop_at_error=True)
            if len(self.errors) == before:
                break
            self.dims = dict(settled)
        if self.errors:
            errors = sorted(self.errors.values(), key=_position)
            raise errors[0] if len(errors) == 1 else CompileErrors(errors)
        return {name: d.dim for name, d in self.dims.items()}

    def _settle(self, guess: bool, stop_at_error: bool = False) -> None:
        """Visit the nodes until no signal learns a dimension (or, with `stop_at_error`, until
        a node fails): every node once, then again the readers of each signal that learned
        one (a signal learns at most twice: a bare number's, then a known one)."""
        self.guess = guess
        todo = deque(n for n in self.ir.nodes if n.id not in self.errors)
        queued = {n.id for n in todo}
        while todo:
            node = todo.popleft()
            queued.discard(node.id)
            try:
                d = FREE if self.unchecked(node) else self._natural(
                    node.block.output_dim(node, _Query(self, node)), node.span)
                learned = self._learn(node, d)
            except BlockcError as exc:
                self.errors[node.id] = exc
                if stop_at_error or len(self.errors) >= _MAX_ERRORS:
                    return
                continue
            if learned:
                for user in self.users.get(node.name, ()):
                    if user.id not in queued and user.id not in self.errors:
                        todo.append(user)
                        queued.add(user.id)

    def _learn(self, node: Node, d: D) -> bool:
        """Record what a node's output turned out to be; True if it is news."""
        old = self.dims.get(node.name)
        if d.dim is None and not d.wild:
            return False
        if old is not None and (old.dim == d.dim and old.wild == d.wild):
            return False
        if old is not None and old.dim is not None and d.dim is not None and \
                not agrees(old.dim, d.dim):
            # (a feedback loop gave the signal one dimension, its definition another)
            notes = [n for n in (old.note("it"),) if n is not None]
            raise BlockcError(f"'{node.name}' is {d.named()} by its definition, but "
                              f"{old.named()} where it feeds back", node.span, notes)
        if old is not None and old.dim is not None:
            return False  # known beats a bare number's
        origin = d.origin or node.span
        why = d.why if d.origin is not None else f"{node.kind}'s output"
        self.dims[node.name] = replace(d, origin=origin, why=why)
        return True

    # ---- expressions
    def expr(self, e: IExpr) -> D:
        if isinstance(e, Literal):
            return self._literal(e)
        if isinstance(e, Sig):  # (and Each: the same instance's element)
            d = self.dims.get(e.name, UNKNOWN)
            if d.dim is None:
                return d
            return D(d.dim, False, d.origin, f"'{e.name}' gets it from here")
        if isinstance(e, Par):
            return self._param(e)
        if isinstance(e, PerInstance | Reduce):
            args = e.values if isinstance(e, PerInstance) else e.args
            dims = [(f"instance {i}", self.expr(a)) for i, a in enumerate(args)]
            if not self.guess and any(d.dim is None and not d.wild for _, d in dims):
                return UNKNOWN
            return same(dims, e.span, "combine")
        op = operator_of(e)
        children = e.children()
        if op is STATED:  # `e as unit`: the unit's, its inside not checked
            return op.dims((WILD, self._literal(children[1])), None, e.span)  # type: ignore
        dims = tuple(self.expr(c) for c in children)
        if not self.guess and any(d.dim is None and not d.wild for d in dims):
            return UNKNOWN
        values = tuple(self._constant(c) for c in children)
        return self._natural(
            op.dims(dims, values if any(v is not None for v in values) else None, e.span), e.span)

    def _natural(self, d: D, span: Span | None) -> D:
        """A dimension no unit written in the diagram decided (a condition as 1 or 0, a count,
        sin's value, atan's angle, a DAC's volts) is kept in a strict file; elsewhere it is, like
        a bare number's, anything."""
        if d.origin is None and d.dim is not None and not self.strict(span):
            return FREE
        return d

    def strict(self, span: Span | None) -> bool:
        """Whether a number written at `span` is dimensionless (its file says `units strict`)."""
        return self.all_strict or (span is not None and self.files.get(span.file) == "strict")

    def unchecked(self, node: Node) -> bool:
        """A node written in a file that says `units off`, or a block called inside `e as
        unit`: its output may be anything."""
        return not node.checked_dims or (
            not self.all_strict and self.files.get(node.span.file) == "off")

    def _literal(self, e: Literal) -> D:
        if e.dim is not None:
            return known(e.dim, e.span, "its unit")
        if isinstance(e.value, bool):  # (as a number, 1 or 0)
            return dimensionless(e.span, "a condition") if self.strict(e.span) else FREE
        if e.value == 0 or math.isinf(e.value):
            return FREE  # zero of any dimension (and so is a product with it)
        if not self.strict(e.span):
            return FREE
        return dimensionless(e.span, "a number without a unit, in strict mode")

    def _param(self, e: Par) -> D:
        decl = self.ir.params.get(e.name)
        if decl is not None and decl.dim is not None:
            return known(decl.dim, decl.span, f"parameter '{e.name}'")
        if not self.strict(decl.span if decl else e.span):
            return FREE
        if self.ir.param_values.get(e.name) == 0:
            # zero: of any dimension where it is added or compared (a bound, an initial value),
            # a dimensionless factor in a product (a switch: `on * flow`)
            return WILD
        return dimensionless(decl.span if decl else e.span,
                             f"parameter '{e.name}' has no unit, in strict mode")

    def _constant(self, e: IExpr) -> float | None:
        """The value of a constant expression (a power's exponent, `x ^ (n + 1)`), else None."""
        if isinstance(e, Literal):
            return float(e.value)
        if isinstance(e, Par):
            value = self.ir.param_values.get(e.name)
            return None if value is None else float(value)
        if not isinstance(e, Bin | Un | Fn):
            return None
        args = [self._constant(c) for c in e.children()]
        if any(a is None for a in args):
            return None
        try:
            return float(operator_of(e).fold(*args))
        except (TypeError, ValueError, OverflowError):
            return None


class _Query:
    """One node's arguments, for its block's `output_dim` (blockc/ir/dims.py, DimQuery)."""

    def __init__(self, inference: _Inference, node: Node):
        self.inference, self.node = inference, node
        self.strict = inference.strict(node.span)

    def arg(self, name: str) -> D:
        e = self.node.inputs.get(name)
        if e is None:
            e = self.node.params.get(name)
        if e is None:
            return UNKNOWN
        if not self.strict and name not in self.node.arg_spans and isinstance(e, Literal) \
                and e.dim is None:
            # an argument not given: its default is no bare number of the user's (which may be
            # of any dimension here), but a block's neutral value (a gain of 1: a number; a
            # bound of 0 or inf: anything). (In a strict file every bare number is a number.)
            value = float(e.value)
            return FREE if value == 0 or math.isinf(value) else WILD
        return self.inference.expr(e)

    def array(self, name: str) -> D:
        if name not in self.node.statics:
            return UNKNOWN
        dim = self.node.statics.get(f"{name}_dim")
        if dim is not None:
            spans = self.node.statics.get(f"{name}_spans")
            first = spans[0] if spans and not isinstance(spans[0], list) else None
            return known(dim, first or self.node.arg_spans.get(name, self.node.span),
                         f"the unit of {name}")
        where = self.node.arg_spans.get(name, self.node.span)
        if self.node.statics.get("file"):  # a table file's numbers have no units
            where = self.node.arg_spans.get("file", self.node.span)
            return FREE if not self.inference.strict(where) else dimensionless(
                where, "a table file's numbers")
        if not self.inference.strict(where):
            return FREE
        return dimensionless(where, f"{name} has no unit, in strict mode")

    def agree(self, *items: str | tuple[str, D]) -> D:
        named = [(f"'{i}'", self.arg(i)) if isinstance(i, str) else i for i in items]
        common = same(named, self.node.span, "combine", self._mismatch)
        if not self.inference.guess and any(d.dim is None and not d.wild for _, d in named):
            return UNKNOWN  # (the known ones agree; the rest is not known yet)
        return common

    def _mismatch(self, a_label: str, a: D, label: str, d: D) -> BlockcError:
        notes = [n for n in (a.note(a_label), d.note(label)) if n is not None]
        return BlockcError(f"{self.node.kind}: {a_label} is {a.named()}, but {label} is "
                           f"{d.named()}; they must have one dimension", self._span_of(label),
                           notes or [Note(f"in '{self.node.name}'", self.node.span)])

    def _span_of(self, label: str):
        name = label.strip("'")
        return self.node.arg_spans.get(name, self.node.span)


def _position(exc: BlockcError) -> tuple:
    span = exc.span
    return (span.file, span.line, span.col) if span is not None else ("", 0, 0)
