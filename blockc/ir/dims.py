"""A signal's dimension as the dimension check sees it: known, a bare number's, or not known.

The check (blockc/passes/dims.py) gives every expression a `D`: its `Dim` when it is known; for a
bare number (`2`, a parameter given without a unit) a wildcard that takes the dimension of what
it is added to or compared with, and counts as dimensionless in a product (`2 * x`, `x + 1`); or
nothing yet (a signal whose definition has not been seen, in a feedback loop). Each known
dimension remembers where it came from (a literal's unit, a parameter, a block's rule), so a
mismatch can say why each side is what it is. The rules here are the ones every block's
`output_dim` and every operator of the language combine dimensions with.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from ..errors import BlockcError, Note, Span
from ..units import DIMENSIONLESS, Dim, article

__all__ = ["D", "UNKNOWN", "WILD", "FREE", "DimQuery", "agrees", "carries_angle", "known",
           "fixed", "same", "times", "over", "power", "dimensionless"]


@dataclass(frozen=True)
class D:
    dim: Dim | None  # None: a bare number's (wild) or not known yet
    wild: bool = False  # a bare number: any dimension where it is added or compared
    origin: Span | None = None  # where the dimension came from
    why: str = ""  # what gave it: "the unit of 2 kg", "parameter bore", "TIME"
    # a parameter given without a unit: its dimension is not stated, so a product with it
    # could be anything too (a bare literal, `2 * x`, is a dimensionless factor)
    free: bool = False

    @property
    def is_known(self) -> bool:
        return self.dim is not None

    def named(self) -> str:
        return article(str(self.dim)) if self.dim is not None else "a number"

    def note(self, side: str) -> Note | None:
        """A note saying where this side's dimension came from."""
        if self.dim is None or self.origin is None:
            return None
        why = f" ({self.why})" if self.why else ""
        return Note(f"{side} is {self.named()}{why}", self.origin)


UNKNOWN = D(None)
WILD = D(None, wild=True)
FREE = D(None, wild=True, free=True)


def known(dim: Dim, origin: Span | None, why: str) -> D:
    return D(dim, False, origin, why)


def dimensionless(origin: Span | None = None, why: str = "") -> D:
    return D(DIMENSIONLESS, False, origin, why)


def agrees(a: Dim, b: Dim) -> bool:
    """One dimension, the angle aside: between signals the radian is a ratio, as in SI, so a
    torque times an angular speed is a power and dV/da times the speed a volume flow. (Where a
    block argument asks for a dimension the angle counts: a frequency in Hz is not an angular
    speed, units.check_dim.)"""
    return a.exps[:-1] == b.exps[:-1]


def carries_angle(a: Dim, b: Dim) -> bool:
    """`a` says an angle that `b`, of the same dimension otherwise, does not (rad/s and 1/s):
    the one to keep, so that an angular speed is shown in rpm, not in Hz."""
    return a.exps[-1] != 0 and b.exps[-1] == 0


def _mismatch(message: str, span: Span, a: D, b: D, sides: tuple[str, str]) -> BlockcError:
    notes = [n for n in (a.note(sides[0]), b.note(sides[1])) if n is not None]
    return BlockcError(message, span, notes)


def same(items: list[tuple[str, D]], span: Span, word: str,
         mismatch: Callable[[str, D, str, D], BlockcError] | None = None) -> D:
    """The common dimension of operands that must agree (`+`, a comparison, LIMIT's u, lo and
    hi); a located error naming both sides when two known ones differ (`mismatch` makes it, of
    the two sides' labels and dimensions, else `cannot <word> a ... and a ...` at `span`). A
    wild operand agrees with anything; the result is the first known one (the one with the
    angle, if the known ones differ in it), else wild if all are wild, else unknown."""
    first: tuple[str, D] | None = None
    for side, d in items:
        if d.dim is None:
            continue
        if first is None:
            first = (side, d)
        elif not agrees(d.dim, first[1].dim):
            a_side, a = first
            if mismatch is not None:
                raise mismatch(a_side, a, side, d)
            raise _mismatch(f"cannot {word} {a.named()} and {d.named()}", span, a, d,
                            (a_side, side))
        elif carries_angle(d.dim, first[1].dim):
            first = (side, d)
    if first is not None:
        return first[1]
    if all(d.wild for _, d in items):
        return FREE if any(d.free for _, d in items) else WILD
    return UNKNOWN


def _as_factor(d: D) -> Dim | None:
    """A factor's dimension in a product: a wild number is dimensionless."""
    return DIMENSIONLESS if d.wild else d.dim


def _from(dim: Dim, a: D, b: D, origin: Span | None) -> D:
    """A product's dimension, remembered as coming from its dimensioned factor (the first one,
    if both are)."""
    source = a if a.dim is not None and not a.dim.is_dimensionless else b
    if source.dim is None or source.dim.is_dimensionless:
        source = a if a.dim is not None else b
    return D(dim, False, origin or source.origin, source.why)


def _factors(a: D, b: D, combine, origin: Span | None) -> D:
    """A product's or a quotient's dimension (`combine` the Dims' operator)."""
    if a.free or b.free:
        return FREE
    if a.wild and b.wild:
        return WILD
    fa, fb = _as_factor(a), _as_factor(b)
    if fa is None or fb is None:
        return UNKNOWN
    return _from(combine(fa, fb), a, b, origin)


def times(a: D, b: D, origin: Span | None = None) -> D:
    return _factors(a, b, Dim.__mul__, origin)


def over(a: D, b: D, origin: Span | None = None) -> D:
    return _factors(a, b, Dim.__truediv__, origin)


def power(base: D, exponent: float | None, span: Span) -> D:
    """`base ^ exponent`: a dimensioned base needs a whole, constant exponent (state the units
    of an empirical law with `as`: docs/language.md)."""
    if base.dim is None or base.dim.is_dimensionless:
        return base
    if not any(base.dim.exps[:-1]):  # an angle: a ratio (`agrees`), raised to any power
        return D(DIMENSIONLESS, False, base.origin, base.why)
    if exponent is None or not float(exponent).is_integer():
        shown = "a signal" if exponent is None else f"{exponent:g}"
        raise BlockcError(f"{base.named()} can only be raised to a whole, constant power, not "
                          f"{shown}: divide it by its unit first, as (p / 1 bar) ^ 0.8, or "
                          "state the unit of an empirical law with `as`", span,
                          [n for n in (base.note("the base"),) if n is not None])
    return D(base.dim ** int(exponent), False, base.origin, base.why)


class DimQuery(Protocol):
    """What a block's `output_dim` asks of the check about one node (passes/dims.py)."""

    strict: bool  # the node is written in a file that says `units strict`

    def arg(self, name: str) -> D:
        """The dimension of a port's or a parameter's expression."""
        ...

    def array(self, name: str) -> D:
        """The one dimension of a list argument's numbers (TAB1's x and y)."""
        ...

    def agree(self, *items: str | tuple[str, D]) -> D:
        """Arguments (by name, or a label and a dimension) that must have one dimension: the
        common one, or a located error naming both."""
        ...


def fixed(dim: Dim, why: str) -> D:
    """A dimension a block gives by its nature (TIME's output is a time)."""
    return D(dim, False, None, why)
