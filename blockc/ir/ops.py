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
from ..units import Dim, article
from . import ieee
from .exprs import BOOL, REAL, Bin, Fn, IExpr, Literal, Un

__all__ = ["Operator", "BINARY", "UNARY", "FUNCTIONS", "REDUCTIONS", "operator_of"]

Dims = tuple[Dim | None, ...]
# how the dimensions of the operands combine: (dims, operand values or None, span) -> dim
DimRule = Callable[[Dims, tuple | None, Span], Dim | None]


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


# ---- dimension rules

def _unspecified(dims: Dims, values: tuple | None, span: Span) -> Dim | None:
    return None


def _keep(dims: Dims, values: tuple | None, span: Span) -> Dim | None:
    return dims[0]


def _same(word: str) -> DimRule:
    def rule(dims: Dims, values: tuple | None, span: Span) -> Dim | None:
        a, b = dims
        if a is not None and b is not None and a != b:
            raise BlockcError(f"cannot {word} {article(str(a))} and {article(str(b))}", span)
        return a if a is not None else b
    return rule


def _product(dims: Dims, values: tuple | None, span: Span) -> Dim | None:
    a, b = dims
    return None if a is None and b is None else (a or Dim()) * (b or Dim())


def _quotient(dims: Dims, values: tuple | None, span: Span) -> Dim | None:
    a, b = dims
    return None if a is None and b is None else (a or Dim()) / (b or Dim())


def _power(dims: Dims, values: tuple | None, span: Span) -> Dim | None:
    base = dims[0]
    if base is None or base.is_dimensionless:
        return base
    exponent = float(values[1]) if values is not None else math.nan
    if not exponent.is_integer():
        raise BlockcError(f"{article(str(base))} can only be raised to a whole power", span)
    return base ** int(exponent)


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


def _compare(fn: Callable[[float, float], bool]) -> Callable[[object, object], bool]:
    return lambda a, b: fn(float(a), float(b))


def _binary(name: str, fold, dims: DimRule, emit=None, **kind) -> Operator:
    return Operator(name, 2, fold, emit or _infix(name), dims, **kind)


BINARY: dict[str, Operator] = {op.name: op for op in (
    _binary("+", lambda a, b: float(a) + float(b), _same("add")),
    _binary("-", lambda a, b: float(a) - float(b), _same("subtract")),
    _binary("*", lambda a, b: float(a) * float(b), _product),
    _binary("/", lambda a, b: ieee.div_(float(a), float(b)), _quotient, _call("div_")),
    _binary("^", lambda a, b: ieee.pow_(float(a), float(b)), _power, _emit_power),
    _binary("==", _compare(lambda a, b: a == b), _unspecified, result=BOOL),
    _binary("!=", _compare(lambda a, b: a != b), _unspecified, result=BOOL),
    _binary("<", _compare(lambda a, b: a < b), _unspecified, result=BOOL),
    _binary("<=", _compare(lambda a, b: a <= b), _unspecified, result=BOOL),
    _binary(">", _compare(lambda a, b: a > b), _unspecified, result=BOOL),
    _binary(">=", _compare(lambda a, b: a >= b), _unspecified, result=BOOL),
    _binary("and", lambda a, b: bool(a) and bool(b), _unspecified, operands=BOOL, result=BOOL),
    _binary("or", lambda a, b: bool(a) or bool(b), _unspecified, operands=BOOL, result=BOOL),
)}

UNARY: dict[str, Operator] = {
    "-": Operator("-", 1, lambda a: -float(a), lambda code, args: f"(-{code[0]})", _keep),
    "not": Operator("not", 1, lambda a: not bool(a), lambda code, args: f"(not {code[0]})",
                    _unspecified, operands=BOOL, result=BOOL),
}


def _function(name: str, arity: int, fold, helper: str) -> Operator:
    return Operator(name, arity, lambda *a: float(fold(*[float(x) for x in a])), _call(helper),
                    _unspecified)


# The math functions of the language: name -> (plain-Python value, the helper the code calls).
# A helper `math.x` is the math module's own (the generated module imports math).
FUNCTIONS: dict[str, Operator] = {f.name: f for f in (
    _function("sin", 1, ieee.sin_, "sin_"), _function("cos", 1, ieee.cos_, "cos_"),
    _function("tan", 1, ieee.tan_, "tan_"), _function("asin", 1, ieee.asin_, "asin_"),
    _function("acos", 1, ieee.acos_, "acos_"), _function("atan", 1, math.atan, "math.atan"),
    _function("atan2", 2, math.atan2, "math.atan2"),
    _function("sinh", 1, ieee.sinh_, "sinh_"), _function("cosh", 1, ieee.cosh_, "cosh_"),
    _function("tanh", 1, math.tanh, "math.tanh"), _function("exp", 1, ieee.exp_, "exp_"),
    _function("log", 1, ieee.log_, "log_"), _function("ln", 1, ieee.log_, "log_"),
    _function("log10", 1, ieee.log10_, "log10_"), _function("sqrt", 1, ieee.sqrt_, "sqrt_"),
    _function("abs", 1, abs, "abs"), _function("sign", 1, ieee.sign_, "sign_"),
    _function("floor", 1, ieee.floor_, "floor_"), _function("ceil", 1, ieee.ceil_, "ceil_"),
    _function("min", 2, ieee.min_, "min_"), _function("max", 2, ieee.max_, "max_"),
    _function("hypot", 2, math.hypot, "math.hypot"), _function("pow", 2, ieee.pow_, "pow_"),
    _function("mod", 2, ieee.mod_, "mod_"), _function("wrap", 3, ieee.wrap_, "wrap_"),
)}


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
        return FUNCTIONS[e.func]
    raise TypeError(f"{type(e).__name__} is not an operation")
