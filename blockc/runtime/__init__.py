"""What generated kernels call: helpers compiled once by numba and shared by every program.

One module per family of helpers: `core` (the language's arithmetic, compiled from
`blockc.ir.ieee`, and reductions), `tables` (function generation), `signals` (the noise
generator), and `pipeline` (the compiler pipeline kernels use). Each helper gives IEEE results
(inf, nan) instead of raising, so that a diagram computes the same numbers compiled and as plain
Python (NUMBA_DISABLE_JIT=1).

This package itself does not load numba: `HELPERS` says which module defines each name a
generated module may import (the code generator imports only those a diagram uses), and a helper
read as an attribute (`blockc.runtime.clamp_`) loads its module on first use.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["HELPERS", "MODULES", "helper_module", "python_impl"]

# Every helper generated code may call, by the module (blockc.runtime.<module>) that defines it.
MODULES: dict[str, tuple[str, ...]] = {
    "core": ("div_", "pow_", "sq_", "mod_", "sqrt_", "exp_", "log_", "log10_", "asin_", "acos_",
             "sin_", "cos_", "tan_", "sinh_", "cosh_", "floor_", "ceil_", "sign_", "clamp_",
             "min_", "max_", "wrap_", "deadband_", "quant_", "vsum_", "vmean_", "vmin_",
             "vmax_"),
    "tables": ("tab1_", "tab1c_", "tab2_", "tab2c_"),
    "signals": ("noise_seed_", "noise_next_", "noise_rebase_", "noise_uniform_",
                "noise_gauss_"),
    "profiling": ("cycles_", "cycles_after_"),
    "fmi_calls": ("fmi2_do_step_", "fmi2_reals_", "fmi3_do_step_", "fmi3_floats_", "byte_at_",
                  "int32_at_", "store_byte_", "store_int32_", "fmi_round_"),
    "fmi_exchange": ("fmi_array_", "fmi_call_", "fmi_detect_", "fmi_event_", "fmi_states_"),
    "lanes": ("wld_", "wst_", "wget_", "wset_", "wsplat_", "wsel_", "wand_", "wor_", "wnot_",
              "wall_", "wany_", "wadd_", "wsub_", "wmul_", "wdiv_", "wneg_", "wlt_", "wle_",
              "wgt_", "wge_", "weq_", "wne_", "wabs_", "wsq_", "wsqrt_", "wfloor_", "wmin_",
              "wmax_", "wclamp_"),
}
HELPERS: dict[str, str] = {name: module for module, names in MODULES.items() for name in names}


def helper_module(name: str) -> ModuleType:
    """The (compiled) module that defines helper `name`."""
    return importlib.import_module(f"{__name__}.{HELPERS[name]}")


def python_impl(name: str):
    """The plain-Python implementation of a helper (what runs with NUMBA_DISABLE_JIT=1)."""
    m = helper_module(name)
    if name in m.PYTHON_IMPLS:
        return m.PYTHON_IMPLS[name]
    fn = getattr(m, name)
    return getattr(fn, "py_func", fn)


def __getattr__(name: str):
    if name in HELPERS:
        return getattr(helper_module(name), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
