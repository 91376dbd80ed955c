"""One instance of a co-simulation FMU (FMI 2.0 or 3.0), from its extraction to its free.

fmpy extracts the FMU, loads its library and calls its life-cycle functions (instantiate, set
up, initialize, terminate, free): Python's pace is enough for what happens once a run. What
happens every frame (set the inputs, step, get the outputs) is the compiled kernel's, through
the addresses `addresses` holds (runtime/fmi_calls.py). Each run and each thread gets an
instance of its own; `free` ends it, unloads the library (fmpy's freeInstance does) and removes
the extracted folder (fmpy's extract leaves one per call), after which the addresses are zeroed:
a freed instance's functions are never called again.
"""

from __future__ import annotations

import contextlib
import ctypes
import shutil
import tempfile
from pathlib import Path

import numpy as np

from ..errors import BlockcError
from .description import CO_SIMULATION, FmuModel

__all__ = ["ADDRESSES", "FmuInstance"]

# what `addresses` holds, in this order: the instance's pointer, then its functions'
ADDRESSES = ("instance", "set reals", "get reals", "do step")
FUNCTIONS = {"2.0": ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep"),
             "3.0": ("fmi3SetFloat64", "fmi3GetFloat64", "fmi3DoStep")}


class FmuInstance:
    """A co-simulation FMU instantiated, its start values and parameters set, initialized at
    `start_time`; its log messages in `messages`."""

    def __init__(self, model: FmuModel, name: str, values: dict[str, float] | None = None,
                 start_time: float = 0.0):
        from fmpy import extract

        self.model = model
        self.name = name
        self.messages: list[str] = []
        self.addresses = np.zeros(len(ADDRESSES), dtype=np.int64)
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
                vr = model.variables[variable].value_reference
                self._call(f"set {variable}", slave.setFloat64 if v3 else slave.setReal, [vr],
                           [float(value)])
            self._call("initialize", slave.exitInitializationMode)
        except BaseException:
            self.free()
            raise
        self.addresses[0] = ctypes.cast(slave.component, ctypes.c_void_p).value or 0
        for j, function in enumerate(FUNCTIONS[model.fmi_version], start=1):
            self.addresses[j] = ctypes.cast(getattr(slave.dll, function), ctypes.c_void_p).value

    def _instantiate2(self):
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        model = self.model
        slave = FMU2Slave(guid=model.guid, unzipDirectory=str(self._folder),
                          modelIdentifier=model.interfaces[CO_SIMULATION],
                          instanceName=self.name)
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
        from fmpy.fmi3 import FMU3Slave

        model = self.model
        slave = FMU3Slave(guid=model.guid, unzipDirectory=str(self._folder),
                          modelIdentifier=model.interfaces[CO_SIMULATION],
                          instanceName=self.name)
        self._call("instantiate", slave.instantiate, loggingOn=True, logMessage=self._log)
        return slave

    def get_reals(self, refs: list[int]) -> list[float]:
        """The values of the real variables `refs` (value references), now."""
        values: list[float] = []
        get = self._slave.getFloat64 if self.model.fmi_version == "3.0" else \
            self._slave.getReal
        self._call("get its outputs", lambda: values.extend(get(list(refs))))
        return values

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
