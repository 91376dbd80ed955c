"""A for loop's body vectorized (codegen/lanes.py, runtime/lanes.py): every lane computes what
its instance's iteration computed, bit for bit.

Three kinds of checks: each vector operation against the scalar one it stands for, compiled,
on values that include nan, the infinities, signed zeros and subnormals (bit patterns compared);
whole diagrams whose loops vectorize against the same loops kept scalar and against their
instances unrolled (logs compared bit for bit); and loops the vectorizer must leave alone.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap

import numba
import numpy as np
import pytest

import blockc
from blockc.codegen.lanes import LANES_MARK, LOOP_MARK, LoopVectorizer
from blockc.codegen.layout import Symbol
from blockc.ir import ieee
from blockc.runtime import _lanes_python as plain
from blockc.runtime import core, lanes

SPECIAL = [0.0, -0.0, 1.0, -1.0, 0.5, -2.5, 3.0, 1e-310, -1e-310, 1e308, -1e308, math.inf,
           -math.inf, math.nan, 2.0**52 + 0.5, -(2.0**52), 7.25, 1e-5]


def _operands(count: int, n: int = 4) -> np.ndarray:
    """Rows of n lanes: every pair of special values, then random ones."""
    rng = np.random.default_rng(7)
    grid = np.array(np.meshgrid(*([SPECIAL] * count))).reshape(count, -1)
    rand = rng.standard_normal((count, 4000)) * 10.0 ** rng.integers(-5, 6, (count, 4000))
    values = np.concatenate([grid, rand], axis=1)
    width = values.shape[1] // n * n
    return values[:, :width].reshape(count, -1, n).copy()


def _bits(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64).view(np.uint64)


# each vector operation, its compiled scalar counterpart (what a scalar loop calls), its arity
BINARY = [
    (lanes.wadd_, lambda a, b: a + b), (lanes.wsub_, lambda a, b: a - b),
    (lanes.wmul_, lambda a, b: a * b), (lanes.wdiv_, core.div_),
    (lanes.wmin_, core.min_), (lanes.wmax_, core.max_),
]
COMPARE = [
    (lanes.wlt_, lambda a, b: a < b), (lanes.wle_, lambda a, b: a <= b),
    (lanes.wgt_, lambda a, b: a > b), (lanes.wge_, lambda a, b: a >= b),
    (lanes.weq_, lambda a, b: a == b), (lanes.wne_, lambda a, b: a != b),
]
UNARY = [(lanes.wneg_, lambda a: -a), (lanes.wabs_, lambda a: abs(a)), (lanes.wsq_, core.sq_),
         (lanes.wsqrt_, core.sqrt_), (lanes.wfloor_, core.floor_)]


def _kernels(vector_op, scalar_op, arity: int):
    """A vector and a scalar loop over rows of 4 lanes, as compiled kernels write them."""
    args = ", ".join(f"x{j}" for j in range(arity))
    loads = ", ".join(f"lanes.wld_(x{j}[r], 0, 4)" for j in range(arity))
    elems = ", ".join(f"x{j}[r, i]" for j in range(arity))
    scope = {"lanes": lanes, "vop": vector_op, "sop": scalar_op, "np": np}
    exec(textwrap.dedent(f"""
        def vector({args}, out):
            for r in range(out.shape[0]):
                lanes.wst_(out[r], 0, vop({loads}))

        def scalar({args}, out):
            for r in range(out.shape[0]):
                for i in range(4):
                    out[r, i] = sop({elems})
        """), scope)
    jit = numba.njit(error_model="numpy")
    if not hasattr(scalar_op, "py_func"):  # (a lambda: compiled, as a loop's code is)
        scope["sop"] = jit(scalar_op)
    return jit(scope["vector"]), jit(scope["scalar"])


@pytest.mark.parametrize("vector_op, scalar_op", BINARY + COMPARE + UNARY,
                         ids=lambda f: getattr(f, "__name__", "op"))
def test_each_operation_is_the_scalar_one_on_every_lane(vector_op, scalar_op) -> None:
    arity = 1 if (vector_op, scalar_op) in UNARY else 2
    boolean = (vector_op, scalar_op) in COMPARE
    vector, scalar = _kernels(vector_op, scalar_op, arity)
    xs = list(_operands(arity))
    got = np.zeros(xs[0].shape, dtype=np.bool_ if boolean else np.float64)
    want = np.zeros_like(got)
    vector(*xs, got)
    scalar(*xs, want)
    if boolean:
        np.testing.assert_array_equal(got, want)
    else:
        np.testing.assert_array_equal(_bits(got), _bits(want))


def test_clamp_select_and_booleans_are_the_scalar_ones() -> None:
    @numba.njit(error_model="numpy")
    def vector(x, lo, hi, out, picked, logic):
        for r in range(x.shape[0]):
            v, a, b = lanes.wld_(x[r], 0, 4), lanes.wld_(lo[r], 0, 4), lanes.wld_(hi[r], 0, 4)
            lanes.wst_(out[r], 0, lanes.wclamp_(v, a, b))
            lanes.wst_(picked[r], 0, lanes.wsel_(lanes.wgt_(v, a), v, 2.0))
            m = lanes.wor_(lanes.wand_(lanes.wlt_(v, b), lanes.wnot_(lanes.wne_(a, a))),
                           r > 3)
            lanes.wst_(logic[r], 0, m)

    @numba.njit(error_model="numpy")
    def scalar(x, lo, hi, out, picked, logic):
        for r in range(x.shape[0]):
            for i in range(4):
                out[r, i] = core.clamp_(x[r, i], lo[r, i], hi[r, i])
                picked[r, i] = x[r, i] if x[r, i] > lo[r, i] else 2.0
                logic[r, i] = (x[r, i] < hi[r, i] and not (lo[r, i] != lo[r, i])) or r > 3  # noqa: SIM202

    x, lo, hi = _operands(3)
    got = [np.zeros(x.shape), np.zeros(x.shape), np.zeros(x.shape, dtype=np.bool_)]
    want = [np.zeros_like(a) for a in got]
    vector(x, lo, hi, *got)
    scalar(x, lo, hi, *want)
    for g, w in zip(got, want, strict=True):
        np.testing.assert_array_equal(g.view(np.uint8) if g.dtype == np.bool_ else _bits(g),
                                      w.view(np.uint8) if w.dtype == np.bool_ else _bits(w))


def test_a_store_converts_to_the_rows_dtype_as_a_scalar_store_does() -> None:
    """A boolean stored into a float row is 1.0 or 0.0; a float into a boolean row is x != 0
    (nan: true), as numba's scalar stores convert."""
    @numba.njit(error_model="numpy")
    def vector(x, reals, flags):
        for r in range(x.shape[0]):
            v = lanes.wld_(x[r], 0, 4)
            lanes.wst_(reals[r], 0, lanes.wgt_(v, 0.0))
            lanes.wst_(flags[r], 0, v)

    @numba.njit(error_model="numpy")
    def scalar(x, reals, flags):
        for r in range(x.shape[0]):
            for i in range(4):
                reals[r, i] = x[r, i] > 0.0
                flags[r, i] = x[r, i]

    (x,) = _operands(1)
    got = [np.zeros(x.shape), np.zeros(x.shape, dtype=np.bool_)]
    want = [np.zeros_like(a) for a in got]
    vector(x, *got)
    scalar(x, *want)
    np.testing.assert_array_equal(_bits(got[0]), _bits(want[0]))
    np.testing.assert_array_equal(got[1].view(np.uint8), want[1].view(np.uint8))
    py = [np.zeros(x.shape), np.zeros(x.shape, dtype=np.bool_)]
    for r in range(x.shape[0]):
        plain.wst_(py[0][r], 0, plain.wgt_(x[r], 0.0))
        plain.wst_(py[1][r], 0, x[r])
    np.testing.assert_array_equal(py[0], want[0])
    np.testing.assert_array_equal(py[1], want[1])


def test_the_plain_python_lanes_are_the_language_definitions() -> None:
    """What runs with NUMBA_DISABLE_JIT=1: numpy per lane, against ir/ieee.py's scalars."""
    a, b, c = _operands(3)
    pairs = [(plain.wdiv_, ieee.div_), (plain.wmin_, ieee.min_), (plain.wmax_, ieee.max_)]
    for vop, sop in pairs:
        got = vop(a, b)
        want = np.vectorize(sop)(a, b)
        np.testing.assert_array_equal(_bits(got), _bits(np.where(np.isnan(want), got, want)))
        assert np.array_equal(np.isnan(got), np.isnan(want))
    got = plain.wclamp_(a, b, c)
    want = np.vectorize(ieee.clamp_)(a, b, c)
    np.testing.assert_array_equal(got, want)
    for vop, sop in [(plain.wsqrt_, ieee.sqrt_), (plain.wfloor_, ieee.floor_),
                     (plain.wsq_, ieee.sq_)]:
        got, want = vop(a), np.vectorize(sop)(a)
        np.testing.assert_array_equal(np.signbit(got) & ~np.isnan(got),
                                      np.signbit(want) & ~np.isnan(want))
        np.testing.assert_array_equal(got, want)


# ---- whole diagrams

LOOPED = """
subsystem unit
    input theta, u
    output p, q, r, n, d, a, w, e, lit
    param phase = 0 deg, gain = 1, ch = 0
    ang = wrap(theta - phase, 0 deg, 720 deg)           # a call lane by lane
    x = LAG(gain * u * (1 + cos(ang)), 2 ms)             # a state of each instance
    lit = ang > 100 deg and ang < 300 deg                # a boolean row
    p = IF(lit, (x + 1) ^ 1.3, -x)                       # pow only where the condition holds
    q = min(max(sqrt(abs(p)) - 0.5, -1), 1) / (x + 2)
    r = LIMIT(p * gain, -0.8, 0.8) + floor(x * 3)
    d = DELAY(p, n = 5)                                  # a ring buffer (an integer position)
    a = ADC(ch = ch, bits = 10)                          # read through a channel index
    w = IF(lit, a, q) - 1 / (x - 0.25)                   # a division by zero at x = 0.25 ok
    e = IF(lit, IF(x > 0.3, exp(-x), x ^ 0.8), 0) + HOLD(sqrt(x + 1) ^ 1.5)   # as the engine's
    on cross(ang, 360 deg, wrap = 720 deg)               # an event: a task of each instance
        n = DELAY(n + 1)
    end
end

diagram looped
    frame 100 us
    method rk2
    theta = INT(1500 rpm, wrap = 720 deg)
    u = 1 + 0.5 * SINE(freq = 3 Hz)
    for k in 0..3
        c[k] = unit(theta = theta, u = u, phase = k * 180 deg, gain = 1 + k / 10, ch = k)
    end
    total = sum(c[*].p)
    log theta, c[*].p, c[*].q, c[*].r, c[*].n, c[*].d, c[*].a, c[*].w, c[*].e, c[*].lit, \
        total
end
"""

INPUTS = {"AI0": 1.0, "AI1": -2.0, "AI2": 3.25, "AI3": 7.5}


@pytest.fixture(scope="module")
def vectorized() -> blockc.Program:
    return blockc.compile_string(LOOPED, "looped.blk")


@pytest.mark.parametrize("method", ["rk2", "ab2"])
def test_a_vectorized_loop_gives_the_scalar_loops_and_the_unrolled_numbers(vectorized,
                                                                          method) -> None:
    """The body's constructs, those of the engine's cylinders among them (pow under a
    condition, nested conditions, exp, a held power, states integrated by two methods)."""
    if method != "rk2":
        vectorized = blockc.compile_string(LOOPED, "looped.blk", method=method)
    scalar = blockc.compile_string(LOOPED, "looped.blk", method=method, lanes=False)
    unrolled = blockc.compile_string(LOOPED, "looped.blk", method=method, loops=False)
    assert LANES_MARK in vectorized.source and LOOP_MARK not in vectorized.source.replace(
        LANES_MARK, "")
    assert LOOP_MARK in scalar.source and LANES_MARK not in scalar.source
    runs = [p.run(0.3, inputs=INPUTS) for p in (vectorized, scalar, unrolled)]
    for other in runs[1:]:
        assert other.names == runs[0].names
        np.testing.assert_array_equal(_bits(runs[0].data), _bits(other.data))
    # every part of the body did something: the events counted, the pow's branch taken
    n = runs[0]["c[2].n"]
    assert n[-1] >= 2
    assert np.any(runs[0]["c[1].lit"] > 0.5) and np.any(runs[0]["c[1].lit"] < 0.5)
    assert np.all(np.isfinite(runs[0]["c[0].d"]))


def test_plain_python_runs_the_vectorized_loop_as_the_compiled_one(vectorized, tmp_path) -> None:
    path = tmp_path / "looped.blk"
    path.write_text(LOOPED)
    script = textwrap.dedent(f"""
        import sys, numpy as np, blockc
        p = blockc.compile_file({str(path)!r})
        assert {LANES_MARK!r} in p.source
        r = p.run(0.05, inputs={INPUTS!r})
        np.save(sys.argv[1], r.data)
        """)
    out = tmp_path / "plain.npy"
    env = {"NUMBA_DISABLE_JIT": "1", "BLOCKC_CACHE_DIR": str(tmp_path / "cache")}
    subprocess.run([sys.executable, "-c", script, str(out)], check=True,
                   env={**os.environ, **env}, timeout=300)
    compiled = vectorized.run(0.05, inputs=INPUTS).data
    np.testing.assert_array_equal(_bits(np.load(out)), _bits(compiled))


def test_a_profiled_kernel_marks_the_vectorized_blocks(vectorized) -> None:
    """`blockc profile`'s kernel keeps the loops vectorized (its marks wait for a vector, a
    boolean one too) and computes the same numbers."""
    timed = blockc.program.Program((LOOPED, "looped.blk"), profile=True)
    assert LANES_MARK in timed.source and "cycles_after_(o" in timed.source
    a, b = timed.run(0.1, inputs=INPUTS), vectorized.run(0.1, inputs=INPUTS)
    np.testing.assert_array_equal(_bits(a.data), _bits(b.data))
    cycles, marks = a.profile
    assert (cycles >= 0).all() and marks.max() >= 1001


# ---- what stays a scalar loop

def _lines(body: str) -> list[str]:
    return ["    for i in range(4):  " + LOOP_MARK,
            *("        " + line for line in textwrap.dedent(body).strip().splitlines())]


ROWS = {name: Symbol(name, "f8", (4,)) for name in ("s1", "s2", "s3")}
ROWS["f1"] = Symbol("f1", "b1", (4,))


def test_a_plain_body_is_vectorized_and_keeps_its_comments() -> None:
    lines = _lines("""
        # the block
        o1 = s1[i] * P[3 + i] + 2.0
        if countdown == 0: s2[i] = o1
        o2 = pow_(o1, 1.5) if o1 > 0.0 else 0.0
        s3[i] = o2
        """)
    out = LoopVectorizer(ROWS).lines(lines)
    text = "\n".join(out)
    assert LANES_MARK in text and "# the block" in text
    assert "wmul_(wld_(s1, 0, 4), wld_(P, 3, 4))" in text
    assert "if wget_(" in text and "pow_(wget_(" in text  # pow lane by lane, where o1 > 0
    assert "wst_(s3, 0, o2w)" in text


@pytest.mark.parametrize("body", [
    # an event's task that assigns a local: its value in the lanes not taken is undefined
    """
    f1[i] = s1[i] > 0.0
    if f1[i]:
        o1 = s2[i]
    s3[i] = 1.0
    """,
    # another instance's element of a row the loop writes: the loop's order decides it
    """
    s1[i] = s2[i] + 1.0
    o1 = s1[0] * 2.0
    s3[i] = o1
    """,
    # the same, in a statement run lane by lane
    """
    s1[i] = s2[i] + 1.0
    OUT[TI[4 + i]] = s1[0]
    """,
    # a value carried from one instance to the next
    """
    o2 = o1 + 1.0
    o1 = s1[i]
    s3[i] = o2
    """,
    # an integer from a table of integers
    """
    o1 = TI[4 + i]
    s3[i] = o1
    """,
], ids=["local-in-event", "other-instance", "other-instance-lane-by-lane", "carried",
        "integer"])
def test_a_body_it_cannot_vectorize_stays_a_loop(body) -> None:
    lines = _lines(body)
    assert LoopVectorizer(ROWS).lines(lines) == lines


def _wrap_values(lo: float, hi: float) -> np.ndarray:
    """Rows of 4 lanes for wrap_(x, lo, hi): rows inside the interval, rows within a period of
    it (wrap_'s slow path as vectors), rows with a lane farther or not finite (lane by lane)."""
    w = hi - lo
    rng = np.random.default_rng(11)
    edges = [lo, np.nextafter(hi, lo), hi, np.nextafter(lo, -np.inf), lo - w,
             np.nextafter(lo - w, np.inf), lo + 2 * w, np.nextafter(lo + 2 * w, lo), lo + w,
             -0.0, 0.0, 1e-310, -1e-310]
    near = rng.uniform(lo - w, lo + 2 * w, (400, 4))
    inside = rng.uniform(lo, hi, (50, 4))
    rows = [np.array([e, *near[k, 1:]]) for k, e in enumerate(edges)]
    far = [lo + 2.5 * w, lo - 7 * w, 1e300, -1e300, math.inf, -math.inf, math.nan]
    rows += [np.array([*near[k, :3], f]) for k, f in enumerate(far)]
    return np.vstack([*rows, near, inside])


@pytest.mark.parametrize("lo, hi", [(0.0, 4 * math.pi), (-180.0, 180.0), (0.5, 0.75), (3, 10)])
def test_a_wrap_within_a_period_is_wrap_on_every_lane(lo, hi) -> None:
    """wrap_'s slow path as vectors (codegen/lanes.py, near_wrap), compiled and in plain
    Python, against wrap_'s definition lane by lane; the edges of the near interval, signed
    zeros, far and non-finite lanes included."""
    rows = {name: Symbol(name, "f8", (4,)) for name in ("s1", "s2")}
    body = LoopVectorizer(rows).lines(_lines(f"s2[i] = wrap_(s1[i], {lo!r}, {hi!r})"))
    text = "\n".join(body)
    assert "wrap_(wget_(" in text and "wsel_(wge_(" in text  # (both paths are there)
    source = ("def f(S1, S2):\n    for r in range(S1.shape[0]):\n"
              "        s1, s2 = S1[r], S2[r]\n" + textwrap.indent(textwrap.dedent(text), " " * 8))
    x = _wrap_values(float(lo), float(hi))
    want = np.vectorize(ieee.wrap_)(x, float(lo), float(hi))
    for names, wrap in ((lanes, core.wrap_), (plain, ieee.wrap_)):
        scope = {name: getattr(names, name) for name in lanes.NAMES} | {"wrap_": wrap}
        exec(source, scope)
        f = numba.njit(error_model="numpy")(scope["f"]) if names is lanes else scope["f"]
        got = np.zeros_like(x)
        f(x, got)
        np.testing.assert_array_equal(_bits(got), _bits(want))
