"""The operators and functions of the language, in one table.

Each entry says what an operation takes and gives (`operands`, `result`: a number or a
condition), how the dimensions of its operands combine (`dims`), its value when its operands are
constants (`fold`, with the generated code's IEEE semantics, from `blockc.ir.ieee`) and the code
the generator emits for it (`emit`). Constant folding (elaboration), type checking (the sorting
pass) and code generation all read this table, so an operator means one thing everywhere.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import BlockcError, Span
from ..units import ANGLE, DIMENSIONLESS, Dim, article
from . import ieee
from .dims import D, agrees, dimensionless, over, power, same, times
from .exprs import BOOL, REAL, Bin, Fn, IExpr, Literal, Un

__all__ = ["Operator", "BINARY", "UNARY", "FUNCTIONS", "STATED", "REDUCTIONS", "operator_of"]

Dims = tuple[D, ...]
# how the dimensions of the operands combine: (dims, operand values or None, span) -> dim. The
# values are the operands' where they are constants (None for a signal): a power's exponent.
DimRule = Callable[[Dims, tuple | None, Span], D]


@dataclass(frozen=True)
class Operator:
    """One operator or function. Operand code given to `emit` is numeric code for `operands`
    REAL (a condition converted to 1.0 or 0.0) and boolean code for BOOL."""

    name: str
    arity: int
    fold: Callable[..., float | bool]
    emit: Callable[[tuple[str, ...], tuple[IExpr, ...]], str]
    dims: DimRule
    operands: str = REAL  # REAL: numbers (a condition counts as 1.0 or 0.0); BOOL: conditions
    result: str = REAL


# ---- dimension rules (blockc/ir/dims.py: known, a bare number's, or not known yet)

_SIDES = ("the left side", "the right side")


def _condition(dims: Dims, values: tuple | None, span: Span) -> D:
    return dimensionless()


def _keep(dims: Dims, values: tuple | None, span: Span) -> D:
    return dims[0]


def _same(word: str) -> DimRule:
    def rule(dims: Dims, values: tuple | None, span: Span) -> D:
        return same(list(zip(_SIDES, dims, strict=True)), span, word)
    return rule


def _compare(dims: Dims, values: tuple | None, span: Span) -> D:
    same(list(zip(_SIDES, dims, strict=True)), span, "compare")
    return dimensionless()


def _product(dims: Dims, values: tuple | None, span: Span) -> D:
    return times(dims[0], dims[1])


def _quotient(dims: Dims, values: tuple | None, span: Span) -> D:
    return over(dims[0], dims[1])


def _power(dims: Dims, values: tuple | None, span: Span) -> D:
    exponent = dims[1]
    if exponent.dim is not None and any(exponent.dim.exps[:-1]):
        raise BlockcError(f"an exponent must be a number, not {exponent.named()}", span,
                          [n for n in (exponent.note("the exponent"),) if n is not None])
    return power(dims[0], None if values is None else values[1], span)


def _arguments(n: int) -> tuple[str, ...]:
    return tuple(f"argument {i + 1}" for i in range(n))


def _agree(name: str) -> DimRule:
    """min, max, hypot, mod, wrap: arguments of one dimension, the result of it."""
    def rule(dims: Dims, values: tuple | None, span: Span) -> D:
        return same(list(zip(_arguments(len(dims)), dims, strict=True)), span,
                    f"take the {name} of")
    return rule


def _of(name: str, accepts: tuple[Dim, ...], gives: Dim) -> DimRule:
    """A function of a number (or of one of `accepts`): sin of an angle, exp of a number."""
    def rule(dims: Dims, values: tuple | None, span: Span) -> D:
        for d in dims:
            if d.dim is not None and not any(agrees(d.dim, a) for a in accepts):
                wanted = " or ".join(article(str(a)) for a in accepts)
                raise BlockcError(f"{name}() takes {wanted}, not {d.named()}", span,
                                  [n for n in (d.note("its argument"),) if n is not None])
        return D(gives)
    return rule


def _sqrt(dims: Dims, values: tuple | None, span: Span) -> D:
    d = dims[0]
    if d.dim is None or d.dim.is_dimensionless:
        return d
    if any(e % 2 for e in d.dim.exps[:-1]):  # (the radian is a ratio: blockc.ir.dims.agrees)
        raise BlockcError(f"sqrt() of {d.named()} has no dimension: its units' powers must be "
                          "even (m^2, m^2/s^2)", span,
                          [n for n in (d.note("its argument"),) if n is not None])
    return D(Dim(tuple(e // 2 for e in d.dim.exps)), False, d.origin, d.why)


def _atan2(dims: Dims, values: tuple | None, span: Span) -> D:
    same(list(zip(_arguments(2), dims, strict=True)), span, "take atan2 of")
    return D(ANGLE)


def _stated(dims: Dims, values: tuple | None, span: Span) -> D:
    # `e as W/m^2/K`: the unit's dimension, whatever e's (the check does not look inside)
    return D(dims[1].dim, False, span, "stated with `as`")


# ---- code

def _infix(op: str) -> Callable[[tuple[str, ...], tuple[IExpr, ...]], str]:
    return lambda code, args: f"({code[0]} {op} {code[1]})"


def _call(helper: str) -> Callable[[tuple[str, ...], tuple[IExpr, ...]], str]:
    return lambda code, args: f"{helper}({', '.join(code)})"


def _emit_power(code: tuple[str, ...], args: tuple[IExpr, ...]) -> str:
    # x^2, the commonest power, is a product (the same correctly rounded result as pow)
    exponent = args[1]
    if isinstance(exponent, Literal) and float(exponent.value) == 2.0:
        return f"sq_({code[0]})"
    return f"pow_({code[0]}, {code[1]})"


def _compare_values(fn: Callable[[float, float], bool]) -> Callable[[object, object], bool]:
    return lambda a, b: fn(float(a), float(b))


def _binary(name: str, fold, dims: DimRule, emit=None, **kind) -> Operator:
    return Operator(name, 2, fold, emit or _infix(name), dims, **kind)


BINARY: dict[str, Operator] = {op.name: op for op in (
    _binary("+", lambda a, b: float(a) + float(b), _same("add")),
    _binary("-", lambda a, b: float(a) - float(b), _same("subtract")),
    _binary("*", lambda a, b: float(a) * float(b), _product),
    _binary("/", lambda a, b: ieee.div_(float(a), float(b)), _quotient, _call("div_")),
    _binary("^", lambda a, b: ieee.pow_(float(a), float(b)), _power, _emit_power),
    _binary("==", _compare_values(lambda a, b: a == b), _compare, result=BOOL),
    _binary("!=", _compare_values(lambda a, b: a != b), _compare, result=BOOL),
    _binary("<", _compare_values(lambda a, b: a < b), _compare, result=BOOL),
    _binary("<=", _compare_values(lambda a, b: a <= b), _compare, result=BOOL),
    _binary(">", _compare_values(lambda a, b: a > b), _compare, result=BOOL),
    _binary(">=", _compare_values(lambda a, b: a >= b), _compare, result=BOOL),
    _binary("and", lambda a, b: bool(a) and bool(b), _condition, operands=BOOL, result=BOOL),
    _binary("or", lambda a, b: bool(a) or bool(b), _condition, operands=BOOL, result=BOOL),
)}

UNARY: dict[str, Operator] = {
    "-": Operator("-", 1, lambda a: -float(a), lambda code, args: f"(-{code[0]})", _keep),
    "not": Operator("not", 1, lambda a: not bool(a), lambda code, args: f"(not {code[0]})",
                    _condition, operands=BOOL, result=BOOL),
}


def _function(name: str, arity: int, fold, helper: str, dims: DimRule) -> Operator:
    return Operator(name, arity, lambda *a: float(fold(*[float(x) for x in a])), _call(helper),
                    dims)


def _unary(name: str, fold, helper: str, accepts: tuple[Dim, ...], gives: Dim) -> Operator:
    """A function of one argument of `accepts` (sin of an angle or a number), giving `gives`."""
    return _function(name, 1, fold, helper, _of(name, accepts, gives))


_NUMBER = (DIMENSIONLESS,)
_ANGLE_OR_NUMBER = (ANGLE, DIMENSIONLESS)

# The math functions of the language: name -> (plain-Python value, the helper the code calls,
# how the dimensions go). A helper `math.x` is the math module's own (the generated module
# imports math).
FUNCTIONS: dict[str, Operator] = {f.name: f for f in (
    _unary("sin", ieee.sin_, "sin_", _ANGLE_OR_NUMBER, DIMENSIONLESS),
    _unary("cos", ieee.cos_, "cos_", _ANGLE_OR_NUMBER, DIMENSIONLESS),
    _unary("tan", ieee.tan_, "tan_", _ANGLE_OR_NUMBER, DIMENSIONLESS),
    _unary("asin", ieee.asin_, "asin_", _NUMBER, ANGLE),
    _unary("acos", ieee.acos_, "acos_", _NUMBER, ANGLE),
    _unary("atan", math.atan, "math.atan", _NUMBER, ANGLE),
    _function("atan2", 2, math.atan2, "math.atan2", _atan2),
    _unary("sinh", ieee.sinh_, "sinh_", _NUMBER, DIMENSIONLESS),
    _unary("cosh", ieee.cosh_, "cosh_", _NUMBER, DIMENSIONLESS),
    _unary("tanh", math.tanh, "math.tanh", _NUMBER, DIMENSIONLESS),
    _unary("exp", ieee.exp_, "exp_", _NUMBER, DIMENSIONLESS),
    _unary("log", ieee.log_, "log_", _NUMBER, DIMENSIONLESS),
    _unary("ln", ieee.log_, "log_", _NUMBER, DIMENSIONLESS),
    _unary("log10", ieee.log10_, "log10_", _NUMBER, DIMENSIONLESS),
    _function("sqrt", 1, ieee.sqrt_, "sqrt_", _sqrt),
    _function("abs", 1, abs, "abs", _keep), _function("sign", 1, ieee.sign_, "sign_", _condition),
    _function("floor", 1, ieee.floor_, "floor_", _keep),
    _function("ceil", 1, ieee.ceil_, "ceil_", _keep),
    _function("min", 2, ieee.min_, "min_", _agree("minimum")),
    _function("max", 2, ieee.max_, "max_", _agree("maximum")),
    _function("hypot", 2, math.hypot, "math.hypot", _agree("hypotenuse")),
    _function("pow", 2, ieee.pow_, "pow_", _power),
    _function("mod", 2, ieee.mod_, "mod_", _agree("remainder")),
    _function("wrap", 3, ieee.wrap_, "wrap_", _agree("wrapped value")),
)}

# `e as W/m^2/K` (lowered to this, over e and the unit as a literal): the value of e, in SI,
# times the unit's factor, of the unit's dimension. Not a function a diagram can call by name.
STATED = Operator("as", 2, lambda a, b: float(a) * float(b),
                  lambda code, args: f"({code[0]} * {code[1]})", _stated)


@dataclass(frozen=True)
class Reduction:
    """A reduction over every instance of a replicated signal (`sum(cyl[*].torque)`): over an
    array of them `vector` (a helper), else the instances combined left to right by `pair`
    (`((a + b) + c) + d`: the same operations, in the same order, as the helper)."""

    name: str
    vector: str
    pair: Callable[[str, str], str]
    mean: bool = False


REDUCTIONS: dict[str, Reduction] = {r.name: r for r in (
    Reduction("sum", "vsum_", lambda a, b: f"({a} + {b})"),
    Reduction("mean", "vmean_", lambda a, b: f"({a} + {b})", mean=True),
    Reduction("min", "vmin_", lambda a, b: f"min_({a}, {b})"),
    Reduction("max", "vmax_", lambda a, b: f"max_({a}, {b})"),
)}


def operator_of(e: IExpr) -> Operator:
    """The table's entry for an operation node (Bin, Un or Fn)."""
    if isinstance(e, Bin):
        return BINARY[e.op]
    if isinstance(e, Un):
        return UNARY[e.op]
    if isinstance(e, Fn):
        return STATED if e.func == STATED.name else FUNCTIONS[e.func]
    raise TypeError(f"{type(e).__name__} is not an operation")
