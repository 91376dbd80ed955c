"""Code generation: the elaborated, scheduled diagram -> a Python module with a numba run loop."""

from .module import GeneratedModule, generate

__all__ = ["GeneratedModule", "generate"]
