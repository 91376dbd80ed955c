"""One instance of an FMU (FMI 2.0 or 3.0, co-simulation or model exchange), from its
extraction to its free.

fmpy extracts the FMU, loads its library and calls its life-cycle functions (instantiate, set
up, initialize, terminate, free): Python's pace is enough for what happens once a run. A
model-exchange FMU's initialization ends here too: its events at the start time handled, its
continuous-time mode entered, its initial states and event indicators read (`states`,
`indicators`, `next_event`). What happens every frame (set the inputs, step or evaluate, get the
outputs, events) is the compiled kernel's, through the addresses `addresses` holds
(runtime/fmi_calls.py, runtime/fmi_exchange.py). Each run and each thread gets an
instance of its own; `free` ends it, unloads the library (fmpy's freeInstance does) and removes
the extracted folder (fmpy's extract leaves one per call), after which the addresses are zeroed:
a freed instance's functions are never called again.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import shutil
import tempfile
import threading
from pathlib import Path

import numpy as np

from ..errors import BlockcError
from .description import CO_SIMULATION, MODEL_EXCHANGE, FmuModel

__all__ = ["ADDRESSES", "FmuInstance"]

# what `addresses` holds, in this order: the instance's pointer, then its functions' (those of
# the other interface 0)
ADDRESSES = ("instance", "set reals", "get reals", "do step", "set time",
             "set continuous states", "get derivatives", "get event indicators",
             "get continuous states", "completed integrator step", "enter event mode",
             "update discrete states", "enter continuous time mode", "set integers",
             "get integers", "set booleans", "get booleans")
# the C function at each address, by FMI version ((2.0's, 3.0's) names after fmi2 / fmi3):
# those of both interfaces, then each interface's own
_BOTH = {"set reals": ("SetReal", "SetFloat64"), "get reals": ("GetReal", "GetFloat64"),
         "set integers": ("SetInteger", "SetInt32"), "get integers": ("GetInteger", "GetInt32"),
         "set booleans": ("SetBoolean", "SetBoolean"),
         "get booleans": ("GetBoolean", "GetBoolean")}
FUNCTIONS = {
    CO_SIMULATION: {**_BOTH, "do step": ("DoStep", "DoStep")},
    MODEL_EXCHANGE: {
        **_BOTH, "set time": ("SetTime", "SetTime"),
        "set continuous states": ("SetContinuousStates", "SetContinuousStates"),
        "get derivatives": ("GetDerivatives", "GetContinuousStateDerivatives"),
        "get event indicators": ("GetEventIndicators", "GetEventIndicators"),
        "get continuous states": ("GetContinuousStates", "GetContinuousStates"),
        "completed integrator step": ("CompletedIntegratorStep", "CompletedIntegratorStep"),
        "enter event mode": ("EnterEventMode", "EnterEventMode"),
        "update discrete states": ("NewDiscreteStates", "UpdateDiscreteStates"),
        "enter continuous time mode": ("EnterContinuousTimeMode", "EnterContinuousTimeMode")}}
# fmpy's methods that set and get a kind of variable (fmi/description.KINDS), by FMI version
_SETTERS = {"2.0": {"real": "setReal", "integer": "setInteger", "boolean": "setBoolean"},
            "3.0": {"real": "setFloat64", "integer": "setInt32", "boolean": "setBoolean"}}
_GETTERS = {"2.0": {"real": "getReal", "integer": "getInteger", "boolean": "getBoolean"},
            "3.0": {"real": "getFloat64", "integer": "getInt32", "boolean": "getBoolean"}}
# updates of the discrete states at the start time before they must have settled
_EVENT_ITERATIONS = 100
# fmpy changes the process's working folder to an FMU's library folder while it loads the
# library, then back to the one it found; two threads loading at once (a study's runs) can
# leave the process in a folder that `free` then removes, and a failed load leaves it there
_LOADING = threading.Lock()


class FmuInstance:
    """An FMU instantiated for the interface its model says (`model.interface`), its start
    values and parameters set, initialized at `start_time`; its log messages in `messages`."""

    def __init__(self, model: FmuModel, name: str, values: dict[str, float] | None = None,
                 start_time: float = 0.0):
        from fmpy import extract

        self.model = model
        self.name = name
        self.messages: list[str] = []
        self.addresses = np.zeros(len(ADDRESSES), dtype=np.int64)
        exchange = model.interface == MODEL_EXCHANGE
        self.states = np.zeros(len(model.states))  # (model exchange: its initial states,
        self.indicators = np.zeros(model.n_indicators)  # event indicators and next time event)
        self.next_event = np.inf
        self._why: tuple[np.ndarray, int] | None = None
        self._slave = None
        self._folder = Path(tempfile.mkdtemp(prefix="blockc-fmu-"))
        v3 = model.fmi_version == "3.0"
        try:
            extract(str(model.path), unzipdir=str(self._folder))
            slave = (self._instantiate3 if v3 else self._instantiate2)()
            self._slave = slave
            if v3:
                self._call("initialize", slave.enterInitializationMode, startTime=start_time)
            else:
                self._call("set up", slave.setupExperiment, startTime=start_time)
                self._call("initialize", slave.enterInitializationMode)
            for variable, value in (values or {}).items():
                self._set(variable, value)
            self._call("initialize", slave.exitInitializationMode)
            if exchange:
                self._start_continuous_time(slave)
        except BaseException:
            self.free()
            raise
        self.addresses[0] = ctypes.cast(slave.component, ctypes.c_void_p).value or 0
        for address, names in FUNCTIONS[model.interface].items():
            function = f"fmi{model.fmi_version[0]}{names[v3]}"
            self.addresses[ADDRESSES.index(address)] = ctypes.cast(
                getattr(slave.dll, function), ctypes.c_void_p).value

    def _set(self, variable: str, value: float) -> None:
        """A parameter's (or start) value, by its kind: an integer's must be whole, a
        boolean's 0 or 1."""
        model = self.model
        v = model.variables[variable]
        kind = model.kind(v)
        if kind == "integer" and not (float(value).is_integer() and
                                      -2 ** 31 <= value < 2 ** 31):
            raise BlockcError(f"FMU '{model.name}' ({self.name}): '{variable}' is an integer "
                              f"parameter; {value:g} is not a whole number a C int holds",
                              model.where)
        if kind == "boolean" and value not in (0, 1):
            raise BlockcError(f"FMU '{model.name}' ({self.name}): '{variable}' is a boolean "
                              f"parameter, 0 or 1; got {value:g}", model.where)
        said = float(value) if kind == "real" else int(value) if kind == "integer" else \
            bool(value)
        self._call(f"set {variable}", getattr(self._slave, _SETTERS[model.fmi_version][kind]),
                   [v.value_reference], [said])

    def _start_continuous_time(self, slave) -> None:
        """Model exchange, after its initialization (in event mode): its discrete states
        updated until they settle, continuous-time mode, its states and event indicators read."""
        update = slave.updateDiscreteStates if self.model.fmi_version == "3.0" else \
            slave.newDiscreteStates
        reported: list = []
        for _ in range(_EVENT_ITERATIONS):
            reported.clear()
            self._call("update its discrete states at the start",
                       lambda: reported.extend(update()))
            needed, terminate, _, _, defined, next_time = reported
            if terminate:
                raise BlockcError(f"FMU '{self.model.name}' ({self.name}) asked to end the "
                                  "simulation at its start", self.model.where)
            if not needed:
                break
        else:
            raise BlockcError(f"FMU '{self.model.name}' ({self.name}): its discrete states did "
                              f"not settle at the start in {_EVENT_ITERATIONS} updates",
                              self.model.where)
        self.next_event = float(next_time) if defined else np.inf
        self._call("enter continuous-time mode", slave.enterContinuousTimeMode)
        for array, get in ((self.states, slave.getContinuousStates),
                           (self.indicators, slave.getEventIndicators)):
            if array.size:
                self._call("get its states and event indicators", get,
                           array.ctypes.data_as(ctypes.POINTER(ctypes.c_double)), array.size)

    def watch(self, cells: np.ndarray, at: int) -> None:
        """Where the kernel says why this instance failed (model exchange: runtime/
        fmi_exchange.WHY_*), read by `why`."""
        self._why = (cells, at)

    @property
    def why(self) -> int:
        """Why the kernel stopped calling this instance (0: it did not)."""
        return int(self._why[0][self._why[1]]) if self._why is not None else 0

    def _instantiate2(self):
        from fmpy.fmi2 import (
            FMU2Model,
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        slave = self._loaded(FMU2Model if self.model.interface == MODEL_EXCHANGE else FMU2Slave)
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc().calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc().free)
        self._callbacks = callbacks  # (alive as long as the instance: C keeps its pointer)
        with contextlib.suppress(Exception):  # (a platform without fmpy's proxy)
            from fmpy.logging import addLoggerProxy  # formats a message's printf arguments

            addLoggerProxy(ctypes.byref(callbacks))
        self._call("instantiate", slave.instantiate, callbacks=callbacks, loggingOn=True)
        return slave

    def _instantiate3(self):
        from fmpy.fmi3 import FMU3Model, FMU3Slave

        slave = self._loaded(FMU3Model if self.model.interface == MODEL_EXCHANGE else FMU3Slave)
        self._call("instantiate", slave.instantiate, loggingOn=True, logMessage=self._log)
        return slave

    def get_outputs(self, cells: np.ndarray, at: int, names: list[str],
                    kinds: list[str]) -> None:
        """The values of the variables `names` now, into `cells[at:]` as the kernel keeps them
        (one slot each: a real as itself, an integer as a C int, a boolean as a C int in FMI
        2.0 and a C bool in 3.0: blocks/fmu.py)."""
        model = self.model
        for j, (name, kind) in enumerate(zip(names, kinds, strict=True)):
            got: list = []
            get = getattr(self._slave, _GETTERS[model.fmi_version][kind])
            vr = model.variables[name].value_reference
            self._call("get its outputs", lambda g=get, r=vr, into=got: into.extend(g([r])))
            slot = cells[at + j:at + j + 1]
            if kind == "real":
                slot[0] = got[0]
            elif kind == "integer" or model.fmi_version == "2.0":
                slot.view(np.int32)[0] = int(got[0])
            else:
                slot.view(np.uint8)[0] = int(bool(got[0]))

    def _loaded(self, kind):
        """fmpy's object of `kind` for this instance, its library loaded: one load at a time,
        the process's working folder as it was; a library that does not load (not one for
        this machine, a damaged file) is the FMU's error, at its block."""
        model = self.model
        with _LOADING:
            folder = os.getcwd()
            try:
                return kind(guid=model.guid, unzipDirectory=str(self._folder),
                            modelIdentifier=model.interfaces[model.interface],
                            instanceName=self.name)
            except Exception as exc:  # (fmpy raises a bare Exception for it)
                said = str(exc).rstrip(".").replace(f"{self._folder}{os.sep}", "")  # (in it)
                raise BlockcError(f"FMU '{model.name}' ({self.name}): its library does not "
                                  f"load ({said})", model.where) from None
            finally:
                os.chdir(folder)

    def _log(self, *args) -> None:
        """The FMU's logger (FMI 2.0's and 3.0's: the message comes last): keep its text."""
        message = args[-1]
        self.messages.append(message.decode("utf-8", "replace") if message else "")

    def _call(self, what: str, function, *args, **kwargs) -> None:
        try:
            function(*args, **kwargs)
        except Exception as exc:
            said = f": {'; '.join(self.messages)}" if self.messages else ""
            raise BlockcError(f"FMU '{self.model.name}' ({self.name}) failed to {what} "
                              f"({str(exc).rstrip('.')}){said}", self.model.where) from None

    def free(self) -> None:
        """Terminate and free the instance, unload its library, remove its folder (again: a
        no-op)."""
        self.addresses[:] = 0
        slave, self._slave = self._slave, None
        if slave is not None:
            # (an instance that failed may refuse to terminate; it is freed all the same)
            with contextlib.suppress(Exception):
                slave.terminate()
            slave.freeInstance()
        shutil.rmtree(self._folder, ignore_errors=True)

    def __enter__(self) -> FmuInstance:
        return self

    def __exit__(self, *exc) -> None:
        self.free()


def _libc() -> ctypes.CDLL:
    return ctypes.CDLL(None)
