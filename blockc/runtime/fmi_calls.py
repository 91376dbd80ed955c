"""An FMU's own C functions, called from compiled code by address.

The addresses (the FMU instance's pointer and its functions', blockc/fmi/instance.py) are data
the kernel is given at run time, so its machine code stays cacheable (`cache=True`): each
call is an LLVM `inttoptr` of the address and an indirect call, as the system's loop calls a
part (runtime/parts.py). fmpy's Python wrappers are not on the per-frame path: they cost
8-13 us a step, a call here well under one. Arrays go as the addresses of their data
(`a.ctypes.data`), as the C functions take pointers.

FMI 2.0's signatures, with its types on this platform (fmi2TypesPlatform.h): fmi2Status and
fmi2Boolean are C ints, fmi2ValueReference an unsigned int, size_t 64 bits, pointers 64.
FMI 3.0's (fmi3PlatformTypes.h): fmi3Status an enum (a C int), fmi3Boolean a C bool (one
byte), fmi3ValueReference a uint32.

As plain Python (NUMBA_DISABLE_JIT=1) the same calls are made through ctypes (`_PLAIN`): the
numbers are the FMU's own either way.

Integer and boolean variables use the same calls' shapes (fmi2SetInteger is fmi2SetReal's with
C ints, fmi3SetBoolean fmi3SetFloat64's with C bools): their values go through one slot of
FMV each, written and read as the C type (`store_int32_`, `int32_at_`, ...).
"""

from __future__ import annotations

import ctypes
import math

import numba
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from ._jit import jit

__all__ = ["INT32_LIMIT", "PYTHON_IMPLS", "byte_at_", "c_call", "fmi2_do_step_",
           "fmi2_reals_", "fmi3_do_step_", "fmi3_floats_", "fmi_round_", "int32_at_",
           "store_byte_", "store_int32_"]

# a real input for an integer variable must be below this in magnitude (then it is rounded)
INT32_LIMIT = 2147483647.5

_I32 = ir.IntType(32)
_I64 = ir.IntType(64)
_F64 = ir.DoubleType()
_PTR = ir.IntType(8).as_pointer()


@intrinsic
def fmi2_do_step_(typingctx, function, component, t, h, no_prior):
    """fmi2DoStep(component, t, h, noSetFMUStatePriorToCurrentPoint): its fmi2Status."""
    def codegen(context, builder, signature, args):
        fn, c, t_, h_, flag = args
        fnty = ir.FunctionType(_I32, [_PTR, _F64, _F64, _I32])
        status = builder.call(builder.inttoptr(fn, fnty.as_pointer()),
                              [builder.inttoptr(c, _PTR), t_, h_, builder.trunc(flag, _I32)])
        return builder.sext(status, _I64)
    return (types.int64(types.int64, types.int64, types.float64, types.float64, types.int64),
            codegen)


@intrinsic
def fmi2_reals_(typingctx, function, component, refs, n, values):
    """fmi2SetReal or fmi2GetReal (one signature: component, vr[], nvr, value[]), the arrays
    by the addresses of their data: its fmi2Status."""
    def codegen(context, builder, signature, args):
        fn, c, vr, count, vals = args
        fnty = ir.FunctionType(_I32, [_PTR, _PTR, _I64, _PTR])
        status = builder.call(builder.inttoptr(fn, fnty.as_pointer()),
                              [builder.inttoptr(c, _PTR), builder.inttoptr(vr, _PTR), count,
                               builder.inttoptr(vals, _PTR)])
        return builder.sext(status, _I64)
    return (types.int64(types.int64, types.int64, types.int64, types.int64, types.int64),
            codegen)


@intrinsic
def fmi3_floats_(typingctx, function, instance, refs, n, values):
    """fmi3SetFloat64 or fmi3GetFloat64 (instance, vr[], nvr, values[], nValues), one value
    per reference, the arrays by the addresses of their data: its fmi3Status."""
    def codegen(context, builder, signature, args):
        fn, c, vr, count, vals = args
        fnty = ir.FunctionType(_I32, [_PTR, _PTR, _I64, _PTR, _I64])
        status = builder.call(builder.inttoptr(fn, fnty.as_pointer()),
                              [builder.inttoptr(c, _PTR), builder.inttoptr(vr, _PTR), count,
                               builder.inttoptr(vals, _PTR), count])
        return builder.sext(status, _I64)
    return (types.int64(types.int64, types.int64, types.int64, types.int64, types.int64),
            codegen)


@intrinsic
def fmi3_do_step_(typingctx, function, instance, t, h, scratch):
    """fmi3DoStep(instance, t, h, noSetFMUStatePriorToCurrentPoint = true, the three flags it
    sets at the bytes of `scratch` (an address), lastSuccessfulTime at scratch + 8): its
    fmi3Status."""
    def codegen(context, builder, signature, args):
        fn, c, t_, h_, at = args
        i8 = ir.IntType(8)
        fnty = ir.FunctionType(_I32, [_PTR, _F64, _F64, i8, _PTR, _PTR, _PTR,
                                      _F64.as_pointer()])
        flags = [builder.inttoptr(builder.add(at, ir.Constant(_I64, j)), _PTR)
                 for j in range(3)]
        last = builder.inttoptr(builder.add(at, ir.Constant(_I64, 8)), _F64.as_pointer())
        status = builder.call(builder.inttoptr(fn, fnty.as_pointer()),
                              [builder.inttoptr(c, _PTR), t_, h_, ir.Constant(i8, 1), *flags,
                               last])
        return builder.sext(status, _I64)
    return (types.int64(types.int64, types.int64, types.float64, types.float64, types.int64),
            codegen)


@intrinsic
def int32_at_(typingctx, address):
    """The C int at `address` (what an FMI function reported, an integer variable's value)."""
    def codegen(context, builder, signature, args):
        return builder.sext(builder.load(builder.inttoptr(args[0], _I32.as_pointer())), _I64)
    return types.int64(types.int64), codegen


@intrinsic
def byte_at_(typingctx, address):
    """The byte at `address` (a C bool an FMI 3.0 function reported)."""
    def codegen(context, builder, signature, args):
        return builder.zext(builder.load(builder.inttoptr(args[0], _PTR)), _I64)
    return types.int64(types.int64), codegen


@intrinsic
def store_int32_(typingctx, address, value):
    """Write `value` as a C int at `address` (an integer or an FMI 2.0 boolean variable's)."""
    def codegen(context, builder, signature, args):
        builder.store(builder.trunc(args[1], _I32), builder.inttoptr(args[0], _I32.as_pointer()))
        return ir.Constant(_I64, 0)
    return types.int64(types.int64, types.int64), codegen


@intrinsic
def store_byte_(typingctx, address, value):
    """Write `value` as one byte at `address` (an FMI 3.0 boolean variable's C bool)."""
    def codegen(context, builder, signature, args):
        builder.store(builder.trunc(args[1], ir.IntType(8)), builder.inttoptr(args[0], _PTR))
        return ir.Constant(_I64, 0)
    return types.int64(types.int64, types.int64), codegen


@jit
def fmi_round_(value: float) -> int:
    """The integer nearest `value`, halves away from zero (the caller checks it is within
    INT32_LIMIT)."""
    return int(math.floor(abs(value) + 0.5)) * (1 if value >= 0.0 else -1)


# ---- the same calls as plain Python (NUMBA_DISABLE_JIT=1), through ctypes

_P, _INT, _DBL, _SIZE = ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_size_t


def c_call(result, *arguments):
    """A plain-Python caller of a C function of this signature at a given address (its
    address first, then its arguments, as the intrinsics take them)."""
    prototype = ctypes.CFUNCTYPE(result, *arguments)
    return lambda address, *args: prototype(int(address))(*(
        int(a) if kind is _P else a for a, kind in zip(args, arguments, strict=True)))


_reals = c_call(_INT, _P, _P, _SIZE, _P)
_floats = c_call(_INT, _P, _P, _SIZE, _P, _SIZE)
_step2 = c_call(_INT, _P, _DBL, _DBL, _INT)
_step3 = c_call(_INT, _P, _DBL, _DBL, ctypes.c_bool, _P, _P, _P, _P)


def _store(ctype):
    def store(address: int, value: int) -> int:
        ctype.from_address(int(address)).value = int(value)
        return 0
    return store


_PLAIN = {
    "fmi2_reals_": lambda fn, c, refs, n, values: _reals(fn, c, refs, n, values),
    "fmi3_floats_": lambda fn, c, refs, n, values: _floats(fn, c, refs, n, values, n),
    "fmi2_do_step_": lambda fn, c, t, h, flag: _step2(fn, c, t, h, flag),
    "fmi3_do_step_": lambda fn, c, t, h, at: _step3(fn, c, t, h, True, at, at + 1, at + 2,
                                                    at + 8),
    "int32_at_": lambda address: ctypes.c_int32.from_address(int(address)).value,
    "byte_at_": lambda address: ctypes.c_uint8.from_address(int(address)).value,
    "store_int32_": _store(ctypes.c_int32),
    "store_byte_": _store(ctypes.c_uint8),
}
PYTHON_IMPLS: dict = dict(_PLAIN)
if numba.config.DISABLE_JIT:  # (an intrinsic cannot run as Python: generated code imports these)
    fmi2_reals_, fmi3_floats_ = _PLAIN["fmi2_reals_"], _PLAIN["fmi3_floats_"]
    fmi2_do_step_, fmi3_do_step_ = _PLAIN["fmi2_do_step_"], _PLAIN["fmi3_do_step_"]
    int32_at_, byte_at_ = _PLAIN["int32_at_"], _PLAIN["byte_at_"]
    store_int32_, store_byte_ = _PLAIN["store_int32_"], _PLAIN["store_byte_"]
