"""The one decorator every runtime helper is compiled with."""

from numba import njit

# error_model="numpy", as the kernels: a float division by zero gives inf or nan, as IEEE says,
# instead of a check and an exception (plain Python needs its own implementations for those).
jit = njit(cache=True, nogil=True, error_model="numpy")
