"""The one decorator every runtime helper is compiled with."""

from numba import njit

jit = njit(cache=True, nogil=True)
