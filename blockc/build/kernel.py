"""One run of a compiled kernel, in one call or in several.

A run in several calls (Program.run with `out=`: its log written as it goes, in memory of a
bounded size) calls the kernel once per stretch of frames. The kernel's values live in its
locals within a call; at its end it stores every value the next frame reads into the X arrays
(one per dtype, codegen/module.py's `carry`), and a call from k0 > 0 loads them instead of
setting the initial states. So the run computes what one call computes, bit for bit (tests
compare them).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..codegen.module import GeneratedModule
from ..codegen.part import PartModule
from ..fmi import read_fmu
from ..fmi.description import check_step
from ..fmi.instance import ADDRESSES, FmuInstance
from ..runtime.part_abi import CARRIED_DTYPES
from ..runtime.sampling import HEAD, ROW_HEAD

__all__ = ["Call", "KernelRun", "NUMPY_DTYPES", "open_fmus"]

NUMPY_DTYPES = {"f8": np.float64, "i8": np.int64, "u8": np.uint64, "b1": np.bool_}


@dataclass(frozen=True)
class Call:
    """What one call of a kernel did."""

    done: int  # the first frame not run (the run's frames so far)
    rows: int  # rows logged by this call, from row 0 of its LOG
    status: int  # COMPLETED, a state check's index (a fault), or a backend's reason to stop
    CHK: np.ndarray  # the checked values, where a fault is found
    wall: float  # s, the call alone


class KernelRun:
    """The memory of one run of a kernel: its arguments, the values carried from one call to
    the next, and the run's own FMU instances (`fmu_values`: each FMU parameter's value by
    the diagram's name for it; None: no instances); `close` frees them. A merged system's
    kernel (`bus`) writes its input image itself, from its parts' outputs: it carries it."""

    def __init__(self, kernel: Callable, generated: GeneratedModule, P: np.ndarray, h: float,
                 LI: np.ndarray, IN: np.ndarray, OUT: np.ndarray, extra: tuple = (),
                 counters: tuple = (), fmu_values: Mapping[str, float] | None = None,
                 samples: tuple[np.ndarray, np.ndarray] | None = None, bus: bool = False):
        g = generated
        self.kernel = kernel
        self.head = (P, g.table_data, g.int_data, float(h))
        self.CHK = np.zeros(max(1, len(g.checks)))
        SIG = np.zeros(g.image.size)  # the signal image the log reads (codegen/image.py)
        X = tuple(np.zeros(max(1, g.carried.get(d, 0)), dtype=NUMPY_DTYPES[d])
                  for d in CARRIED_DTYPES)
        FMA = np.zeros((max(1, len(g.fmus)), len(ADDRESSES)), dtype=np.int64)
        FMV = np.zeros(len(g.fmu_refs))
        # (none for a call that runs no frame: the warm-up that compiles or loads the kernel)
        self.fmus = open_fmus(g, fmu_values, FMA, FMV, h) if g.fmus and fmu_values is not None \
            else []
        # what a live run's master samples, and the ring it is sampled into (none: nothing)
        self.DQ, self.DR = samples or (np.zeros(HEAD, dtype=np.int64), np.zeros((1, ROW_HEAD + 1)))
        self.tail = (LI, SIG, IN, OUT, self.CHK, *X, FMA, FMV, g.fmu_refs, self.DQ, self.DR,
                     *extra, *counters)
        self._carried = (SIG, OUT, *X, *((IN,) if bus else ()))
        self._countdown = (X[CARRIED_DTYPES.index("i8")], g.countdown_at)

    def state_arrays(self) -> list[np.ndarray]:
        """What the next call reads of this one's (build/state.py): the signal image, the
        output image and the carried values (the input image is the run's own, but for a
        merged system's, whose bus fills it)."""
        return list(self._carried)

    def restart_decimation(self) -> None:
        """Log the next frame, then every decimate-th: a run from a state saved by a run of
        another decimation (whose countdown means nothing to this one)."""
        X, at = self._countdown
        X[at] = 0

    def close(self) -> None:
        """Free the run's FMU instances (their addresses are not called again)."""
        for fmu in self.fmus:
            fmu.free()

    def call(self, k0: int, n_frames: int, decimate: int, LOG: np.ndarray) -> Call:
        """Frames k0 to n_frames - 1, logged from row 0 of LOG."""
        t0 = time.perf_counter()
        done, n_log, status = self.kernel(*self.head, int(k0), int(n_frames), int(decimate),
                                          LOG, *self.tail)
        return Call(int(done), int(n_log), int(status), self.CHK, time.perf_counter() - t0)


def open_fmus(g: GeneratedModule | PartModule, values: Mapping[str, float], FMA: np.ndarray,
              FMV: np.ndarray, h: float, prefix: str = "") -> list[FmuInstance]:
    """An instance of each of the kernel's (or a part's) FMUs for one run, initialized with
    its parameters' `values`, named by its node (after the part's `prefix`): its addresses in
    its row of FMA, its initial outputs in FMV (what frame 0 reads; a model-exchange FMU's
    initial states, event indicators and next time event too). On an error the ones made so
    far are freed."""
    instances: list[FmuInstance] = []
    try:
        for slot in g.fmus:
            model = read_fmu(Path(slot.path), slot.span, slot.interface)
            check_step(model.name, slot.fixed_step, h, slot.span)  # (a run at another frame)
            fmu = FmuInstance(model, prefix + slot.node, {var: values[param] for var, param
                                                           in slot.params})
            instances.append(fmu)
            FMA[slot.row] = fmu.addresses
            fmu.get_outputs(FMV, slot.out_at, list(slot.outputs), list(slot.out_kinds))
            FMV[slot.why_at] = 0.0
            fmu.watch(FMV, slot.why_at)
            if slot.x_at >= 0:  # (model exchange: blocks/fmu_exchange.py)
                FMV[slot.x_at:slot.x_at + slot.nx] = fmu.states
                FMV[slot.z_at:slot.z_at + slot.nz] = fmu.indicators
                FMV[slot.z_at + slot.nz:slot.z_at + 2 * slot.nz] = fmu.indicators
                FMV[slot.info_at + 4] = fmu.next_event
    except BaseException:
        for fmu in instances:
            fmu.free()
        raise
    return instances
