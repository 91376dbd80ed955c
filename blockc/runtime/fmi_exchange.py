"""A model-exchange FMU's C functions, called from compiled code by address, and what happens
at a frame boundary (the integrator step completed, events).

As for co-simulation (fmi_calls.py), the instance's pointer and its functions' addresses are a
row of FMA, given to the kernel at run time; arrays go as the addresses of their data. FMI 2.0
and 3.0 give the model-exchange functions the same shapes but two: fmi2CompletedIntegratorStep
reports through C ints where FMI 3.0's reports through C bools (one byte), and FMI 3.0's
fmi3UpdateDiscreteStates reports through six pointers where fmi2NewDiscreteStates fills a
struct (fmi2EventInfo: five C ints, then a double at byte 24).

`fmi_detect_` and `fmi_event_` are what a model-exchange FMU block does at each frame time t_k
before its outputs are read (blocks/fmu_exchange.py): the FMU's time and states set, and,
after frame 0, the integrator step completed and events looked for; an event (the FMU asks for
one, an event indicator changed sign since t_(k-1), its next time event is due, or a discrete
input changed) is handled at t_k, its discrete states updated until they settle. Which
addresses a row holds is fmi/instance.py's ADDRESSES.
"""

from __future__ import annotations

import ctypes

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from . import fmi_calls
from ._jit import jit
from .fmi_calls import c_call

__all__ = ["EVENT_ITERATIONS", "PYTHON_IMPLS", "WHY_FAILED", "WHY_ITERATIONS", "WHY_TERMINATE",
           "fmi_array_", "fmi_call_", "fmi_detect_", "fmi_event_", "fmi_states_"]

_I8 = ir.IntType(8)
_I32 = ir.IntType(32)
_I64 = ir.IntType(64)
_F64 = ir.DoubleType()
_PTR = _I8.as_pointer()

# FMA's columns (fmi/instance.py's ADDRESSES: this layer cannot import it; a test keeps them
# equal)
_C, _SET_TIME, _SET_STATES, _DERIVATIVES, _INDICATORS, _GET_STATES = 0, 4, 5, 6, 7, 8
_COMPLETED, _ENTER_EVENT, _DISCRETE, _ENTER_CONTINUOUS = 9, 10, 11, 12

# why an FMU stopped a run, as `fmi_detect_` and `fmi_event_` say it (0: it did not;
# blocks/fmu_exchange.py has the same numbers, and program.py words them)
WHY_FAILED = 1  # a call returned a status other than OK
WHY_TERMINATE = 2  # the FMU asked to end the simulation
WHY_ITERATIONS = 3  # its discrete states did not settle in EVENT_ITERATIONS updates
EVENT_ITERATIONS = 100


def _status(builder, value):
    return builder.sext(value, _I64)


@intrinsic
def fmi_call_(typingctx, function, component):
    """function(component): fmi2/3EnterEventMode, EnterContinuousTimeMode."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I32, [_PTR])
        return _status(builder, builder.call(builder.inttoptr(args[0], fnty.as_pointer()),
                                             [builder.inttoptr(args[1], _PTR)]))
    return types.int64(types.int64, types.int64), codegen


@intrinsic
def fmi_pointer_(typingctx, function, component, address):
    """function(component, pointer): fmi2NewDiscreteStates(component, &eventInfo)."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I32, [_PTR, _PTR])
        return _status(builder, builder.call(builder.inttoptr(args[0], fnty.as_pointer()),
                                             [builder.inttoptr(args[1], _PTR),
                                              builder.inttoptr(args[2], _PTR)]))
    return types.int64(types.int64, types.int64, types.int64), codegen


@intrinsic
def fmi_time_(typingctx, function, component, t):
    """function(component, t): fmi2/3SetTime."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I32, [_PTR, _F64])
        return _status(builder, builder.call(builder.inttoptr(args[0], fnty.as_pointer()),
                                             [builder.inttoptr(args[1], _PTR), args[2]]))
    return types.int64(types.int64, types.int64, types.float64), codegen


@intrinsic
def fmi_array_(typingctx, function, component, address, n):
    """function(component, values[], n): Set/GetContinuousStates, GetDerivatives (FMI 3.0's
    GetContinuousStateDerivatives), GetEventIndicators, the array by its data's address."""
    def codegen(context, builder, signature, args):
        fnty = ir.FunctionType(_I32, [_PTR, _PTR, _I64])
        return _status(builder, builder.call(builder.inttoptr(args[0], fnty.as_pointer()),
                                             [builder.inttoptr(args[1], _PTR),
                                              builder.inttoptr(args[2], _PTR), args[3]]))
    return types.int64(types.int64, types.int64, types.int64, types.int64), codegen


@intrinsic
def fmi_completed_(typingctx, function, component, address, v3):
    """CompletedIntegratorStep(component, noSetFMUStatePriorToCurrentPoint = true,
    &enterEventMode, &terminateSimulation), its two flags at `address` and after: C ints
    (FMI 2.0, bytes 0 and 4) or C bools (FMI 3.0, v3 true: bytes 0 and 1)."""
    def codegen(context, builder, signature, args):
        fn, c, at, is3 = args
        at2 = builder.select(is3, builder.add(at, ir.Constant(_I64, 1)),
                             builder.add(at, ir.Constant(_I64, 4)))
        c_, p1, p2 = (builder.inttoptr(a, _PTR) for a in (c, at, at2))
        status = builder.alloca(_I32)
        with builder.if_else(is3) as (then3, then2):
            with then3:
                fnty = ir.FunctionType(_I32, [_PTR, _I8, _PTR, _PTR])
                builder.store(builder.call(builder.inttoptr(fn, fnty.as_pointer()),
                                           [c_, ir.Constant(_I8, 1), p1, p2]), status)
            with then2:
                fnty = ir.FunctionType(_I32, [_PTR, _I32, _PTR, _PTR])
                builder.store(builder.call(builder.inttoptr(fn, fnty.as_pointer()),
                                           [c_, ir.Constant(_I32, 1), p1, p2]), status)
        return _status(builder, builder.load(status))
    return types.int64(types.int64, types.int64, types.int64, types.boolean), codegen


@intrinsic
def fmi3_update_discrete_(typingctx, function, instance, address):
    """fmi3UpdateDiscreteStates(instance, &discreteStatesNeedUpdate, &terminateSimulation,
    &nominalsChanged, &valuesOfContinuousStatesChanged, &nextEventTimeDefined,
    &nextEventTime): the five bools at bytes 0 to 4 of `address`, the time at byte 8."""
    def codegen(context, builder, signature, args):
        fn, c, at = args
        flags = [builder.inttoptr(builder.add(at, ir.Constant(_I64, j)), _PTR) for j in range(5)]
        last = builder.inttoptr(builder.add(at, ir.Constant(_I64, 8)), _F64.as_pointer())
        fnty = ir.FunctionType(_I32, [_PTR, *[_PTR] * 5, _F64.as_pointer()])
        return _status(builder, builder.call(builder.inttoptr(fn, fnty.as_pointer()),
                                             [builder.inttoptr(c, _PTR), *flags, last]))
    return types.int64(types.int64, types.int64, types.int64), codegen


# ---- the same calls as plain Python (NUMBA_DISABLE_JIT=1), through ctypes
_P, _INT = ctypes.c_void_p, ctypes.c_int
_completed2 = c_call(_INT, _P, _INT, _P, _P)
_completed3 = c_call(_INT, _P, ctypes.c_bool, _P, _P)
_update3 = c_call(_INT, _P, _P, _P, _P, _P, _P, _P)
PYTHON_IMPLS: dict = {
    "fmi_call_": c_call(_INT, _P),
    "fmi_pointer_": c_call(_INT, _P, _P),
    "fmi_time_": c_call(_INT, _P, ctypes.c_double),
    "fmi_array_": c_call(_INT, _P, _P, ctypes.c_size_t),
    "fmi_completed_": lambda fn, c, at, v3: (_completed3(fn, c, True, at, at + 1) if v3 else
                                             _completed2(fn, c, 1, at, at + 4)),
    "fmi3_update_discrete_": lambda fn, c, at: _update3(fn, c, at, at + 1, at + 2, at + 3,
                                                        at + 4, at + 8),
}
if numba.config.DISABLE_JIT:  # (an intrinsic cannot run as Python)
    fmi_call_, fmi_pointer_ = PYTHON_IMPLS["fmi_call_"], PYTHON_IMPLS["fmi_pointer_"]
    fmi_time_, fmi_array_ = PYTHON_IMPLS["fmi_time_"], PYTHON_IMPLS["fmi_array_"]
    fmi_completed_ = PYTHON_IMPLS["fmi_completed_"]
    fmi3_update_discrete_ = PYTHON_IMPLS["fmi3_update_discrete_"]
int32_at_, byte_at_ = fmi_calls.int32_at_, fmi_calls.byte_at_


@jit
def _flag(address: int, j: int, v3: bool) -> bool:
    """Flag j of what a call reported at `address`: C bools (FMI 3.0) or C ints (FMI 2.0)."""
    return byte_at_(address + j) != 0 if v3 else int32_at_(address + 4 * j) != 0


@jit
def _clear(FMV: np.ndarray, info: int) -> None:
    """The scratch an FMU reports into, zeroed (a flag it does not set reads false)."""
    for j in range(4):
        FMV[info + j] = 0.0


@jit
def _settle(A: np.ndarray, FMV: np.ndarray, info: int, v3: bool) -> int:
    """Event mode: the FMU's discrete states updated until it needs no more updates, then
    continuous-time mode. 0, or WHY_*. Sets FMV[info + 4], the next time event (inf: none),
    and FMV[info + 5], 1.0 if the values of the continuous states changed."""
    c = A[_C]
    at = FMV.ctypes.data + 8 * info
    changed = False
    for _ in range(EVENT_ITERATIONS):
        _clear(FMV, info)
        # FMI 3.0: bools (need update, terminate, nominals, values changed, time defined) and
        # the time at byte 8; FMI 2.0: fmi2EventInfo, the same as ints and the time at byte 24
        status = fmi3_update_discrete_(A[_DISCRETE], c, at) if v3 else \
            fmi_pointer_(A[_DISCRETE], c, at)
        if status != 0:
            return WHY_FAILED
        if _flag(at, 1, v3):
            return WHY_TERMINATE
        changed = changed or _flag(at, 3, v3)
        FMV[info + 4] = (FMV[info + 1] if v3 else FMV[info + 3]) if _flag(at, 4, v3) \
            else np.inf
        if not _flag(at, 0, v3):
            FMV[info + 5] = 1.0 if changed else 0.0
            return WHY_FAILED if fmi_call_(A[_ENTER_CONTINUOUS], c) != 0 else 0
    return WHY_ITERATIONS


@jit
def fmi_states_(FMA: np.ndarray, row: int, FMV: np.ndarray, x: int, nx: int, t: float) -> int:
    """The FMU of FMA's `row` at time t (a Runge-Kutta stage's): its time and its states
    (FMV[x:x+nx], the stage's) set. 0, or WHY_FAILED."""
    A = FMA[row]
    if fmi_time_(A[_SET_TIME], A[_C], t) != 0:
        return WHY_FAILED
    if nx > 0 and fmi_array_(A[_SET_STATES], A[_C], FMV.ctypes.data + 8 * x, nx) != 0:
        return WHY_FAILED
    return 0


@jit
def _indicators(A: np.ndarray, FMV: np.ndarray, z: int, nz: int) -> int:
    """The event indicators now into FMV[z:z+nz], then kept as the previous frame time's
    (FMV[z+nz:z+2*nz]): how many changed sign since then, or -1 if the call failed."""
    if nz == 0:
        return 0
    if fmi_array_(A[_INDICATORS], A[_C], FMV.ctypes.data + 8 * z, nz) != 0:
        return -1
    crossed = 0
    for i in range(nz):
        if (FMV[z + i] > 0.0) != (FMV[z + nz + i] > 0.0):
            crossed += 1
        FMV[z + nz + i] = FMV[z + i]
    return crossed


@jit
def fmi_detect_(FMA: np.ndarray, row: int, FMV: np.ndarray, x: int, nx: int, z: int,
                nz: int, info: int, t: float, k: int, v3: bool) -> int:
    """The FMU of FMA's `row` at frame time t (frame k): its time and its states (FMV[x:x+nx],
    the diagram's) set; after frame 0, its integrator step completed and whether an event is
    due: the FMU asks for one, an event indicator's sign (FMV[z:z+nz] now) differs from the
    previous frame time's (FMV[z+nz:z+2*nz]), or its next time event (FMV[info+4]) is at or
    before t. -1: an event is due (the caller enters event mode, `fmi_event_`); 0: none; else
    why it failed (WHY_*). FMV[info+5], which says the states changed, is cleared."""
    if fmi_states_(FMA, row, FMV, x, nx, t) != 0:
        return WHY_FAILED
    FMV[info + 5] = 0.0
    if k == 0:  # (its initialization handled the events at the start)
        return 0
    A = FMA[row]
    c = A[_C]
    data = FMV.ctypes.data
    at = data + 8 * info
    _clear(FMV, info)
    if fmi_completed_(A[_COMPLETED], c, at, v3) != 0:
        return WHY_FAILED
    if _flag(at, 1, v3):
        return WHY_TERMINATE
    event = _flag(at, 0, v3) or t >= FMV[info + 4]  # (asked for, or a time event due)
    crossed = _indicators(A, FMV, z, nz)
    if crossed < 0:
        return WHY_FAILED
    return -1 if event or crossed else 0


@jit
def fmi_event_(FMA: np.ndarray, row: int, FMV: np.ndarray, x: int, nx: int, z: int, nz: int,
               info: int, v3: bool) -> int:
    """The FMU of FMA's `row`, in event mode (the caller entered it and set its discrete
    inputs): its discrete states updated until they settle, continuous-time mode again, its
    states read into FMV[x:x+nx] if it says they changed (FMV[info+5] then 1.0), its event
    indicators read again (now and as the previous frame time's). 0, or WHY_*."""
    why = _settle(FMA[row], FMV, info, v3)
    if why != 0:
        return why
    A = FMA[row]
    if FMV[info + 5] != 0.0 and nx > 0 and \
            fmi_array_(A[_GET_STATES], A[_C], FMV.ctypes.data + 8 * x, nx) != 0:
        return WHY_FAILED
    return WHY_FAILED if _indicators(A, FMV, z, nz) < 0 else 0
