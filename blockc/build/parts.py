"""A system of parts compiled on their own: their modules loaded, and the loop that runs them.

Each part's module (codegen/part.py) is compiled by numba on its own and cached beside its file,
named by the hash of its text, so an edited controller leaves the engine's machine code as it
was: only the controller compiles. On a cold start the parts that are not in the cache compile
at once, in one lane per core: this process compiles the first lane's, a process of its own
each other lane's, one after the other (numba's compile holds the interpreter; a process costs
a second or two to start, so a lane takes several parts rather than a process each), and this
process then loads what they cached. The loop (runtime/parts.py) is compiled once for every
system and calls each part through its address.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from ..codegen.hooks import SIM_HOOKS
from ..codegen.part import SystemModule
from ..fmi.instance import ADDRESSES, FmuInstance
from ..ir.names import with_part
from ..runtime.part_abi import ARRAYS, CARRIED_DTYPES, CTX
from .cache import import_generated, is_compiled, write_generated
from .kernel import NUMPY_DTYPES, Call, open_fmus

__all__ = ["SystemKernel", "SystemRun"]


# what a compiling process runs: import each module (numba compiles and caches its part)
_COMPILE = ("import sys\n"
            "from pathlib import Path\n"
            "from blockc.build.cache import import_generated\n"
            "for path in sys.argv[1:]:\n"
            "    import_generated(Path(path))\n")


class SystemKernel:
    """The parts of a system, loaded; a `SystemRun` of them runs as one kernel would."""

    def __init__(self, system: SystemModule, loop: Callable[[], Callable] = SIM_HOOKS.parts_loop):
        self.system = system
        self.loop = loop  # the backend's loop over parts (KernelHooks.parts_loop)
        self.paths = [write_generated(module.source) for _, module in system.parts]
        self.links = np.array(system.links, dtype=np.int64).reshape(-1, 2)
        self.width = ARRAYS + max(len(m.arrays) for _, m in system.parts)
        self.functions: np.ndarray | None = None

    def compiled(self) -> bool:
        """Whether every part's machine code is in the cache."""
        return not self.cold_parts()

    def cold_parts(self) -> list[str]:
        """The labels of the parts whose machine code is not in the cache (SystemModule.labels:
        a system's prefixes, a diagram's segments)."""
        return [label for label, _ in self._cold()]

    def _cold(self) -> list[tuple[str, Path]]:
        return [(label, path) for label, path in zip(self.system.labels, self.paths, strict=True)
                if not is_compiled(path)]

    def load(self) -> None:
        """Import every part, compiling the ones not in the cache, in parallel. A part whose
        process failed (or could not start) compiles here after the others, and says why."""
        # (two parts of the same text are one module: compiled once)
        cold = list(dict.fromkeys(path for _, path in self._cold()))
        here, *lanes = _lanes(cold, _cores())
        others: list[subprocess.Popen] = []
        try:
            try:
                for lane in lanes:
                    others.append(_compile_process(lane))
            except OSError:  # (no process to be had: its lane's parts compile here, below)
                pass
            for path in here:
                import_generated(path)
            for process in others:
                process.wait()
        finally:  # interrupted, or the compile here failed: the others are not needed
            for process in others:
                if process.poll() is None:
                    process.kill()
                    process.wait()
        from ..runtime import parts  # noqa: F401  (the loop: compiled once, then cached)

        self.functions = np.array([import_generated(path).part.address for path in self.paths],
                                  dtype=np.int64)

    def start(self, P: np.ndarray, h: float, LI: list[np.ndarray], IN: np.ndarray,
              OUT: np.ndarray, backend_arg, fmu_values: Mapping[str, float] | None = None
              ) -> SystemRun:
        """A run of the parts: their memory, which `SystemRun.call` runs frames on;
        `backend_arg` is the backend's argument of its loop (the sim's stop flag, a hardware
        link's arrays); the parts' FMU instances made with their parameters' `fmu_values` (the
        system's names; None: no instances, for a call of no frames)."""
        assert self.functions is not None, "load() first"
        return SystemRun(self, P, h, LI, IN, OUT, backend_arg, fmu_values)


class SystemRun:
    """The memory of one run of a system's parts (their contexts, arrays and carried values),
    kept from one call of the loop to the next: a run in several calls resumes where the last
    one ended."""

    def __init__(self, kernel: SystemKernel, P: np.ndarray, h: float, LI: list[np.ndarray],
                 IN: np.ndarray, OUT: np.ndarray, backend_arg,
                 fmu_values: Mapping[str, float] | None = None):
        system = kernel.system
        self.backend_arg = backend_arg
        self.fmus: list[FmuInstance] = []
        self.kernel = kernel
        self.CHK = np.zeros(max(1, len(system.checks)))
        self.H = np.array([float(h)])
        self.P = np.ascontiguousarray(P, dtype=np.float64)
        self.IN, self.OUT = IN, OUT
        self.countdown = np.zeros(1, dtype=np.int64)
        self.keep: list[np.ndarray] = []  # every array a context points into, alive for the run
        self._carried: list[np.ndarray] = []  # what the next call reads of this one's
        # what a segment computed that later segments read (codegen/segments.py): carried, as
        # a task's output is written only when the task runs and read every frame
        self.XS = self._carry(np.zeros(max(1, system.cross_size)))

        def address(a: np.ndarray) -> int:
            self.keep.append(a)
            return a.ctypes.data

        self.CTXS = CTXS = np.zeros((len(system.parts), kernel.width), dtype=np.int64)
        for p, (prefix, module) in enumerate(system.parts):
            row = CTXS[p]
            row[CTX["P"]] = self.P.ctypes.data + 8 * system.slot_offsets[p]
            row[CTX["TD"]] = address(module.table_data)
            row[CTX["TI"]] = address(module.int_data)
            row[CTX["SIG"]] = address(self._carry(np.zeros(max(1, module.image.size))))
            bus = 8 * system.image_offset(p)  # (bytes: the part's region of each image)
            row[CTX["IN"]], row[CTX["OUT"]] = IN.ctypes.data + bus, OUT.ctypes.data + bus
            row[CTX["LI"]] = address(LI[p])
            row[CTX["CHK"]] = self.CHK.ctypes.data + 8 * system.check_offsets[p]
            row[CTX["H"]] = self.H.ctypes.data
            row[CTX["XS"]] = self.XS.ctypes.data
            for dtype in CARRIED_DTYPES:
                row[CTX["X" + dtype]] = address(self._carry(np.zeros(
                    max(1, module.carried[dtype]), dtype=NUMPY_DTYPES[dtype])))
            row[CTX["image_size"]] = system.bus_size
            row[CTX["log_signals"]] = LI[p].shape[0]
            for j, sym in enumerate(module.arrays):
                row[ARRAYS + j] = address(self._carry(np.zeros(sym.shape,
                                                               dtype=NUMPY_DTYPES[sym.dtype])))
            FMA = np.zeros((max(1, len(module.fmus)), len(ADDRESSES)), dtype=np.int64)
            FMV = np.zeros(len(module.fmu_refs))
            row[CTX["FMA"]], row[CTX["FMV"]] = address(FMA), address(FMV)
            row[CTX["FMR"]] = address(module.fmu_refs)
            if module.fmus and fmu_values is not None:
                try:
                    # (a diagram's segments, or its one part, have no prefix: the program's
                    # names are the diagram's own)
                    self.fmus += open_fmus(module, {
                        param: fmu_values[with_part(prefix, param) if prefix else param]
                        for slot in module.fmus for _, param in slot.params}, FMA, FMV,
                        h, prefix=f"{prefix}." if prefix else "")
                except BaseException:
                    self.close()
                    raise

    def _carry(self, a: np.ndarray) -> np.ndarray:
        self._carried.append(a)
        return a

    def state_arrays(self) -> list[np.ndarray]:
        """What the next call reads of this one's (build/state.py): each part's signal image,
        carried values and arrays, the images between the parts, the stop's countdown."""
        return [*self._carried, self.IN, self.OUT, self.countdown]

    def restart_decimation(self) -> None:
        """Log the next frame, then every decimate-th (KernelRun.restart_decimation)."""
        self.countdown[0] = 0

    def call(self, k0: int, n_frames: int, decimate: int, LOG: np.ndarray) -> Call:
        """Frames k0 to n_frames - 1, logged from row 0 of LOG, as a merged kernel's call."""
        CTXS = self.CTXS
        CTXS[:, CTX["LOG"]] = LOG.ctypes.data
        CTXS[:, CTX["log_rows"]], CTXS[:, CTX["log_columns"]] = LOG.shape
        loop = self.kernel.loop()
        t0 = time.perf_counter()
        done, n_log, status = loop(self.kernel.functions, CTXS, float(self.H[0]), int(k0),
                                   int(n_frames), int(decimate), LOG, self.kernel.links,
                                   self.IN, self.OUT, self.backend_arg, self.countdown)
        return Call(done, n_log, status, self.CHK, time.perf_counter() - t0)

    def close(self) -> None:
        """Free the parts' FMU instances (their addresses are not called again)."""
        for fmu in self.fmus:
            fmu.free()


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # (not on Linux)
        return os.cpu_count() or 1


def _lanes(paths: list[Path], n: int) -> list[list[Path]]:
    """`paths` shared among at most `n` lanes, balanced by their text's size (about their
    compile time): the largest first, each to the lane that has the least so far."""
    lanes: list[list[Path]] = [[] for _ in range(max(1, min(n, len(paths))))]
    sizes = [0] * len(lanes)
    for size, path in sorted(((p.stat().st_size, p) for p in paths), reverse=True):
        lane = sizes.index(min(sizes))
        lanes[lane].append(path)
        sizes[lane] += size
    return lanes


def _compile_process(paths: list[Path]) -> subprocess.Popen:
    """A process that compiles the parts at `paths` into the cache, and says nothing."""
    env = dict(os.environ)
    package_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [package_root, env.get("PYTHONPATH")]))
    return subprocess.Popen([sys.executable, "-c", _COMPILE, *map(str, paths)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
