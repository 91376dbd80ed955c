"""The operator table (blockc/ir/ops.py) is the one meaning of each operator and function: the
value the compiler folds from constants is the value the compiled kernel computes from signals,
bit for bit, and every helper the table names exists in the runtime."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockc
from blockc import runtime
from blockc.ir import Bin, Fn, Literal, Par, Sig, Un, expr_key, render, signals_in, transform, walk
from blockc.ir.ops import BINARY, FUNCTIONS, REDUCTIONS, UNARY
from blockc.passes.typecheck import ExprTyper

# operands with the awkward cases: zero of both signs, a negative base, a fraction, large values
A = [0.0, -0.0, 1.5, -2.0, 3.0, 1e300, 0.25]
B = [0.0, -0.0, 2.0, -3.0, 0.5, 1e10, 7.0]


def _diagram(name: str, codes: list[str]) -> str:
    """Each pair (a, b) as signals (held steps, so nothing folds) and as literals (folded by the
    compiler), each operation `codes[k]` logged both ways: s{k}_{i} and c{k}_{i}. One diagram
    for a family of operations: a kernel's compile costs the suite more than its blocks do."""
    lines = [f"diagram {name}", "  frame 1 s"]
    logs = []
    for i, (a, b) in enumerate(zip(A, B, strict=True)):
        lines += [f"  a{i} = STEP(at = 0 s, to = {a!r})", f"  b{i} = STEP(at = 0 s, to = {b!r})"]
        for k, code in enumerate(codes):
            lines += [f"  s{k}_{i} = {code.format(a=f'a{i}', b=f'b{i}')}",
                      f"  c{k}_{i} = {code.format(a=f'({a!r})', b=f'({b!r})')}"]
            logs += [f"s{k}_{i}", f"c{k}_{i}"]
    lines += [f"  log {', '.join(logs)}", "end"]
    return "\n".join(lines) + "\n"


def _folded_equals_compiled(r: blockc.Result, k: int, what: str, signed: bool = False) -> None:
    """Operation k's folded value is its compiled one for every pair (with `signed`, a zero's
    sign too)."""
    for i in range(len(A)):
        s, c = r[f"s{k}_{i}"][0], r[f"c{k}_{i}"][0]
        assert (s == c) or (math.isnan(s) and math.isnan(c)), (what, A[i], B[i], s, c)
        if signed:
            assert math.copysign(1.0, s) == math.copysign(1.0, c) or math.isnan(s), \
                (what, A[i], B[i])


ARITHMETIC = ["+", "-", "*", "/", "^", "==", "!=", "<", "<=", ">", ">="]
NAMES = sorted(FUNCTIONS)


@pytest.fixture(scope="module")
def operators() -> blockc.Result:
    return blockc.Program((_diagram("ops", [f"{{a}} {op} {{b}}" for op in ARITHMETIC]), "ops"),
                          parts=False).run(0.0)


@pytest.fixture(scope="module")
def functions() -> blockc.Result:
    def call(name: str) -> str:
        arity = FUNCTIONS[name].arity
        args = "{a}" if arity == 1 else "{a}, {b}" if arity == 2 else "{a}, {b}, 10.0"
        return f"{name}({args})"

    # (one kernel, as a small diagram is, however many functions the table grows to)
    return blockc.Program((_diagram("fns", [call(name) for name in NAMES]), "fns"),
                          parts=False).run(0.0)


@pytest.mark.parametrize("op", ARITHMETIC)
def test_folded_operator_equals_the_compiled_one(operators, op) -> None:
    _folded_equals_compiled(operators, ARITHMETIC.index(op), op, signed=True)


@pytest.mark.parametrize("name", NAMES)
def test_folded_function_equals_the_compiled_one(functions, name) -> None:
    _folded_equals_compiled(functions, NAMES.index(name), name)


def test_every_helper_the_table_names_is_in_the_runtime() -> None:
    helpers = set()
    for op in [*BINARY.values(), *UNARY.values(), *FUNCTIONS.values()]:
        code = op.emit(("x", "y", "z")[:op.arity], (Literal(None, 3.0),) * op.arity)
        helpers |= {word for word in code.replace("(", " ").split() if word.endswith("_")}
    helpers |= {r.vector for r in REDUCTIONS.values()} | {"sq_", "min_", "max_"}
    assert helpers <= set(runtime.HELPERS), helpers - set(runtime.HELPERS)
    for name in runtime.HELPERS:  # and every name the runtime lists is defined where it says
        assert callable(getattr(runtime.helper_module(name), name)), name


def test_conditions_fold_only_from_conditions() -> None:
    """`1 and true` is not folded: the type check reports it at the operand."""
    from blockc.elab.consteval import fold

    assert fold(Bin(None, "and", Literal(None, True), Literal(None, False))) == \
        Literal(None, False)
    mixed = Bin(None, "and", Literal(None, 1.0), Literal(None, True))
    assert fold(mixed) is mixed
    with pytest.raises(blockc.BlockcError, match="'and' needs conditions"):
        ExprTyper({}, {}).type_of(mixed)
    assert ExprTyper({}, {}).type_of(Un(None, "not", Literal(None, True))) == "bool"


def test_expressions_have_generic_children_and_rebuild() -> None:
    e = Fn(None, "max", (Bin(None, "+", Sig(None, "x"), Par(None, "k")),
                         Un(None, "-", Sig(None, "y"))))
    assert [type(x).__name__ for x in walk(e)] == ["Fn", "Bin", "Sig", "Par", "Un", "Sig"]
    assert signals_in(e) == ["x", "y"]
    renamed = transform(e, lambda x: Sig(x.span, "p." + x.name) if isinstance(x, Sig) else x)
    assert signals_in(renamed) == ["p.x", "p.y"] and isinstance(renamed, Fn)
    assert expr_key(renamed) != expr_key(e)
    assert expr_key(e.rebuild(e.children())) == expr_key(e)
    assert render(e) == "max(x + k, -y)"
    assert expr_key(Literal(None, 1.0)) != expr_key(Literal(None, True))
    assert np.isnan(FUNCTIONS["sqrt"].fold(-1.0))
