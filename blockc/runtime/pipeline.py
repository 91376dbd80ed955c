"""The compiler pipeline generated kernels use: numba's nopython pipeline without its SSA
reconstruction pass.

Why: numba's SSA pass rewrites the whole function once per variable assigned in more than one
place, and in a generated frame every state is such a variable (set before the loop, updated in
it), so that pass grows with (states x statements) and dominated the compile time of big
diagrams (bench/compile_scale.py). Generated code gives every variable one type, which is all
type inference needs without SSA (numba worked that way before 0.50). If this numba's pipeline
does not have the pass, the default pipeline is used unchanged.
"""

from __future__ import annotations

from numba.core.compiler import CompilerBase, DefaultPassBuilder

from . import _jit  # noqa: F401  (numba's start-up without its BLAS probe: see _jit.py)

try:
    from numba.core.untyped_passes import ReconstructSSA
except ImportError:  # pragma: no cover - a numba without the pass
    ReconstructSSA = None

__all__ = ["KernelPipeline"]


class KernelPipeline(CompilerBase):
    def define_pipelines(self):
        pm = DefaultPassBuilder.define_nopython_pipeline(self.state)
        if ReconstructSSA is not None:
            pm.passes = [(p, d) for p, d in pm.passes if p is not ReconstructSSA]
        pm.finalize()
        return [pm]
