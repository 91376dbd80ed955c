"""Function generation: TAB1 and TAB2 from inline data, CSV and YAML; the cached interval search;
located errors for bad data.

One diagram (compiled once for the module) holds every variant of the table blocks; its inputs
are sinusoids whose parameters select a slow sweep or big jumps between frames, without
recompiling. Helper-level tests call the runtime helpers directly (no diagram compilation).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numba.core.registry import CPUDispatcher
from scipy.interpolate import RegularGridInterpolator

import blockc
from blockc import BlockcError, CompileErrors
from blockc.elab.elaborate import elaborate
from blockc.passes.schedule import schedule
from blockc.runtime import tables as rt_tables
from blockc.syntax.loader import Loader
from tests.conftest import ROOT

# ---------------------------------------------------------------------------- the tables

X = [0.0, 1.0, 2.5, 4.0, 7.0]  # breakpoints of u1: the rows of Z
Y = [-10.0, 0.0, 5.0, 20.0]  # breakpoints of u2: the columns of Z
Z = [[1.0, 2.0, -1.0, 0.5],
     [3.0, -2.0, 4.0, 1.0],
     [0.0, 5.0, 2.0, -3.0],
     [2.5, 1.5, -0.5, 6.0],
     [-1.0, 0.0, 3.0, 2.0]]
X1 = [-2.0, -1.0, 0.5, 3.0]
Y1 = [4.0, 1.0, 0.0, 2.5]

MAP_CSV = """\
# engine map: rows over x (u1), columns over y (u2)
u1\\u2, -10, 0, 5, 20
0,   1, 2, -1, 0.5
1,   3, -2, 4, 1

2.5, 0, 5, 2, -3
4,   2.5, 1.5, -0.5, 6
7,   -1, 0, 3, 2
"""

MAP_YAML = """\
# the same map in YAML
x: [0, 1, 2.5, 4, 7]
y:
  - -10
  - 0
  - 5
  - 2e1        # YAML 1.1 reads this as text; blockc reads it as a number
z:
  - [1, 2, -1, 0.5]     # x = 0
  - [3, -2, 4, 1]
  - [0, 5, 2, -3]
  - [2.5, 1.5, -0.5, 6]
  - [-1, 0, 3, 2]       # x = 7
"""

CURVE_CSV = "x,y\n# a comment\n-2,4\n-1,1\n0.5,0\n3,2.5\n"
CURVE_YAML = "x: [-2, -1, 0.5, 3]\ny: [4, 1, 0, 2.5]\n"


def _inline(values) -> str:
    return "[" + ", ".join(_inline(v) if isinstance(v, list) else repr(v) for v in values) + "]"


DIAGRAM = f"""\
diagram tables
  frame 1 ms
  param a1 = 3.5
  param b1 = 5
  param w1 = 3
  param a2 = 5
  param b2 = 20
  param w2 = 7.1
  u1 = a1 + b1 * sin(w1 * TIME())
  u2 = a2 + b2 * sin(w2 * TIME() + 1)
  v = u1 - 3
  zc = TAB2(u1, u2, x = {_inline(X)}, y = {_inline(Y)}, z = {_inline(Z)})
  zl = TAB2(u1, u2, x = {_inline(X)}, y = {_inline(Y)}, z = {_inline(Z)}, extrap = linear)
  zc_csv = TAB2(u1, u2, file = "map.csv")
  zl_csv = TAB2(u1, u2, file = "map.csv", extrap = linear)
  zc_yaml = TAB2(u1, u2, file = "map.yaml")
  zl_yaml = TAB2(u1, u2, file = "map.yaml", extrap = linear)
  yc = TAB1(v, x = {_inline(X1)}, y = {_inline(Y1)})
  yl = TAB1(v, x = {_inline(X1)}, y = {_inline(Y1)}, extrap = linear)
  yc_csv = TAB1(v, file = "curve.csv")
  yl_yaml = TAB1(v, file = "curve.yaml", extrap = linear)
  # a table on the continuous path: re-evaluated at every Runge-Kutta stage
  s = INT(TAB1(s, x = [-1, 0, 1], y = [1, 0.5, -1]), ic = -0.5)
  log u1, u2, v, zc, zl, zc_csv, zl_csv, zc_yaml, zl_yaml, yc, yl, yc_csv, yl_yaml, s
end
"""

SLOW = {}  # the defaults: a sweep over a few intervals per second (mostly the same interval)
FAST = {"w1": 901.0, "w2": 1303.0}  # about one radian per frame: jumps over many intervals


def _write_tables(d: Path) -> None:
    (d / "map.csv").write_text(MAP_CSV, encoding="utf-8")
    (d / "map.yaml").write_text(MAP_YAML, encoding="utf-8")
    (d / "curve.csv").write_text(CURVE_CSV, encoding="utf-8")
    (d / "curve.yaml").write_text(CURVE_YAML, encoding="utf-8")


@pytest.fixture(scope="module")
def tables_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("tables")
    _write_tables(d)
    (d / "tables.blk").write_text(DIAGRAM, encoding="utf-8")
    return d


@pytest.fixture(scope="module")
def program(tables_dir: Path) -> blockc.Program:
    return blockc.compile_file(tables_dir / "tables.blk")


@pytest.fixture(scope="module")
def runs(program) -> dict[str, blockc.Result]:
    return {"slow": program.run(2.0, params=SLOW), "fast": program.run(2.0, params=FAST)}


def td1(x, y, pad: int = 3) -> tuple[np.ndarray, int]:
    """A 1-D table in a table array after `pad` unrelated numbers (offsets must be honoured)."""
    return np.concatenate([np.full(pad, 99.0), x, y]).astype(np.float64), pad


def td2(x, y, z, pad: int = 2) -> tuple[np.ndarray, int]:
    z = np.asarray(z, dtype=np.float64).reshape(-1)
    return np.concatenate([np.full(pad, -99.0), x, y, z]).astype(np.float64), pad


# ---------------------------------------------------------------------------- hand references


def bilinear_linear(u1: float, u2: float, x, y, z) -> float:
    """Bilinear interpolation with the edge cell's formula extended outside (by hand)."""
    x, y, z = np.asarray(x), np.asarray(y), np.asarray(z)
    i = min(max(int(np.searchsorted(x, u1, side="right")) - 1, 0), len(x) - 2)
    j = min(max(int(np.searchsorted(y, u2, side="right")) - 1, 0), len(y) - 2)
    tx = (u1 - x[i]) / (x[i + 1] - x[i])
    ty = (u2 - y[j]) / (y[j + 1] - y[j])
    return ((1 - tx) * (1 - ty) * z[i, j] + tx * (1 - ty) * z[i + 1, j]
            + (1 - tx) * ty * z[i, j + 1] + tx * ty * z[i + 1, j + 1])


def interp1_linear(u: float, x, y) -> float:
    i = min(max(int(np.searchsorted(x, u, side="right")) - 1, 0), len(x) - 2)
    return y[i] + (y[i + 1] - y[i]) * (u - x[i]) / (x[i + 1] - x[i])


# ---------------------------------------------------------------------------- TAB2 values


@pytest.mark.parametrize("speed", ["slow", "fast"])
def test_tab2_inside_the_grid_matches_regular_grid_interpolator(runs, speed) -> None:
    r = runs[speed]
    u1, u2 = r["u1"], r["u2"]
    inside = (u1 >= X[0]) & (u1 <= X[-1]) & (u2 >= Y[0]) & (u2 <= Y[-1])
    assert inside.sum() > 300 and (~inside).sum() > 300  # both regions are exercised
    rgi = RegularGridInterpolator((X, Y), np.array(Z), method="linear")
    want = rgi(np.column_stack([u1[inside], u2[inside]]))
    for name in ("zc", "zl"):  # the extrapolation mode does not matter inside
        np.testing.assert_allclose(r[name][inside], want, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("speed", ["slow", "fast"])
def test_tab2_outside_clamps_or_extends_the_edge_cells(runs, speed) -> None:
    r = runs[speed]
    u1, u2 = r["u1"], r["u2"]
    rgi = RegularGridInterpolator((X, Y), np.array(Z), method="linear")
    # clamp: the input is held at the end breakpoint on each axis
    held = rgi(np.column_stack([np.clip(u1, X[0], X[-1]), np.clip(u2, Y[0], Y[-1])]))
    np.testing.assert_allclose(r["zc"], held, rtol=1e-12, atol=1e-12)
    # linear: the edge cell's bilinear formula, beyond an edge and beyond a corner
    want = [bilinear_linear(a, b, X, Y, Z) for a, b in zip(u1, u2, strict=True)]
    np.testing.assert_allclose(r["zl"], want, rtol=1e-12, atol=1e-12)
    corner = (u1 > X[-1]) & (u2 < Y[0])
    assert corner.any()  # beyond a corner too


def test_tab2_extrapolation_by_hand() -> None:
    # z = 2*u1 + u2 on the unit square: bilinear is exact for it, inside and extended
    td, off = td2([0.0, 1.0], [0.0, 1.0], [[0.0, 1.0], [2.0, 3.0]])
    def f(u1, u2, extrap):
        return rt_tables.tab2_(td, off, 2, 2, u1, u2, extrap)
    assert f(0.25, 0.5, 0) == 1.0
    assert f(2.0, 0.5, 1) == 4.5 and f(-1.0, 2.0, 1) == 0.0 and f(3.0, -2.0, 1) == 4.0
    assert f(2.0, 0.5, 0) == 2.5  # u1 held at 1
    assert f(-1.0, 2.0, 0) == 1.0  # held at the corner (0, 1)
    assert f(5.0, 5.0, 0) == 3.0
    assert math.isnan(f(math.nan, 0.5, 0)) and math.isnan(f(0.5, math.nan, 1))


def test_tab2_gives_the_grid_values_exactly_at_the_grid_points() -> None:
    td, off = td2(X, Y, Z)
    for i, xv in enumerate(X):
        for j, yv in enumerate(Y):
            for extrap in (0, 1):
                assert rt_tables.tab2_(td, off, len(X), len(Y), xv, yv, extrap) == Z[i][j]


# ---------------------------------------------------------------------------- data sources


@pytest.mark.parametrize("speed", ["slow", "fast"])
def test_csv_and_yaml_tables_give_the_same_as_inline(runs, speed) -> None:
    r = runs[speed]
    for a, b in [("zc", "zc_csv"), ("zc", "zc_yaml"), ("zl", "zl_csv"), ("zl", "zl_yaml"),
                 ("yc", "yc_csv"), ("yl", "yl_yaml")]:
        np.testing.assert_array_equal(r[a], r[b], err_msg=f"{a} != {b}")


@pytest.mark.parametrize("speed", ["slow", "fast"])
def test_tab1_clamps_or_extends_its_end_segments(runs, speed) -> None:
    r = runs[speed]
    v = r["v"]
    assert (v < X1[0]).any() and (v > X1[-1]).any()
    np.testing.assert_allclose(r["yc"], np.interp(v, X1, Y1), rtol=1e-12, atol=1e-12)
    want = [interp1_linear(u, X1, Y1) for u in v]
    np.testing.assert_allclose(r["yl"], want, rtol=1e-12, atol=1e-12)


def test_table_on_the_continuous_path_matches_rk4_by_hand(runs) -> None:
    # ds/dt = TAB1(s), s(0) = -0.5, integrated with the classic RK4 at 1 ms
    def f(s: float) -> float:
        return float(np.interp(s, [-1, 0, 1], [1, 0.5, -1]))
    s, h, want = -0.5, 1e-3, []
    for _ in range(len(runs["slow"].t)):
        want.append(s)
        d1 = f(s)
        d2 = f(s + h / 2 * d1)
        d3 = f(s + h / 2 * d2)
        d4 = f(s + h * d3)
        s += h / 6 * (d1 + 2 * d2 + 2 * d3 + d4)
    np.testing.assert_allclose(runs["slow"]["s"], want, rtol=0, atol=1e-12)


def test_table_program_runs_the_same_as_plain_python(tables_dir, runs, tmp_path) -> None:
    """The generated module, helpers returning (value, interval) included, as plain Python."""
    script = textwrap.dedent("""\
        import sys, numpy as np, blockc
        p = blockc.compile_file(sys.argv[1])
        np.save(sys.argv[2], p.run(2.0, params={"w1": 901.0, "w2": 1303.0}).data)
        """)
    out = tmp_path / "py.npy"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1", "BLOCKC_CACHE_DIR": str(tmp_path / "c")}
    proc = subprocess.run([sys.executable, "-c", script, str(tables_dir / "tables.blk"),
                           str(out)], env=env, capture_output=True, text=True, timeout=300,
                          cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    np.testing.assert_array_equal(np.load(out), runs["fast"].data)


# ---------------------------------------------------------------------------- cached search


@pytest.mark.parametrize("speed", ["slow", "fast"])
def test_cached_search_in_the_program_equals_binary_search(runs, speed) -> None:
    r = runs[speed]
    t2, o2 = td2(X, Y, Z)
    t1, o1 = td1(X1, Y1)
    for k in range(len(r.t)):
        u1, u2, v = r["u1"][k], r["u2"][k], r["v"][k]
        assert r["zc"][k] == rt_tables.tab2_(t2, o2, len(X), len(Y), u1, u2, 0)
        assert r["zl"][k] == rt_tables.tab2_(t2, o2, len(X), len(Y), u1, u2, 1)
        assert r["yc"][k] == rt_tables.tab1_(t1, o1, len(X1), v, 0)
        assert r["yl"][k] == rt_tables.tab1_(t1, o1, len(X1), v, 1)


def _sequences(rng: np.random.Generator, lo: float, hi: float, n: int) -> list[np.ndarray]:
    span = hi - lo
    ramp = np.linspace(lo - 0.2 * span, hi + 0.2 * span, n)  # slowly up ...
    walk = lo + span / 2 + np.cumsum(rng.normal(0, span / 200, n))  # a random walk
    jumps = rng.uniform(lo - 0.3 * span, hi + 0.3 * span, n)  # anywhere, every step
    # mostly a walk, with a jump anywhere in one step of twenty
    mixed = np.where(rng.random(n) < 0.05, rng.uniform(lo - span, hi + span, n), walk)
    repeats = rng.choice(np.linspace(lo, hi, 9), n)  # a few values, often repeated
    return [ramp, ramp[::-1].copy(), walk, jumps, mixed, repeats]


@pytest.mark.parametrize("n", [2, 3, 4, 17, 200])
def test_cached_interval_equals_binary_search_on_random_sequences(n: int) -> None:
    rng = np.random.default_rng(n)
    x = np.cumsum(rng.uniform(0.01, 1.0, n)) - 3.0
    td, off = td1(x, rng.normal(size=n))
    for seq in _sequences(rng, x[0], x[-1], 3000):
        seq = np.concatenate([seq, x, [math.nan, x[0], math.nan]])  # breakpoints, nan
        i = 0
        for u in seq:
            j = rt_tables.interval_from(td, off, n, u, i)
            if not math.isnan(u):
                assert j == rt_tables.interval(td, off, n, u), (u, i)
            assert 0 <= j <= n - 2
            i = j


def test_cached_tab1_and_tab2_values_equal_the_binary_search_ones() -> None:
    rng = np.random.default_rng(7)
    x = np.array(X)
    t1, o1 = td1(x, rng.normal(size=len(x)))
    t2, o2 = td2(X, Y, Z)
    seqs1 = _sequences(rng, X[0], X[-1], 2000)
    seqs2 = _sequences(rng, Y[0], Y[-1], 2000)
    for extrap in (0, 1):
        for s1, s2 in zip(seqs1, seqs2, strict=True):
            i = j = k = 0
            for u1, u2 in zip(s1, s2, strict=True):
                y, i = rt_tables.tab1c_(t1, o1, len(X), u1, i, extrap)
                assert y == rt_tables.tab1_(t1, o1, len(X), u1, extrap)
                z, j, k = rt_tables.tab2c_(t2, o2, len(X), len(Y), u1, u2, j, k, extrap)
                assert z == rt_tables.tab2_(t2, o2, len(X), len(Y), u1, u2, extrap)


def test_a_corrupt_interval_state_is_recovered() -> None:
    # only the helper writes the state; a value out of range is still never used to read TD
    td, off = td1(X1, Y1)
    for bad in (-5, 3, 100):
        assert rt_tables.interval_from(td, off, len(X1), 0.7, bad) == 2


# ---------------------------------------------------------------------------- properties

_finite = st.floats(-1e3, 1e3)


def _breakpoints(xs: list[float]) -> np.ndarray | None:
    x = np.sort(np.array(xs))
    return None if np.any(np.diff(x) < 1e-6) else x


@settings(max_examples=200, deadline=None)
@given(xs=st.lists(_finite, min_size=2, max_size=10, unique=True), data=st.data())
def test_tab1_goes_through_its_breakpoints(xs, data) -> None:
    x = _breakpoints(xs)
    if x is None:
        return
    y = np.array(data.draw(st.lists(_finite, min_size=len(x), max_size=len(x))))
    td, off = td1(x, y)
    i = data.draw(st.integers(0, len(x) - 2))  # from any previous interval
    for extrap in (0, 1):
        for xv, yv in zip(x, y, strict=True):
            assert rt_tables.tab1c_(td, off, len(x), xv, i, extrap)[0] == yv


@settings(max_examples=200, deadline=None)
@given(xs=st.lists(_finite, min_size=2, max_size=10, unique=True),
       ys=st.lists(st.floats(-1e6, 1e6), min_size=10, max_size=10),
       us=st.lists(st.floats(-2e3, 2e3), min_size=1, max_size=60),
       decreasing=st.booleans(), extrap=st.sampled_from([0, 1]))
def test_tab1_is_monotone_on_monotone_data(xs, ys, us, decreasing, extrap) -> None:
    x = _breakpoints(xs)
    if x is None:
        return
    y = np.sort(np.array(ys[: len(x)]))
    if decreasing:
        y = y[::-1].copy()
    td, off = td1(x, y)
    # the inputs in order, with the breakpoints and their neighbours (where rounding bites)
    near = np.concatenate([x, np.nextafter(x, -np.inf), np.nextafter(x, np.inf)])
    u = np.sort(np.concatenate([np.array(us), near]))
    i, out = 0, []
    for v in u:
        val, i = rt_tables.tab1c_(td, off, len(x), v, i, extrap)
        out.append(val)
    steps = np.diff(out)
    assert np.all(steps <= 0) if decreasing else np.all(steps >= 0), (x, y)


# ---------------------------------------------------------------------------- compiled == Python


def _pure(module: types.ModuleType) -> dict[str, types.FunctionType]:
    """The module's helpers as plain Python all the way down (what NUMBA_DISABLE_JIT=1 runs):
    a helper's py_func would still call the compiled helpers it uses."""
    g = dict(vars(module))
    for name, obj in vars(module).items():
        if isinstance(obj, CPUDispatcher):
            py = obj.py_func
            g[name] = types.FunctionType(py.__code__, g, name, py.__defaults__, py.__closure__)
    return g


PURE = _pure(rt_tables)
_any = st.floats(allow_nan=True, allow_infinity=True, width=64)


def same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or a == b


@settings(max_examples=300, deadline=None)
@given(xs=st.lists(_finite, min_size=2, max_size=8, unique=True),
       data=st.data(), u1=_any, u2=_any, extrap=st.sampled_from([0, 1]))
def test_table_helpers_agree_compiled_and_python(xs, data, u1, u2, extrap) -> None:
    x = _breakpoints(xs)
    if x is None:
        return
    n = len(x)
    y = np.array(data.draw(st.lists(st.floats(-1e300, 1e300), min_size=n, max_size=n)))
    z = np.array(data.draw(st.lists(st.floats(-1e6, 1e6), min_size=n * n, max_size=n * n)))
    i = data.draw(st.integers(0, n - 2))
    j = data.draw(st.integers(0, n - 2))
    t1, o1 = td1(x, y)
    t2, o2 = td2(x, x, z)
    a = rt_tables.tab1c_(t1, o1, n, u1, i, extrap)
    b = PURE["tab1c_"](t1, o1, n, u1, i, extrap)
    assert same(a[0], b[0]) and a[1] == b[1]
    assert same(rt_tables.tab1_(t1, o1, n, u1, extrap), PURE["tab1_"](t1, o1, n, u1, extrap))
    a = rt_tables.tab2c_(t2, o2, n, n, u1, u2, i, j, extrap)
    b = PURE["tab2c_"](t2, o2, n, n, u1, u2, i, j, extrap)
    assert same(a[0], b[0]) and a[1:] == b[1:]
    assert same(rt_tables.tab2_(t2, o2, n, n, u1, u2, extrap),
                PURE["tab2_"](t2, o2, n, n, u1, u2, extrap))


# ---------------------------------------------------------------------------- located errors

NAME = "t.blk"


def errors(path_or_text: Path | str) -> list[BlockcError]:
    """Parse, elaborate and sort (what `blockc check` does): the errors reported."""
    loader = Loader()
    with pytest.raises(BlockcError) as info:
        if isinstance(path_or_text, Path):
            files = loader.load(path_or_text)
        else:
            files = loader.load_text(textwrap.dedent(path_or_text), NAME)
        schedule(elaborate(files, loader, {}))
    err = info.value
    return list(err.errors) if isinstance(err, CompileErrors) else [err]


def one(path_or_text: Path | str) -> BlockcError:
    errs = errors(path_or_text)
    assert len(errs) == 1, "expected one error, got:\n" + "\n".join(map(str, errs))
    return errs[0]


def at(err: BlockcError, line: int, col: int, file: str | Path = NAME) -> None:
    assert err.span is not None, err.message
    got = (err.span.file, err.span.line, err.span.col)
    assert got == (str(file), line, col), f"at {err.span}, expected {file}:{line}:{col}: {err}"


def says(err: BlockcError, *words: str) -> None:
    for w in words:
        assert w in err.message, f"{w!r} not in {err.message!r}"


def with_file(tmp_path: Path, name: str, content: str, call: str) -> tuple[Path, Path]:
    """A data file and a diagram whose line 2 is `y = <call>` (the call starts at column 7)."""
    data = tmp_path / name
    data.write_text(textwrap.dedent(content), encoding="utf-8")
    blk = tmp_path / "d.blk"
    blk.write_text(f"diagram d\n  y = {call}\nend\n", encoding="utf-8")
    return data, blk


# ---- inline data

@pytest.mark.parametrize("call, line_col, words", [
    # the element that does not increase: column of '1' in 'x = [0, 2, 1]'
    ("TAB2(1, 2, x = [0, 2, 1], y = [0, 1], z = [[1, 2], [3, 4], [5, 6]])", (2, 29),
     ["x breakpoints must be strictly increasing", "1 follows 2"]),
    ("TAB2(1, 2, x = [0, 1], y = [0, 0], z = [[1, 2], [3, 4]])", (2, 38),
     ["y breakpoints must be strictly increasing", "0 follows 0"]),
    ("TAB2(1, 2, x = [0, 1], y = [5], z = [[1], [3]])", (2, 34),
     ["y needs at least 2 breakpoints, got 1"]),
    ("TAB2(1, 2, x = [0, 1, 2], y = [0, 1], z = [[1, 2], [3, 4]])", (2, 49),
     ["z has 2 rows but x has 3 breakpoints", "one row per x breakpoint"]),
    ("TAB2(1, 2, x = [0, 1], y = [0, 1, 2], z = [[1, 2], [3, 4]])", (2, 49),
     ["a row of z has 2 values but y has 3 breakpoints"]),
    ("TAB2(1, 2, x = [0, 1], y = [0, 1], z = [[1, 2], [3, 1/0]])", (2, 59),
     ["z value inf is not finite"]),
    ("TAB2(1, 2, x = [0, 1], y = [0, 1])", (2, 7), ["needs x, y and z", "missing z"]),
    ("TAB2(1, 2, x = [0, 1], file = \"m.csv\")", (2, 37), ["either file", "not both"]),
    ("TAB1(1, x = [0, 1], y = [1, 0/0])", (2, 35), ["y value nan is not finite"]),
    ("TAB1(1, x = [0, -1/0], y = [1, 2])", (2, 23), ["x breakpoint -inf is not finite"]),
])
def test_bad_inline_table_data(call, line_col, words) -> None:
    err = one(f"diagram d\n  y = {call}\nend\n")
    at(err, *line_col)
    says(err, *words)


# ---- CSV files

@pytest.mark.parametrize("content, line_col, words", [
    ("""\
     ,0,1
     0,1,2
     1,3,x4
     """, (3, 5), ["'x4' is not a number"]),
    ("""\
     # comment
     corner, 0, 1, 2
     0, 1, 2, 3
     1, 3, 4
     """, (4, 1), ["this row has 2 values after its x", "3 y breakpoints"]),
    ("""\
     -, 0, 2, 1
     0, 1, 2, 3
     1, 3, 4, 5
     """, (1, 10), ["y breakpoints must be strictly increasing", "1 follows 2"]),
    ("""\
     -, 0, 1
     0, 1, 2
     1, 3, 4
       1, 5, 6
     """, (4, 3), ["x breakpoints must be strictly increasing", "1 follows 1"]),
    ("""\
     -, 0, 1
     0, 1, 2
     """, (2, 1), ["x needs at least 2 breakpoints, got 1"]),
    ("""\
     -, 0, 1
     0, 1, 2,
     1, 3, 4
     """, (2, 9), ["empty cell"]),
    ("""\
     -, 0, 1
     0, 1, nan
     1, 3, 4
     """, (2, 7), ["z value nan is not finite"]),
    ("""\
     -, 0, 1
     """, (1, 1), ["no rows after the first"]),
])
def test_bad_csv_map_is_located_in_the_file(tmp_path, content, line_col, words) -> None:
    data, blk = with_file(tmp_path, "m.csv", content, 'TAB2(1, 2, file = "m.csv")')
    err = one(blk)
    at(err, *line_col, file=data)
    says(err, *words)
    # and the diagram's file argument is named in a note
    assert [(n.span.file, n.span.line, n.span.col) for n in err.notes] == [(str(blk), 2, 25)]


def test_csv_curve_with_infinite_value_is_located(tmp_path) -> None:
    data, blk = with_file(tmp_path, "c.csv", "x,y\n0,1\n1, inf\n", 'TAB1(1, file = "c.csv")')
    err = one(blk)
    at(err, 3, 4, file=data)
    says(err, "y value inf is not finite")


# ---- YAML files

@pytest.mark.parametrize("content, line_col, words", [
    ("""\
     x: [0, 1]
     y: [0, 1]
     z:
       - [1, 2]
       - [3, 4
     """, (6, 1), ["invalid YAML", "expected ',' or ']'"]),
    ("""\
     x: [0, 1]
     y: [0, abc]
     z: [[1, 2], [3, 4]]
     """, (2, 8), ["'abc' is not a number"]),
    ("""\
     x: [0, 1]
     y: [0, "1"]
     z: [[1, 2], [3, 4]]
     """, (2, 8), ["'1' is not a number"]),
    ("""\
     x: [0, 1]
     y: [0, 1]
     z: [[1, 2], [3, true]]
     """, (3, 17), ["'true' is not a number"]),
    ("""\
     x: [0, 1]
     y: [0, 1]
     x: [0, 2]
     z: [[1, 2], [3, 4]]
     """, (3, 1), ["duplicate key 'x'", "line 1"]),
    ("""\
     x: [0, 1]
     y: [0, 1]
     zz: [[1, 2], [3, 4]]
     """, (3, 1), ["unknown key 'zz'", "keys x, y and z"]),
    ("""\
     # no z
     x: [0, 1]
     y: [0, 1]
     """, (2, 1), ["missing key 'z'"]),
    ("""\
     x: [0, 1]
     y: [0, 1, 2]
     z:
       - [1, 2, 3]
       - [3, 4]
     """, (5, 5), ["a row of z has 2 values but y has 3 breakpoints"]),
    ("""\
     x: [0, 1, 1]
     y: [0, 1]
     z: [[1, 2], [3, 4], [5, 6]]
     """, (1, 11), ["x breakpoints must be strictly increasing"]),
    ("""\
     x: [0, 1]
     y: [0, 1]
     z: [1, 2]
     """, (3, 4), ["'z' must be a list of rows"]),
    ("""\
     - x
     - y
     """, (1, 1), ["is a mapping with keys x, y and z"]),
    ("x: [0, 1]\ny: [0, 1]\nz: [[1, 2], [3, \x07]]\n", (3, 17),
     ["invalid YAML", "special characters"]),
])
def test_bad_yaml_map_is_located_in_the_file(tmp_path, content, line_col, words) -> None:
    data, blk = with_file(tmp_path, "m.yaml", content, 'TAB2(1, 2, file = "m.yaml")')
    err = one(blk)
    at(err, *line_col, file=data)
    says(err, *words)


def test_yaml_syntax_error_has_the_context_as_a_note(tmp_path) -> None:
    data, blk = with_file(tmp_path, "m.yaml", "x: [0, 1\ny: [0, 1]\n",
                          'TAB2(1, 2, file = "m.yaml")')
    err = one(blk)
    contexts = [(n.message, n.span.line, n.span.col) for n in err.notes if n.span.file == str(data)]
    assert contexts == [("while parsing a flow sequence", 1, 4)]
    text = err.render()
    assert f"{data}:" in text and "x: [0, 1" in text  # the excerpt of the YAML file


def test_yaml_curve_of_mismatched_lengths(tmp_path) -> None:
    data, blk = with_file(tmp_path, "c.yml", "x: [0, 1, 2]\ny: [1, 2]\n",
                          'TAB1(1, file = "c.yml")')
    err = one(blk)
    at(err, 2, 4, file=data)
    says(err, "x has 3 breakpoints but y has 2 values")


def test_empty_yaml_file_is_reported_at_the_file_argument(tmp_path) -> None:
    _, blk = with_file(tmp_path, "e.yaml", "# nothing\n", 'TAB1(1, file = "e.yaml")')
    err = one(blk)
    at(err, 2, 22, file=blk)
    says(err, "is empty", "keys x and y")


def test_yaml_block_lists_and_comments_are_read(tmp_path) -> None:
    (tmp_path / "c.yaml").write_text("# curve\nx:\n  - 0\n  - 1e1   # ten\ny: [0x10, 1_000]\n",
                                     encoding="utf-8")
    (tmp_path / "d.blk").write_text('diagram d\n  y = TAB1(1, file = "c.yaml")\nend\n',
                                    encoding="utf-8")
    loader = Loader()
    ir = elaborate(loader.load(tmp_path / "d.blk"), loader, {})
    x, y = next(n for n in ir.nodes if n.kind == "TAB1").statics["table"]
    assert list(x) == [0.0, 10.0] and list(y) == [16.0, 1000.0]
