"""An FMU's own C functions called by address from compiled code (runtime/fmi_calls.py), on an
instance blockc/fmi/instance.py made: the same numbers as fmpy's own calls, step for step; a
failed step is its status and the FMU's message; a failed initialization one message; every
instance freed and its folder removed."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from blockc.errors import BlockcError, Span
from blockc.fmi import read_fmu
from blockc.fmi.instance import ADDRESSES, FmuInstance
from blockc.runtime.fmi_calls import fmi2_do_step_, fmi2_reals_
from tests.fmus.build import build

COMPONENT, SET_REAL, GET_REAL, DO_STEP = (ADDRESSES.index(n) for n in ADDRESSES[:4])


@numba.njit(nogil=True)
def _steps(A, U, h, Y, VR_IN, VR_OUT, V):
    """u = U[k], a step from k*h, y after it: (steps done, the first status not OK, or 0)."""
    for k in range(U.shape[0]):
        V[0] = U[k]
        status = fmi2_reals_(A[SET_REAL], A[COMPONENT], VR_IN.ctypes.data, 1, V.ctypes.data)
        if status == 0:
            status = fmi2_do_step_(A[DO_STEP], A[COMPONENT], k * h, h, 1)
        if status == 0:
            status = fmi2_reals_(A[GET_REAL], A[COMPONENT], VR_OUT.ctypes.data, 1,
                                 V.ctypes.data)
        if status != 0:
            return k, status
        Y[k] = V[0]
    return U.shape[0], 0


@pytest.fixture(scope="module")
def lag(tmp_path_factory):
    return read_fmu(build("lag2", tmp_path_factory.mktemp("fmus")), Span("d.blk", 2, 3, 2, 9))


def _refs(*vrs: int) -> np.ndarray:
    return np.array(vrs, dtype=np.uint32)


def test_steps_by_address_are_fmpys_steps_bit_for_bit(lag) -> None:
    n, h = 5000, 1e-3
    U = np.sin(np.arange(n) * 0.01)
    Y = np.empty(n)
    with FmuInstance(lag, "compiled", {"T": 0.05, "y0": 0.3}) as fmu:
        assert _steps(fmu.addresses, U, h, Y, _refs(0), _refs(1), np.zeros(1)) == (n, 0)
    with FmuInstance(lag, "fmpy", {"T": 0.05, "y0": 0.3}) as fmu:
        slave = fmu._slave
        by_fmpy = np.empty(n)
        for k in range(n):
            slave.setReal([0], [U[k]])
            slave.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
            by_fmpy[k] = slave.getReal([1])[0]
    np.testing.assert_array_equal(Y, by_fmpy)
    # and the model: the first step from y0 = 0.3 with u = 0 held over it
    assert Y[0] == 0.3 * np.exp(-h / 0.05)


def test_two_instances_of_one_fmu_keep_their_own_state(lag) -> None:
    U = np.ones(100)
    with FmuInstance(lag, "fast", {"T": 0.01}) as fast, \
            FmuInstance(lag, "slow", {"T": 1.0}) as slow:
        a, b = np.empty(100), np.empty(100)
        for k in range(100):  # interleaved, step by step
            _steps(fast.addresses, U[k:k + 1], 1e-3, a[k:k + 1], _refs(0), _refs(1), np.zeros(1))
            _steps(slow.addresses, U[k:k + 1], 1e-3, b[k:k + 1], _refs(0), _refs(1), np.zeros(1))
    assert a[-1] == pytest.approx(1 - np.exp(-0.1 / 0.01), rel=1e-12)
    assert b[-1] == pytest.approx(1 - np.exp(-0.1 / 1.0), rel=1e-12)


def test_a_failed_step_is_its_status_and_the_fmus_message(lag) -> None:
    with FmuInstance(lag, "bad", {"T": 0.05}) as fmu:
        done = _steps(fmu.addresses, np.ones(3), -1.0, np.empty(3), _refs(0), _refs(1),
                      np.zeros(1))
        assert done == (0, 3)  # fmi2Error at the first step
        assert fmu.messages == ["the step must be positive"]


def test_a_failed_initialization_is_one_message_and_frees_the_instance(lag,
                                                                      fmu_folders) -> None:
    with pytest.raises(BlockcError) as info:
        FmuInstance(lag, "neg", {"T": -1.0})
    assert info.value.message == ("FMU 'lag' (neg) failed to initialize (fmi2ExitInitialization"
                                  "Mode failed with status 3 (error)): T must be positive")
    assert info.value.span == lag.where
    assert fmu_folders() == []


def test_a_freed_instance_has_no_addresses_and_no_folder(lag) -> None:
    fmu = FmuInstance(lag, "once")
    folder = fmu._folder
    assert folder.is_dir() and np.all(fmu.addresses[:4] != 0)  # (co-simulation's)
    fmu.free()
    assert not folder.exists() and np.all(fmu.addresses == 0)
    fmu.free()  # (again: nothing)


def test_the_kernels_columns_of_fma_are_the_instances_addresses() -> None:
    """The code generator's and the runtime's columns of FMA (which cannot import fmi/) are
    where fmi/instance.py puts each function's address."""
    from blockc.blocks import fmu
    from blockc.runtime import fmi_calls, fmi_exchange

    for kind in ("real", "integer", "boolean"):
        plural = "reals" if kind == "real" else f"{kind}s"
        assert ADDRESSES[fmu.SET_COLUMN[kind]] == f"set {plural}"
        assert ADDRESSES[fmu.GET_COLUMN[kind]] == f"get {plural}"
    for name, column in (("instance", fmi_exchange._C), ("set time", fmi_exchange._SET_TIME),
                         ("set continuous states", fmi_exchange._SET_STATES),
                         ("get derivatives", fmi_exchange._DERIVATIVES),
                         ("get event indicators", fmi_exchange._INDICATORS),
                         ("get continuous states", fmi_exchange._GET_STATES),
                         ("completed integrator step", fmi_exchange._COMPLETED),
                         ("enter event mode", fmi_exchange._ENTER_EVENT),
                         ("update discrete states", fmi_exchange._DISCRETE),
                         ("enter continuous time mode", fmi_exchange._ENTER_CONTINUOUS)):
        assert ADDRESSES.index(name) == column, name
    assert fmu.INT32_LIMIT == fmi_calls.INT32_LIMIT == 2 ** 31 - 0.5
