"""A system of parts compiled on their own: their modules loaded, and the loop that runs them.

Each part's module (codegen/part.py) is compiled by numba on its own and cached beside its file,
named by the hash of its text, so an edited controller leaves the engine's machine code as it
was: only the controller compiles. On a cold start the parts that are not in the cache compile
at once, each but the first in a process of its own (numba's compile holds the interpreter), and
this process then loads what they cached. The loop (runtime/parts.py) is compiled once for every
system and calls each part through its address.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from ..codegen.part import SystemModule
from ..runtime.part_abi import ARRAYS, CARRIED_DTYPES, CTX
from .cache import import_generated, is_compiled, write_generated

__all__ = ["SystemKernel"]

_NUMPY = {"f8": np.float64, "i8": np.int64, "u8": np.uint64, "b1": np.bool_}

# what a compiling process runs: import the module (numba compiles and caches its part)
_COMPILE = ("import sys\n"
            "from pathlib import Path\n"
            "from blockc.build.cache import import_generated\n"
            "import_generated(Path(sys.argv[1]))\n")


class SystemKernel:
    """The parts of a system, loaded; `call` runs them as one kernel would."""

    def __init__(self, system: SystemModule, image_size: int):
        self.system = system
        self.image_size = image_size
        self.paths = [write_generated(module.source) for _, module in system.parts]
        self.links = np.array(system.links, dtype=np.int64).reshape(-1, 2)
        self.width = ARRAYS + max(len(m.arrays) for _, m in system.parts)
        self.functions: np.ndarray | None = None

    def compiled(self) -> bool:
        """Whether every part's machine code is in the cache."""
        return not self.cold_parts()

    def cold_parts(self) -> list[str]:
        """The prefixes of the parts whose machine code is not in the cache."""
        return [prefix for prefix, _ in self._cold()]

    def _cold(self) -> list[tuple[str, Path]]:
        return [(prefix, path) for (prefix, _), path in zip(self.system.parts, self.paths,
                                                              strict=True)
                if not is_compiled(path)]

    def load(self) -> None:
        """Import every part, compiling the ones not in the cache, in parallel. A part whose
        process failed (or could not start) compiles here after the others, and says why."""
        cold = [path for _, path in self._cold()]
        others: list[subprocess.Popen] = []
        try:
            for path in cold[1:]:
                others.append(_compile_process(path))
        except OSError:  # (no process to be had: the parts compile here, one after the other)
            pass
        try:
            if cold:
                import_generated(cold[0])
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

    def call(self, P: np.ndarray, h: float, n_frames: int, decimate: int, LOG: np.ndarray,
             LI: list[np.ndarray], IN: np.ndarray, OUT: np.ndarray, STOP: np.ndarray
             ) -> tuple[int, int, int, np.ndarray]:
        """Run the parts: (frames done, rows logged, status, CHK), as a merged kernel."""
        from ..runtime.parts import run_parts_

        assert self.functions is not None, "load() first"
        system = self.system
        CHK = np.zeros(max(1, len(system.checks)))
        H = np.array([float(h)])
        P = np.ascontiguousarray(P, dtype=np.float64)
        keep: list[np.ndarray] = []  # every array a context points into, alive for the call

        def address(a: np.ndarray) -> int:
            keep.append(a)
            return a.ctypes.data

        CTXS = np.zeros((len(system.parts), self.width), dtype=np.int64)
        for p, (_, module) in enumerate(system.parts):
            row = CTXS[p]
            row[CTX["P"]] = P.ctypes.data + 8 * system.slot_offsets[p]
            row[CTX["TD"]] = address(module.table_data)
            row[CTX["TI"]] = address(module.int_data)
            row[CTX["SIG"]] = address(np.zeros(max(1, module.image.size)))
            row[CTX["IN"]], row[CTX["OUT"]] = IN.ctypes.data, OUT.ctypes.data
            row[CTX["LOG"]] = LOG.ctypes.data
            row[CTX["LI"]] = address(LI[p])
            row[CTX["CHK"]] = CHK.ctypes.data + 8 * system.check_offsets[p]
            row[CTX["H"]] = H.ctypes.data
            for dtype in CARRIED_DTYPES:
                row[CTX["X" + dtype]] = address(np.zeros(max(1, module.carried[dtype]),
                                                         dtype=_NUMPY[dtype]))
            row[CTX["image_size"]] = self.image_size
            row[CTX["log_rows"]], row[CTX["log_columns"]] = LOG.shape
            row[CTX["log_signals"]] = LI[p].shape[0]
            for j, sym in enumerate(module.arrays):
                row[ARRAYS + j] = address(np.zeros(sym.shape, dtype=_NUMPY[sym.dtype]))
        done, n_log, status = run_parts_(self.functions, CTXS, float(h), int(n_frames),
                                         int(decimate), LOG, self.links, IN, OUT, STOP)
        return done, n_log, status, CHK


def _compile_process(path: Path) -> subprocess.Popen:
    """A process that compiles the part at `path` into the cache, and says nothing."""
    env = dict(os.environ)
    package_root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [package_root, env.get("PYTHONPATH")]))
    return subprocess.Popen([sys.executable, "-c", _COMPILE, str(path)], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
