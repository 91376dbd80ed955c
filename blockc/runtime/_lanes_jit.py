"""Compiled lanes (runtime/lanes.py): numba types for `<n x double>` and `<n x i1>` and the
intrinsics that make each operation one LLVM vector instruction.

Every operation takes lanes or scalars (a scalar is every lane's value: a parameter, a signal
from outside the loop, a constant) and is the vector form of what the scalar code does: `fdiv`
for `/` (IEEE under numba's numpy error model, as div_), ordered comparisons as Python's (`!=`
unordered), a select for `x if c else y` (both sides are pure, so computing both changes no
lane), and blockc's own helpers (min_, max_, clamp_, sqrt_) spelt as their definitions in
ir/ieee.py are, with the same comparisons on the same operands.
"""

from __future__ import annotations

from llvmlite import ir
from numba.core import cgutils, types
from numba.extending import intrinsic, models, register_model

from . import MODULES

__all__ = ["Lanes", *MODULES["lanes"]]

_DOUBLE = ir.DoubleType()
_BIT = ir.IntType(1)
_BYTE = ir.IntType(8)


class Lanes(types.Type):
    """n float64 (kind "f") or boolean (kind "b") values, one per instance, in one vector."""

    def __init__(self, kind: str, n: int):
        self.kind, self.n = kind, n
        super().__init__(name=f"lanes_{kind}{n}")

    @property
    def key(self):
        return self.kind, self.n

    def llvm(self) -> ir.VectorType:
        return ir.VectorType(_DOUBLE if self.kind == "f" else _BIT, self.n)


@register_model(Lanes)
class _LanesModel(models.PrimitiveModel):
    def __init__(self, dmm, fe_type):
        super().__init__(dmm, fe_type, fe_type.llvm())


def _lanes_in(*tys) -> Lanes | None:
    """The one lane count of the arguments (None: no lanes, or two counts)."""
    ns = {t.n for t in tys if isinstance(t, Lanes)}
    if len(ns) != 1:
        return None
    return next(t for t in tys if isinstance(t, Lanes))


def _is_real(ty) -> bool:
    return isinstance(ty, types.Float | types.Integer) or (isinstance(ty, Lanes)
                                                           and ty.kind == "f")


def _is_bool(ty) -> bool:
    return isinstance(ty, types.Boolean) or (isinstance(ty, Lanes) and ty.kind == "b")


def _splat(builder, scalar, vt: ir.VectorType):
    v = ir.Constant(vt, ir.Undefined)
    for j in range(vt.count):
        v = builder.insert_element(v, scalar, ir.Constant(ir.IntType(32), j))
    return v


def _vector(context, builder, ty, value, kind: str, n: int):
    """`value` of type `ty` as n lanes of `kind` (a scalar on every lane)."""
    if isinstance(ty, Lanes):
        return value
    if kind == "f":
        value = context.cast(builder, value, ty, types.float64)
        return _splat(builder, value, ir.VectorType(_DOUBLE, n))
    value = context.cast(builder, value, ty, types.boolean)
    return _splat(builder, value, ir.VectorType(_BIT, n))


def _call(builder, name: str, vt: ir.VectorType, *args):
    suffix = f"v{vt.count}f64"
    fn = cgutils.get_or_insert_function(builder.module,
                                        ir.FunctionType(vt, [vt] * len(args)),
                                        f"llvm.{name}.{suffix}")
    return builder.call(fn, list(args))


def _element_pointer(context, builder, aty, arr, off):
    a = context.make_array(aty)(context, builder, arr)
    return cgutils.gep(builder, a.data, off)


# ---- loads and stores of a row (n consecutive elements of a 1-d array)

@intrinsic(prefer_literal=True)
def wld_(typingctx, arr, off, n):
    """arr[off:off + n] as lanes (a float64 or boolean array)."""
    if not (isinstance(arr, types.Array) and arr.ndim == 1 and isinstance(n, types.IntegerLiteral)
            and isinstance(off, types.Integer)):
        return None
    if isinstance(arr.dtype, types.Float):
        out = Lanes("f", n.literal_value)
    elif isinstance(arr.dtype, types.Boolean):
        out = Lanes("b", n.literal_value)
    else:
        return None

    def codegen(context, builder, sig, args):
        p = _element_pointer(context, builder, sig.args[0], args[0], args[1])
        if out.kind == "f":
            return builder.load(builder.bitcast(p, out.llvm().as_pointer()), align=8)
        raw = builder.load(builder.bitcast(p, ir.VectorType(_BYTE, out.n).as_pointer()), align=1)
        return builder.icmp_unsigned("!=", raw, ir.Constant(raw.type, None))
    return out(arr, off, n), codegen


@intrinsic
def wst_(typingctx, arr, off, v):
    """arr[off:off + n] = v, converted to the array's dtype as a scalar store converts: a
    boolean into a float array is 1.0 or 0.0, a float into a boolean one is `x != 0`."""
    if not (isinstance(arr, types.Array) and arr.ndim == 1 and isinstance(v, Lanes)
            and isinstance(arr.dtype, types.Float | types.Boolean)):
        return None
    real = isinstance(arr.dtype, types.Float)

    def codegen(context, builder, sig, args):
        p = _element_pointer(context, builder, sig.args[0], args[0], args[1])
        value = args[2]
        if real:
            if v.kind == "b":
                value = builder.uitofp(value, ir.VectorType(_DOUBLE, v.n))
            builder.store(value, builder.bitcast(p, value.type.as_pointer()), align=8)
        else:
            if v.kind == "f":
                value = builder.fcmp_unordered("!=", value, ir.Constant(value.type, None))
            raw = builder.zext(value, ir.VectorType(_BYTE, v.n))
            builder.store(raw, builder.bitcast(p, raw.type.as_pointer()), align=1)
        return context.get_dummy_value()
    return types.void(arr, off, v), codegen


# ---- one lane

@intrinsic
def wget_(typingctx, v, i):
    """Lane i of v (a scalar: itself)."""
    if not isinstance(i, types.Integer):
        return None
    if not isinstance(v, Lanes):
        return v(v, i), lambda context, builder, sig, args: args[0]
    out = types.float64 if v.kind == "f" else types.boolean
    return out(v, i), lambda context, builder, sig, args: builder.extract_element(args[0],
                                                                                   args[1])


@intrinsic
def wset_(typingctx, v, i, x):
    """v with lane i set to x."""
    if not (isinstance(v, Lanes) and isinstance(i, types.Integer)):
        return None

    def codegen(context, builder, sig, args):
        x = context.cast(builder, args[2], sig.args[2],
                         types.float64 if v.kind == "f" else types.boolean)
        return builder.insert_element(args[0], x, args[1])
    return v(v, i, x), codegen


@intrinsic(prefer_literal=True)
def wsplat_(typingctx, x, n):
    """x on every one of n lanes."""
    if not isinstance(n, types.IntegerLiteral):
        return None
    out = Lanes("b" if isinstance(x, types.Boolean) else "f", n.literal_value)

    def codegen(context, builder, sig, args):
        return _vector(context, builder, sig.args[0], args[0], out.kind, out.n)
    return out(x, n), codegen


# ---- arithmetic and comparisons

def _elementwise(name: str, out: str, builds: dict):
    """The intrinsic `name` of two operands, lanes or scalars, both reals ("f") or both
    booleans ("b"): lanes of kind `out`, built lane-wise by `builds[kind](builder, x, y)`."""
    accepts = {"f": _is_real, "b": _is_bool}

    def typer(typingctx, a, b):
        t = _lanes_in(a, b)
        kind = next((k for k in builds if accepts[k](a) and accepts[k](b)), None)
        if t is None or kind is None:
            return None

        def codegen(context, builder, sig, args):
            x = _vector(context, builder, sig.args[0], args[0], kind, t.n)
            y = _vector(context, builder, sig.args[1], args[1], kind, t.n)
            return builds[kind](builder, x, y)
        return Lanes(out, t.n)(a, b), codegen
    typer.__name__ = typer.__qualname__ = name
    return intrinsic(typer)


def _unary(name: str, kind: str, build):
    """The intrinsic `name` of lanes of `kind`: lanes of that kind, `build(builder, x)`."""
    def typer(typingctx, a):
        if not (isinstance(a, Lanes) and a.kind == kind):
            return None
        return a(a), lambda context, builder, sig, args: build(builder, args[0])
    typer.__name__ = typer.__qualname__ = name
    return intrinsic(typer)


def _reduction(name: str, op: str, bits: int):
    """The intrinsic `name` of a mask: whether its lanes, as an integer, compare `op` to
    `bits` (-1: every lane true; 0: none)."""
    def typer(typingctx, m):
        if not (isinstance(m, Lanes) and m.kind == "b"):
            return None

        def codegen(context, builder, sig, args):
            word = builder.bitcast(args[0], ir.IntType(m.n))
            return builder.icmp_unsigned(op, word, ir.Constant(ir.IntType(m.n), bits))
        return types.boolean(m), codegen
    typer.__name__ = typer.__qualname__ = name
    return intrinsic(typer)


wadd_ = _elementwise("wadd_", "f", {"f": lambda b, x, y: b.fadd(x, y)})
wsub_ = _elementwise("wsub_", "f", {"f": lambda b, x, y: b.fsub(x, y)})
wmul_ = _elementwise("wmul_", "f", {"f": lambda b, x, y: b.fmul(x, y)})
wdiv_ = _elementwise("wdiv_", "f", {"f": lambda b, x, y: b.fdiv(x, y)})
wneg_ = _unary("wneg_", "f", lambda b, x: b.fneg(x))


def _compare(name: str, op: str, ordered: bool):
    def reals(b, x, y):
        return (b.fcmp_ordered if ordered else b.fcmp_unordered)(op, x, y)

    builds = {"f": reals}
    if op in ("==", "!="):
        builds["b"] = lambda b, x, y: b.icmp_unsigned(op, x, y)
    return _elementwise(name, "b", builds)


# Python's comparisons of floats: false when either side is nan, except !=, which is true.
wlt_ = _compare("wlt_", "<", True)
wle_ = _compare("wle_", "<=", True)
wgt_ = _compare("wgt_", ">", True)
wge_ = _compare("wge_", ">=", True)
weq_ = _compare("weq_", "==", True)
wne_ = _compare("wne_", "!=", False)


# ---- booleans

wand_ = _elementwise("wand_", "b", {"b": lambda b, x, y: b.and_(x, y)})
wor_ = _elementwise("wor_", "b", {"b": lambda b, x, y: b.or_(x, y)})
wnot_ = _unary("wnot_", "b", lambda b, x: b.not_(x))
wany_ = _reduction("wany_", "!=", 0)  # some lane true
wall_ = _reduction("wall_", "==", -1)  # every lane true


@intrinsic
def wsel_(typingctx, m, a, b):
    """a where m, else b, lane by lane (m, a and b lanes or scalars)."""
    t = _lanes_in(m, a, b)
    if t is None or not _is_bool(m):
        return None
    if _is_real(a) and _is_real(b):
        kind = "f"
    elif _is_bool(a) and _is_bool(b):
        kind = "b"
    else:
        return None
    out = Lanes(kind, t.n)

    def codegen(context, builder, sig, args):
        c = _vector(context, builder, sig.args[0], args[0], "b", t.n)
        x = _vector(context, builder, sig.args[1], args[1], kind, t.n)
        y = _vector(context, builder, sig.args[2], args[2], kind, t.n)
        return builder.select(c, x, y)
    return out(m, a, b), codegen


# ---- functions with a vector instruction: blockc's helpers as ir/ieee.py defines them

def _nan_like(vt: ir.VectorType):
    return ir.Constant(vt, [ir.Constant(_DOUBLE, float("nan"))] * vt.count)


wabs_ = _unary("wabs_", "f", lambda b, x: _call(b, "fabs", x.type, x))
wsq_ = _unary("wsq_", "f", lambda b, x: b.fmul(x, x))
wfloor_ = _unary("wfloor_", "f", lambda b, x: _call(b, "floor", x.type, x))
# sqrt_: math.sqrt(x) if x >= 0.0 else nan
wsqrt_ = _unary("wsqrt_", "f", lambda b, x: b.select(
    b.fcmp_ordered(">=", x, ir.Constant(x.type, None)), _call(b, "sqrt", x.type, x),
    _nan_like(x.type)))


# min_: a if a <= b or b != b else b; max_: a if a >= b or b != b else b
wmin_ = _elementwise("wmin_", "f", {"f": lambda bl, a, b: bl.select(
    bl.or_(bl.fcmp_ordered("<=", a, b), bl.fcmp_unordered("uno", b, b)), a, b)})
wmax_ = _elementwise("wmax_", "f", {"f": lambda bl, a, b: bl.select(
    bl.or_(bl.fcmp_ordered(">=", a, b), bl.fcmp_unordered("uno", b, b)), a, b)})


@intrinsic
def wclamp_(typingctx, x, lo, hi):
    """clamp_: lo if x < lo, else hi if x > hi, else x."""
    t = _lanes_in(x, lo, hi)
    if t is None or not (_is_real(x) and _is_real(lo) and _is_real(hi)):
        return None

    def codegen(context, builder, sig, args):
        v, a, b = (_vector(context, builder, ty, val, "f", t.n)
                   for ty, val in zip(sig.args, args, strict=True))
        above = builder.select(builder.fcmp_ordered(">", v, b), b, v)
        return builder.select(builder.fcmp_ordered("<", v, a), a, above)
    return Lanes("f", t.n)(x, lo, hi), codegen

